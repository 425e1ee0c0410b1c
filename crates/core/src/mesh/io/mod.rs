//! Mesh files. Surfaces: OBJ, STL (ASCII and binary), PLY (ASCII and binary) read; OBJ written.
//! Tet meshes: Gmsh `.msh` (2.2 and 4.1), TetGen `.node`/`.ele`, VTK `.vtu`, read and written.
//! The format is chosen by the file's extension. A malformed file gives [`Error::MeshFile`]
//! naming the file, the line or record, and the problem.

use std::path::Path;

use crate::error::{Error, Result};
use crate::mesh::{TetMesh, TriMesh};

/// Reads a surface (`.obj`, `.stl`, `.ply`).
pub fn load_surface(path: &Path) -> Result<TriMesh> {
    Err(Error::Unsupported(format!("{}: surface files are not implemented yet", path.display())))
}

/// Writes a surface (`.obj`).
pub fn save_surface(mesh: &TriMesh, path: &Path) -> Result<()> {
    let _ = mesh;
    Err(Error::Unsupported(format!("{}: surface files are not implemented yet", path.display())))
}

/// Reads a tet mesh (`.msh`, `.node`/`.ele`, `.vtu`).
pub fn load_tets(path: &Path) -> Result<TetMesh> {
    Err(Error::Unsupported(format!("{}: tet files are not implemented yet", path.display())))
}

/// Writes a tet mesh (`.msh` as 4.1, `.node` + `.ele`, `.vtu`).
pub fn save_tets(mesh: &TetMesh, path: &Path) -> Result<()> {
    let _ = mesh;
    Err(Error::Unsupported(format!("{}: tet files are not implemented yet", path.display())))
}
