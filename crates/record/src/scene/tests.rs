//! The scene encoder against prost: byte for byte, for every [`Draw`] combination.

use super::*;
use crate::messages::timestamp;
use hooke_core::ClothSpec;
use hooke_core::mesh::shapes;

/// A model with every kind of scene entity: loose springs (a rope), a cloth, a soft body
/// drawn through an embedded surface, a sphere and a plane.
fn model() -> Model {
    let mut b = hooke_core::ModelBuilder::new();
    b.add_cloth(&ClothSpec { rows: 5, cols: 4, ..Default::default() }).unwrap();
    b.add_rope([0.0, 1.5, 0.0], [1.0, 1.5, 0.0], 3, 1.0, 100.0, 0.1).unwrap();
    let tets = shapes::tet_box([1.0, 1.0, 1.0], [2, 2, 2]).unwrap();
    let surface = shapes::sphere(0.3, 1).unwrap();
    b.add_soft_body(&tets, 1000.0, 1e4, 1.0, Some(&surface)).unwrap();
    b.add_sphere([0.5, 0.6, 0.5], 0.3, 2e3, 2.0, 0.0).unwrap();
    b.add_plane([0.0, -0.5, 0.0], [0.0, 1.0, 0.0], 1e4, 1.0, 0.0).unwrap();
    b.build().unwrap()
}

#[test]
fn scene_updates_are_byte_for_byte_what_prost_writes() {
    let model = model();
    assert_eq!(
        SceneEncoder::new(&model, &Draw::DEFAULT).meshes.len(),
        3,
        "springs, the cloth and the soft body"
    );
    let x0 = model.initial_state().x.clone();
    // the rest pose (with exact zeros, which prost leaves out), a moved one, and odd values
    let moved: Vec<_> =
        x0.iter().enumerate().map(|(i, p)| p * 1.1 + nalgebra::Vector3::repeat(i as f64 * 1e-3)).collect();
    let mut odd = x0.clone();
    odd[0] = nalgebra::Vector3::new(-0.0, f64::NAN, 1e300);
    odd[1] = nalgebra::Vector3::new(f64::INFINITY, 0.0, -1e-300);
    let mut draws = vec![Draw::DEFAULT, Draw::NONE];
    for bits in 1..16u8 {
        draws.push(Draw {
            surfaces: bits & 1 != 0,
            loose_springs: bits & 2 != 0,
            springs: bits & 4 != 0,
            particles: bits & 8 != 0,
        });
    }
    let mut buf = Vec::new();
    for draw in &draws {
        let mut enc = SceneEncoder::new(&model, draw);
        for (x, t) in [(&x0, 0.0), (&moved, 0.5), (&odd, 1234.567)] {
            let (stamp, _) = timestamp(t);
            enc.encode(&mut buf, &model, x, stamp);
            let mut reference = Vec::new();
            scene_update(&model, draw, x, stamp).encode(&mut reference).unwrap();
            assert_eq!(buf, reference, "{draw:?}");
            // and twice in a row: the reused buffers start afresh
            enc.encode(&mut buf, &model, x, stamp);
            assert_eq!(buf, reference, "{draw:?}");
        }
    }
}

#[test]
fn springs_draws_every_spring() {
    let model = model();
    let draw = Draw::from_names(&["springs"]).unwrap();
    let update = scene_update(&model, &draw, &model.initial_state().x, timestamp(0.0).0);
    let lines: Vec<_> = update.entities.iter().flat_map(|e| &e.lines).collect();
    assert_eq!(lines.len(), 1);
    assert_eq!(lines[0].indices.len(), 2 * model.spring_count());
    assert!(update.entities.iter().all(|e| e.triangles.is_empty() || e.id.starts_with("obstacle")));
}
