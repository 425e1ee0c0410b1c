//! 3D Delaunay triangulation of a point set with exact geometric predicates.

use nalgebra::Vector3;

use crate::error::{Error, Result};

/// The Delaunay tetrahedralisation of `points`: positively oriented tets (indices into
/// `points`) that cover their convex hull. Deterministic: the same points give the same tets.
pub fn delaunay(points: &[Vector3<f64>]) -> Result<Vec<[u32; 4]>> {
    let _ = points;
    Err(Error::Unsupported("delaunay: not implemented yet".into()))
}
