//! Soft bodies in a simulation: resting on a plane, stacking without tunnelling under two
//! integrators, and a free collision that conserves momentum.

use hooke_core::mesh::{Method, TetMesh, TetrahedralizeOptions, shapes, tetrahedralize};
use hooke_core::{Body, CollisionSettings, IntegratorConfig, ModelBuilder, Simulation};
use nalgebra::Vector3;

fn cube(size: f64) -> TetMesh {
    let s = shapes::cuboid([size; 3]).unwrap();
    tetrahedralize(&s, &TetrahedralizeOptions { spacing: size / 4.0, method: Method::Bcc, seed: 0 }).unwrap()
}

fn shifted(m: &TetMesh, by: Vector3<f64>) -> TetMesh {
    TetMesh::try_new(m.vertices.iter().map(|v| v + by).collect(), m.tets.clone()).unwrap()
}

fn lowest(sim: &Simulation, body: &Body) -> f64 {
    body.particles.iter().map(|&p| sim.state().x[p as usize].y).fold(f64::INFINITY, f64::min)
}

fn highest(sim: &Simulation, body: &Body) -> f64 {
    body.particles.iter().map(|&p| sim.state().x[p as usize].y).fold(f64::NEG_INFINITY, f64::max)
}

fn max_speed(sim: &Simulation) -> f64 {
    sim.state().v.iter().map(|v| v.norm()).fold(0.0, f64::max)
}

/// Two cubes of side 0.2 (BCC at spacing 0.1, so about 0.3 across with the outer layer), the
/// second dropped from above onto the first, on a floor at y = 0.
fn stack(config: IntegratorConfig, dt: f64, seconds: f64) -> (Simulation, Body, Body) {
    let c = cube(0.2);
    let (lo, hi) = c.bounds().unwrap();
    let height = hi.y - lo.y;
    let mut b = ModelBuilder::new();
    b.add_plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1e5, 50.0, 0.0).unwrap();
    let bottom = b.add_soft_body(&shifted(&c, Vector3::new(0.0, -lo.y + 0.01, 0.0)), 300.0, 5e3, 2.0, None).unwrap();
    let top = b
        .add_soft_body(&shifted(&c, Vector3::new(0.03, -lo.y + height + 0.06, 0.02)), 300.0, 5e3, 2.0, None)
        .unwrap();
    b.enable_collisions(CollisionSettings { stiffness: 2e4, damping: 20.0, self_collisions: false, cell_size: None })
        .unwrap();
    let mut sim = Simulation::new(b.build().unwrap(), config, dt).unwrap();
    assert!(hooke_collide::model::attach(&mut sim).unwrap());
    let steps = (seconds / dt).round() as u64;
    let mut contacts = 0;
    for _ in 0..steps {
        sim.step().unwrap();
        contacts = contacts.max(sim.last_step().contacts);
        // never tunnels: the top cube's lowest point stays above the bottom cube's middle
        let mid = (lowest(&sim, &bottom) + highest(&sim, &bottom)) / 2.0;
        assert!(lowest(&sim, &top) > mid, "tunnelled at t = {}", sim.state().t);
    }
    assert!(contacts > 0, "the cubes never touched");
    (sim, bottom, top)
}

fn check_rest(sim: &Simulation, bottom: &Body, top: &Body) {
    // the bottom cube rests on the floor (penalty: a little below it), the top on the bottom
    let floor = lowest(sim, bottom);
    assert!(floor > -0.01 && floor < 0.01, "bottom cube's lowest point at {floor}");
    let gap = lowest(sim, top) - highest(sim, bottom);
    assert!(gap > -0.03 && gap < 0.01, "top cube sits {gap} from the bottom cube's top");
    assert!(max_speed(sim) < 0.05, "still moving at {} m/s", max_speed(sim));
}

#[test]
fn two_soft_cubes_stack_with_implicit_euler_at_240_hz() {
    let (sim, bottom, top) = stack(IntegratorConfig::ImplicitEuler(Default::default()), 1.0 / 240.0, 2.0);
    check_rest(&sim, &bottom, &top);
}

#[test]
fn two_soft_cubes_stack_with_symplectic_euler_at_a_small_step() {
    let (sim, bottom, top) = stack(IntegratorConfig::from_name("symplectic_euler").unwrap(), 2e-4, 2.0);
    check_rest(&sim, &bottom, &top);
}

#[test]
fn a_soft_cube_dropped_on_a_plane_comes_to_rest_on_it() {
    let c = cube(0.2);
    let (lo, _) = c.bounds().unwrap();
    let mut b = ModelBuilder::new();
    b.add_plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1e5, 50.0, 0.0).unwrap();
    let body = b.add_soft_body(&shifted(&c, Vector3::new(0.0, -lo.y + 0.2, 0.0)), 300.0, 5e3, 2.0, None).unwrap();
    let mut sim =
        Simulation::new(b.build().unwrap(), IntegratorConfig::ImplicitEuler(Default::default()), 1.0 / 240.0).unwrap();
    for _ in 0..480 {
        sim.step().unwrap();
    }
    let floor = lowest(&sim, &body);
    assert!(floor > -0.01 && floor < 0.005, "lowest point at {floor}");
    assert!(max_speed(&sim) < 0.05, "still moving at {}", max_speed(&sim));
}

#[test]
fn a_free_collision_of_two_soft_cubes_conserves_momentum() {
    let c = cube(0.2);
    let mut b = ModelBuilder::new();
    b.set_gravity([0.0; 3]).unwrap();
    let left = b.add_soft_body(&shifted(&c, Vector3::new(-0.2, 0.0, 0.0)), 300.0, 5e3, 0.5, None).unwrap();
    let right = b.add_soft_body(&shifted(&c, Vector3::new(0.2, 0.05, 0.0)), 500.0, 5e3, 0.5, None).unwrap();
    b.enable_collisions(CollisionSettings { stiffness: 2e4, damping: 5.0, self_collisions: true, cell_size: None })
        .unwrap();
    let model = b.build().unwrap();
    let mut sim = Simulation::new(model, IntegratorConfig::from_name("velocity_verlet").unwrap(), 2e-4).unwrap();
    let mut v = sim.state().v.clone();
    for &p in &left.particles {
        v[p as usize] = Vector3::new(1.0, 0.0, 0.0);
    }
    for &p in &right.particles {
        v[p as usize] = Vector3::new(-0.6, 0.0, 0.1);
    }
    sim.set_velocities(&v).unwrap();
    hooke_collide::model::attach(&mut sim).unwrap();
    let p0 = sim.momentum();
    let mut touched = 0;
    for _ in 0..2500 {
        sim.step().unwrap();
        touched = touched.max(sim.last_step().contacts);
    }
    assert!(touched > 0, "the cubes never met");
    let p1 = sim.momentum();
    assert!((p1 - p0).norm() < 1e-9 * p0.norm().max(1.0), "{p0:?} -> {p1:?}");
    // they bounced: the left cube now moves slower to the right than it came in
    let vl: f64 = left.particles.iter().map(|&p| sim.state().v[p as usize].x).sum::<f64>() / left.particles.len() as f64;
    assert!(vl < 0.9, "left cube's mean x velocity {vl}");
}

#[test]
fn debug_stack() {
    let c = cube(0.2);
    let (lo, hi) = c.bounds().unwrap();
    let height = hi.y - lo.y;
    let mut b = ModelBuilder::new();
    b.add_plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1e5, 50.0, 0.0).unwrap();
    let bottom = b.add_soft_body(&shifted(&c, Vector3::new(0.0, -lo.y + 0.01, 0.0)), 300.0, 5e3, 2.0, None).unwrap();
    let top = b
        .add_soft_body(&shifted(&c, Vector3::new(0.03, -lo.y + height + 0.06, 0.02)), 300.0, 5e3, 2.0, None)
        .unwrap();
    b.enable_collisions(CollisionSettings { stiffness: 2e4, damping: 20.0, self_collisions: false, cell_size: None })
        .unwrap();
    let mut sim = Simulation::new(b.build().unwrap(), IntegratorConfig::ImplicitEuler(Default::default()), 1.0/240.0).unwrap();
    hooke_collide::model::attach(&mut sim).unwrap();
    eprintln!("tets {} verts {} mass {}", c.tets.len(), c.vertices.len(), sim.model().masses().iter().sum::<f64>());
    for s in 0..200 {
        sim.step().unwrap();
        if s % 20 == 0 {
            let m = sim.model();
            let mut vertex_body = vec![hooke_collide::NO_BODY; m.particle_count()];
            let (mut tets, mut tet_body) = (Vec::new(), Vec::new());
            for (bi, body) in m.bodies().iter().enumerate() {
                for &p in &body.particles { vertex_body[p as usize] = bi as u32; }
                for t in &body.tets { tets.push(t.map(|k| body.particles[k as usize])); tet_body.push(bi as u32); }
            }
            let bodies = hooke_collide::Bodies { positions: &sim.state().x, tets: &tets, tet_body: &tet_body, vertex_body: &vertex_body };
            let cfg = hooke_collide::Config::default();
            let a = hooke_collide::colliding_points(&bodies, &cfg).unwrap();
            let bf = hooke_collide::hash::colliding_points_brute_force(&bodies, &cfg).unwrap();
            let pen = hooke_collide::penetration(&bodies, &cfg).unwrap();
            let com = |b: &Body| b.particles.iter().map(|&p| sim.state().x[p as usize]).sum::<Vector3<f64>>() / b.particles.len() as f64;
            eprintln!("s={s} hash {} brute {} pen {} unresolved {} top {:?} bottom {:?}", a.len(), bf.len(), pen.len(), pen.unresolved.len(), com(&top), com(&bottom));
        }
        if let Some(k) = hooke_collide::model::last_contacts(&sim) {
            if !k.is_empty() && s % 5 == 0 {
                eprintln!("t={:.3} n={} unresolved={} depths={:?} dirs={:?} low_top={:.4} high_bot={:.4}", sim.state().t, k.len(), k.unresolved.len(),
                    &k.depths[..k.len().min(4)], &k.directions[..k.len().min(2)], lowest(&sim, &top), highest(&sim, &bottom));
            }
        }
    }
}
