//! Barycentric embedding of points in a tet mesh (seed part 11's anchoring).

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::mesh::TetMesh;

/// For each embedded point: the tet that contains it and its barycentric weights there.
#[derive(Debug, Clone, PartialEq)]
pub struct Embedding {
    /// Containing tet of each point.
    pub tet_indices: Vec<u32>,
    /// Barycentric weights of each point in its tet (rows sum to 1).
    pub weights: Vec<[f64; 4]>,
    /// The tets (copied from the mesh) so that [`Embedding::apply`] needs only positions.
    pub tets: Vec<[u32; 4]>,
}

/// Embeds `points` in `mesh`.
pub fn embed(points: &[Vector3<f64>], mesh: &TetMesh) -> Result<Embedding> {
    let _ = (points, mesh);
    Err(Error::Unsupported("embed: not implemented yet".into()))
}
