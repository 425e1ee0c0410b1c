//! One frame of an export: points, cells of mixed kinds and their data, written as one
//! OBJ, PLY or VTU file. Used by the per-frame export of recordings ([`super::series`]) and,
//! for plain surfaces and tet meshes, by [`super::save_surface`] and [`super::save_tets`].
//!
//! Map of the module:
//! - [`Format`]: the three formats an export writes, by name (`obj`, `ply`, `vtu`).
//! - [`Cells`] (lone points, triangles, tets, and integer data per cell, such as a body id) and
//!   [`PointField`] (a vector per point, such as a velocity): what a frame holds besides its points.
//! - [`write`]: one frame to one file. OBJ writes lone points as `p` elements and triangles as
//!   `f`; PLY writes every point as a vertex and the triangles as faces (a lone point is a vertex
//!   no face uses); VTU writes lone points as vertex cells (VTK type 1), triangles (type 5) and
//!   tets (type 10), the cell data as `Int64` arrays and the point fields as `Float64` vectors.
//!   OBJ and PLY hold neither tets nor data: asking them for either is an error.
//!
//! The text formats print coordinates in the shortest form that reads back to the same `f64`,
//! PLY stores them as little-endian doubles: every file reads back bit-identical.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;

use super::{push_f64, write_bytes};
use crate::error::{Error, Result};

/// The file formats of a per-frame export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Wavefront OBJ (text): points and triangles.
    Obj,
    /// PLY, binary little endian with double coordinates: points and triangles.
    Ply,
    /// VTK XML unstructured grid (ASCII): points, lone points, triangles and tets, with data.
    Vtu,
}

impl Format {
    /// The names [`Format::from_name`] accepts, comma-separated.
    pub const NAMES: &'static str = "obj, ply, vtu";

    /// The format called `name` (`"obj"`, `"ply"` or `"vtu"`, in any case).
    pub fn from_name(name: &str) -> Result<Self> {
        match name.to_lowercase().as_str() {
            "obj" => Ok(Self::Obj),
            "ply" => Ok(Self::Ply),
            "vtu" => Ok(Self::Vtu),
            _ => Err(Error::UnknownName { what: "export format", name: name.into(), expected: Self::NAMES }),
        }
    }

    /// The file extension, without the dot; the same as the name.
    pub fn extension(self) -> &'static str {
        match self {
            Self::Obj => "obj",
            Self::Ply => "ply",
            Self::Vtu => "vtu",
        }
    }
}

/// Integer data with one value per cell, named.
#[derive(Clone, Copy, Debug)]
pub struct CellField<'a> {
    /// The array's name in the file.
    pub name: &'a str,
    /// One value per cell, over the cells in the order lone points, triangles, tets.
    pub values: &'a [i64],
}

/// A vector per point, named.
#[derive(Clone, Copy, Debug)]
pub struct PointField<'a> {
    /// The array's name in the file.
    pub name: &'a str,
    /// One vector per point.
    pub values: &'a [Vector3<f64>],
}

/// The cells of a frame, indexing its points, and their data. A frame written with [`write`]
/// lists its cells in this order: lone points, triangles, tets.
#[derive(Clone, Copy, Debug, Default)]
pub struct Cells<'a> {
    /// Points that belong to no cell, each its own cell (a rope's or a cloth's particles).
    pub points: &'a [u32],
    /// Triangles.
    pub triangles: &'a [[u32; 3]],
    /// Tetrahedra.
    pub tets: &'a [[u32; 4]],
    /// Integer arrays with a value per cell.
    pub data: &'a [CellField<'a>],
}

impl Cells<'_> {
    /// Number of cells: lone points, triangles and tets.
    pub fn len(&self) -> usize {
        self.points.len() + self.triangles.len() + self.tets.len()
    }

    /// Whether there are no cells.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks that every index is below `n_points` and every data array has a value per cell.
    pub fn check(&self, n_points: usize) -> Result<()> {
        let lone = self.points.iter().map(|&k| ("point", k));
        let tris = self.triangles.iter().flatten().map(|&k| ("triangle", k));
        let tets = self.tets.iter().flatten().map(|&k| ("tet", k));
        if let Some((what, k)) = lone.chain(tris).chain(tets).find(|&(_, k)| k as usize >= n_points) {
            return Err(Error::IndexOutOfRange { what, index: k as usize, len: n_points });
        }
        for d in self.data {
            if d.values.len() != self.len() {
                return Err(Error::ShapeMismatch {
                    what: "cell data",
                    expected: self.len(),
                    got: d.values.len(),
                });
            }
        }
        Ok(())
    }
}

/// Writes one frame: `points` with `cells`, and `point_data` (VTU only) to `path` in `format`.
/// The indices and array lengths are checked first ([`Cells::check`]).
pub fn write(
    path: &Path,
    format: Format,
    points: &[Vector3<f64>],
    cells: &Cells,
    point_data: &[PointField],
) -> Result<()> {
    cells.check(points.len())?;
    if let Some(f) = point_data.iter().find(|f| f.values.len() != points.len()) {
        return Err(Error::ShapeMismatch { what: "point data", expected: points.len(), got: f.values.len() });
    }
    if format != Format::Vtu {
        let name = format.extension();
        if !cells.tets.is_empty() {
            return Err(Error::Unsupported(format!("{name} files hold no tetrahedra; write tets as vtu")));
        }
        if !cells.data.is_empty() || !point_data.is_empty() {
            return Err(Error::Unsupported(format!("{name} files hold no cell or point data; write vtu")));
        }
    }
    match format {
        Format::Obj => write_bytes(path, obj_text(points, cells.points, cells.triangles).as_bytes()),
        Format::Ply => write_bytes(path, &ply_bytes(points, cells.triangles)),
        Format::Vtu => write_bytes(path, vtu_text(points, cells, point_data).as_bytes()),
    }
}

/// An OBJ file: `v x y z` lines, `p k` for the lone points and `f a b c`, all 1-based.
pub(crate) fn obj_text(points: &[Vector3<f64>], lone: &[u32], triangles: &[[u32; 3]]) -> String {
    let mut out = String::with_capacity(40 * points.len() + 24 * triangles.len() + 8 * lone.len() + 32);
    out.push_str("# written by hooke\n");
    for v in points {
        out.push('v');
        for c in v.iter() {
            out.push(' ');
            push_f64(&mut out, *c);
        }
        out.push('\n');
    }
    for k in lone {
        let _ = writeln!(out, "p {}", k + 1);
    }
    for t in triangles {
        let _ = writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    out
}

/// A binary little-endian PLY file: double `x y z` per vertex, faces as `uchar`-counted `uint` lists.
pub(crate) fn ply_bytes(points: &[Vector3<f64>], triangles: &[[u32; 3]]) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment written by hooke\nelement vertex {}\nproperty double x\n\
         property double y\nproperty double z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        points.len(),
        triangles.len()
    );
    let mut out = Vec::with_capacity(header.len() + 24 * points.len() + 13 * triangles.len());
    out.extend_from_slice(header.as_bytes());
    for v in points {
        for c in v.iter() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in triangles {
        out.push(3);
        for k in t {
            out.extend_from_slice(&k.to_le_bytes());
        }
    }
    out
}

/// VTK cell types: vertex, triangle, tetrahedron.
const VTK_VERTEX: u8 = 1;
const VTK_TRIANGLE: u8 = 5;
const VTK_TETRA: u8 = 10;

/// An ASCII `.vtu` file; its `PointData` and `CellData` sections appear only when there is data.
pub(crate) fn vtu_text(points: &[Vector3<f64>], cells: &Cells, point_data: &[PointField]) -> String {
    let n = points.len();
    let m = cells.len();
    let fields = 3 * point_data.len() + cells.data.len();
    let mut out = String::with_capacity(64 * n * (1 + fields) + 64 * m + 1024);
    out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    let _ = writeln!(out, "  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{m}\">");
    if !point_data.is_empty() {
        out.push_str("      <PointData>\n");
        for f in point_data {
            let _ = writeln!(
                out,
                "        <DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"3\" format=\"ascii\">",
                xml_escape(f.name)
            );
            push_vectors(&mut out, f.values);
            out.push_str("        </DataArray>\n");
        }
        out.push_str("      </PointData>\n");
    }
    if !cells.data.is_empty() {
        out.push_str("      <CellData>\n");
        for f in cells.data {
            let _ = writeln!(
                out,
                "        <DataArray type=\"Int64\" Name=\"{}\" format=\"ascii\">",
                xml_escape(f.name)
            );
            for v in f.values {
                let _ = writeln!(out, "          {v}");
            }
            out.push_str("        </DataArray>\n");
        }
        out.push_str("      </CellData>\n");
    }
    out.push_str("      <Points>\n        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    push_vectors(&mut out, points);
    out.push_str("        </DataArray>\n      </Points>\n      <Cells>\n");
    out.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for k in cells.points {
        let _ = writeln!(out, "          {k}");
    }
    for t in cells.triangles {
        let _ = writeln!(out, "          {} {} {}", t[0], t[1], t[2]);
    }
    for t in cells.tets {
        let _ = writeln!(out, "          {} {} {} {}", t[0], t[1], t[2], t[3]);
    }
    out.push_str(
        "        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n",
    );
    let kinds = [
        (cells.points.len(), 1, VTK_VERTEX),
        (cells.triangles.len(), 3, VTK_TRIANGLE),
        (cells.tets.len(), 4, VTK_TETRA),
    ];
    let mut end = 0;
    for &(count, size, _) in &kinds {
        for _ in 0..count {
            end += size;
            let _ = writeln!(out, "          {end}");
        }
    }
    out.push_str(
        "        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n",
    );
    for &(count, _, ty) in &kinds {
        for _ in 0..count {
            let _ = writeln!(out, "          {ty}");
        }
    }
    out.push_str("        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    out
}

/// Appends one `x y z` line per vector, as the `Points` array prints them.
fn push_vectors(out: &mut String, values: &[Vector3<f64>]) {
    for p in values {
        out.push_str("         ");
        for c in p.iter() {
            out.push(' ');
            push_f64(out, *c);
        }
        out.push('\n');
    }
}

/// `text` with the five XML special characters escaped, for an attribute value.
pub(crate) fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use std::fmt::Write as _;

    use super::*;
    use crate::mesh::{TetMesh, TriMesh, io, shapes};

    fn tmp(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("hooke-frame-{}-{name}", std::process::id()))
    }

    /// The OBJ writer as it was before it moved here, verbatim: the output must not change.
    fn old_obj(mesh: &TriMesh) -> String {
        let mut out = String::new();
        out.push_str("# written by hooke\n");
        for v in &mesh.vertices {
            out.push('v');
            for c in v.iter() {
                out.push(' ');
                push_f64(&mut out, *c);
            }
            out.push('\n');
        }
        for t in &mesh.triangles {
            out.push_str(&format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1));
        }
        out
    }

    /// The PLY writer as it was, verbatim.
    fn old_ply(mesh: &TriMesh) -> Vec<u8> {
        let header = format!(
            "ply\nformat binary_little_endian 1.0\ncomment written by hooke\nelement vertex {}\nproperty double x\n\
             property double y\nproperty double z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
            mesh.vertices.len(),
            mesh.triangles.len()
        );
        let mut out = header.into_bytes();
        for v in &mesh.vertices {
            for c in v.iter() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        for t in &mesh.triangles {
            out.push(3);
            for k in t {
                out.extend_from_slice(&k.to_le_bytes());
            }
        }
        out
    }

    /// The VTU writer as it was, verbatim.
    fn old_vtu(mesh: &TetMesh) -> String {
        let n = mesh.vertices.len();
        let m = mesh.tets.len();
        let mut out = String::new();
        out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
        let _ =
            writeln!(out, "  <UnstructuredGrid>\n    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{m}\">");
        out.push_str("      <Points>\n        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">\n");
        for p in &mesh.vertices {
            out.push_str("         ");
            for c in p.iter() {
                out.push(' ');
                push_f64(&mut out, *c);
            }
            out.push('\n');
        }
        out.push_str("        </DataArray>\n      </Points>\n      <Cells>\n");
        out.push_str("        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
        for t in &mesh.tets {
            let _ = writeln!(out, "          {} {} {} {}", t[0], t[1], t[2], t[3]);
        }
        out.push_str(
            "        </DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n",
        );
        for e in 0..m {
            let _ = writeln!(out, "          {}", 4 * (e + 1));
        }
        out.push_str(
            "        </DataArray>\n        <DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n",
        );
        for _ in 0..m {
            out.push_str("          10\n");
        }
        out.push_str(
            "        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n",
        );
        out
    }

    #[test]
    fn the_surface_and_tet_writers_keep_their_bytes() {
        let s = shapes::sphere(0.37, 2).unwrap();
        let t = shapes::tet_box([1.1, 0.7, 0.3], [3, 2, 2]).unwrap();
        let (obj, ply, vtu) = (tmp("s.obj"), tmp("s.ply"), tmp("t.vtu"));
        io::save_surface(&s, &obj).unwrap();
        io::save_surface(&s, &ply).unwrap();
        io::save_tets(&t, &vtu).unwrap();
        assert_eq!(std::fs::read_to_string(&obj).unwrap(), old_obj(&s));
        assert_eq!(std::fs::read(&ply).unwrap(), old_ply(&s));
        assert_eq!(std::fs::read_to_string(&vtu).unwrap(), old_vtu(&t));
        for p in [obj, ply, vtu] {
            std::fs::remove_file(p).unwrap();
        }
    }

    fn square() -> Vec<Vector3<f64>> {
        vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z(), Vector3::new(0.1, 1.0 / 3.0, 2.0)]
    }

    #[test]
    fn a_mixed_vtu_lists_lone_points_triangles_and_tets_with_their_data() {
        let (lone, tris, tets) = ([4u32], [[0u32, 1, 2]], [[0u32, 1, 2, 3]]);
        let body = [-1i64, 0, 1];
        let data = [CellField { name: "body", values: &body }];
        let cells = Cells { points: &lone, triangles: &tris, tets: &tets, data: &data };
        let v: Vec<Vector3<f64>> = square().iter().map(|p| p * 2.0).collect();
        let fields = [PointField { name: "velocity", values: &v }];
        let path = tmp("mixed.vtu");
        write(&path, Format::Vtu, &square(), &cells, &fields).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert!(text.contains("<Piece NumberOfPoints=\"5\" NumberOfCells=\"3\">"));
        assert!(text.contains("Name=\"velocity\" NumberOfComponents=\"3\""));
        assert!(text.contains("          0.2 0.6666666666666666 4\n"));
        assert!(text.contains("<DataArray type=\"Int64\" Name=\"body\" format=\"ascii\">\n          -1\n          0\n          1\n"));
        assert!(text.contains("          4\n          0 1 2\n          0 1 2 3\n"));
        assert!(text.contains("Name=\"offsets\" format=\"ascii\">\n          1\n          4\n          8\n"));
        assert!(text.contains("Name=\"types\" format=\"ascii\">\n          1\n          5\n          10\n"));
    }

    #[test]
    fn obj_writes_lone_points_as_p_elements() {
        let cells = Cells { points: &[3, 4], triangles: &[[0, 1, 2]], ..Cells::default() };
        let path = tmp("lone.obj");
        write(&path, Format::Obj, &square(), &cells, &[]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert!(text.ends_with("v 0.1 0.3333333333333333 2\np 4\np 5\nf 1 2 3\n"), "{text}");
    }

    #[test]
    fn bad_frames_are_errors_naming_the_problem() {
        let path = tmp("never");
        let p = square();
        let tets = [[0u32, 1, 2, 3]];
        let with_tets = Cells { tets: &tets, ..Cells::default() };
        let e = write(&path, Format::Obj, &p, &with_tets, &[]).unwrap_err();
        assert_eq!(e.to_string(), "obj files hold no tetrahedra; write tets as vtu");
        let v = vec![Vector3::zeros(); 5];
        let e = write(&path, Format::Ply, &p, &Cells::default(), &[PointField { name: "v", values: &v }])
            .unwrap_err();
        assert_eq!(e.to_string(), "ply files hold no cell or point data; write vtu");
        let far = Cells { triangles: &[[0, 1, 5]], ..Cells::default() };
        let e = write(&path, Format::Vtu, &p, &far, &[]).unwrap_err();
        assert_eq!(e.to_string(), "triangle index 5 is out of range (there are 5)");
        let short = [CellField { name: "body", values: &[] }];
        let e = write(&path, Format::Vtu, &p, &Cells { data: &short, ..with_tets }, &[]).unwrap_err();
        assert_eq!(e.to_string(), "cell data: expected 1 rows, got 0");
        let e =
            write(&path, Format::Vtu, &p, &Cells::default(), &[PointField { name: "v", values: &v[..2] }]);
        assert_eq!(e.unwrap_err().to_string(), "point data: expected 5 rows, got 2");
        let e = Format::from_name("stl").unwrap_err();
        assert_eq!(e.to_string(), "unknown export format \"stl\"; expected one of: obj, ply, vtu");
        assert_eq!(Format::from_name("VTU").unwrap(), Format::Vtu);
        assert!(!path.exists());
    }

    #[test]
    fn names_are_escaped_for_xml() {
        assert_eq!(xml_escape("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&apos;");
    }
}
