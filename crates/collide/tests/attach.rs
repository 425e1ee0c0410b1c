//! The collision entry points of `hooke_collide::attach` on a Rust-built scene: a soft box
//! dropped on a pinned one stays on it with collisions and falls through it without, and
//! switching collisions on at the simulation does what the model's own settings do.

use hooke_collide::NO_BODY;
use hooke_collide::attach::{BodyIdCount, attach, body_ids, enable_collisions};
use hooke_core::mesh::{TetMesh, shapes};
use hooke_core::{Body, CollisionSettings, IntegratorConfig, ModelBuilder, Simulation};
use nalgebra::Vector3;

fn shifted(m: &TetMesh, by: Vector3<f64>) -> TetMesh {
    TetMesh::try_new(m.vertices.iter().map(|v| v + by).collect(), m.tets.clone()).unwrap()
}

fn lowest(sim: &Simulation, body: &Body) -> f64 {
    body.particles.iter().map(|&p| sim.state().x[p as usize].y).fold(f64::INFINITY, f64::min)
}

fn settings() -> CollisionSettings {
    CollisionSettings { stiffness: 2e4, damping: 20.0, self_collisions: false, ..Default::default() }
}

/// A box of side 0.12 dropped from 4 cm above a pinned box of side 0.2 (top face at y = 0.2),
/// with the model's collisions on when `model_collisions`; returns the simulation and the
/// lower and upper bodies.
fn scene(model_collisions: bool) -> (Simulation, Body, Body) {
    let mut b = ModelBuilder::new();
    let lower = shapes::tet_box([0.2; 3], [4, 4, 4]).unwrap();
    let upper = shapes::tet_box([0.12; 3], [4, 4, 4]).unwrap();
    let bottom =
        b.add_soft_body(&shifted(&lower, Vector3::new(0.0, 0.1, 0.0)), 300.0, 5e3, 2.0, None).unwrap();
    let top = b.add_soft_body(&shifted(&upper, Vector3::new(0.0, 0.3, 0.0)), 300.0, 5e3, 2.0, None).unwrap();
    let pinned: Vec<usize> = bottom.particles.iter().map(|&p| p as usize).collect();
    b.fix_all(&pinned).unwrap();
    if model_collisions {
        b.enable_collisions(settings()).unwrap();
    }
    let config = IntegratorConfig::ImplicitEuler(Default::default());
    let sim = Simulation::new(b.build().unwrap(), config, 1.0 / 240.0).unwrap();
    (sim, bottom, top)
}

/// Steps `sim` `steps` times; returns the most contacts of a step and the lowest point the
/// upper body reached.
fn run(sim: &mut Simulation, steps: usize, top: &Body) -> (u32, f64) {
    let (mut contacts, mut low) = (0, f64::INFINITY);
    for _ in 0..steps {
        sim.step().unwrap();
        contacts = contacts.max(sim.last_step().contacts);
        low = low.min(lowest(sim, top));
    }
    (contacts, low)
}

#[test]
fn a_box_dropped_on_another_stays_on_it_with_collisions_and_falls_through_without() {
    let (mut with, bottom, top) = scene(false);
    assert!(enable_collisions(&mut with, settings()).unwrap());
    let (contacts, low) = run(&mut with, 240, &top);
    assert!(contacts > 0, "the boxes never touched");
    // the lower box's top face is at y = 0.2, its middle at 0.1
    assert!(low > 0.1, "with collisions the upper box went down to {low}");
    let rest = lowest(&with, &top);
    assert!(rest > 0.18, "with collisions the upper box ends with its lowest point at {rest}");
    let (mut without, _, _) = scene(false);
    assert!(!attach(&mut without).unwrap(), "the model has no collisions on");
    assert_eq!(run(&mut without, 240, &top).0, 0);
    let fallen = lowest(&without, &top);
    assert!(fallen < lowest(&without, &bottom), "without collisions it stays at {fallen}");
}

#[test]
fn enabling_collisions_on_the_simulation_matches_the_models_own_settings() {
    let (mut from_model, _, top) = scene(true);
    assert!(attach(&mut from_model).unwrap());
    let (mut from_sim, _, _) = scene(false);
    assert!(enable_collisions(&mut from_sim, settings()).unwrap());
    run(&mut from_model, 60, &top);
    run(&mut from_sim, 60, &top);
    assert_eq!(from_model.state().x, from_sim.state().x);
    let bad = CollisionSettings { friction: -1.0, ..settings() };
    let e = enable_collisions(&mut from_sim, bad).unwrap_err();
    assert_eq!(e.to_string(), "invalid collision friction: friction must be >= 0, got -1");
}

#[test]
fn body_ids_are_one_per_tet_or_one_per_vertex() {
    let tets = [[0, 1, 2, 3], [2, 3, 4, 5]];
    let per_tet = body_ids(&tets, 7, vec![1, 0]).unwrap();
    assert_eq!(per_tet.tet_body, vec![1, 0]);
    assert_eq!(per_tet.vertex_body, vec![1, 1, 1, 1, 0, 0, NO_BODY]);
    let per_vertex = body_ids(&tets, 7, vec![0, 0, 0, 0, 1, 1, 1]).unwrap();
    assert_eq!(per_vertex.tet_body, vec![0, 0]);
    assert_eq!(per_vertex.vertex_body, vec![0, 0, 0, 0, 1, 1, NO_BODY]);
    let e = body_ids(&tets, 7, vec![0; 3]).unwrap_err();
    assert_eq!(e, BodyIdCount { tets: 2, vertices: 7, got: 3 });
    assert_eq!(e.to_string(), "body_ids must have one entry per tet (2) or per position (7), got 3");
}
