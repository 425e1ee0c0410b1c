//! Barycentric embedding of points in a tet mesh (seed part 11's anchoring): each point is
//! tied to the tet that contains it by weights `w` with `p = sum w_k x_k`, `sum w_k = 1`, so
//! that a detailed surface follows a coarse simulated tet mesh.
//!
//! Tets are binned by their bounding boxes in a uniform grid (cell = the mean edge length);
//! a point tests the tets of its cell and keeps the one where its smallest weight is largest.
//! A point outside every tet keeps the nearest tet by that measure (searching outward ring by
//! ring) with extrapolated weights (some negative), and is listed in [`Embedding::outside`]:
//! `apply` still reproduces it exactly at rest, nothing is dropped.
//!
//! ```
//! use hooke_core::mesh::{TetMesh, embed};
//! use nalgebra::Vector3;
//! let m = TetMesh::try_new(vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()], vec![[0, 1, 2, 3]]).unwrap();
//! let e = embed(&[Vector3::new(0.25, 0.25, 0.25)], &m).unwrap();
//! assert_eq!(e.tet_indices, vec![0]);
//! assert!(e.weights[0].iter().all(|w| (w - 0.25).abs() < 1e-15));
//! let moved: Vec<_> = m.vertices.iter().map(|v| 2.0 * v).collect();
//! assert!((e.apply(&moved).unwrap()[0] - Vector3::repeat(0.5)).norm() < 1e-15);
//! ```

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mesh::TetMesh;

/// Weights within this of 0 count as inside (points on shared faces and edges).
pub const INSIDE_TOLERANCE: f64 = 1e-10;

/// For each embedded point: the tet that contains it and its barycentric weights there.
#[derive(Debug, Clone, PartialEq)]
pub struct Embedding {
    /// Containing tet of each point.
    pub tet_indices: Vec<u32>,
    /// Barycentric weights of each point in its tet (each row sums to 1).
    pub weights: Vec<[f64; 4]>,
    /// The tets of the mesh (copied), so that [`Embedding::apply`] needs only positions.
    pub tets: Vec<[u32; 4]>,
    /// Number of vertices of the mesh the weights refer to.
    pub vertex_count: usize,
    /// Points that lie in no tet (their weights extrapolate from the nearest one).
    pub outside: Vec<u32>,
}

/// How far outside its tet a point may lie before [`Embedding::extrapolation_warning`] warns:
/// its smallest weight below minus this (a quarter of the tet's height beyond the face).
pub const FAR_OUTSIDE: f64 = 0.25;

impl Embedding {
    /// The points outside every tet whose smallest weight is below `-depth` (`depth >= 0`: how
    /// far out, as a fraction of the tet's height over the face they lie beyond), and the
    /// smallest weight among them (0 when there are none).
    ///
    /// ```
    /// use hooke_core::mesh::{embed, shapes};
    /// use nalgebra::Vector3;
    /// let cube = shapes::tet_box([1.0; 3], [2, 2, 2]).unwrap();
    /// let e = embed(&[Vector3::new(0.1, 0.2, 0.0), Vector3::new(0.5, 0.0, 2.0)], &cube).unwrap();
    /// let (far, lowest) = e.extrapolated_beyond(0.25);
    /// assert_eq!(far, 1);
    /// assert!(lowest < -1.0, "{lowest}");
    /// ```
    pub fn extrapolated_beyond(&self, depth: f64) -> (usize, f64) {
        let lowest = |i: u32| self.weights[i as usize].iter().copied().fold(f64::INFINITY, f64::min);
        self.outside
            .iter()
            .map(|&i| lowest(i))
            .filter(|&w| w < -depth)
            .fold((0, 0.0), |(n, m), w| (n + 1, w.min(m)))
    }

    /// The warning for points that lie far outside every tet (smallest weight below
    /// `-`[`FAR_OUTSIDE`]): their weights extrapolate the nearest tet, so they swing with its
    /// every deformation. `what` names the caller. `None` when there are none.
    pub fn extrapolation_warning(&self, what: &str) -> Option<String> {
        let (far, lowest) = self.extrapolated_beyond(FAR_OUTSIDE);
        if far == 0 {
            return None;
        }
        Some(format!(
            "{what}: {far} of {} points lie outside every tet by more than {FAR_OUTSIDE} of its height \
             (the farthest with weight {lowest:.3}); their positions are extrapolated from the nearest tet \
             and swing with its every deformation (embed a surface the tets enclose, such as the one \
             tetrahedralize filled; `Embedding.outside` lists every point outside)",
            self.tet_indices.len()
        ))
    }

    /// The embedded points for tet-mesh vertex positions `positions` (one row per mesh vertex).
    pub fn apply(&self, positions: &[Vector3<f64>]) -> Result<Vec<Vector3<f64>>> {
        if positions.len() != self.vertex_count {
            return Err(Error::ShapeMismatch {
                what: "embedding positions (one per tet-mesh vertex)",
                expected: self.vertex_count,
                got: positions.len(),
            });
        }
        Ok(self.apply_unchecked(positions))
    }

    /// [`Embedding::apply`] for positions known to have the right length.
    pub fn apply_unchecked(&self, positions: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        self.tet_indices
            .iter()
            .zip(&self.weights)
            .map(|(&t, w)| {
                let tet = self.tets[t as usize];
                (0..4).map(|k| w[k] * positions[tet[k] as usize]).sum()
            })
            .collect()
    }
}

/// Barycentric weights of `p` in the tet `q` (`None` if the tet is flat).
pub fn barycentric(q: &[Vector3<f64>; 4], p: &Vector3<f64>) -> Option<[f64; 4]> {
    let m = Matrix3::from_columns(&[q[1] - q[0], q[2] - q[0], q[3] - q[0]]);
    let l = m.try_inverse()? * (p - q[0]);
    Some([1.0 - l.x - l.y - l.z, l.x, l.y, l.z])
}

/// A uniform grid over tets' bounding boxes.
struct Grid {
    lo: Vector3<f64>,
    cell: f64,
    dims: [usize; 3],
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn new(mesh: &TetMesh) -> Self {
        let (lo, hi) = mesh.bounds().unwrap_or((Vector3::zeros(), Vector3::zeros()));
        let edges: f64 = mesh
            .tets
            .iter()
            .take(4096)
            .map(|t| (mesh.vertices[t[0] as usize] - mesh.vertices[t[1] as usize]).norm())
            .sum();
        let mean = edges / mesh.tets.len().clamp(1, 4096) as f64;
        let extent = (hi - lo).max().max(f64::MIN_POSITIVE);
        // at most ~2 cells per tet, at least the mean edge
        let budget = (2.0 * mesh.tets.len() as f64).max(1.0);
        let vol = (hi - lo).map(|e| e.max(extent * 1e-6)).product();
        let cell = mean.max((vol / budget).cbrt()).max(extent * 1e-6);
        let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell).floor() as usize + 1).max(1));
        let mut grid = Self { lo, cell, dims, starts: Vec::new(), items: Vec::new() };
        let ranges: Vec<[[usize; 3]; 2]> = mesh
            .tets
            .iter()
            .map(|t| {
                let p = t.map(|k| mesh.vertices[k as usize]);
                let (a, b) = p.iter().fold((p[0], p[0]), |(l, h), q| (l.inf(q), h.sup(q)));
                [grid.cell_of(&a), grid.cell_of(&b)]
            })
            .collect();
        let ncells = dims[0] * dims[1] * dims[2];
        let mut counts = vec![0u32; ncells + 1];
        let for_cells = |r: &[[usize; 3]; 2], f: &mut dyn FnMut(usize)| {
            for k in r[0][2]..=r[1][2] {
                for j in r[0][1]..=r[1][1] {
                    for i in r[0][0]..=r[1][0] {
                        f(i + dims[0] * (j + dims[1] * k));
                    }
                }
            }
        };
        for r in &ranges {
            for_cells(r, &mut |c| counts[c + 1] += 1);
        }
        for c in 0..ncells {
            counts[c + 1] += counts[c];
        }
        let mut fill = counts.clone();
        let mut items = vec![0u32; counts[ncells] as usize];
        for (t, r) in ranges.iter().enumerate() {
            for_cells(r, &mut |c| {
                items[fill[c] as usize] = t as u32;
                fill[c] += 1;
            });
        }
        grid.starts = counts;
        grid.items = items;
        grid
    }

    fn cell_of(&self, p: &Vector3<f64>) -> [usize; 3] {
        [0, 1, 2].map(|a| (((p[a] - self.lo[a]) / self.cell).floor().max(0.0) as usize).min(self.dims[a] - 1))
    }

    fn cell_tets(&self, c: [usize; 3]) -> &[u32] {
        let id = c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2]);
        &self.items[self.starts[id] as usize..self.starts[id + 1] as usize]
    }
}

/// Embeds `points` in `mesh`: the containing tet of each point and its barycentric weights.
pub fn embed(points: &[Vector3<f64>], mesh: &TetMesh) -> Result<Embedding> {
    if mesh.tets.is_empty() {
        return Err(Error::Mesh("cannot embed points in a tet mesh without tets".into()));
    }
    for (i, p) in points.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            return Err(Error::InvalidMesh {
                what: "embedded point",
                index: i,
                reason: format!("coordinates must be finite, got [{}, {}, {}]", p.x, p.y, p.z),
            });
        }
    }
    let grid = Grid::new(mesh);
    let located: Vec<(u32, [f64; 4], bool)> =
        points.par_iter().with_min_len(64).map(|p| locate(&grid, mesh, p)).collect();
    let mut e = Embedding {
        tet_indices: Vec::with_capacity(points.len()),
        weights: Vec::with_capacity(points.len()),
        tets: mesh.tets.clone(),
        vertex_count: mesh.vertices.len(),
        outside: Vec::new(),
    };
    for (i, (t, w, inside)) in located.into_iter().enumerate() {
        e.tet_indices.push(t);
        e.weights.push(w);
        if !inside {
            e.outside.push(i as u32);
        }
    }
    Ok(e)
}

/// Best tet for `p`: the largest smallest weight; ties go to the lower tet index.
fn locate(grid: &Grid, mesh: &TetMesh, p: &Vector3<f64>) -> (u32, [f64; 4], bool) {
    let mut best: Option<(f64, u32, [f64; 4])> = None;
    let consider = |t: u32, best: &mut Option<(f64, u32, [f64; 4])>| {
        let q = mesh.tets[t as usize].map(|k| mesh.vertices[k as usize]);
        if let Some(w) = barycentric(&q, p) {
            let min = w.iter().copied().fold(f64::INFINITY, f64::min);
            let better = match best {
                None => true,
                Some((m, bt, _)) => min > *m || (min == *m && t < *bt),
            };
            if better {
                *best = Some((min, t, w));
            }
        }
    };
    let c = grid.cell_of(p);
    let outside_box =
        (0..3).any(|a| p[a] < grid.lo[a] || p[a] > grid.lo[a] + grid.cell * grid.dims[a] as f64);
    if !outside_box {
        for &t in grid.cell_tets(c) {
            consider(t, &mut best);
        }
        if let Some((m, t, w)) = best
            && m >= -INSIDE_TOLERANCE
        {
            return (t, w, true);
        }
    }
    // Not inside a tet of its cell: search rings of cells outward until a ring adds nothing
    // better after something was found.
    let max_ring = grid.dims.iter().copied().max().unwrap_or(1);
    for ring in 1..=max_ring {
        let before = best.map(|b| b.0);
        let lo = [0, 1, 2].map(|a| c[a].saturating_sub(ring));
        let hi = [0, 1, 2].map(|a| (c[a] + ring).min(grid.dims[a] - 1));
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let on_shell = [i, j, k].iter().zip(c).any(|(&x, cx)| x.abs_diff(cx) == ring);
                    if on_shell {
                        for &t in grid.cell_tets([i, j, k]) {
                            consider(t, &mut best);
                        }
                    }
                }
            }
        }
        if let Some((m, t, w)) = best {
            if m >= -INSIDE_TOLERANCE {
                return (t, w, true);
            }
            if before.is_some() && before == Some(m) && ring >= 2 {
                return (t, w, false);
            }
        }
    }
    let (_, t, w) = best.expect("a tet mesh with tets has a non-flat tet");
    (t, w, false)
}
