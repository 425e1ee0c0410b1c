//! Meshes: triangle surfaces and tetrahedral volumes, and what turns one into the other
//! (seed part 11).
//!
//! Map of the module:
//! - [`TriMesh`], [`TetMesh`]: validated vertex and index arrays (this file).
//! - [`shapes`]: procedural closed surfaces centred at the origin (box, icosphere, torus, capsule),
//!   and a conforming tet grid of a box.
//! - [`io`]: surface files (OBJ, STL, PLY) and tet files (Gmsh `.msh`, TetGen `.node`/`.ele`, VTK `.vtu`).
//! - [`winding`]: the generalised winding number, the inside test that survives holes in scans.
//! - [`tetrahedralize`](mod@tetrahedralize): a closed surface to tets, by a BCC lattice or by the
//!   Delaunay triangulation ([`delaunay`]) of Steiner points, carved to the solid plus a layer.
//! - [`quality`]: dihedral angles and aspect ratios.
//! - [`embed`](mod@embed): barycentric anchoring of surface points in a tet mesh.
//!
//! Indices are `u32`; coordinates f64. A [`TetMesh`]'s tets are positively oriented:
//! `(b - a) . ((c - a) x (d - a)) > 0`.

pub mod closest;
pub mod delaunay;
pub mod embed;
pub mod io;
pub mod quality;
pub mod shapes;
pub mod tetrahedralize;
pub mod winding;

use std::collections::HashSet;

use nalgebra::Vector3;

use crate::error::{Error, Result};

pub use embed::{Embedding, embed};
pub use quality::Quality;
pub use tetrahedralize::{Method, TetrahedralizeOptions, tetrahedralize};

/// A triangle surface: vertices [m] and triangles (outward by the right-hand rule when closed).
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    /// Vertex positions [m].
    pub vertices: Vec<Vector3<f64>>,
    /// Triangles, three vertex indices each.
    pub triangles: Vec<[u32; 3]>,
}

/// A tetrahedral mesh: vertices [m] and positively oriented tets.
#[derive(Debug, Clone, PartialEq)]
pub struct TetMesh {
    /// Vertex positions [m].
    pub vertices: Vec<Vector3<f64>>,
    /// Tets, four vertex indices each, `(b - a) . ((c - a) x (d - a)) > 0`.
    pub tets: Vec<[u32; 4]>,
}

/// The largest vertex coordinate a mesh takes: a volume (the cube of a length) stays finite.
const MAX_COORDINATE: f64 = 1e100;

fn check_vertices(vertices: &[Vector3<f64>]) -> Result<()> {
    if vertices.len() > u32::MAX as usize {
        return Err(Error::Mesh(format!("{} vertices do not fit u32 indices", vertices.len())));
    }
    for (i, v) in vertices.iter().enumerate() {
        if !v.iter().all(|c| c.is_finite()) {
            return Err(Error::InvalidMesh {
                what: "vertex",
                index: i,
                reason: format!("coordinates must be finite, got [{}, {}, {}]", v.x, v.y, v.z),
            });
        }
        if v.iter().any(|c| c.abs() > MAX_COORDINATE) {
            return Err(Error::InvalidMesh {
                what: "vertex",
                index: i,
                reason: format!(
                    "coordinates must be at most {MAX_COORDINATE:e} in magnitude (areas and volumes \
                     overflow beyond), got [{:e}, {:e}, {:e}]",
                    v.x, v.y, v.z
                ),
            });
        }
    }
    Ok(())
}

fn check_indices<const K: usize>(what: &'static str, elements: &[[u32; K]], n: usize) -> Result<()> {
    let mut seen = HashSet::with_capacity(elements.len());
    for (e, el) in elements.iter().enumerate() {
        for &k in el {
            if k as usize >= n {
                return Err(Error::InvalidMesh {
                    what,
                    index: e,
                    reason: format!("vertex index {k} is out of range (there are {n} vertices)"),
                });
            }
        }
        let mut sorted = *el;
        sorted.sort_unstable();
        if sorted.windows(2).any(|w| w[0] == w[1]) {
            return Err(Error::InvalidMesh { what, index: e, reason: format!("repeats a vertex: {el:?}") });
        }
        if !seen.insert(sorted) {
            return Err(Error::InvalidMesh {
                what,
                index: e,
                reason: format!("duplicates an earlier {what} with the same vertices {el:?}"),
            });
        }
    }
    Ok(())
}

/// Six times the signed volume of the tet `(a, b, c, d)`.
#[inline]
pub fn tet_volume6(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
    (b - a).dot(&(c - a).cross(&(d - a)))
}

/// Whether a triangle's area is zero up to rounding (relative to its longer edge from `a`).
fn zero_area(vertices: &[Vector3<f64>], [a, b, c]: [u32; 3]) -> bool {
    let (a, b, c) = (vertices[a as usize], vertices[b as usize], vertices[c as usize]);
    let scale = (b - a).norm().max((c - a).norm());
    (b - a).cross(&(c - a)).norm() <= 1e-14 * scale * scale
}

/// Merges vertices at the same position (bit for bit, `-0.0` as `0.0`) into the first of
/// them: the distinct vertices in order of first occurrence, and each input vertex's index
/// among them.
fn merge_repeated(vertices: Vec<Vector3<f64>>) -> (Vec<Vector3<f64>>, Vec<u32>) {
    let key = |p: &Vector3<f64>| [p.x, p.y, p.z].map(|c| (c + 0.0).to_bits()); // -0.0 + 0.0 = 0.0
    let mut first: std::collections::HashMap<[u64; 3], u32> =
        std::collections::HashMap::with_capacity(vertices.len());
    let mut kept = Vec::with_capacity(vertices.len());
    let remap = vertices
        .into_iter()
        .map(|p| {
            *first.entry(key(&p)).or_insert_with(|| {
                kept.push(p);
                (kept.len() - 1) as u32
            })
        })
        .collect();
    (kept, remap)
}

/// What [`TriMesh::cleaned`] merged and dropped, by reason.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Dropped {
    /// Vertices merged into an earlier vertex at the same position (bit for bit, `-0.0` as
    /// `0.0`), as OBJ exports repeat them along texture seams.
    pub merged_vertices: usize,
    /// Triangles naming a vertex twice (as an STL facet with two coincident corners becomes).
    pub repeated_vertex: usize,
    /// Triangles of zero area (collinear corners).
    pub zero_area: usize,
    /// Later copies of a triangle with the same vertices and orientation.
    pub duplicate: usize,
    /// Pairs of triangles with the same vertices in opposite orientations (both dropped).
    pub opposite_pairs: usize,
}

impl Dropped {
    /// The number of triangles dropped.
    pub fn total(&self) -> usize {
        self.repeated_vertex + self.zero_area + self.duplicate + 2 * self.opposite_pairs
    }

    /// Whether nothing was merged or dropped.
    pub fn is_empty(&self) -> bool {
        self.merged_vertices == 0 && self.total() == 0
    }

    /// What cleaning did, as a sentence fragment: "merged 3 repeated vertices, dropped 2
    /// triangles (1 of zero area, 1 duplicate)"; empty when nothing was done.
    pub fn summary(&self) -> String {
        let mut parts = Vec::new();
        if self.merged_vertices > 0 {
            let n = self.merged_vertices;
            parts.push(format!("merged {n} repeated vert{}", if n == 1 { "ex" } else { "ices" }));
        }
        if self.total() > 0 {
            parts.push(format!("dropped {}", self.describe()));
        }
        parts.join(", ")
    }

    /// A sentence fragment such as "2 triangles (1 of zero area, 1 duplicate)".
    pub fn describe(&self) -> String {
        let parts: Vec<String> = [
            (self.repeated_vertex, "with a repeated vertex"),
            (self.zero_area, "of zero area"),
            (self.duplicate, "duplicate"),
            (2 * self.opposite_pairs, "in opposite pairs"),
        ]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, why)| format!("{n} {why}"))
        .collect();
        let total = self.total();
        format!("{total} triangle{} ({})", if total == 1 { "" } else { "s" }, parts.join(", "))
    }
}

impl TriMesh {
    /// Validates and wraps: indices in range, no repeated vertex in a triangle, no duplicate
    /// triangle, finite coordinates, no zero-area triangle.
    ///
    /// ```
    /// use hooke_core::mesh::TriMesh;
    /// use nalgebra::Vector3;
    /// let v = vec![Vector3::zeros(), Vector3::x(), Vector3::y()];
    /// assert!(TriMesh::try_new(v.clone(), vec![[0, 1, 2]]).is_ok());
    /// assert!(TriMesh::try_new(v, vec![[0, 1, 3]]).is_err());
    /// ```
    pub fn try_new(vertices: Vec<Vector3<f64>>, triangles: Vec<[u32; 3]>) -> Result<Self> {
        check_vertices(&vertices)?;
        check_indices("triangle", &triangles, vertices.len())?;
        for (t, &tri) in triangles.iter().enumerate() {
            if zero_area(&vertices, tri) {
                return Err(Error::InvalidMesh {
                    what: "triangle",
                    index: t,
                    reason: "is degenerate (zero area)".into(),
                });
            }
        }
        Ok(Self { vertices, triangles })
    }

    /// [`TriMesh::try_new`] for real files: the triangles it would refuse for their shape are
    /// dropped instead, and counted. Dropped: a triangle that repeats a vertex, one of zero area
    /// (the same test as `try_new`'s), a later copy of an earlier triangle with the same
    /// orientation, and both triangles of a pair with the same vertices in opposite
    /// orientations (two walls that cancel: they bound nothing). Indices out of range and
    /// non-finite coordinates are still errors, and so is a surface left without triangles.
    /// First, vertices at the same position (bit for bit) are merged into the first of them,
    /// so a surface whose file repeats vertices along seams comes out closed; the triangles
    /// are then renumbered (and checked) on the merged vertices, which keep their order.
    /// Unreferenced vertices are kept.
    ///
    /// ```
    /// use hooke_core::mesh::TriMesh;
    /// use nalgebra::Vector3;
    /// let v = vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::x() * 2.0, Vector3::y()];
    /// let (m, dropped) =
    ///     TriMesh::cleaned(v, vec![[0, 1, 2], [0, 1, 3], [1, 4, 0], [2, 2, 1]]).unwrap();
    /// assert_eq!(m.triangles, vec![[0, 1, 2]]);
    /// assert_eq!(m.vertices.len(), 4); // vertex 4 repeated vertex 2
    /// assert_eq!((dropped.zero_area, dropped.duplicate, dropped.repeated_vertex), (1, 1, 1));
    /// assert_eq!(dropped.merged_vertices, 1);
    /// ```
    pub fn cleaned(vertices: Vec<Vector3<f64>>, triangles: Vec<[u32; 3]>) -> Result<(Self, Dropped)> {
        check_vertices(&vertices)?;
        let n = vertices.len();
        if let Some((t, &k)) = triangles
            .iter()
            .enumerate()
            .find_map(|(t, tri)| tri.iter().find(|&&k| k as usize >= n).map(|k| (t, k)))
        {
            return Err(Error::InvalidMesh {
                what: "triangle",
                index: t,
                reason: format!("vertex index {k} is out of range (there are {n} vertices)"),
            });
        }
        let (vertices, remap) = merge_repeated(vertices);
        let mut dropped = Dropped { merged_vertices: n - vertices.len(), ..Dropped::default() };
        let triangles = triangles.into_iter().map(|t| t.map(|k| remap[k as usize]));
        // (sorted vertices) -> (index in `kept`, orientation parity), for duplicates
        let mut seen: std::collections::HashMap<[u32; 3], (usize, bool)> = std::collections::HashMap::new();
        let mut kept: Vec<Option<[u32; 3]>> = Vec::with_capacity(triangles.len());
        for tri in triangles {
            let [a, b, c] = tri;
            if a == b || b == c || a == c {
                dropped.repeated_vertex += 1;
                continue;
            }
            if zero_area(&vertices, tri) {
                dropped.zero_area += 1;
                continue;
            }
            // the rotation starting at the smallest index: equal for the same orientation
            let m = if a < b && a < c {
                0
            } else if b < c {
                1
            } else {
                2
            };
            let r = [tri[m], tri[(m + 1) % 3], tri[(m + 2) % 3]];
            let (key, parity) =
                if r[1] < r[2] { ([r[0], r[1], r[2]], true) } else { ([r[0], r[2], r[1]], false) };
            match seen.get(&key) {
                Some(&(_, p)) if p == parity => dropped.duplicate += 1,
                Some(&(i, _)) => {
                    // opposite walls: drop the earlier one too (once)
                    if kept[i].take().is_some() {
                        dropped.opposite_pairs += 1;
                    } else {
                        dropped.duplicate += 1;
                    }
                }
                None => {
                    seen.insert(key, (kept.len(), parity));
                    kept.push(Some(tri));
                }
            }
        }
        let triangles: Vec<[u32; 3]> = kept.into_iter().flatten().collect();
        if triangles.is_empty() {
            return Err(Error::Mesh(format!("no triangle is left after dropping {}", dropped.describe())));
        }
        Ok((Self { vertices, triangles }, dropped))
    }

    /// Axis-aligned bounds `(min, max)`; `None` without vertices.
    pub fn bounds(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        bounds(&self.vertices)
    }

    /// Total area [m^2].
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|&[a, b, c]| {
                let (a, b, c) =
                    (self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]);
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum()
    }

    /// Enclosed volume [m^3] by the divergence theorem (exact for a closed, outward surface).
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|&[a, b, c]| {
                let (a, b, c) =
                    (self.vertices[a as usize], self.vertices[b as usize], self.vertices[c as usize]);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Number of edges used by exactly one triangle (0 for a closed surface).
    pub fn boundary_edge_count(&self) -> usize {
        let mut count = std::collections::HashMap::<(u32, u32), u32>::new();
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        count.values().filter(|&&c| c == 1).count()
    }
}

impl TetMesh {
    /// Validates and wraps: indices in range, no repeated vertex, no duplicate tet, finite
    /// coordinates, no degenerate (zero-volume) tet. A negatively oriented tet is reoriented by
    /// swapping its last two vertices, so that every tet of the result is positive.
    ///
    /// ```
    /// use hooke_core::mesh::TetMesh;
    /// use nalgebra::Vector3;
    /// let v = vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
    /// let m = TetMesh::try_new(v, vec![[0, 2, 1, 3]]).unwrap();
    /// assert_eq!(m.tets, vec![[0, 2, 3, 1]]);
    /// assert!((m.volumes()[0] - 1.0 / 6.0).abs() < 1e-15);
    /// ```
    pub fn try_new(vertices: Vec<Vector3<f64>>, mut tets: Vec<[u32; 4]>) -> Result<Self> {
        check_vertices(&vertices)?;
        check_indices("tet", &tets, vertices.len())?;
        for (t, tet) in tets.iter_mut().enumerate() {
            let p = tet.map(|k| vertices[k as usize]);
            let v6 = tet_volume6(&p[0], &p[1], &p[2], &p[3]);
            let scale = (1..4).map(|k| (p[k] - p[0]).norm()).fold(0.0, f64::max);
            if v6.abs().is_nan() || v6.abs() <= 1e-12 * scale * scale * scale {
                let reason = if v6 == 0.0 || v6.is_nan() {
                    format!("is degenerate (volume {:.3e})", v6 / 6.0)
                } else {
                    format!(
                        "is a sliver or needle (too poor in quality): its volume {:.3e} is below 1e-12 \
                         of its longest edge cubed ({:.3e})",
                        v6.abs() / 6.0,
                        scale * scale * scale
                    )
                };
                return Err(Error::InvalidMesh { what: "tet", index: t, reason });
            }
            if v6 < 0.0 {
                tet.swap(2, 3);
            }
        }
        Ok(Self { vertices, tets })
    }

    /// Wraps arrays already known to be valid and positive (internal producers).
    pub(crate) fn from_parts_unchecked(vertices: Vec<Vector3<f64>>, tets: Vec<[u32; 4]>) -> Self {
        debug_assert!(tets.iter().all(|t| {
            let p = t.map(|k| vertices[k as usize]);
            tet_volume6(&p[0], &p[1], &p[2], &p[3]) > 0.0
        }));
        Self { vertices, tets }
    }

    /// Volume of each tet [m^3], all positive.
    pub fn volumes(&self) -> Vec<f64> {
        self.tets
            .iter()
            .map(|t| {
                let p = t.map(|k| self.vertices[k as usize]);
                tet_volume6(&p[0], &p[1], &p[2], &p[3]) / 6.0
            })
            .collect()
    }

    /// Total volume [m^3].
    pub fn volume(&self) -> f64 {
        self.volumes().iter().sum()
    }

    /// Unique edges `(a, b)` with `a < b`, sorted.
    pub fn edges(&self) -> Vec<[u32; 2]> {
        let mut edges: Vec<[u32; 2]> = Vec::with_capacity(self.tets.len() * 7);
        for t in &self.tets {
            for i in 0..4 {
                for j in i + 1..4 {
                    let (a, b) = (t[i], t[j]);
                    edges.push([a.min(b), a.max(b)]);
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        edges
    }

    /// Boundary faces: the faces that belong to one tet only, oriented outward, each with the
    /// index of its tet. Sorted by (tet, local face).
    pub fn boundary_faces(&self) -> Vec<([u32; 3], u32)> {
        // Local faces opposite vertex 0..3, ordered so that the normal points away from it.
        const FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];
        let mut keyed: Vec<([u32; 3], u32, u8)> = Vec::with_capacity(self.tets.len() * 4);
        for (t, tet) in self.tets.iter().enumerate() {
            for (f, face) in FACES.iter().enumerate() {
                let mut key = face.map(|k| tet[k]);
                key.sort_unstable();
                keyed.push((key, t as u32, f as u8));
            }
        }
        keyed.sort_unstable();
        let mut out = Vec::new();
        let mut i = 0;
        while i < keyed.len() {
            let mut j = i + 1;
            while j < keyed.len() && keyed[j].0 == keyed[i].0 {
                j += 1;
            }
            if j - i == 1 {
                let (_, t, f) = keyed[i];
                out.push((FACES[f as usize].map(|k| self.tets[t as usize][k]), t));
            }
            i = j;
        }
        out.sort_unstable_by_key(|&(face, t)| (t, face));
        out
    }

    /// Per-vertex lumped mass [kg]: each tet's `density x volume` spread evenly over its four vertices.
    pub fn lumped_masses(&self, density: f64) -> Vec<f64> {
        let mut m = vec![0.0; self.vertices.len()];
        for (t, vol) in self.tets.iter().zip(self.volumes()) {
            for &k in t {
                m[k as usize] += density * vol / 4.0;
            }
        }
        m
    }

    /// Axis-aligned bounds `(min, max)`; `None` without vertices.
    pub fn bounds(&self) -> Option<(Vector3<f64>, Vector3<f64>)> {
        bounds(&self.vertices)
    }

    /// Quality statistics of the tets.
    pub fn quality(&self) -> Quality {
        quality::quality(self)
    }
}

/// Axis-aligned bounds of points.
pub(crate) fn bounds(points: &[Vector3<f64>]) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let first = *points.first()?;
    Some(points.iter().fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))))
}
