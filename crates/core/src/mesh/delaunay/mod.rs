//! 3D Delaunay triangulation of a point set with exact geometric predicates (the joining step
//! of seed part 11's Delaunay tetrahedralisation, [`super::tetrahedralize`]).
//!
//! Map of the module:
//! - this file: [`delaunay`], the entry point. Validates the points, orders them, builds the
//!   first tet (`initial_simplex`) and inserts the other points one at a time (incremental
//!   Bowyer-Watson).
//! - `order`: the insertion order (`insertion_order`): a BRIO (biased randomised insertion order: rounds
//!   growing 8x, membership drawn by a fixed-seed xorshift) with each round sorted along a 3D
//!   Hilbert curve (`hilbert_key`), so that consecutive points are close and the walk is short.
//! - `triangulation`: `Triangulation`, flat arrays of tets (four vertex indices) and their neighbours (four per
//!   tet, the one opposite each vertex). The hull is closed by a vertex at infinity: every hull
//!   face carries a "ghost" tet made of the face and that vertex, so the real tets cover the
//!   convex hull exactly, with no far super-tetrahedron to remove and no hole it could leave.
//! - Point location (`Triangulation::locate`): a remembering visibility walk from the last
//!   created tet, the face tried first drawn by the same seeded xorshift (so a co-spherical
//!   configuration cannot make it cycle), with an exhaustive search as a backstop.
//! - Insertion (`Triangulation::insert`): the cavity is every tet whose open circumball contains
//!   the new point, grown by a depth-first search from the located tet; it is replaced by the tets
//!   joining its boundary faces to the point, linked to each other through a small hash table of
//!   cavity-boundary edges (which also checks that the boundary is a closed surface, as exact
//!   predicates guarantee); the cavity's slots are reused, so an insertion allocates nothing.
//! - `predicates`: [`robust`]'s adaptive exact `orient3d` and `insphere`, signs turned to this
//!   crate's convention (`orient`, `insphere`).
//!
//! - `tests` (tests only): validity, empty circumspheres and hull checks against brute force,
//!   degenerate and extreme inputs, link consistency during insertion.
//!
//! Co-spherical points (lattices) need no symbolic perturbation: a point *on* a circumsphere is
//! outside it. Then every tet joining a cavity boundary face to the point has a strictly positive
//! volume, because a point in the plane of a face is inside both circumballs through that face or
//! in neither. On the hull the vertex at infinity plays the same game: a ghost tet is in conflict
//! with a point strictly outside its hull face, and with a point in the plane of the face exactly
//! when the real tet under the face is.

mod order;
mod predicates;
#[cfg(test)]
mod tests;
mod triangulation;

use nalgebra::Vector3;

use crate::error::{Error, Result};
use order::insertion_order;
use predicates::{collinear, orient};
use triangulation::Triangulation;

/// A point as three coordinates, the layout the predicates read.
type Point = [f64; 3];
/// The largest coordinate magnitude accepted: the in-sphere determinant is of degree 5 in
/// coordinate differences, which must not overflow f64.
const MAX_COORDINATE: f64 = 1e50;
/// The smallest extent of the point set accepted (when it is not a single point), so that the
/// predicates' products of differences do not underflow.
const MIN_EXTENT: f64 = 1e-50;
/// The most points accepted: vertex indices stay below [`DEAD`](triangulation::DEAD), and the tet count of a
/// well-spread point set (about 6.5 per point) leaves neighbour links ample room.
const MAX_POINTS: usize = 1 << 26;

/// The Delaunay tetrahedralisation of `points`: positively oriented tets
/// (`(b - a) . ((c - a) x (d - a)) > 0`, indices into `points`) that cover the convex hull of
/// the points, each with no point strictly inside its circumsphere, and every point a vertex of
/// some tet. Where points are co-spherical (a lattice) the Delaunay tetrahedralisation is not
/// unique; this returns one of them, still with no flat tet. Deterministic: the same points
/// give the same tets, in the same order.
///
/// Exact predicates (Shewchuk's adaptive `orient3d` and `insphere`) decide every geometric
/// question, so the result is valid for any accepted input, however close to degenerate.
///
/// Cost: about O(n log n) for well-spread points (the tetrahedraliser's jittered lattices,
/// uniform clouds); 1e5 uniform points take a few tenths of a second on one core. Memory is
/// about 400 bytes per point, the result included.
///
/// # Errors
/// [`Error::InvalidParameter`] named `points` when there are fewer than 4 points, when a
/// coordinate is not finite or beyond +-1e50, when the points span less than 1e-50 (both limits
/// keep the exact predicates clear of f64 overflow and underflow), when a point duplicates
/// another one (the message names both: "point 12 duplicates point 3"), when all points are
/// collinear or coplanar, or when there are more than 2^26 points. [`Error::Mesh`] if the
/// tet count outgrows the 2^30 that neighbour links can address (only adversarial point sets
/// come near it).
///
/// # Example
/// ```
/// use hooke_core::mesh::delaunay::delaunay;
/// use nalgebra::Vector3;
///
/// // The 8 corners of a unit cube: co-spherical, so any split into tets is Delaunay.
/// let corners: Vec<Vector3<f64>> = (0..8)
///     .map(|k| Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64))
///     .collect();
/// let tets = delaunay(&corners).unwrap();
/// let volume: f64 = tets
///     .iter()
///     .map(|t| hooke_core::mesh::tet_volume6(
///         &corners[t[0] as usize], &corners[t[1] as usize],
///         &corners[t[2] as usize], &corners[t[3] as usize]) / 6.0)
///     .sum();
/// assert!((volume - 1.0).abs() < 1e-12);
/// ```
pub fn delaunay(points: &[Vector3<f64>]) -> Result<Vec<[u32; 4]>> {
    let n = points.len();
    if n < 4 {
        return Err(invalid(format!("a tetrahedralisation needs at least 4 points, got {n}")));
    }
    if n > MAX_POINTS {
        return Err(invalid(format!("at most {MAX_POINTS} points are supported, got {n}")));
    }
    for (i, p) in points.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            return Err(invalid(format!(
                "point {i} has a non-finite coordinate: [{}, {}, {}]",
                p.x, p.y, p.z
            )));
        }
        if let Some(c) = p.iter().find(|c| c.abs() > MAX_COORDINATE) {
            return Err(invalid(format!(
                "point {i} has a coordinate beyond +-{MAX_COORDINATE:e} ({c:e}), where the exact predicates could overflow"
            )));
        }
    }
    let extent = points.iter().fold(0.0f64, |e, p| e.max((p - points[0]).amax()));
    if extent > 0.0 && extent < MIN_EXTENT {
        return Err(invalid(format!(
            "the points span only {extent:e}; below {MIN_EXTENT:e} the exact predicates could underflow"
        )));
    }
    let order = insertion_order(points);
    let pts: Vec<Point> = order.iter().map(|&i| points[i as usize].into()).collect();
    let simplex = initial_simplex(&pts)?;
    let mut tri = Triangulation::new(&pts, &order, simplex);
    for v in 0..n as u32 {
        if !simplex.contains(&v) {
            tri.insert(v)?;
        }
    }
    Ok(tri.real_tets())
}

fn invalid(reason: String) -> Error {
    Error::InvalidParameter { name: "points", reason }
}

fn duplicate(i: u32, j: u32) -> Error {
    invalid(format!("point {} duplicates point {}", i.max(j), i.min(j)))
}

/// The first tet: the first point, the first one distinct from it, the first one off their
/// line and the first one off their plane, as ranks in the insertion order.
fn initial_simplex(pts: &[Point]) -> Result<[u32; 4]> {
    let n = pts.len();
    let p0 = &pts[0];
    let Some(i1) = (1..n).find(|&i| pts[i] != *p0) else {
        // All points coincide, so original points 0 and 1 do too.
        return Err(duplicate(0, 1));
    };
    let Some(i2) = (i1 + 1..n).find(|&i| !collinear(p0, &pts[i1], &pts[i])) else {
        return Err(invalid(format!(
            "all {n} points are collinear; a tetrahedralisation needs 4 points off one plane"
        )));
    };
    let Some(i3) = (i2 + 1..n).find(|&i| orient(p0, &pts[i1], &pts[i2], &pts[i]) != 0.0) else {
        return Err(invalid(format!(
            "all {n} points are coplanar; a tetrahedralisation needs 4 points off one plane"
        )));
    };
    Ok([0, i1 as u32, i2 as u32, i3 as u32])
}
