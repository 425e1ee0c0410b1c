//! Gmsh writers: [`write()`] (ASCII 4.1, one volume entity holding every node and tet) and
//! [`write_v22`] (ASCII 2.2), node tags `1..=n`.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;

use crate::error::Result;
use crate::mesh::TetMesh;
use crate::mesh::io::{push_f64, write_bytes};

fn push_node_line(out: &mut String, p: &Vector3<f64>) {
    for (k, c) in p.iter().enumerate() {
        if k > 0 {
            out.push(' ');
        }
        push_f64(out, *c);
    }
    out.push('\n');
}

/// Writes Gmsh ASCII 4.1: one volume entity holding all nodes and tets, node tags `1..=n`.
pub fn write(mesh: &TetMesh, path: &Path) -> Result<()> {
    let n = mesh.vertices.len();
    let m = mesh.tets.len();
    let mut out = String::with_capacity(64 * n + 48 * m + 256);
    out.push_str("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n");
    if let Some((lo, hi)) = mesh.bounds() {
        out.push_str("0 0 0 1\n1");
        for c in lo.iter().chain(hi.iter()) {
            out.push(' ');
            push_f64(&mut out, *c);
        }
        out.push_str(" 0 0\n");
    } else {
        out.push_str("0 0 0 0\n");
    }
    out.push_str("$EndEntities\n$Nodes\n");
    if n == 0 {
        out.push_str("0 0 0 0\n");
    } else {
        let _ = writeln!(out, "1 {n} 1 {n}\n3 1 0 {n}");
        for i in 1..=n {
            let _ = writeln!(out, "{i}");
        }
        for p in &mesh.vertices {
            push_node_line(&mut out, p);
        }
    }
    out.push_str("$EndNodes\n$Elements\n");
    if m == 0 {
        out.push_str("0 0 0 0\n");
    } else {
        let _ = writeln!(out, "1 {m} 1 {m}\n3 1 4 {m}");
        for (e, t) in mesh.tets.iter().enumerate() {
            let _ = writeln!(out, "{} {} {} {} {}", e + 1, t[0] + 1, t[1] + 1, t[2] + 1, t[3] + 1);
        }
    }
    out.push_str("$EndElements\n");
    write_bytes(path, out.as_bytes())
}

/// Writes Gmsh ASCII 2.2: node tags `1..=n`, tets with two tags (physical 1, elementary 1).
///
/// ```
/// use hooke_core::mesh::{io, TetMesh};
/// use nalgebra::Vector3;
/// let tets = TetMesh::try_new(vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()], vec![[0, 1, 2, 3]])
///     .unwrap();
/// let path = std::env::temp_dir().join(format!("hooke-doc-v22-{}.msh", std::process::id()));
/// io::msh::write_v22(&tets, &path).unwrap();
/// assert!(std::fs::read_to_string(&path).unwrap().starts_with("$MeshFormat\n2.2 0 8\n"));
/// assert_eq!(io::load_tets(&path).unwrap(), tets);
/// ```
pub fn write_v22(mesh: &TetMesh, path: &Path) -> Result<()> {
    let mut out = String::with_capacity(64 * mesh.vertices.len() + 48 * mesh.tets.len() + 128);
    let _ = write!(out, "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n{}\n", mesh.vertices.len());
    for (i, p) in mesh.vertices.iter().enumerate() {
        let _ = write!(out, "{} ", i + 1);
        push_node_line(&mut out, p);
    }
    let _ = write!(out, "$EndNodes\n$Elements\n{}\n", mesh.tets.len());
    for (e, t) in mesh.tets.iter().enumerate() {
        let _ = writeln!(out, "{} 4 2 1 1 {} {} {} {}", e + 1, t[0] + 1, t[1] + 1, t[2] + 1, t[3] + 1);
    }
    out.push_str("$EndElements\n");
    write_bytes(path, out.as_bytes())
}
