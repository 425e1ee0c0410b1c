//! Mesh files. The format is chosen by the file's extension, compared in lower case.
//!
//! Map of the module:
//! - [`obj`]: Wavefront OBJ surfaces, read (polygons fan-triangulated, objects merged) and written.
//! - [`stl`]: STL surfaces, ASCII and binary, read (coincident corners merged into shared vertices).
//! - [`ply`]: PLY surfaces, ASCII and binary of either byte order, read; binary little endian written.
//! - [`msh`]: Gmsh tet meshes, ASCII 2.2 and ASCII or binary 4.1 read; ASCII 4.1 and 2.2 written.
//! - [`tetgen`]: TetGen `.node` + `.ele` pairs, read and written.
//! - [`vtu`]: VTK XML unstructured grids, ASCII, base64 (optionally zlib) or appended data read; ASCII written.
//! - [`frame`]: one frame of an export (points, lone points, triangles, tets, cell and point
//!   data) written as OBJ, PLY or VTU; the surface and tet writers above use it.
//! - [`series`]: many frames written in parallel, and the ParaView `.pvd` collection of a series.
//!
//! A malformed file gives [`Error::MeshFile`] naming the file, the line, record or byte, and the
//! problem; a file that cannot be opened gives [`Error::Io`] (`not_found` when it does not exist).
//! Meshes that parse but fail validation ([`TriMesh::try_new`], [`TetMesh::try_new`]) are reported
//! as [`Error::MeshFile`] too, located at the offending `triangle N` / `tet N` of the result.
//!
//! Every writer prints coordinates in the shortest form that reads back to the same `f64`, so a
//! mesh written and read again is bit-identical.

pub mod frame;
pub mod msh;
pub mod obj;
pub mod ply;
pub mod series;
pub mod stl;
pub mod tetgen;
pub mod vtu;

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};
use crate::mesh::{TetMesh, TriMesh};

/// Extensions [`load_surface`] accepts.
pub const SURFACE_READ_EXTENSIONS: &str = ".obj, .stl, .ply";
/// Extensions [`save_surface`] accepts.
pub const SURFACE_WRITE_EXTENSIONS: &str = ".obj, .ply";
/// Extensions [`load_tets`] and [`save_tets`] accept.
pub const TET_EXTENSIONS: &str = ".msh, .node, .ele, .vtu";

/// Reads a surface (`.obj`, `.stl`, `.ply`).
///
/// ```
/// use hooke_core::mesh::{io, TriMesh};
/// use nalgebra::Vector3;
/// let path = std::env::temp_dir().join(format!("hooke-doc-surface-{}.obj", std::process::id()));
/// let tri = TriMesh::try_new(vec![Vector3::zeros(), Vector3::x(), Vector3::y()], vec![[0, 1, 2]]).unwrap();
/// io::save_surface(&tri, &path).unwrap();
/// assert_eq!(io::load_surface(&path).unwrap(), tri);
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub fn load_surface(path: &Path) -> Result<TriMesh> {
    let (vertices, triangles) = read_surface_raw(path)?;
    surface(path, vertices, triangles)
}

/// The vertices and triangles of a surface file, by its extension, before validation.
fn read_surface_raw(path: &Path) -> Result<RawSurface> {
    match extension(path).as_str() {
        "obj" => obj::read_raw(path),
        "stl" => stl::read_raw(path),
        "ply" => ply::read_raw(path),
        _ => Err(unknown_extension(path, "surface file extension", SURFACE_READ_EXTENSIONS)),
    }
}

/// Reads a surface like [`load_surface`], merging vertices at the same position and dropping
/// the triangles that it would refuse for their shape ([`TriMesh::cleaned`]: repeated
/// vertices, zero area, duplicates), and says what it merged and dropped. Real exports and scans often carry a few such triangles; the generalised winding
/// number that [`tetrahedralize`](crate::mesh::tetrahedralize()) uses is not disturbed by the
/// cracks their removal can leave.
pub fn load_surface_cleaned(path: &Path) -> Result<(TriMesh, crate::mesh::Dropped)> {
    let (vertices, triangles) = read_surface_raw(path)?;
    TriMesh::cleaned(vertices, triangles).map_err(|e| in_file(path, e))
}

/// Writes a surface (`.obj` as text, `.ply` as binary little endian with double coordinates).
/// STL is not written: it stores `f32`, so coordinates would not read back exactly. See
/// [`load_surface`] for an example.
pub fn save_surface(mesh: &TriMesh, path: &Path) -> Result<()> {
    match extension(path).as_str() {
        "obj" => obj::write(mesh, path),
        "ply" => ply::write(mesh, path),
        _ => Err(unknown_extension(path, "surface file extension for writing", SURFACE_WRITE_EXTENSIONS)),
    }
}

/// Reads a tet mesh (`.msh`, `.node`/`.ele`, `.vtu`).
///
/// ```
/// use hooke_core::mesh::{io, TetMesh};
/// use nalgebra::Vector3;
/// let dir = std::env::temp_dir();
/// let tets = TetMesh::try_new(
///     vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::new(0.1, 0.2, 1.0 / 3.0)],
///     vec![[0, 1, 2, 3]],
/// )
/// .unwrap();
/// for ext in ["msh", "node", "vtu"] {
///     let path = dir.join(format!("hooke-doc-tets-{}.{ext}", std::process::id()));
///     io::save_tets(&tets, &path).unwrap();
///     assert_eq!(io::load_tets(&path).unwrap(), tets);
/// }
/// ```
pub fn load_tets(path: &Path) -> Result<TetMesh> {
    match extension(path).as_str() {
        "msh" => msh::read(path),
        "node" | "ele" => tetgen::read(path),
        "vtu" => vtu::read(path),
        _ => Err(unknown_extension(path, "tet file extension", TET_EXTENSIONS)),
    }
}

/// Writes a tet mesh (`.msh` as Gmsh ASCII 4.1, `.node` or `.ele` as both TetGen files, `.vtu`
/// as ASCII XML). See [`load_tets`] for an example.
pub fn save_tets(mesh: &TetMesh, path: &Path) -> Result<()> {
    match extension(path).as_str() {
        "msh" => msh::write(mesh, path),
        "node" | "ele" => tetgen::write(mesh, path),
        "vtu" => vtu::write(mesh, path),
        _ => Err(unknown_extension(path, "tet file extension", TET_EXTENSIONS)),
    }
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_lowercase()).unwrap_or_default()
}

fn unknown_extension(path: &Path, what: &'static str, expected: &'static str) -> Error {
    Error::UnknownName { what, name: path.display().to_string(), expected }
}

/// The file name as errors print it.
pub(crate) fn shown(path: &Path) -> String {
    path.display().to_string()
}

/// A [`Error::MeshFile`] for `path`.
pub(crate) fn bad(path: &Path, location: impl Into<String>, reason: impl Into<String>) -> Error {
    Error::MeshFile { path: shown(path), location: location.into(), reason: reason.into() }
}

/// An [`Error::Io`] for `path` from an OS error.
pub(crate) fn io_error(path: &Path, e: &std::io::Error) -> Error {
    Error::Io {
        path: shown(path),
        reason: e.to_string(),
        not_found: e.kind() == std::io::ErrorKind::NotFound,
    }
}

/// Reads a whole file.
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| io_error(path, &e))
}

/// Reads a whole file as UTF-8 text.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        bad(path, format!("line {line}"), "is not valid UTF-8 text")
    })
}

/// Writes a whole file.
pub(crate) fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| io_error(path, &e))
}

/// Appends `x` in the shortest decimal form that parses back to the same `f64`: plain for
/// moderate magnitudes, with an exponent otherwise (never hundreds of zeros).
pub(crate) fn push_f64(out: &mut String, x: f64) {
    let a = x.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        let _ = write!(out, "{x}");
    } else {
        let _ = write!(out, "{x:e}");
    }
}

/// Wraps a validation error of the mesh built from `path` so that the message names the file
/// (and an STL file's triangles by their name there, facets).
pub(crate) fn in_file(path: &Path, e: Error) -> Error {
    match e {
        Error::InvalidMesh { what, index, reason } => {
            let what = if what == "triangle" && extension(path) == "stl" { "facet" } else { what };
            bad(path, format!("{what} {index}"), reason)
        }
        Error::Mesh(reason) => bad(path, "mesh", reason),
        other => other,
    }
}

/// A surface as read from a file, before validation: vertices and triangles.
pub(crate) type RawSurface = (Vec<nalgebra::Vector3<f64>>, Vec<[u32; 3]>);

/// Validates a surface read from `path`.
pub(crate) fn surface(
    path: &Path,
    vertices: Vec<nalgebra::Vector3<f64>>,
    triangles: Vec<[u32; 3]>,
) -> Result<TriMesh> {
    TriMesh::try_new(vertices, triangles).map_err(|e| match e {
        // the triangles that loading with cleaning would drop: say so
        Error::InvalidMesh { what: "triangle", index, reason } if !reason.contains("out of range") => in_file(
            path,
            Error::InvalidMesh {
                what: "triangle",
                index,
                reason: format!(
                    "{reason} (hooke.mesh.load(path) without strict=True, or io::load_surface_cleaned, drops such triangles)"
                ),
            },
        ),
        e => in_file(path, e),
    })
}

/// Validates a tet mesh read from `path`.
pub(crate) fn tet_mesh(
    path: &Path,
    vertices: Vec<nalgebra::Vector3<f64>>,
    tets: Vec<[u32; 4]>,
) -> Result<TetMesh> {
    TetMesh::try_new(vertices, tets).map_err(|e| in_file(path, e))
}

/// The non-empty lines of a text file as whitespace-separated tokens, with 1-based line
/// numbers; `#` starts a comment when `comments` is set.
pub(crate) struct Tokens<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    /// Number of the last line read.
    pub line: usize,
    comments: bool,
}

impl<'a> Tokens<'a> {
    pub(crate) fn new(text: &'a str, comments: bool) -> Self {
        Self { lines: text.lines().enumerate(), line: 0, comments }
    }

    /// The tokens of the next non-empty line, with its number; `None` at the end of the text.
    pub(crate) fn next_line(&mut self) -> Option<(usize, Vec<&'a str>)> {
        loop {
            let (i, l) = self.lines.next()?;
            self.line = i + 1;
            let l = if self.comments { l.split('#').next().unwrap_or("") } else { l };
            let tokens: Vec<&str> = l.split_whitespace().collect();
            if !tokens.is_empty() {
                return Some((i + 1, tokens));
            }
        }
    }
}

/// Parses a token as `T`, describing it as `what` in the error.
pub(crate) fn parse_num<T: std::str::FromStr>(token: &str, what: &str) -> std::result::Result<T, String> {
    token.parse::<T>().map_err(|_| format!("{what} must be a {}, got {token:?}", type_word::<T>()))
}

fn type_word<T>() -> &'static str {
    let name = std::any::type_name::<T>();
    if name.starts_with('f') {
        "number"
    } else if name.starts_with('u') {
        "non-negative integer"
    } else {
        "integer"
    }
}

/// Parses a finite coordinate.
pub(crate) fn parse_coord(token: &str, what: &str) -> std::result::Result<f64, String> {
    let x: f64 = parse_num(token, what)?;
    if x.is_finite() { Ok(x) } else { Err(format!("{what} must be finite, got {token:?}")) }
}

#[cfg(test)]
mod tests {
    use super::push_f64;

    #[test]
    fn written_floats_are_short_and_read_back_exactly() {
        let values = [
            0.1 + 1.0 / 3.0,
            -2.0 / 7.0,
            1e-300,
            5e-324,
            f64::MAX,
            -0.0,
            1e16,
            9.999e15,
            1e-5,
            0.99e-5,
            123456.789,
        ];
        for x in values {
            let mut s = String::new();
            push_f64(&mut s, x);
            assert!(s.len() <= 24, "{s}");
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x:e} written as {s}");
        }
        let mut s = String::new();
        push_f64(&mut s, 0.5);
        assert_eq!(s, "0.5");
    }
}
