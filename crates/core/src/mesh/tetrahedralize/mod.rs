//! Tetrahedralisation of a closed surface (seed part 11, made robust): Steiner points fill the
//! solid and a layer just outside it, and tets join them.
//!
//! - [`Method::Bcc`]: the body-centred cubic lattice (Molino et al. 2003): cube corners at
//!   spacing `h` plus cube centres; every pair of neighbouring centres and each edge of the
//!   square face between them make a tet (12 per cube, dihedral angles 60 and 90 degrees).
//! - [`Method::Delaunay`]: a body-centred cubic lattice of one point per `h^3` (cubes of
//!   `2^(1/3) h`), each point jittered by up to 5% of the cube's edge per axis
//!   (deterministic for a seed), joined by the exact-predicate Delaunay triangulation of
//!   [`super::delaunay`]. The BCC lattice's triangulation is unique and well shaped, and
//!   this jitter keeps it so (a cubic lattice jittered by `h/4`, the rule before, left 0.5%
//!   slivers under 5 degrees). Its points are those inside, those within a cell or so of a
//!   surface triangle, and one lattice step around them, so that no tet that meets the solid
//!   spans a gap in the points.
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
//!
//! Map of the module (every file transcribes seed part 11, "volumetric bodies from a 3D model":
//! Steiner points inside the geometry and in a layer outside it, then tets joining them):
//! - this file: [`Method`], [`TetrahedralizeOptions`], [`tetrahedralize`] (checks, then the
//!   method, then the layer), and the lattice helpers both methods share (`dilate`, `compact`).
//! - `classify`: the inside flags of a lattice's points by the winding number, decided block
//!   by block away from the surface, and the check that the surface encloses a volume.
//! - `lattice`: the body-centred cubic lattice both methods start from, centred on the
//!   surface's bounding box, and its points' inside flags.
//! - `bcc`: the lattice's 12 tets per cube ([`Method::Bcc`]).
//! - `jittered`: jittered lattice points joined by [`super::delaunay`] ([`Method::Delaunay`]).
//! - `grid`: the surface's triangles binned in a grid, for "does this tet (or face) meet the
//!   surface" queries.
//! - `overlap`: the separating-axis tests behind those queries (triangle against tet, triangle
//!   against triangle).
//! - `conform`: the layer: outside vertices moved to [`LAYER`] spacings from the surface, each
//!   move kept only while quality and covering hold.

mod bcc;
mod classify;
mod conform;
mod grid;
mod jittered;
mod lattice;
mod overlap;

pub use conform::LAYER;

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::mesh::winding::WindingNumber;
use crate::mesh::{TetMesh, TriMesh};
use bcc::bcc;
use conform::conform;
use grid::TriangleGrid;
use jittered::jittered_delaunay;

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

/// Tetrahedralises a closed surface.
///
/// ```
/// use hooke_core::mesh::{shapes, tetrahedralize, Method, TetrahedralizeOptions};
/// let s = shapes::cuboid([1.0, 1.0, 1.0]).unwrap();
/// let t = tetrahedralize(&s, &TetrahedralizeOptions { spacing: 0.25, method: Method::Bcc, seed: 0 }).unwrap();
/// // the unit box, covered, and a thin layer (about 0.3 spacings) outside it
/// assert!(t.volume() >= 1.0 && t.volume() < 1.0 + 6.0 * 0.35 * 0.25, "{}", t.volume());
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
