//! Tetrahedralisation of a closed surface (seed part 11, made robust): Steiner points fill the
//! solid and a layer just outside it, and tets join them.
//!
//! - [`Method::Bcc`]: the body-centred cubic lattice (Molino et al. 2003): cube corners at
//!   spacing `h` plus cube centres; every pair of neighbouring centres and each edge of the
//!   square face between them make a tet (12 per cube, dihedral angles 60 and 90 degrees).
//! - [`Method::Delaunay`]: a cubic lattice at spacing `h`, each point jittered by up to
//!   `h/4` per axis (deterministic for a seed), joined by the exact-predicate Delaunay
//!   triangulation of [`super::delaunay`]. Its points are those inside, those within a cell
//!   or so of a surface triangle, and one lattice step around them, so that no tet that meets
//!   the solid spans a gap in the points.
//!
//! Inside/outside is the generalised winding number ([`super::winding`]), `|w| >= 1/2`, so a
//! scan with small holes still meshes.
//!
//! **Covering.** Kept is every lattice tet that meets the solid: one with a vertex inside, or
//! one that a surface triangle meets (a separating-axis test of the triangle against the tet,
//! conservative by a relative `1e-9` spacings, the triangles binned in a grid so that only
//! the tets near the surface are tested; a tet holding a surface vertex is one of them). A
//! dropped tet has no vertex inside and no triangle through it, so it lies wholly outside the
//! solid, and every boundary face of the kept tets (shared with a dropped tet, or on the
//! lattice's hull, spacings away) misses the solid: the kept tets cover every point of it, and
//! every surface vertex embeds with weights in `[0, 1]`. (The rule before, a tet with two of
//! four vertices inside kept by its centroid and one with a single inside vertex dropped, lost
//! solid near the surface: 2 to 5% of its points, and a surface vertex of a closed
//! tetrahedron outside every Delaunay tet.) Each kept tet reaches at most its own size past
//! the solid: a spacing for BCC, under two for Delaunay.
//!
//! **The layer.** The vertices outside the solid are then moved to [`LAYER`] spacings outside
//! their closest surface points (`conform`), so that the mesh's boundary, which collisions
//! use, follows the surface instead of the lattice's steps: a box's faces come out flat. A
//! move is kept only where (1) the tets around it keep their quality (dihedral angles within
//! 10 to 170 degrees, or no worse than they were), (2) no boundary face with a moved vertex
//! meets a surface triangle, and (3) every surface vertex still lies in a tet. The moved
//! vertex stays outside (it moves towards its closest surface point, not past it); with (2)
//! the boundary still misses the solid, and with (3) no part of the solid is cut off, so the
//! covering survives. The tets' volume comes out between the solid's and the solid's plus
//! about `LAYER x spacing x area`, more at sharp edges and corners.
//!
//! Vertices are renumbered in lattice order; the result is the same for the same input on any
//! thread count (the parallel loops collect in order). A closed surface whose bounding box's
//! diagonal is below the spacing, or that holds no lattice point, is refused with
//! [`Error::InvalidParameter`] naming the spacing.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mesh::embed::{INSIDE_TOLERANCE, barycentric, embed};
use crate::mesh::quality::{aspect_ratio, dihedral_angles};
use crate::mesh::winding::WindingNumber;
use crate::mesh::{TetMesh, TriMesh, delaunay::delaunay, tet_volume6};

/// How Steiner points are placed and connected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// A body-centred cubic lattice: regular, well-shaped tets.
    Bcc,
    /// Jittered lattice points joined by a Delaunay triangulation.
    Delaunay,
}

impl Method {
    /// `"bcc"` or `"delaunay"`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "bcc" => Ok(Self::Bcc),
            "delaunay" => Ok(Self::Delaunay),
            _ => Err(Error::UnknownName {
                what: "tetrahedralisation method",
                name: name.into(),
                expected: "bcc, delaunay",
            }),
        }
    }
}

/// Options of [`tetrahedralize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetrahedralizeOptions {
    /// Lattice spacing [m]: the edge of the BCC cubes, or the mean distance of Delaunay points.
    pub spacing: f64,
    /// The method.
    pub method: Method,
    /// Seed of the jitter (delaunay).
    pub seed: u64,
}

/// Peak memory of [`tetrahedralize`] per lattice cell [bytes], for the estimate it checks
/// before it starts ([`crate::memory::check`]): the lattice, its classification, the tets and
/// the mesh's copies, measured on a box filled with tets.
const BYTES_PER_CELL: f64 = 700.0;

/// Largest number of lattice cells before the spacing is refused as too fine.
pub const MAX_CELLS: usize = 50_000_000;

/// Above this fraction of inside points with an ambiguous winding number (`1/2 <= |w| < 3/4`),
/// the surface is taken as open.
const AMBIGUOUS: f64 = 0.3;

/// Tetrahedralises a closed surface.
///
/// ```
/// use hooke_core::mesh::{shapes, tetrahedralize, Method, TetrahedralizeOptions};
/// let s = shapes::cuboid([1.0, 1.0, 1.0]).unwrap();
/// let t = tetrahedralize(&s, &TetrahedralizeOptions { spacing: 0.25, method: Method::Bcc, seed: 0 }).unwrap();
/// // the unit box, covered, and a thin layer (0.3 spacings) outside it
/// assert!(t.volume() >= 1.0 && t.volume() < 1.0 + 6.0 * 0.3 * 0.25 + 0.01, "{}", t.volume());
/// assert_eq!(t.quality().inverted, 0);
/// ```
pub fn tetrahedralize(surface: &TriMesh, options: &TetrahedralizeOptions) -> Result<TetMesh> {
    let h = options.spacing;
    if !(h.is_finite() && h > 0.0) {
        return Err(Error::InvalidParameter {
            name: "spacing",
            reason: format!("must be finite and > 0, got {h}"),
        });
    }
    // vertices no triangle uses (strays in scans) neither bound the lattice nor need a tet
    let mut used = vec![false; surface.vertices.len()];
    for t in &surface.triangles {
        for &k in t {
            used[k as usize] = true;
        }
    }
    let points: Vec<Vector3<f64>> =
        surface.vertices.iter().zip(&used).filter(|&(_, &u)| u).map(|(p, _)| *p).collect();
    let Some((lo, hi)) = crate::mesh::bounds(&points).filter(|_| !surface.triangles.is_empty()) else {
        return Err(Error::Mesh("cannot tetrahedralise a surface without triangles".into()));
    };
    let size = hi - lo;
    let cells = size.map(|e| (e / h).ceil() + 4.0);
    if cells.product() > MAX_CELLS as f64 {
        return Err(Error::InvalidParameter {
            name: "spacing",
            reason: format!(
                "{h} is too fine for a surface of extent {:.3} x {:.3} x {:.3}: {:.2e} lattice cells (the limit is {MAX_CELLS:.0e})",
                size.x,
                size.y,
                size.z,
                cells.product()
            ),
        });
    }
    // measured: a unit box at spacing 0.01 (1.06e6 lattice cells, 1.2e7 tets) peaks at 680 MB
    crate::memory::check((cells.product() * BYTES_PER_CELL) as u128, || {
        format!("tetrahedralising at spacing {h} ({:.2e} lattice cells)", cells.product())
    })?;
    let closed = surface.boundary_edge_count() == 0;
    if closed && size.norm() < h {
        return Err(Error::InvalidParameter {
            name: "spacing",
            reason: format!(
                "{h} is larger than the surface (its bounding box's diagonal is {:.3e}); a spacing below that meshes it",
                size.norm()
            ),
        });
    }
    let s = Prepared {
        surface,
        points,
        winding: WindingNumber::new(surface),
        grid: TriangleGrid::new(surface, 1.5 * h),
        closed,
    };
    let (mut mesh, inside) = match options.method {
        Method::Bcc => bcc(&s, lo, hi, h)?,
        Method::Delaunay => jittered_delaunay(&s, lo, hi, h, options.seed)?,
    };
    if mesh.tets.is_empty() {
        return Err(Error::Mesh("tetrahedralisation produced no tets".into()));
    }
    // vertices in order of first use by the lattice (deterministic), unused ones dropped
    let kept = compact(&mut mesh);
    let inside: Vec<bool> = kept.iter().map(|&v| inside[v as usize]).collect();
    conform(&mut mesh, &inside, &s, h)?;
    Ok(mesh)
}

/// The surface and what the lattices query of it.
struct Prepared<'a> {
    surface: &'a TriMesh,
    /// The vertices that triangles use.
    points: Vec<Vector3<f64>>,
    winding: WindingNumber,
    grid: TriangleGrid,
    /// Whether every edge has two triangles.
    closed: bool,
}

/// Lattice points per block edge in [`classify_grid`].
const BLOCK: usize = 2;

/// The inside flags of the points of a lattice, with what [`check_encloses`] needs.
struct Classified {
    inside: Vec<bool>,
    /// Inside points whose winding number was evaluated and found ambiguous (`1/2 <= |w| < 3/4`).
    ambiguous: usize,
    /// Largest `|w|` evaluated.
    max: f64,
}

/// Classifies the points of a lattice: `points[i + n0 (j + n1 k)]` lies within `margin` of
/// `origin + h (i, j, k)`. The winding number is harmonic away from the surface, so it is
/// evaluated only at the corners of blocks of `BLOCK^3` lattice cells that no triangle comes
/// near: when all eight corners are clearly inside (`|w| > 0.6`) or clearly outside (`< 0.4`), the
/// block's points take that side (the maximum principle bounds `w` inside the block by its
/// boundary values). Points in blocks near the surface or with mixed corners are evaluated
/// one by one, so every classification near the surface is exact.
fn classify_grid(
    winding: &WindingNumber,
    boxes: &[(Vector3<f64>, Vector3<f64>)],
    points: &[Vector3<f64>],
    origin: Vector3<f64>,
    h: f64,
    dims: [usize; 3],
    margin: f64,
) -> Classified {
    debug_assert_eq!(points.len(), dims[0] * dims[1] * dims[2]);
    let nb = dims.map(|d| d.div_ceil(BLOCK).max(1));
    let block_id = |b: [usize; 3]| b[0] + nb[0] * (b[1] + nb[1] * b[2]);
    // blocks a triangle comes near: the block's lattice range, widened by `margin`
    let mut near = vec![false; nb[0] * nb[1] * nb[2]];
    let span = BLOCK as f64 * h;
    for (lo, hi) in boxes {
        let b0 = [0, 1, 2]
            .map(|a| (((lo[a] - origin[a] - margin) / span).floor().max(0.0) as usize).min(nb[a] - 1));
        let b1 = [0, 1, 2]
            .map(|a| (((hi[a] - origin[a] + margin) / span).floor().max(0.0) as usize).min(nb[a] - 1));
        for k in b0[2]..=b1[2] {
            for j in b0[1]..=b1[1] {
                for i in b0[0]..=b1[0] {
                    near[block_id([i, j, k])] = true;
                }
            }
        }
    }
    // winding numbers at the corners of the blocks far from the surface
    let cd = nb.map(|n| n + 1);
    let corner_id = |c: [usize; 3]| c[0] + cd[0] * (c[1] + cd[1] * c[2]);
    let mut wanted = vec![false; cd[0] * cd[1] * cd[2]];
    for k in 0..nb[2] {
        for j in 0..nb[1] {
            for i in 0..nb[0] {
                if !near[block_id([i, j, k])] {
                    for c in 0..8 {
                        wanted[corner_id([i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2)])] = true;
                    }
                }
            }
        }
    }
    let corner_ids: Vec<usize> = (0..wanted.len()).filter(|&c| wanted[c]).collect();
    let corner_points: Vec<Vector3<f64>> = corner_ids
        .iter()
        .map(|&c| {
            let (i, j, k) = (c % cd[0], (c / cd[0]) % cd[1], c / (cd[0] * cd[1]));
            origin + span * Vector3::new(i as f64, j as f64, k as f64)
        })
        .collect();
    let mut corner_w = vec![f64::NAN; wanted.len()];
    for (&c, w) in corner_ids.iter().zip(winding.at_all(&corner_points)) {
        corner_w[c] = w.abs();
    }
    // per block: Some(side) when decided by its corners
    let decided: Vec<Option<bool>> = (0..near.len())
        .map(|b| {
            if near[b] {
                return None;
            }
            let (i, j, k) = (b % nb[0], (b / nb[0]) % nb[1], b / (nb[0] * nb[1]));
            let w: Vec<f64> = (0..8)
                .map(|c| corner_w[corner_id([i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2)])])
                .collect();
            if w.iter().all(|&w| w > 0.6) {
                Some(true)
            } else if w.iter().all(|&w| w < 0.4) {
                Some(false)
            } else {
                None
            }
        })
        .collect();
    let mut inside = vec![false; points.len()];
    let mut todo = Vec::new();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = i + dims[0] * (j + dims[1] * k);
                match decided[block_id([i / BLOCK, j / BLOCK, k / BLOCK])] {
                    Some(side) => inside[p] = side,
                    None => todo.push(p),
                }
            }
        }
    }
    let todo_points: Vec<Vector3<f64>> = todo.iter().map(|&p| points[p]).collect();
    let mut ambiguous = 0;
    let mut max = corner_w.iter().copied().filter(|w| w.is_finite()).fold(0.0f64, f64::max);
    for (&p, w) in todo.iter().zip(winding.at_all(&todo_points)) {
        let w = w.abs();
        inside[p] = w >= 0.5;
        ambiguous += (0.5..0.75).contains(&w) as usize;
        max = max.max(w);
    }
    Classified { inside, ambiguous, max }
}

/// Triangles' bounding boxes.
fn triangle_boxes(surface: &TriMesh) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    surface
        .triangles
        .iter()
        .map(|t| {
            let p = t.map(|k| surface.vertices[k as usize]);
            (p[0].inf(&p[1]).inf(&p[2]), p[0].sup(&p[1]).sup(&p[2]))
        })
        .collect()
}

/// Checks that the surface encloses a volume: some point inside, and few inside points with
/// an ambiguous winding number (an open surface such as a hemisphere has many).
fn check_encloses(inside: &[bool], ambiguous: usize, max: f64, h: f64, closed: bool) -> Result<()> {
    let count = inside.iter().filter(|&&b| b).count();
    if count == 0 && closed {
        return Err(Error::InvalidParameter {
            name: "spacing",
            reason: format!(
                "{h} is too coarse for the surface: no lattice point lies inside it (largest |winding number| {max:.3}); \
                 a spacing below the solid's thickness meshes it"
            ),
        });
    }
    if count == 0 {
        return Err(Error::Mesh(format!(
            "the surface encloses no volume at spacing {h}: no lattice point is inside (largest |winding number| \
             {max:.3}, 1 inside a closed surface); is the surface closed, and larger than the spacing?"
        )));
    }
    if ambiguous as f64 > AMBIGUOUS * count as f64 {
        return Err(Error::Mesh(format!(
            "the surface does not enclose a volume: {ambiguous} of the {count} points classified inside have a \
             winding number between 0.5 and 0.75 (a closed surface gives 1); close its holes"
        )));
    }
    Ok(())
}

/// BCC lattice: corners `(i, j, k)`, `0 <= i <= n`, then centres `(i, j, k)`, `0 <= i < n`.
fn bcc(s: &Prepared, lo: Vector3<f64>, hi: Vector3<f64>, h: f64) -> Result<(TetMesh, Vec<bool>)> {
    // shifted off the bounds by fractions of a spacing, so that the lattice's planes (of
    // corners and of centres) miss axis-aligned faces: a point on the surface has a winding
    // number of 1/2, on the edge of either side, and tets by the centroid rule would follow
    // rounding
    let origin = lo - Vector3::new(1.5 - 0.2371, 1.5 - 0.3119, 1.5 - 0.2693) * h;
    let n = ((hi - origin).map(|e| (e / h).ceil() as usize + 2)).into_owned();
    let (nx, ny, nz) = (n.x, n.y, n.z);
    let corner = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
    let corners = (nx + 1) * (ny + 1) * (nz + 1);
    let centre = |i: usize, j: usize, k: usize| (corners + i + nx * (j + ny * k)) as u32;
    let mut points = Vec::with_capacity(corners + nx * ny * nz);
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                points.push(origin + h * Vector3::new(i as f64, j as f64, k as f64));
            }
        }
    }
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                points.push(origin + h * Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5));
            }
        }
    }
    let boxes = triangle_boxes(s.surface);
    let a = classify_grid(&s.winding, &boxes, &points[..corners], origin, h, [nx + 1, ny + 1, nz + 1], 0.0);
    let centre_origin = origin + Vector3::repeat(0.5 * h);
    let b = classify_grid(&s.winding, &boxes, &points[corners..], centre_origin, h, [nx, ny, nz], 0.0);
    let inside: Vec<bool> = a.inside.iter().chain(&b.inside).copied().collect();
    check_encloses(&inside, a.ambiguous + b.ambiguous, a.max.max(b.max), h, s.closed)?;
    // Tet (axis a, cell c, m): centres c and c + e_a with the m-th edge of the face between them.
    let cells = nx * ny * nz;
    let tet_of = |a: usize, i: usize, j: usize, k: usize, m: usize| -> Option<[u32; 4]> {
        let c = [i, j, k];
        let mut d = c;
        d[a] += 1;
        if d[a] >= [nx, ny, nz][a] {
            return None;
        }
        let (b, e) = ((a + 1) % 3, (a + 2) % 3);
        let square = [(0, 0), (1, 0), (1, 1), (0, 1)];
        let q = |s: (usize, usize)| {
            let mut p = c;
            p[a] += 1;
            p[b] += s.0;
            p[e] += s.1;
            corner(p[0], p[1], p[2])
        };
        Some([centre(c[0], c[1], c[2]), centre(d[0], d[1], d[2]), q(square[m]), q(square[(m + 1) % 4])])
    };
    let id = |a: usize, i: usize, j: usize, k: usize, m: usize| (a * cells + i + nx * (j + ny * k)) * 4 + m;
    // kept: every tet that meets the solid, by an inside vertex or a surface triangle that
    // meets it (in parallel, in lattice order)
    let mut keep: Vec<bool> = (0..3 * cells * 4)
        .into_par_iter()
        .with_min_len(4096)
        .map(|slot| {
            let (m, rest) = (slot % 4, slot / 4);
            let (a, c) = (rest / cells, rest % cells);
            let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
            tet_of(a, i, j, k, m).is_some_and(|t| {
                t.iter().any(|&v| inside[v as usize]) || s.grid.meets_tet(&t.map(|v| points[v as usize]))
            })
        })
        .collect();
    // Every surface vertex in a kept tet: its cube is covered by the 24 tets around its centre
    // (the 6 faces' 4 tets each, on either side).
    for (sv, p) in s.points.iter().enumerate() {
        let c = ((p - origin) / h).map(|x| x.floor() as usize);
        let mut best: Option<(f64, usize)> = None;
        for a in 0..3 {
            for side in 0..2 {
                let mut lower = [c.x, c.y, c.z];
                if side == 0 {
                    if lower[a] == 0 {
                        continue;
                    }
                    lower[a] -= 1;
                }
                for m in 0..4 {
                    let Some(t) = tet_of(a, lower[0], lower[1], lower[2], m) else { continue };
                    let q = t.map(|v| points[v as usize]);
                    if let Some(w) = barycentric(&q, p) {
                        let min = w.iter().copied().fold(f64::INFINITY, f64::min);
                        if best.is_none_or(|(b, _)| min > b) {
                            best = Some((min, id(a, lower[0], lower[1], lower[2], m)));
                        }
                    }
                }
            }
        }
        match best {
            Some((min, t)) if min >= -INSIDE_TOLERANCE => keep[t] = true,
            _ => return Err(Error::Mesh(format!("surface vertex {sv} lies in no lattice tet (a bug)"))),
        }
    }
    let mut tets = Vec::new();
    for a in 0..3 {
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    for m in 0..4 {
                        if keep[id(a, i, j, k, m)] {
                            let mut t = tet_of(a, i, j, k, m).expect("kept tets exist");
                            let q = t.map(|v| points[v as usize]);
                            if tet_volume6(&q[0], &q[1], &q[2], &q[3]) < 0.0 {
                                t.swap(2, 3);
                            }
                            tets.push(t);
                        }
                    }
                }
            }
        }
    }
    Ok((TetMesh::from_parts_unchecked(points, tets), inside))
}

/// splitmix64: a deterministic hash of the seed and the lattice index.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn jittered_delaunay(
    s: &Prepared,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    h: f64,
    seed: u64,
) -> Result<(TetMesh, Vec<bool>)> {
    let origin = lo - Vector3::repeat(1.5 * h);
    let n = ((hi - origin).map(|e| (e / h).ceil() as usize + 2)).into_owned();
    let (nx, ny, nz) = (n.x + 1, n.y + 1, n.z + 1);
    let mut lattice = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let index = (i + nx * (j + ny * k)) as u64;
                let r = mix(seed ^ mix(index));
                let u = |s: u32| ((r >> s) & 0xFFFF) as f64 / 65535.0 - 0.5; // in [-1/2, 1/2]
                let jitter = Vector3::new(u(0), u(16), u(32)) * (0.5 * h);
                lattice.push(origin + h * Vector3::new(i as f64, j as f64, k as f64) + jitter);
            }
        }
    }
    let c =
        classify_grid(&s.winding, &triangle_boxes(s.surface), &lattice, origin, h, [nx, ny, nz], 0.25 * h);
    check_encloses(&c.inside, c.ambiguous, c.max, h, s.closed)?;
    let inside = c.inside;
    // the points that the tets meeting the solid need: the inside ones and those in a cell of
    // `grid` that a triangle reaches (within about a spacing of the surface), and every point
    // up to RINGS lattice steps from those, so that no tet meeting the solid spans a gap
    // left in the points (a thin part or sharp corner without inside points, a concavity)
    let mut used = inside.clone();
    for (p, u) in lattice.iter().zip(used.iter_mut()) {
        *u |= s.grid.near(p);
    }
    dilate(&mut used, [nx, ny, nz], RINGS);
    let index: Vec<usize> = (0..lattice.len()).filter(|&p| used[p]).collect();
    let points: Vec<Vector3<f64>> = index.iter().map(|&p| lattice[p]).collect();
    let point_inside: Vec<bool> = index.iter().map(|&p| inside[p]).collect();
    let all = delaunay(&points)?;
    // drop (near-)flat tets of the hull; keep every tet that meets the solid, by an inside
    // vertex or a surface triangle that meets it (in parallel, in order)
    let flat = 1e-9 * h * h * h;
    let sound: Vec<[u32; 4]> = all
        .into_iter()
        .filter(|t| {
            let q = t.map(|v| points[v as usize]);
            tet_volume6(&q[0], &q[1], &q[2], &q[3]) > flat
        })
        .collect();
    let full = TetMesh::from_parts_unchecked(points, sound);
    let mut keep: Vec<bool> = full
        .tets
        .par_iter()
        .with_min_len(1024)
        .map(|t| {
            t.iter().any(|&v| point_inside[v as usize])
                || s.grid.meets_tet(&t.map(|v| full.vertices[v as usize]))
        })
        .collect();
    let located = embed(&s.points, &full)?;
    if let Some(&s) = located.outside.first() {
        return Err(Error::Mesh(format!(
            "surface vertex {s} lies outside the Delaunay triangulation of the Steiner points (a bug)"
        )));
    }
    for &t in &located.tet_indices {
        keep[t as usize] = true;
    }
    let tets = full.tets.iter().zip(&keep).filter(|&(_, &k)| k).map(|(t, _)| *t).collect();
    Ok((TetMesh::from_parts_unchecked(full.vertices, tets), point_inside))
}

/// Lattice steps by which the Delaunay points near the solid are widened ([`dilate`]).
const RINGS: usize = 1;

/// Marks every point of a `dims` lattice within `rings` steps (along each axis, so a cube)
/// of a marked one: three passes of a one-dimensional widening.
fn dilate(mark: &mut [bool], dims: [usize; 3], rings: usize) {
    let stride = [1, dims[0], dims[0] * dims[1]];
    for a in 0..3 {
        let src = mark.to_vec();
        for (p, m) in mark.iter_mut().enumerate() {
            if *m {
                continue;
            }
            let x = (p / stride[a]) % dims[a];
            let (from, to) = (x.saturating_sub(rings), (x + rings).min(dims[a] - 1));
            *m = (from..=to).any(|y| src[p - x * stride[a] + y * stride[a]]);
        }
    }
}

/// Drops unused vertices, numbering the rest in their original order; returns the old index of
/// each kept vertex.
fn compact(mesh: &mut TetMesh) -> Vec<u32> {
    let mut map = vec![u32::MAX; mesh.vertices.len()];
    for t in &mesh.tets {
        for &v in t {
            map[v as usize] = 0;
        }
    }
    let (mut vertices, mut kept) = (Vec::new(), Vec::new());
    for (v, m) in map.iter_mut().enumerate() {
        if *m == 0 {
            *m = vertices.len() as u32;
            vertices.push(mesh.vertices[v]);
            kept.push(v as u32);
        }
    }
    for t in &mut mesh.tets {
        *t = t.map(|v| map[v as usize]);
    }
    mesh.vertices = vertices;
    kept
}

/// How far outside the surface [`conform`] puts the layer's outer vertices, in spacings: the
/// tets' volume exceeds the solid's by about this layer's (`LAYER x spacing x area`), more
/// where the tets at sharp edges and corners keep their vertices. The thinner the layer, the
/// lighter its vertices (mass is lumped by volume) and the smaller explicit integrators'
/// critical step: a 0.2 m box at spacing 0.05 (k = 5e3, 300 kg/m^3) has a critical step of
/// 9.1e-5 s at 0.3 (46% over its volume; 5.5e-5 s and 1% over under the previous rule, which
/// left solid out, and 1.3e-4 s with the lattice's own layer of up to a spacing). Since
/// the tets cover the solid (see the module's doc), every boundary vertex is outside it, and
/// the whole layer adds to the volume: a box of 1 x 0.6 x 0.8 at spacing 0.1 comes out 24%
/// over, a sphere of radius 0.5 18% (0.3 x spacing x area / volume: 23% and 18%).
pub const LAYER: f64 = 0.3;
/// The dihedral angles [degrees] a tet moved by [`conform`] must keep within
/// `[MIN_DIHEDRAL, 180 - MIN_DIHEDRAL]`.
const MIN_DIHEDRAL: f64 = 10.0;
/// The aspect ratio ([`aspect_ratio`]) a tet moved by [`conform`] must keep.
const MIN_ASPECT: f64 = 0.2;

/// Evens the layer out: every vertex of the mesh that lies outside the solid (the boundary's
/// among them) moves to `LAYER` spacings outside its closest surface point, so that the tet
/// mesh's boundary follows the surface (flat on a box's faces) instead of the lattice's steps
/// a whole spacing out. A move is undone where it would leave a tet inverted or with a
/// dihedral angle outside `[MIN_DIHEDRAL, 180 - MIN_DIHEDRAL]` degrees or an aspect ratio below
/// `MIN_ASPECT` (or worse than it was, for a tet that was worse already), where a boundary face
/// with a moved vertex would meet a surface triangle, and near any surface vertex that would
/// no longer lie in a tet; what is left covers the solid as the lattice did (the module's
/// doc says why).
fn conform(mesh: &mut TetMesh, inside: &[bool], s: &Prepared, h: f64) -> Result<()> {
    let surface_points = &s.points[..];
    use rayon::prelude::*;
    let original = mesh.vertices.clone();
    // every vertex outside the solid: the boundary's (the tets beyond a boundary face have no
    // inside vertex) and any inner one, which the quality floor guards alike
    let layer = LAYER * h;
    let moved_to: Vec<Option<Vector3<f64>>> = original
        .par_iter()
        .enumerate()
        .with_min_len(1024)
        .map(|(v, p)| {
            if inside[v] {
                return None;
            }
            let (c, d) = s.winding.closest(p);
            // (a vertex on the surface stays: its outward direction is not defined)
            (d > 1e-9 * h && d.is_finite() && (d - layer).abs() > 1e-9 * layer)
                .then(|| c + (p - c) * (layer / d))
        })
        .collect();
    let mut moved: Vec<bool> = moved_to.iter().map(Option::is_some).collect();
    for (p, to) in mesh.vertices.iter_mut().zip(&moved_to) {
        if let Some(to) = to {
            *p = *to;
        }
    }
    // the tets that a move touches, and a band around them (those sharing a vertex with one):
    // only there can a surface vertex lose its tet
    let touched: Vec<usize> =
        (0..mesh.tets.len()).filter(|&t| mesh.tets[t].iter().any(|&v| moved[v as usize])).collect();
    let mut near = vec![false; original.len()];
    for &t in &touched {
        for v in mesh.tets[t] {
            near[v as usize] = true;
        }
    }
    let band: Vec<usize> =
        (0..mesh.tets.len()).filter(|&t| mesh.tets[t].iter().any(|&v| near[v as usize])).collect();
    // surface vertices in a tet outside the band stay where they are; the others are checked
    if band.is_empty() {
        return Ok(());
    }
    let band_tets: Vec<[u32; 4]> = band.iter().map(|&t| mesh.tets[t]).collect();
    let before = embed(surface_points, &TetMesh::from_parts_unchecked(original.clone(), band_tets.clone()))?;
    let watched: Vec<usize> = (0..surface_points.len())
        .filter(|&i| before.weights[i].iter().all(|&w| w >= -INSIDE_TOLERANCE))
        .collect();
    let watched_points: Vec<Vector3<f64>> = watched.iter().map(|&i| surface_points[i]).collect();
    // a tet's worst angle: its smallest dihedral angle or 180 degrees less its largest
    let worst = |q: &[Vector3<f64>; 4]| {
        if tet_volume6(&q[0], &q[1], &q[2], &q[3]) <= 0.0 {
            return f64::NEG_INFINITY;
        }
        let angle =
            dihedral_angles(q).iter().map(|&a| a.min(std::f64::consts::PI - a)).fold(f64::INFINITY, f64::min);
        // an aspect ratio below MIN_ASPECT counts as an angle below MIN_DIHEDRAL
        let aspect = aspect_ratio(q);
        if aspect < MIN_ASPECT { angle.min(MIN_DIHEDRAL.to_radians() * aspect / MIN_ASPECT) } else { angle }
    };
    // a move may not make a tet worse than MIN_DIHEDRAL, or than it was where it was worse already
    let floor: Vec<f64> = touched
        .par_iter()
        .with_min_len(256)
        .map(|&t| worst(&mesh.tets[t].map(|v| original[v as usize])).min(MIN_DIHEDRAL.to_radians()))
        .collect();
    // the touched tets of each vertex (positions in `touched`), to re-check only the tets
    // around the moves undone in a round (undoing restores a vertex, so the others keep their
    // verdict)
    let mut starts = vec![0u32; original.len() + 1];
    for &t in &touched {
        for v in mesh.tets[t] {
            starts[v as usize + 1] += 1;
        }
    }
    for v in 0..original.len() {
        starts[v + 1] += starts[v];
    }
    let mut fill = starts.clone();
    let mut around = vec![0u32; starts[original.len()] as usize];
    for (k, &t) in touched.iter().enumerate() {
        for v in mesh.tets[t] {
            around[fill[v as usize] as usize] = k as u32;
            fill[v as usize] += 1;
        }
    }
    // each watched vertex's tet of the band, where it is looked for first
    let band_tets_ref = &band_tets;
    let mut tet_of: Vec<u32> = watched.iter().map(|&i| before.tet_indices[i]).collect();
    // the boundary faces with a moved vertex: faces of touched tets (every tet around a moved
    // vertex is touched) that no other tet shares
    let mut keyed: Vec<[u32; 3]> = touched
        .iter()
        .flat_map(|&t| {
            let q = mesh.tets[t];
            [[q[1], q[2], q[3]], [q[0], q[2], q[3]], [q[0], q[1], q[3]], [q[0], q[1], q[2]]]
        })
        .map(|mut f| {
            f.sort_unstable();
            f
        })
        .collect();
    keyed.sort_unstable();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut i = 0;
    while i < keyed.len() {
        let mut j = i + 1;
        while j < keyed.len() && keyed[j] == keyed[i] {
            j += 1;
        }
        if j - i == 1 && keyed[i].iter().any(|&v| moved[v as usize]) {
            faces.push(keyed[i]);
        }
        i = j;
    }
    drop(keyed);
    let mut pending: Vec<usize> = (0..touched.len()).collect();
    let mut undone_now: Vec<u32> = Vec::new();
    let undo = |v: usize, moved: &mut [bool], mesh: &mut TetMesh, undone_now: &mut Vec<u32>| {
        if moved[v] {
            moved[v] = false;
            mesh.vertices[v] = original[v];
            undone_now.push(v as u32);
            true
        } else {
            false
        }
    };
    for _round in 0..10_000 {
        // every pending tet below its floor gives up all its moves (decided on one state)
        let vertices = &mesh.vertices;
        let tets = &mesh.tets;
        let bad: Vec<usize> = pending
            .par_iter()
            .with_min_len(256)
            .filter(|&&k| worst(&tets[touched[k]].map(|v| vertices[v as usize])) < floor[k])
            .map(|&k| touched[k])
            .collect();
        undone_now.clear();
        for t in bad {
            for v in mesh.tets[t] {
                undo(v as usize, &mut moved, mesh, &mut undone_now);
            }
        }
        if !undone_now.is_empty() {
            pending = neighbours(&undone_now, &starts, &around);
            continue;
        }
        // no boundary face with a moved vertex may meet the surface: then the boundary of the
        // mesh still misses the solid, and the mesh still covers it (see the module's doc)
        let x = &mesh.vertices;
        let moved_ref = &moved;
        let crossing: Vec<usize> = faces
            .par_iter()
            .enumerate()
            .with_min_len(256)
            .filter(|(_, f)| {
                f.iter().any(|&v| moved_ref[v as usize]) && s.grid.meets_triangle(&f.map(|v| x[v as usize]))
            })
            .map(|(k, _)| k)
            .collect();
        for k in crossing {
            for v in faces[k] {
                undo(v as usize, &mut moved, mesh, &mut undone_now);
            }
        }
        if !undone_now.is_empty() {
            pending = neighbours(&undone_now, &starts, &around);
            continue;
        }
        // every watched surface vertex still in a tet of the band: in its last one, or found anew
        let x = &mesh.vertices;
        let inside_tet = |k: usize, t: u32| {
            let q = band_tets_ref[t as usize].map(|v| x[v as usize]);
            barycentric(&q, &watched_points[k]).is_some_and(|w| w.iter().all(|&w| w >= -INSIDE_TOLERANCE))
        };
        let missing: Vec<usize> = (0..watched.len()).filter(|&k| !inside_tet(k, tet_of[k])).collect();
        if missing.is_empty() {
            return Ok(());
        }
        let sub = TetMesh::from_parts_unchecked(mesh.vertices.clone(), band_tets.clone());
        let points: Vec<Vector3<f64>> = missing.iter().map(|&k| watched_points[k]).collect();
        let located = embed(&points, &sub)?;
        let mut lost = Vec::new();
        for (j, &k) in missing.iter().enumerate() {
            if located.weights[j].iter().all(|&w| w >= -INSIDE_TOLERANCE) {
                tet_of[k] = located.tet_indices[j];
            } else {
                lost.push((k, located.tet_indices[j]));
            }
        }
        if lost.is_empty() {
            return Ok(());
        }
        // first the moves of the tet each lost vertex is nearest to being in, then those near it
        for &(k, t) in &lost {
            let mut any = false;
            for v in band_tets[t as usize] {
                any |= undo(v as usize, &mut moved, mesh, &mut undone_now);
            }
            if !any {
                let p = watched_points[k];
                for v in 0..moved.len() {
                    if moved[v] && (original[v] - p).norm() < 2.0 * h {
                        undo(v, &mut moved, mesh, &mut undone_now);
                    }
                }
            }
        }
        if undone_now.is_empty() {
            return Ok(()); // no move is near them: they were no better in the lattice
        }
        pending = neighbours(&undone_now, &starts, &around);
    }
    // not settled (never seen): the lattice as it was
    mesh.vertices = original;
    Ok(())
}

/// The positions in `touched` of the tets around `vertices` (`around[starts[v]..starts[v + 1]]`),
/// ascending and once each.
fn neighbours(vertices: &[u32], starts: &[u32], around: &[u32]) -> Vec<usize> {
    let mut out: Vec<usize> = vertices
        .iter()
        .flat_map(|&v| around[starts[v as usize] as usize..starts[v as usize + 1] as usize].iter())
        .map(|&k| k as usize)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Whether two convex point sets overlap on every axis of `axes` (the separating axis test):
/// `false` as soon as their projections on one axis are apart by more than `tol` (a length).
/// Axes of (near) zero length are skipped, so the test errs only towards overlap: a pair it
/// calls apart is apart.
fn overlap_on_axes(a: &[Vector3<f64>], b: &[Vector3<f64>], axes: &[Vector3<f64>], tol: f64) -> bool {
    let range = |p: &[Vector3<f64>], n: &Vector3<f64>| {
        p.iter().map(|q| q.dot(n)).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)))
    };
    axes.iter().all(|n| {
        let len = n.norm();
        if len == 0.0 || !len.is_finite() {
            return true;
        }
        let ((a0, a1), (b0, b1)) = (range(a, n), range(b, n));
        let slack = tol * len;
        a1 >= b0 - slack && b1 >= a0 - slack
    })
}

/// Pushes `u x v`, or nothing where `u` and `v` are (nearly) parallel.
fn push_cross(axes: &mut Vec<Vector3<f64>>, u: &Vector3<f64>, v: &Vector3<f64>) {
    let c = u.cross(v);
    if c.norm_squared() > 1e-24 * u.norm_squared() * v.norm_squared() {
        axes.push(c);
    }
}

/// Whether the triangle `tri` and the tet `tet` (closed sets) meet, up to `tol`: the separating
/// axis test over the triangle's normal, the tet's four face normals and the 18 crossings of
/// their edges. Conservative: a pair it calls apart is apart by at least about `tol`.
pub(crate) fn triangle_meets_tet(tri: &[Vector3<f64>; 3], tet: &[Vector3<f64>; 4], tol: f64) -> bool {
    let mut axes = Vec::with_capacity(23);
    let te = [tri[1] - tri[0], tri[2] - tri[1], tri[0] - tri[2]];
    push_cross(&mut axes, &te[0], &te[2]);
    let ke = [
        tet[1] - tet[0],
        tet[2] - tet[0],
        tet[3] - tet[0],
        tet[2] - tet[1],
        tet[3] - tet[1],
        tet[3] - tet[2],
    ];
    for (u, v) in [(0, 1), (0, 2), (1, 2), (3, 4)] {
        push_cross(&mut axes, &ke[u], &ke[v]);
    }
    for u in &te {
        for v in &ke {
            push_cross(&mut axes, u, v);
        }
    }
    overlap_on_axes(tri, tet, &axes, tol)
}

/// Whether two triangles meet, up to `tol` (the separating axis test over both normals and
/// the 9 crossings of their edges; conservative as [`triangle_meets_tet`], and coplanar
/// triangles count as meeting where their planes' slabs do).
pub(crate) fn triangles_meet(a: &[Vector3<f64>; 3], b: &[Vector3<f64>; 3], tol: f64) -> bool {
    let mut axes = Vec::with_capacity(11);
    let ae = [a[1] - a[0], a[2] - a[1], a[0] - a[2]];
    let be = [b[1] - b[0], b[2] - b[1], b[0] - b[2]];
    push_cross(&mut axes, &ae[0], &ae[2]);
    push_cross(&mut axes, &be[0], &be[2]);
    for u in &ae {
        for v in &be {
            push_cross(&mut axes, u, v);
        }
    }
    overlap_on_axes(a, b, &axes, tol)
}

/// The surface's triangles binned in a uniform grid of cubes (each triangle in every cell whose
/// cube, widened by the tolerance, its plane's slab and bounding box reach), for the overlap
/// queries that decide which tets the solid needs.
struct TriangleGrid {
    tris: Vec<[Vector3<f64>; 3]>,
    boxes: Vec<(Vector3<f64>, Vector3<f64>)>,
    origin: Vector3<f64>,
    cell: f64,
    dims: [usize; 3],
    starts: Vec<u32>,
    items: Vec<u32>,
    /// Per cell: whether it or one of its 26 neighbours holds a triangle.
    near: Vec<bool>,
    /// Distances below this count as touching.
    tol: f64,
}

impl TriangleGrid {
    /// Bins the triangles of `surface` in cells of edge `cell` (the lattice spacing).
    fn new(surface: &TriMesh, cell: f64) -> Self {
        use rayon::prelude::*;
        let tris: Vec<[Vector3<f64>; 3]> =
            surface.triangles.iter().map(|t| t.map(|k| surface.vertices[k as usize])).collect();
        let tol = 1e-9 * cell;
        let boxes: Vec<(Vector3<f64>, Vector3<f64>)> = tris
            .iter()
            .map(|p| {
                (p[0].inf(&p[1]).inf(&p[2]).add_scalar(-tol), p[0].sup(&p[1]).sup(&p[2]).add_scalar(tol))
            })
            .collect();
        let (lo, hi) = boxes
            .iter()
            .fold((Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY)), |(l, h), (a, b)| {
                (l.inf(a), h.sup(b))
            });
        let origin = lo - Vector3::repeat(cell);
        let dims = [0, 1, 2].map(|a| (((hi[a] - origin[a]) / cell).ceil() as usize + 2).max(1));
        let mut grid = Self {
            tris,
            boxes,
            origin,
            cell,
            dims,
            starts: Vec::new(),
            items: Vec::new(),
            near: Vec::new(),
            tol,
        };
        // the cells of each triangle, in parallel, then counted and filled in triangle order
        let cells: Vec<Vec<u32>> = (0..grid.tris.len())
            .into_par_iter()
            .with_min_len(64)
            .map(|t| {
                let (a, b) = grid.boxes[t];
                let (c0, c1) = (grid.cell_of(&a), grid.cell_of(&b));
                let p = &grid.tris[t];
                let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
                let reach = (0.5 * cell + tol) * n.abs().sum();
                let mut out = Vec::new();
                for k in c0[2]..=c1[2] {
                    for j in c0[1]..=c1[1] {
                        for i in c0[0]..=c1[0] {
                            let centre = grid.origin
                                + cell * Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5);
                            if n.dot(&(centre - p[0])).abs() <= reach {
                                out.push(grid.id([i, j, k]) as u32);
                            }
                        }
                    }
                }
                out
            })
            .collect();
        let ncells = dims[0] * dims[1] * dims[2];
        let mut starts = vec![0u32; ncells + 1];
        for list in &cells {
            for &c in list {
                starts[c as usize + 1] += 1;
            }
        }
        for c in 0..ncells {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        let mut items = vec![0u32; starts[ncells] as usize];
        for (t, list) in cells.iter().enumerate() {
            for &c in list {
                items[fill[c as usize] as usize] = t as u32;
                fill[c as usize] += 1;
            }
        }
        let mut near: Vec<bool> = (0..ncells).map(|c| starts[c + 1] > starts[c]).collect();
        dilate(&mut near, dims, 1);
        grid.starts = starts;
        grid.items = items;
        grid.near = near;
        grid
    }

    fn id(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    fn cell_of(&self, p: &Vector3<f64>) -> [usize; 3] {
        [0, 1, 2]
            .map(|a| (((p[a] - self.origin[a]) / self.cell).floor().max(0.0) as usize).min(self.dims[a] - 1))
    }

    /// Whether some triangle in the cells of the box `(lo, hi)` passes `meets`.
    fn any_in_box(
        &self,
        lo: &Vector3<f64>,
        hi: &Vector3<f64>,
        meets: impl Fn(&[Vector3<f64>; 3]) -> bool,
    ) -> bool {
        let (lo, hi) = (lo.add_scalar(-self.tol), hi.add_scalar(self.tol));
        // entirely outside the grid: no triangle near
        if (0..3).any(|a| hi[a] < self.origin[a] || lo[a] > self.origin[a] + self.cell * self.dims[a] as f64)
        {
            return false;
        }
        let (c0, c1) = (self.cell_of(&lo), self.cell_of(&hi));
        for k in c0[2]..=c1[2] {
            for j in c0[1]..=c1[1] {
                for i in c0[0]..=c1[0] {
                    let id = self.id([i, j, k]);
                    for &t in &self.items[self.starts[id] as usize..self.starts[id + 1] as usize] {
                        let (a, b) = &self.boxes[t as usize];
                        let apart = (0..3).any(|x| b[x] < lo[x] || a[x] > hi[x]);
                        if !apart && meets(&self.tris[t as usize]) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }

    /// Whether a triangle reaches the cell of `p`.
    fn near(&self, p: &Vector3<f64>) -> bool {
        let outside =
            (0..3).any(|a| p[a] < self.origin[a] || p[a] > self.origin[a] + self.cell * self.dims[a] as f64);
        let id = self.id(self.cell_of(p));
        !outside && self.starts[id + 1] > self.starts[id]
    }

    /// Whether the tet `q` meets a triangle of the surface.
    fn meets_tet(&self, q: &[Vector3<f64>; 4]) -> bool {
        let (lo, hi) = q.iter().fold((q[0], q[0]), |(l, h), p| (l.inf(p), h.sup(p)));
        // a tet no wider than a cell lies in the cells around its first vertex's: none of
        // them holding a triangle, it meets none
        let inside_grid = (0..3).all(|a| {
            q[0][a] >= self.origin[a] && q[0][a] <= self.origin[a] + self.cell * self.dims[a] as f64
        });
        if inside_grid
            && (hi - lo).max() < self.cell - 2.0 * self.tol
            && !self.near[self.id(self.cell_of(&q[0]))]
        {
            return false;
        }
        self.any_in_box(&lo, &hi, |t| triangle_meets_tet(t, q, self.tol))
    }

    /// Whether the triangle `f` meets a triangle of the surface.
    fn meets_triangle(&self, f: &[Vector3<f64>; 3]) -> bool {
        let (lo, hi) = (f[0].inf(&f[1]).inf(&f[2]), f[0].sup(&f[1]).sup(&f[2]));
        self.any_in_box(&lo, &hi, |t| triangles_meet(t, f, self.tol))
    }
}
