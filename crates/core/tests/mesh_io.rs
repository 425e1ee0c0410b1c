//! Mesh files: round trips of every written format, readers on hand-written fixtures of every
//! read format, and malformed files that must give errors naming the file and the place.

use std::path::{Path, PathBuf};

use hooke_core::error::Error;
use hooke_core::mesh::{Dropped, TetMesh, TriMesh, io};
use nalgebra::Vector3;

/// A fresh path in the temp directory, unique to this process and test.
fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hooke-mesh-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write(name: &str, content: impl AsRef<[u8]>) -> PathBuf {
    let p = tmp(name);
    std::fs::write(&p, content).unwrap();
    p
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

/// A box with awkward coordinates split into 5 tets (corner `i` at bits x, y, z of `i`).
fn box_tets(scale: f64) -> TetMesh {
    let origin = Vector3::new(0.1 + 1.0 / 3.0, -2.0 / 7.0, 1e-7 + 0.3);
    let size = Vector3::new(1.0 / 3.0, 0.7 + 1e-9, 2.0 / 7.0);
    let vertices = (0..8)
        .map(|i| {
            let b = Vector3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64);
            (origin + b.component_mul(&size)) * scale
        })
        .collect();
    let tets = vec![[1, 2, 4, 7], [0, 1, 2, 4], [3, 1, 2, 7], [5, 1, 4, 7], [6, 2, 4, 7]];
    TetMesh::try_new(vertices, tets).unwrap()
}

/// The boundary of [`box_tets`], renumbered so that vertices come in order of first use (as
/// OBJ reading returns them).
fn box_surface(scale: f64) -> TriMesh {
    let tets = box_tets(scale);
    let faces: Vec<[u32; 3]> = tets.boundary_faces().into_iter().map(|(f, _)| f).collect();
    let mut new_index = vec![u32::MAX; tets.vertices.len()];
    let mut vertices = Vec::new();
    let triangles = faces
        .iter()
        .map(|f| {
            f.map(|k| {
                if new_index[k as usize] == u32::MAX {
                    new_index[k as usize] = vertices.len() as u32;
                    vertices.push(tets.vertices[k as usize]);
                }
                new_index[k as usize]
            })
        })
        .collect();
    TriMesh::try_new(vertices, triangles).unwrap()
}

/// Asserts a `MeshFile` error naming `path` at a location containing `location`, with a reason
/// containing `reason`; the message must show the file and the location.
fn assert_mesh_file(result: Result<impl std::fmt::Debug, Error>, path: &Path, location: &str, reason: &str) {
    let err = result.expect_err("a malformed file must not load");
    let message = err.to_string();
    match &err {
        Error::MeshFile { path: p, location: l, reason: r } => {
            assert_eq!(p, &path.display().to_string(), "{message}");
            assert!(l.contains(location), "location {l:?} should contain {location:?}: {message}");
            assert!(r.contains(reason), "reason {r:?} should contain {reason:?}: {message}");
        }
        other => panic!("expected MeshFile, got {other:?}"),
    }
    assert!(message.contains(&path.display().to_string()) && message.contains(location), "{message}");
}

fn assert_not_found(result: Result<impl std::fmt::Debug, Error>, path: &Path) {
    match result.expect_err("a missing file must not load") {
        Error::Io { path: p, not_found, reason } => {
            assert!(not_found, "{reason}");
            assert_eq!(p, path.display().to_string());
        }
        other => panic!("expected Io, got {other:?}"),
    }
}

fn bits(m: &TetMesh) -> Vec<[u64; 3]> {
    m.vertices.iter().map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]).collect()
}

// ---------------------------------------------------------------- round trips

#[test]
fn tet_formats_round_trip_bit_exactly() {
    for scale in [1.0, 1e-30, 3e25] {
        let mesh = box_tets(scale);
        for name in ["rt.msh", "rt.vtu", "rt.node", "rt-ele.ele", "rt.1.node"] {
            let path = tmp(&format!("{scale}-{name}"));
            io::save_tets(&mesh, &path).unwrap();
            let back = io::load_tets(&path).unwrap();
            assert_eq!(back.tets, mesh.tets, "{name}");
            assert_eq!(bits(&back), bits(&mesh), "{name} at scale {scale}");
        }
        let path = tmp(&format!("{scale}-rt22.msh"));
        io::msh::write_v22(&mesh, &path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("$MeshFormat\n2.2 0 8\n"));
        let back = io::load_tets(&path).unwrap();
        assert_eq!(back, mesh);
        assert_eq!(bits(&back), bits(&mesh));
    }
}

#[test]
fn tetgen_writes_both_files_numbered_from_one() {
    let mesh = box_tets(1.0);
    let path = tmp("pair.ele");
    io::save_tets(&mesh, &path).unwrap();
    let node = std::fs::read_to_string(tmp("pair.node")).unwrap();
    let ele = std::fs::read_to_string(tmp("pair.ele")).unwrap();
    assert!(
        node.lines().nth(1) == Some("8 3 0 0") && node.lines().nth(2).unwrap().starts_with("1 "),
        "{node}"
    );
    assert!(ele.lines().nth(1) == Some("5 4 0") && ele.lines().nth(2).unwrap().starts_with("1 "), "{ele}");
    assert_eq!(io::load_tets(&tmp("pair.node")).unwrap(), mesh);
}

#[test]
fn msh41_output_has_entities_nodes_and_elements() {
    let path = tmp("layout.msh");
    io::save_tets(&box_tets(1.0), &path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    for section in [
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat",
        "$Entities\n0 0 0 1\n1 ",
        "$Nodes\n1 8 1 8\n3 1 0 8\n",
        "$Elements\n1 5 1 5\n3 1 4 5\n",
    ] {
        assert!(text.contains(section), "missing {section:?} in\n{text}");
    }
}

#[test]
fn surface_formats_round_trip_bit_exactly() {
    for scale in [1.0, 1e-30, 3e25] {
        let mesh = box_surface(scale);
        for name in ["rt.obj", "rt.PLY"] {
            let path = tmp(&format!("{scale}-{name}"));
            io::save_surface(&mesh, &path).unwrap();
            let back = io::load_surface(&path).unwrap();
            assert_eq!(back.triangles, mesh.triangles, "{name}");
            let b: Vec<_> = back.vertices.iter().map(|v| v.map(f64::to_bits)).collect();
            let m: Vec<_> = mesh.vertices.iter().map(|v| v.map(f64::to_bits)).collect();
            assert_eq!(b, m, "{name} at scale {scale}");
        }
    }
}

#[test]
fn obj_output_is_one_based_text() {
    let mesh =
        TriMesh::try_new(vec![Vector3::zeros(), Vector3::new(0.1, 0.0, 0.0), Vector3::y()], vec![[0, 1, 2]])
            .unwrap();
    let path = tmp("plain.obj");
    io::save_surface(&mesh, &path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("v 0 0 0\nv 0.1 0 0\nv 0 1 0\nf 1 2 3\n"), "{text}");
}

// ---------------------------------------------------------------- readers on fixtures

const CUBE_V: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n";

#[test]
fn obj_quads_second_object_normals_and_uvs() {
    let text = format!(
        "# unit cube, quads, two objects\nmtllib missing.mtl\n{CUBE_V}vn 0 0 1\nvt 0.5 0.5\n\
         o lid\nusemtl red\nf 5/1/1 6/1/1 7/1/1 8/1/1\n\
         o box\nf 1 4 3 2\nf 1//1 2//1 6//1 5//1\nf 3 4 8 7\nf 1 5 8 4\nf -7 -6 -2 -3\nl 1 2\n"
    );
    let path = write("cube.obj", text);
    let m = io::load_surface(&path).unwrap();
    assert_eq!(m.vertices.len(), 8);
    assert_eq!(m.triangles.len(), 12);
    assert_eq!(m.boundary_edge_count(), 0);
    assert!((m.signed_volume() - 1.0).abs() < 1e-15);
    // Vertices keep the file's order; the lid's quad 5 6 7 8 is the fan (5 6 7) (5 7 8).
    assert_eq!(m.vertices[0], Vector3::new(0.0, 0.0, 0.0));
    assert_eq!(m.vertices[4], Vector3::new(0.0, 0.0, 1.0));
    assert_eq!(&m.triangles[..2], &[[4, 5, 6], [4, 6, 7]]);
    // the relative face -7 -6 -2 -3 is 2 3 7 6
    assert_eq!(&m.triangles[10..], &[[1, 2, 6], [1, 6, 5]]);
}

#[test]
fn obj_pentagon_is_a_fan() {
    let path = write("pentagon.obj", "v 0 0 0\nv 1 0 0\nv 1.5 1 0\nv 0.5 1.5 0\nv -0.5 1 0\nf 1 2 3 4 5\n");
    let m = io::load_surface(&path).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
}

/// A closed tet surface as facets, with a `-0` that must merge with `0`.
const TET_FACETS: [[[f32; 3]; 3]; 4] = [
    [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]],
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    [[-0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]],
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
];

fn ascii_stl() -> String {
    ascii_stl_of("tet", &TET_FACETS)
}

fn ascii_stl_of(name: &str, facets: &[[[f32; 3]; 3]]) -> String {
    let mut s = format!("solid {name}\n");
    for f in facets {
        s.push_str("  facet normal 0 0 0\n    outer loop\n");
        for v in f {
            s.push_str(&format!("      vertex {:?} {:?} {:?}\n", v[0], v[1], v[2]));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s + &format!("endsolid {name}\n")
}

fn binary_stl(header: &[u8]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b[..header.len()].copy_from_slice(header);
    b.extend_from_slice(&(TET_FACETS.len() as u32).to_le_bytes());
    for f in TET_FACETS {
        b.extend_from_slice(&[0u8; 12]);
        for v in f {
            for c in v {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

fn check_stl_tet(m: &TriMesh) {
    assert_eq!(m.vertices, vec![Vector3::zeros(), Vector3::y(), Vector3::x(), Vector3::z()]);
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [2, 1, 3]]);
    assert_eq!(m.boundary_edge_count(), 0);
    assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-15);
}

/// The tet's facets with what real exports carry: a facet with two coincident corners, a
/// collinear (zero-area) facet, a repeated facet, and a facet with its reversed twin.
fn messy_tet_stl() -> String {
    let mut facets: Vec<[[f32; 3]; 3]> = TET_FACETS.to_vec();
    facets.insert(1, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]); // facet 1: two corners coincide
    facets.push([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]]); // collinear
    facets.push(TET_FACETS[3]); // a repeat
    let twin = [[0.0, 0.0, 0.0], [0.0, 0.5, 0.5], [0.0, 1.0, 0.0]];
    facets.push(twin);
    facets.push([twin[0], twin[2], twin[1]]); // its reversed twin
    ascii_stl_of("messy", &facets)
}

#[test]
fn stl_with_degenerate_and_duplicate_facets_is_refused_or_cleaned() {
    let path = write("messy.stl", messy_tet_stl());
    // strictly: refused at the first bad facet, with a hint
    assert_mesh_file(io::load_surface(&path), &path, "facet 1", "repeats a vertex");
    let err = io::load_surface(&path).unwrap_err().to_string();
    assert!(err.contains("strict=True"), "{err}");
    // cleaned: the tet's four facets, the rest counted by reason
    let (m, dropped) = io::load_surface_cleaned(&path).unwrap();
    assert_eq!(m.triangles.len(), 4);
    assert_eq!(m.boundary_edge_count(), 0);
    assert!((m.signed_volume() - 1.0 / 6.0).abs() < 1e-15);
    let want =
        Dropped { merged_vertices: 0, repeated_vertex: 1, zero_area: 1, duplicate: 1, opposite_pairs: 1 };
    assert_eq!(dropped, want);
    assert_eq!(dropped.total(), 5);
    assert_eq!(
        dropped.describe(),
        "5 triangles (1 with a repeated vertex, 1 of zero area, 1 duplicate, 2 in opposite pairs)"
    );
    // a file of nothing but bad facets is still an error, naming the file
    let bad_only = write("bad-only.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n");
    let err = io::load_surface_cleaned(&bad_only).unwrap_err().to_string();
    assert!(err.contains("bad-only.obj") && err.contains("no triangle is left"), "{err}");
    // an index out of range is not cleaned away
    let out = write("out-of-range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n");
    assert!(io::load_surface_cleaned(&out).is_err());
}

#[test]
fn stl_ascii_merges_coincident_corners() {
    check_stl_tet(&io::load_surface(&write("tet-ascii.stl", ascii_stl())).unwrap());
}

#[test]
fn stl_ascii_with_two_solids() {
    let text = ascii_stl();
    let (first, rest) = text.split_at(
        text.find("  facet").unwrap()
            + text[text.find("  facet").unwrap() + 1..].find("  facet").unwrap()
            + 1,
    );
    let two = format!("{first}endsolid a\n\nsolid\n{rest}");
    check_stl_tet(&io::load_surface(&write("two-solids.stl", two)).unwrap());
}

#[test]
fn stl_binary_even_with_a_solid_header() {
    check_stl_tet(&io::load_surface(&write("tet-bin.stl", binary_stl(b"exported"))).unwrap());
    check_stl_tet(&io::load_surface(&write("tet-bin-solid.STL", binary_stl(b"solid lies"))).unwrap());
}

const CUBE_FACES: [[u32; 4]; 6] =
    [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [0, 4, 7, 3], [1, 2, 6, 5]];

#[test]
fn ply_ascii_quads_extra_properties_and_elements() {
    let mut s = String::from(
        "ply\nformat ascii 1.0\ncomment a unit cube\nelement vertex 8\nproperty float x\nproperty float y\n\
         property float z\nproperty uchar red\nelement face 6\nproperty list uchar int vertex_index\n\
         element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n",
    );
    for v in CUBE_V.lines() {
        s.push_str(&v[2..]);
        s.push_str(" 255\n");
    }
    for f in CUBE_FACES {
        s.push_str(&format!("4 {} {} {} {}\n", f[0], f[1], f[2], f[3]));
    }
    s.push_str("0 1\n");
    let m = io::load_surface(&write("cube-ascii.ply", s)).unwrap();
    assert_eq!(m.vertices.len(), 8);
    assert_eq!(m.vertices[6], Vector3::new(1.0, 1.0, 1.0));
    assert_eq!(m.triangles.len(), 12);
    assert_eq!(m.boundary_edge_count(), 0);
    assert!((m.signed_volume() - 1.0).abs() < 1e-15);
}

fn binary_ply_big_endian(face_count: usize, truncate: usize) -> Vec<u8> {
    let mut b = format!(
        "ply\nformat binary_big_endian 1.0\nelement vertex 8\nproperty double x\nproperty double y\n\
         property double z\nelement face {face_count}\nproperty list uchar uint vertex_indices\nend_header\n"
    )
    .into_bytes();
    for v in CUBE_V.lines() {
        for c in v[2..].split(' ') {
            b.extend_from_slice(&(c.parse::<f64>().unwrap() + 0.1).to_be_bytes());
        }
    }
    for f in CUBE_FACES {
        b.push(4);
        for k in f {
            b.extend_from_slice(&k.to_be_bytes());
        }
    }
    b.truncate(b.len() - truncate);
    b
}

#[test]
fn ply_binary_big_endian_doubles() {
    let m = io::load_surface(&write("cube-be.ply", binary_ply_big_endian(6, 0))).unwrap();
    assert_eq!(m.vertices[1], Vector3::new(1.1, 0.1, 0.1));
    assert_eq!(m.triangles.len(), 12);
    assert!((m.signed_volume() - 1.0).abs() < 1e-12);
}

const MSH22: &str = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n2\n2 1 \"skin\"\n3 2 \"body\"\n$EndPhysicalNames\n\
$Nodes\n6\n10 0 0 0\n20 1 0 0\n30 0 1 0\n40 0 0 1\n50 1 1 1\n99 5 5 5\n$EndNodes\n\
$Elements\n5\n1 15 2 0 1 10\n2 1 2 0 1 10 99\n3 2 2 1 1 10 20 30\n4 4 2 2 1 10 20 30 40\n5 4 3 2 1 7 20 50 30 40\n$EndElements\n";

#[test]
fn msh22_keeps_tets_and_their_nodes_in_tag_order() {
    let m = io::load_tets(&write("two.msh", MSH22)).unwrap();
    // Node 99 is only used by a line: dropped.
    assert_eq!(
        m.vertices,
        vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z(), Vector3::new(1.0, 1.0, 1.0)]
    );
    assert_eq!(m.tets.len(), 2);
    assert!((m.volume() - (1.0 / 6.0 + 1.0 / 3.0)).abs() < 1e-15, "{}", m.volume());
}

const MSH41: &str = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$PhysicalNames\n1\n3 1 \"body\"\n$EndPhysicalNames\n\
$Entities\n0 0 1 1\n1 0 0 0 1 1 1 0 0\n1 0 0 0 1 1 1 1 1 1 1\n$EndEntities\n\
$Nodes\n2 5 1 50\n2 1 0 3\n1\n2\n3\n0 0 0\n1 0 0\n0 1 0\n3 1 0 2\n4\n50\n0 0 1\n1 1 1\n$EndNodes\n\
$Elements\n2 3 1 3\n2 1 2 1\n1 1 2 3\n3 1 4 2\n2 1 2 3 4\n3 2 50 3 4\n$EndElements\n";

#[test]
fn msh22_element_in_two_physical_groups_is_one_tet() {
    let text = MSH22
        .replace("$Elements\n5\n", "$Elements\n6\n")
        .replace("$EndElements", "6 4 2 9 1 10 20 30 40\n$EndElements");
    let m = io::load_tets(&write("twice.msh", text)).unwrap();
    assert_eq!(m.tets.len(), 2);
}

#[test]
fn msh41_ascii_with_entities_and_surface_elements() {
    let m = io::load_tets(&write("two41.msh", MSH41)).unwrap();
    assert_eq!(
        m.vertices,
        vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z(), Vector3::new(1.0, 1.0, 1.0)]
    );
    assert_eq!(m.tets.len(), 2);
    assert!((m.volume() - 0.5).abs() < 1e-15);
}

#[test]
fn tetgen_zero_based_with_attributes_markers_and_comments() {
    write(
        "zero.node",
        "# points\n5 3 1 1\n0 0 0 0 7.5 1\n1 1 0 0 7.5 1\n2 0 1 0 7.5 0 # inner\n3 0 0 1 7.5 1\n\n4 1 1 1 0 1\n",
    );
    let path = write("zero.ele", "2 4 1\n0 0 1 2 3 5\n1 1 4 2 3 5\n");
    let m = io::load_tets(&path).unwrap();
    assert_eq!(m.vertices.len(), 5);
    assert_eq!(m.tets[0], [0, 1, 2, 3]);
    assert!((m.volume() - 0.5).abs() < 1e-15);
}

#[test]
fn tetgen_one_based_by_node_path() {
    let path = write("one.1.node", "4 3 0 0\n1 0 0 0\n2 0 1 0\n3 1 0 0\n4 0 0 1\n");
    write("one.1.ele", "1 4 0\n1 1 2 3 4\n");
    let m = io::load_tets(&path).unwrap();
    // 1 2 3 4 is negatively oriented: reoriented.
    assert_eq!(m.tets, vec![[0, 1, 3, 2]]);
}

const VTU_ASCII: &str = r#"<?xml version="1.0"?>
<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">
  <UnstructuredGrid>
    <Piece NumberOfPoints="5" NumberOfCells="3">
      <PointData><DataArray type="Float32" Name="T" format="ascii">1 2 3 4 5</DataArray></PointData>
      <Points>
        <DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0 0 0 1 1 1 1</DataArray>
      </Points>
      <Cells>
        <DataArray type="Int32" Name="connectivity" format="ascii">0 1 2 0 1 2 3 1 4 2 3</DataArray>
        <DataArray type="Int32" Name="offsets" format="ascii">3 7 11</DataArray>
        <DataArray type="UInt8" Name="types" format="ascii">5 10 10</DataArray>
      </Cells>
    </Piece>
  </UnstructuredGrid>
</VTKFile>
"#;

#[test]
fn vtu_ascii_skips_triangles() {
    let m = io::load_tets(&write("mixed.vtu", VTU_ASCII)).unwrap();
    assert_eq!(m.vertices.len(), 5);
    assert_eq!(m.tets, vec![[0, 1, 2, 3], [1, 4, 2, 3]]);
}

/// The mesh the meshio fixtures hold (see tests/data/README.md).
fn meshio_fixture_mesh() -> TetMesh {
    let third = 1.0 / 3.0;
    let vertices = vec![
        Vector3::new(0.1 + third, 0.0, 0.0),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::new(0.0, 1.0, 0.0),
        Vector3::new(0.0, 0.0, 1.0),
        Vector3::new(1.0, 1.0, 1.0 + third),
    ];
    TetMesh::try_new(vertices, vec![[0, 1, 2, 3], [1, 4, 2, 3]]).unwrap()
}

#[test]
fn meshio_binary_outputs() {
    let expected = meshio_fixture_mesh();
    for name in
        ["meshio-zlib.vtu", "meshio-raw.vtu", "meshio-binary.msh", "meshio-ascii.msh", "meshio-22.msh"]
    {
        let m = io::load_tets(&data(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(m.tets, expected.tets, "{name}");
        assert_eq!(bits(&m), bits(&expected), "{name}");
    }
}

#[test]
fn gmsh_written_files() {
    let ascii = io::load_tets(&data("gmsh-box.msh")).unwrap();
    assert_eq!((ascii.vertices.len(), ascii.tets.len()), (45, 100));
    assert!((ascii.volume() - 1.0).abs() < 1e-12, "{}", ascii.volume());
    let area: f64 = ascii
        .boundary_faces()
        .iter()
        .map(|(f, _)| {
            let p = f.map(|k| ascii.vertices[k as usize]);
            0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm()
        })
        .sum();
    assert!((area - 6.0).abs() < 1e-12, "{area}");
    for name in ["gmsh-box-bin.msh", "gmsh-box-22.msh"] {
        let other = io::load_tets(&data(name)).unwrap();
        assert_eq!(other.tets, ascii.tets, "{name}");
        for (a, b) in other.vertices.iter().zip(&ascii.vertices) {
            assert!((a - b).norm() <= 1e-15, "{name}: {a} vs {b}");
        }
    }
}

/// [`meshio_fixture_mesh`] with appended data, as ParaView writes by default (UInt64 headers).
fn appended_vtu(base64: bool) -> Vec<u8> {
    use base64::Engine as _;
    let m = meshio_fixture_mesh();
    let points: Vec<u8> =
        m.vertices.iter().flat_map(|v| v.iter().flat_map(|c| c.to_le_bytes()).collect::<Vec<_>>()).collect();
    let conn: Vec<u8> = m.tets.iter().flatten().flat_map(|&k| (k as i64).to_le_bytes()).collect();
    let offsets: Vec<u8> = [4i64, 8].iter().flat_map(|k| k.to_le_bytes()).collect();
    let types = vec![10u8, 10];
    let mut payload = Vec::new();
    let mut at = Vec::new();
    for block in [points, conn, offsets, types] {
        at.push(payload.len());
        let header = (block.len() as u64).to_le_bytes();
        if base64 {
            let e = base64::engine::general_purpose::STANDARD;
            payload.extend_from_slice(format!("{}{}", e.encode(header), e.encode(&block)).as_bytes());
        } else {
            payload.extend_from_slice(&header);
            payload.extend_from_slice(&block);
        }
    }
    let mut b = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n\
         <UnstructuredGrid><Piece NumberOfPoints=\"5\" NumberOfCells=\"2\">\n\
         <Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"appended\" offset=\"{}\"/></Points>\n<Cells>\n\
         <DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"{}\"/>\n\
         <DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"{}\"/>\n\
         <DataArray type=\"UInt8\" Name=\"types\" format=\"appended\" offset=\"{}\"/>\n\
         </Cells></Piece></UnstructuredGrid>\n<AppendedData encoding=\"{}\">\n   _",
        at[0],
        at[1],
        at[2],
        at[3],
        if base64 { "base64" } else { "raw" }
    )
    .into_bytes();
    b.extend_from_slice(&payload);
    b.extend_from_slice(b"\n</AppendedData>\n</VTKFile>\n");
    b
}

#[test]
fn vtu_appended_raw_and_base64() {
    let expected = meshio_fixture_mesh();
    for base64 in [false, true] {
        let m = io::load_tets(&write(&format!("appended-{base64}.vtu"), appended_vtu(base64))).unwrap();
        assert_eq!(m.tets, expected.tets);
        assert_eq!(bits(&m), bits(&expected));
    }
    let mut cut = appended_vtu(false);
    let k = cut.windows(4).position(|w| w == b"\n</A").unwrap();
    cut.drain(k - 20..k);
    let p = write("appended-cut.vtu", cut);
    assert_mesh_file(io::load_tets(&p), &p, "line 7", "DataArray \"offsets\": the header says 16 bytes");
}

#[test]
fn shared_meshes_have_their_true_counts() {
    let Some(dir) = std::env::var_os("HOOKE_MESHES").map(PathBuf::from).filter(|d| d.is_dir()) else {
        eprintln!("skipping: HOOKE_MESHES (the folder of real test surfaces) is not set or not a folder");
        return;
    };
    let spot = io::load_surface(&dir.join("spot.obj")).unwrap();
    assert_eq!((spot.vertices.len(), spot.triangles.len()), (2930, 5856));
    assert_eq!(spot.boundary_edge_count(), 0);
    // The scan has 35947 `v` lines, of which 34834 are used by faces; all are kept, in order.
    let bunny = io::load_surface(&dir.join("stanford-bunny.obj")).unwrap();
    assert_eq!((bunny.vertices.len(), bunny.triangles.len()), (35947, 69451));
    let used: std::collections::BTreeSet<u32> = bunny.triangles.iter().flatten().copied().collect();
    assert_eq!(used.len(), 34834);
    assert!(bunny.boundary_edge_count() > 0);
}

// ---------------------------------------------------------------- bad input

/// Every prefix and many one-byte corruptions of a valid file: an error or a mesh, never a panic.
#[test]
fn cut_and_corrupted_files_never_panic() {
    let tets = box_tets(1.0);
    let tri = box_surface(1.0);
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    for ext in ["msh", "vtu", "node"] {
        let p = tmp(&format!("fuzz-src.{ext}"));
        io::save_tets(&tets, &p).unwrap();
        files.push((ext.into(), std::fs::read(&p).unwrap()));
    }
    let p = tmp("fuzz-src22.msh");
    io::msh::write_v22(&tets, &p).unwrap();
    files.push(("msh".into(), std::fs::read(&p).unwrap()));
    for ext in ["obj", "ply"] {
        let p = tmp(&format!("fuzz-src.{ext}"));
        io::save_surface(&tri, &p).unwrap();
        files.push((ext.into(), std::fs::read(&p).unwrap()));
    }
    files.push(("stl".into(), ascii_stl().into_bytes()));
    files.push(("stl".into(), binary_stl(b"solid")));
    files.push(("ply".into(), binary_ply_big_endian(6, 0)));
    for name in ["meshio-zlib.vtu", "meshio-raw.vtu", "meshio-binary.msh"] {
        files.push((name.rsplit('.').next().unwrap().into(), std::fs::read(data(name)).unwrap()));
    }
    files.push(("vtu".into(), appended_vtu(false)));
    files.push(("vtu".into(), appended_vtu(true)));
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    for (f, (ext, bytes)) in files.iter().enumerate() {
        let path = tmp(&format!("fuzz-{f}.{ext}"));
        let ele = tmp(&format!("fuzz-{f}.ele"));
        let load = |b: &[u8]| {
            std::fs::write(&path, b).unwrap();
            if ext == "node" {
                // The .ele stays intact: this exercises the .node reader.
                let _ = io::load_tets(&path);
                return;
            }
            if matches!(ext.as_str(), "obj" | "stl" | "ply") {
                let _ = io::load_surface(&path);
            } else {
                let _ = io::load_tets(&path);
            }
        };
        if ext == "node" {
            std::fs::write(&ele, std::fs::read(tmp("fuzz-src.ele")).unwrap()).unwrap();
        }
        let step = (bytes.len() / 150).max(1);
        for cut in (0..bytes.len()).step_by(step) {
            load(&bytes[..cut]);
        }
        for _ in 0..300 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            let mut b = bytes.clone();
            let k = (seed % b.len() as u64) as usize;
            b[k] = [b'9', b'-', b' ', b'\n', b'$', b'<', 0xff, 0, b'e', b'.'][(seed >> 40) as usize % 10];
            load(&b);
        }
    }
}

#[test]
fn missing_files_are_not_found() {
    for name in ["nope.obj", "nope.stl", "nope.ply"] {
        let p = tmp(name);
        assert_not_found(io::load_surface(&p), &p);
    }
    for name in ["nope.msh", "nope.vtu", "nope.node"] {
        let p = tmp(name);
        assert_not_found(io::load_tets(&p), &p);
    }
    // The .node exists but its .ele does not: the error names the .ele.
    let node = write("lonely.node", "4 3 0 0\n1 0 0 0\n2 0 1 0\n3 1 0 0\n4 0 0 1\n");
    assert_not_found(io::load_tets(&node), &tmp("lonely.ele"));
}

#[test]
fn unknown_extensions_name_the_supported_ones() {
    let tri = box_surface(1.0);
    let tets = box_tets(1.0);
    for (result, expected) in [
        (io::load_surface(Path::new("a.off")).map(|_| ()), ".obj, .stl, .ply"),
        (io::save_surface(&tri, Path::new("a.stl")), ".obj, .ply"),
        (io::load_tets(Path::new("a.mesh")).map(|_| ()), ".msh, .node, .ele, .vtu"),
        (io::save_tets(&tets, Path::new("noext")), ".msh, .node, .ele, .vtu"),
    ] {
        let e = result.unwrap_err();
        assert!(matches!(e, Error::UnknownName { .. }), "{e:?}");
        assert!(e.to_string().contains(expected), "{e}");
    }
}

#[test]
fn bad_obj_files() {
    let p = write("bad-num.obj", "v 0 0 0\nv 1 0 zero\nv 0 1 0\nf 1 2 3\n");
    assert_mesh_file(io::load_surface(&p), &p, "line 2", "z must be a number");
    let p = write("bad-index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 3\nf 1 2 4\n");
    assert_mesh_file(io::load_surface(&p), &p, "line 6", "index 4 is out of range");
    let p = write("bad-face.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n");
    assert_mesh_file(io::load_surface(&p), &p, "line 4", "vertex index must be a");
    let p = write("zero-index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    assert_mesh_file(io::load_surface(&p), &p, "line 4", "start at 1");
    let p = write("short-face.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n");
    assert_mesh_file(io::load_surface(&p), &p, "line 3", "at least 3");
    let p = write("short-v.obj", "v 0 0\n");
    assert_mesh_file(io::load_surface(&p), &p, "line 1", "x y z");
    let p = write("degenerate.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 4\nf 1 2 3\n");
    assert_mesh_file(io::load_surface(&p), &p, "triangle 1", "degenerate");
}

#[test]
fn bad_stl_files() {
    let full = binary_stl(b"x");
    let p = write("trunc.stl", &full[..full.len() - 20]);
    assert_mesh_file(io::load_surface(&p), &p, "byte 234", "truncated: the header says 4 triangles");
    let p = write("tiny.stl", b"abc");
    assert_mesh_file(io::load_surface(&p), &p, "header", "at least 84");
    let mut long = full.clone();
    long.extend_from_slice(&[0; 7]);
    let p = write("long.stl", &long);
    assert_mesh_file(io::load_surface(&p), &p, "byte 284", "the header says 4 triangles");
    let p = write("bad-num.stl", ascii_stl().replacen("vertex 1.0 0.0 0.0", "vertex 1.0 nope 0.0", 1));
    assert_mesh_file(io::load_surface(&p), &p, "facet 0 (line 2)", "");
    let p = write("bad-num2.stl", ascii_stl().replacen("vertex -0.0 0.0 0.0", "vertex -0.0 0.0 zero", 1));
    assert_mesh_file(io::load_surface(&p), &p, "facet 2 (line 16)", "");
    let p = write("cut.stl", ascii_stl().split("endloop").next().unwrap());
    assert_mesh_file(io::load_surface(&p), &p, "facet 0", "EOF");
}

#[test]
fn bad_ply_files() {
    let ascii = |faces: &str, count: usize| {
        format!(
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\n\
             element face {count}\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n{faces}"
        )
    };
    let p = write("range.ply", ascii("3 0 1 2\n3 0 1 3\n", 2));
    assert_mesh_file(io::load_surface(&p), &p, "line 14", "vertex index 3 is out of range");
    let p = write("short.ply", ascii("3 0 1 2\n", 2));
    assert_mesh_file(io::load_surface(&p), &p, "line", "file ends after 1 of 2 face");
    let p = write("nan.ply", ascii("3 0 1 2\n", 1).replace("1 0 0\n", "1 zero 0\n"));
    assert_mesh_file(io::load_surface(&p), &p, "line 11", "vertex 1");
    let p = write("header.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty double\nend_header\n");
    assert_mesh_file(io::load_surface(&p), &p, "line 4", "header");
    let p = write("trunc-be.ply", binary_ply_big_endian(6, 10));
    assert_mesh_file(io::load_surface(&p), &p, "byte", "file ends inside face 5 (of 6)");
}

#[test]
fn bad_msh_files() {
    let p = write("count22.msh", MSH22.replace("$Nodes\n6\n", "$Nodes\n7\n"));
    assert_mesh_file(io::load_tets(&p), &p, "line 17", "declares 7 records but has 6");
    let p = write("num22.msh", MSH22.replace("20 1 0 0", "20 1 O 0"));
    assert_mesh_file(io::load_tets(&p), &p, "line 12", "node 20: coordinate must be a number");
    let p = write("range22.msh", MSH22.replace("7 20 50 30 40", "7 20 51 30 40"));
    assert_mesh_file(io::load_tets(&p), &p, "line 24", "uses node 51");
    let p = write("hex22.msh", MSH22.replace("5 4 3 2 1 7 20 50 30 40", "5 5 2 2 1 10 20 30 40 50 50 50 50"));
    assert_mesh_file(io::load_tets(&p), &p, "line 24", "type 5 (8-node volume element)");
    let p = write("trunc41.msh", &MSH41[..MSH41.find("3 2 50 3 4").unwrap() + 5]);
    assert_mesh_file(io::load_tets(&p), &p, "line 34", "file ends where node tag was expected");
    let p = write("count41.msh", MSH41.replace("$Nodes\n2 5 1 50", "$Nodes\n2 6 1 50"));
    assert_mesh_file(io::load_tets(&p), &p, "line 14", "declares 6 nodes but its blocks hold 5");
    let p = write("num41.msh", MSH41.replace("50\n0 0 1", "50\n0 0 one"));
    assert_mesh_file(io::load_tets(&p), &p, "line 25", "node coordinate must be a number");
    let p = write("version.msh", MSH41.replace("4.1 0 8", "3.0 0 8"));
    assert_mesh_file(io::load_tets(&p), &p, "line 2", "version \"3.0\"");
    let p = write("size.msh", MSH41.replace("4.1 0 8", "4.1 1 3"));
    assert_mesh_file(io::load_tets(&p), &p, "line 2", "data size must be 4 or 8");
    // declared binary, but no binary header follows
    let p = write("binary22.msh", MSH22.replace("2.2 0 8", "2.2 1 8"));
    assert_mesh_file(io::load_tets(&p), &p, "byte 20", "the binary endianness check value is not 1");
    let p = write(
        "empty41.msh",
        "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n0 0 0 0\n$EndNodes\n$Elements\n0 0 0 0\n$EndElements\n",
    );
    assert_mesh_file(io::load_tets(&p), &p, "$Elements", "no 4-node tetrahedra");
    let mut bin = std::fs::read(data("meshio-binary.msh")).unwrap();
    bin.truncate(bin.len() - 40);
    let p = write("trunc-bin.msh", bin);
    assert_mesh_file(io::load_tets(&p), &p, "byte", "");
}

#[test]
fn bad_tetgen_files() {
    let node = "5 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n5 1 1 1\n";
    write("bad.node", node);
    let p = write("bad.ele", "2 4 0\n1 1 2 3 4\n2 2 5 3 6\n");
    assert_mesh_file(io::load_tets(&p), &p, "line 3", "node 6 is out of range");
    let p = write("bad.ele", "3 4 0\n1 1 2 3 4\n2 2 5 3 4\n");
    assert_mesh_file(io::load_tets(&p), &p, "line 4", "file ends after 2 of 3 tets");
    let p = write("bad.ele", "2 4 0\n1 1 2 3 4\n2 2 5 3 four\n");
    assert_mesh_file(io::load_tets(&p), &p, "line 3", "node number must be a non-negative integer");
    let p = write("bad.node", node.replace("3 0 1 0", "3 0 1"));
    assert_mesh_file(io::load_tets(&p), &p, "line 4", "a point needs 4 values");
    let p = write("bad.node", node.replace("3 0 1 0", "4 0 1 0"));
    assert_mesh_file(io::load_tets(&p), &p, "line 4", "consecutively");
    write("bad.node", node);
    let p = write("bad.ele", "1 10 0\n1 1 2 3 4 5 1 2 3 4 5\n");
    assert_mesh_file(io::load_tets(&p), &p, "line 1", "only 4 nodes per tet");
    let p = write("bad.node", node.replace("5 3 0 0", "5 2 0 0"));
    assert_mesh_file(io::load_tets(&p), &p, "line 1", "dimension must be 3");
    let p = write("bad.node", node.replace("5 3 0 0", "4 3 0 0"));
    assert_mesh_file(io::load_tets(&p), &p, "line 6", "declares 4 points but the file goes on");
}

#[test]
fn bad_vtu_files() {
    let p = write("hex.vtu", VTU_ASCII.replace("5 10 10", "5 12 10"));
    assert_mesh_file(io::load_tets(&p), &p, "cell 1", "type 12 (hexahedron)");
    let p = write("range.vtu", VTU_ASCII.replace("1 4 2 3<", "1 5 2 3<"));
    assert_mesh_file(io::load_tets(&p), &p, "line 10", "cell 2: point index 5 is out of range");
    let p = write("num.vtu", VTU_ASCII.replace("1 1 1</", "1 one 1</"));
    assert_mesh_file(io::load_tets(&p), &p, "line 7", "value 13 is not a number");
    let p = write("count.vtu", VTU_ASCII.replace("NumberOfPoints=\"5\"", "NumberOfPoints=\"6\""));
    assert_mesh_file(io::load_tets(&p), &p, "line 7", "NumberOfPoints = 6 needs 18");
    let p = write("cut.vtu", &VTU_ASCII[..300]);
    assert_mesh_file(io::load_tets(&p), &p, "line", "malformed XML");
    let p = write(
        "pieces.vtu",
        VTU_ASCII.replace(
            "</UnstructuredGrid>",
            "<Piece NumberOfPoints=\"0\" NumberOfCells=\"0\"/></UnstructuredGrid>",
        ),
    );
    assert_mesh_file(io::load_tets(&p), &p, "line 3", "expected one <Piece>, found 2");
    let p = write("offsets.vtu", VTU_ASCII.replace("3 7 11", "3 7 12"));
    assert_mesh_file(io::load_tets(&p), &p, "line 11", "offset 12");
}
