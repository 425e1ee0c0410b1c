//! Tetrahedralisation of a closed surface.

use crate::error::{Error, Result};
use crate::mesh::{TetMesh, TriMesh};

/// How Steiner points are placed and connected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// A body-centred cubic lattice.
    Bcc,
    /// Scattered points joined by a Delaunay triangulation.
    Delaunay,
}

/// Options of [`tetrahedralize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetrahedralizeOptions {
    /// Lattice spacing / mean point spacing [m].
    pub spacing: f64,
    /// The method.
    pub method: Method,
    /// Seed of the point scatter (delaunay).
    pub seed: u64,
}

/// Tetrahedralises a closed surface.
pub fn tetrahedralize(surface: &TriMesh, options: &TetrahedralizeOptions) -> Result<TetMesh> {
    let _ = (surface, options);
    Err(Error::Unsupported("tetrahedralize: not implemented yet".into()))
}
