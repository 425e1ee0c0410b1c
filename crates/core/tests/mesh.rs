//! Tetrahedralisation, embedding and soft bodies, checked against exact volumes, per-tet
//! references and the embedding's own definition.

use std::collections::BTreeSet;

use hooke_core::ModelBuilder;
use hooke_core::mesh::quality::dihedral_angles;
use hooke_core::mesh::tetrahedralize::LAYER;
use hooke_core::mesh::winding::WindingNumber;
use hooke_core::mesh::{Method, TetMesh, TetrahedralizeOptions, TriMesh, embed, shapes, tetrahedralize};
use nalgebra::Vector3;

fn opts(spacing: f64, method: Method) -> TetrahedralizeOptions {
    TetrahedralizeOptions { spacing, method, seed: 7 }
}

/// The checks every tetrahedralisation of a closed surface must pass.
fn check(surface: &TriMesh, tets: &TetMesh, spacing: f64, layer: f64) {
    let volumes = tets.volumes();
    assert!(volumes.iter().all(|&v| v > 0.0), "a tet is not positive");
    let q = tets.quality();
    assert_eq!(q.inverted, 0);
    assert!(q.min_dihedral > 0.0 && q.max_dihedral < 180.0, "{q:?}");
    let solid = surface.signed_volume();
    let total: f64 = volumes.iter().sum();
    eprintln!("volume {:.4} of the solid's", total / solid);
    // the tets cover the solid, and reach at most the layer past it, plus the lattice tets at
    // its edges and corners that meet it with no vertex inside (the mass of a soft body follows)
    let layer = surface.area() * layer * spacing;
    assert!(total >= solid && total <= solid + layer, "tets {total}, the solid {solid}, its layer {layer}");
    // every surface vertex embeds with weights in [0, 1], and apply reproduces it
    let e = embed(&surface.vertices, tets).unwrap();
    assert!(e.outside.is_empty(), "{} surface vertices outside", e.outside.len());
    for w in &e.weights {
        assert!(w.iter().all(|&x| (-1e-10..=1.0 + 1e-10).contains(&x)), "{w:?}");
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
    let back = e.apply(&tets.vertices).unwrap();
    for (p, q) in surface.vertices.iter().zip(&back) {
        assert!((p - q).norm() < 1e-10, "{p:?} -> {q:?}");
    }
    // no vertex unused
    let used: BTreeSet<u32> = tets.tets.iter().flatten().copied().collect();
    assert_eq!(used.len(), tets.vertices.len());
}

fn shapes_to_mesh() -> Vec<(&'static str, TriMesh, f64)> {
    vec![
        ("box", shapes::cuboid([1.0, 0.8, 0.6]).unwrap(), 0.1),
        ("sphere", shapes::sphere(0.5, 3).unwrap(), 0.1),
        ("torus", shapes::torus(0.5, 0.2, 48, 24).unwrap(), 0.08),
    ]
}

#[test]
fn bcc_tetrahedralisations_of_box_sphere_and_torus_are_sound() {
    for (name, s, h) in shapes_to_mesh() {
        let t = tetrahedralize(&s, &opts(h, Method::Bcc)).unwrap();
        eprintln!("bcc {name}: {} tets, {:?}", t.tets.len(), t.quality());
        check(&s, &t, h, 1.5);
        // the BCC lattice's angles (60 and 90 degrees) inside; the conformed layer within the
        // quality floor that conform keeps (10 to 170 degrees, aspect ratio 0.2)
        let q = t.quality();
        assert!(q.poor == 0 && q.min_dihedral >= 10.0 && q.min_aspect >= 0.2, "{name} {q:?}");
        let regular = t
            .tets
            .iter()
            .filter(|tet| {
                let a = dihedral_angles(&tet.map(|v| t.vertices[v as usize]));
                a.iter().all(|x| (x.to_degrees() - 60.0).abs() < 1e-6 || (x.to_degrees() - 90.0).abs() < 1e-6)
            })
            .count();
        assert!(regular > t.tets.len() / 3, "{name}: {regular} of {} tets regular", t.tets.len());
    }
}

#[test]
fn the_bcc_layer_follows_the_surface() {
    // the boundary of the tet mesh follows the surface: most of its vertices at exactly LAYER
    // spacings outside, none a spacing away (before conforming, outside vertices lie up to a
    // whole spacing out, in lattice steps)
    for (name, s, h) in shapes_to_mesh() {
        let t = tetrahedralize(&s, &opts(h, Method::Bcc)).unwrap();
        let winding = WindingNumber::new(&s);
        let mut boundary: Vec<u32> = t.boundary_faces().iter().flat_map(|(f, _)| *f).collect();
        boundary.sort_unstable();
        boundary.dedup();
        let (mut far, mut conformed) = (0.0f64, 0);
        for &v in &boundary {
            let p = t.vertices[v as usize];
            let (_, d) = winding.closest(&p);
            // inside only where the centroid rule left out a tet, less than a lattice tet deep
            assert!(winding.at(&p) < 0.5 || d < 0.75 * h, "{name}: boundary vertex {v} {d} inside");
            far = far.max(d);
            conformed += ((d - LAYER * h).abs() < 1e-9 * h) as usize;
        }
        // moves that would spoil a tet or lose a surface vertex are undone, and vertices on the
        // surface stay (a box's edges on the lattice)
        let share = conformed as f64 / boundary.len() as f64;
        eprintln!("{name}: {share:.4} of {} boundary vertices conformed, farthest {far:.4}", boundary.len());
        assert!(share > 0.5 && far < h, "{name}: {share} conformed, farthest {far}");
    }
    // a box comes out a box: its bounds are the box's plus the layer, and its faces are flat
    // (every boundary vertex over a face's interior at the layer)
    let b = shapes::cuboid([0.2, 0.2, 0.2]).unwrap();
    let h = 0.05;
    let t = tetrahedralize(&b, &opts(h, Method::Bcc)).unwrap();
    let (lo, hi) = t.bounds().unwrap();
    for a in 0..3 {
        assert!(
            (hi[a] - 0.1 - LAYER * h).abs() < 1e-9 && (lo[a] + 0.1 + LAYER * h).abs() < 1e-9,
            "{lo} {hi}"
        );
    }
    let mut on_faces = 0;
    for (face, _) in t.boundary_faces() {
        for v in face {
            let p = t.vertices[v as usize];
            for a in 0..3 {
                let (b1, b2) = ((a + 1) % 3, (a + 2) % 3);
                if p[a].abs() > 0.1 && p[b1].abs() < 0.1 - h && p[b2].abs() < 0.1 - h {
                    assert!((p[a].abs() - 0.1 - LAYER * h).abs() < 1e-12, "{p:?} off the face's layer");
                    on_faces += 1;
                }
            }
        }
    }
    assert!(on_faces > 50, "{on_faces}");
}

#[test]
fn surfaces_with_mirror_symmetries_get_meshes_with_them() {
    // a box and a sphere centred anywhere (a 0.4 m box at spacing 0.1 puts lattice planes on
    // its faces): the BCC mesh mirrored through each of the bounding box's mid-planes is the
    // same set of vertices and the same tets. A lattice shifted off the centre by fractions of
    // a spacing gave lopsided meshes, and a ball dropped on such a box crept along the
    // lattice's diagonal and rolled off (tests/test_contact_rest.py)
    let cases = [
        (shapes::cuboid([0.4, 0.4, 0.4]).unwrap(), 0.1, Vector3::new(0.0, 0.0, 0.0)),
        (shapes::cuboid([1.0, 0.6, 0.8]).unwrap(), 0.1, Vector3::new(3.1, -0.7, 12.0)),
        (shapes::sphere(0.15, 3).unwrap(), 0.06, Vector3::new(0.03, 0.45, 0.0)),
    ];
    for (s, h, offset) in cases {
        let s =
            TriMesh::try_new(s.vertices.iter().map(|v| v + offset).collect(), s.triangles.clone()).unwrap();
        let t = tetrahedralize(&s, &opts(h, Method::Bcc)).unwrap();
        let (lo, hi) = t.bounds().unwrap();
        let c = (lo + hi) / 2.0;
        let key = |p: &Vector3<f64>| p.map(|x| (x / (1e-9 * h)).round() as i64);
        let index: std::collections::HashMap<_, usize> =
            t.vertices.iter().enumerate().map(|(i, p)| (key(p), i)).collect();
        let tets: BTreeSet<[u32; 4]> = t
            .tets
            .iter()
            .map(|q| {
                let mut q = *q;
                q.sort_unstable();
                q
            })
            .collect();
        for a in 0..3 {
            let mirror = |p: &Vector3<f64>| {
                let mut m = *p;
                m[a] = 2.0 * c[a] - m[a];
                m
            };
            let image: Vec<usize> = t
                .vertices
                .iter()
                .map(|p| {
                    *index
                        .get(&key(&mirror(p)))
                        .unwrap_or_else(|| panic!("{p} has no mirror image along {a}"))
                })
                .collect();
            for q in &t.tets {
                let mut m = q.map(|v| image[v as usize] as u32);
                m.sort_unstable();
                assert!(tets.contains(&m), "the mirror image of tet {q:?} along {a} is not a tet");
            }
        }
    }
}

#[test]
fn delaunay_tetrahedralisations_of_box_sphere_and_torus_are_sound() {
    for (name, s, h) in shapes_to_mesh() {
        let t = tetrahedralize(&s, &opts(h, Method::Delaunay)).unwrap();
        eprintln!("delaunay {name}: {} tets, {:?}", t.tets.len(), t.quality());
        check(&s, &t, h, 1.5);
    }
}

#[test]
fn delaunay_is_deterministic_for_a_seed_and_varies_with_it() {
    let s = shapes::sphere(0.5, 2).unwrap();
    let a = tetrahedralize(&s, &opts(0.12, Method::Delaunay)).unwrap();
    let b = tetrahedralize(&s, &opts(0.12, Method::Delaunay)).unwrap();
    assert_eq!(a, b);
    let c = tetrahedralize(&s, &TetrahedralizeOptions { seed: 8, ..opts(0.12, Method::Delaunay) }).unwrap();
    assert_ne!(a.vertices, c.vertices);
}

#[test]
fn soft_body_springs_are_the_unique_edges_and_masses_are_lumped() {
    let s = shapes::sphere(0.4, 2).unwrap();
    let t = tetrahedralize(&s, &opts(0.15, Method::Bcc)).unwrap();
    let mut b = ModelBuilder::new();
    b.add_particle([5.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap(); // an offset: the body starts at 1
    let body = b.add_soft_body(&t, 800.0, 1e4, 2.0, Some(&s)).unwrap();
    let m = b.build().unwrap();
    let springs: BTreeSet<[u32; 2]> = (0..m.springs().len())
        .map(|k| {
            let [i, j] = m.springs().ends[k];
            [i.min(j) - 1, i.max(j) - 1]
        })
        .collect();
    // reference: every pair of vertices of every tet
    let mut edges = BTreeSet::new();
    for tet in &t.tets {
        for i in 0..4 {
            for j in 0..4 {
                if tet[i] < tet[j] {
                    edges.insert([tet[i], tet[j]]);
                }
            }
        }
    }
    assert_eq!(springs, edges);
    for k in 0..m.springs().len() {
        let [i, j] = m.springs().ends[k];
        let l = (m.initial_state().x[i as usize] - m.initial_state().x[j as usize]).norm();
        assert!((m.springs().rest_length[k] - l).abs() < 1e-15);
    }
    // per-tet reference of the lumped masses
    let mut reference = vec![0.0; t.vertices.len()];
    for tet in &t.tets {
        let p = tet.map(|k| t.vertices[k as usize]);
        let vol = (p[1] - p[0]).dot(&(p[2] - p[0]).cross(&(p[3] - p[0]))).abs() / 6.0;
        for &k in tet {
            reference[k as usize] += 800.0 * vol / 4.0;
        }
    }
    for (k, r) in reference.iter().enumerate() {
        assert!((m.masses()[k + 1] - r).abs() <= 1e-12 * r, "vertex {k}");
    }
    let total: f64 = m.masses()[1..].iter().sum();
    assert!((total - 800.0 * t.volume()).abs() < 1e-9 * total);
    assert_eq!(body.particles.len(), t.vertices.len());
    assert_eq!(body.particles[0], 1);
    assert_eq!(body.surface_triangles, s.triangles);
    let surf = body.surface_vertices(&m.initial_state().x);
    for (p, q) in s.vertices.iter().zip(&surf) {
        assert!((p - q).norm() < 1e-10);
    }
}

#[test]
fn embedding_follows_an_affine_deformation_exactly() {
    let s = shapes::torus(0.5, 0.2, 32, 16).unwrap();
    let t = tetrahedralize(&s, &opts(0.1, Method::Bcc)).unwrap();
    let e = embed(&s.vertices, &t).unwrap();
    let a = nalgebra::Matrix3::new(1.1, 0.2, 0.0, -0.1, 0.9, 0.3, 0.05, 0.0, 1.2);
    let shift = Vector3::new(0.3, -2.0, 1.0);
    let moved: Vec<_> = t.vertices.iter().map(|v| a * v + shift).collect();
    for (p, q) in s.vertices.iter().zip(e.apply(&moved).unwrap()) {
        assert!((a * p + shift - q).norm() < 1e-10);
    }
    assert!(e.apply(&moved[1..]).is_err());
    // a point far outside is kept, flagged, and still reproduced at rest
    let far = [Vector3::new(3.0, 0.0, 0.0)];
    let e = embed(&far, &t).unwrap();
    assert_eq!(e.outside, vec![0]);
    assert!((e.apply(&t.vertices).unwrap()[0] - far[0]).norm() < 1e-9);
}

#[test]
fn open_or_empty_surfaces_and_bad_spacing_give_clear_errors() {
    let mut s = shapes::sphere(0.5, 3).unwrap();
    s.triangles.retain(|t| t.iter().all(|&k| s.vertices[k as usize].y > -1e-9));
    let e = tetrahedralize(&s, &opts(0.05, Method::Bcc)).unwrap_err().to_string();
    assert!(e.contains("does not enclose a volume") || e.contains("encloses no volume"), "{e}");
    let tri = TriMesh::try_new(vec![Vector3::zeros(), Vector3::x(), Vector3::y()], vec![[0, 1, 2]]).unwrap();
    let e = tetrahedralize(&tri, &opts(0.1, Method::Bcc)).unwrap_err().to_string();
    assert!(e.contains("does not enclose a volume") || e.contains("encloses no volume"), "{e}");
    let e =
        tetrahedralize(&shapes::sphere(0.5, 1).unwrap(), &opts(-1.0, Method::Bcc)).unwrap_err().to_string();
    assert!(e.contains("spacing") && e.contains("-1"), "{e}");
    let e =
        tetrahedralize(&shapes::sphere(0.5, 1).unwrap(), &opts(1e-5, Method::Bcc)).unwrap_err().to_string();
    assert!(e.contains("too fine"), "{e}");
    // a small hole does not stop it
    let mut holed = shapes::sphere(0.5, 3).unwrap();
    holed.triangles.retain(|t| t.iter().all(|&k| holed.vertices[k as usize].y < 0.47));
    assert!(holed.boundary_edge_count() > 0);
    tetrahedralize(&holed, &opts(0.1, Method::Bcc)).unwrap();
}

#[test]
fn tet_mesh_validation_names_the_element() {
    let v = vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z(), Vector3::new(1.0, 1.0, 0.0)];
    let e = TetMesh::try_new(v.clone(), vec![[0, 1, 2, 5]]).unwrap_err().to_string();
    assert!(e.contains("tet 0") && e.contains("5"), "{e}");
    let e = TetMesh::try_new(v.clone(), vec![[0, 1, 2, 3], [0, 1, 2, 4]]).unwrap_err().to_string();
    assert!(e.contains("tet 1") && e.contains("degenerate"), "{e}");
    let e = TetMesh::try_new(v.clone(), vec![[0, 1, 2, 3], [3, 2, 1, 0]]).unwrap_err().to_string();
    assert!(e.contains("tet 1") && e.contains("duplicates"), "{e}");
    let e = TetMesh::try_new(v.clone(), vec![[0, 1, 1, 3]]).unwrap_err().to_string();
    assert!(e.contains("repeats"), "{e}");
    let mut bad = v;
    bad[2].y = f64::NAN;
    let e = TetMesh::try_new(bad, vec![[0, 1, 2, 3]]).unwrap_err().to_string();
    assert!(e.contains("vertex 2") && e.contains("finite"), "{e}");
}

#[test]
fn tetrahedralize_gives_the_same_mesh_on_any_thread_count() {
    // the winding numbers, the layer's moves and their undoing all run in parallel
    let s = shapes::torus(0.5, 0.2, 48, 24).unwrap();
    for method in [Method::Bcc, Method::Delaunay] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| tetrahedralize(&s, &opts(0.06, method)).unwrap())
        };
        let one = run(1);
        for threads in [2, 3] {
            let other = run(threads);
            assert_eq!(one.tets, other.tets, "{method:?} on {threads} threads");
            let same = one
                .vertices
                .iter()
                .zip(&other.vertices)
                .all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits));
            assert!(same && one.vertices.len() == other.vertices.len(), "{method:?} on {threads} threads");
        }
    }
}
