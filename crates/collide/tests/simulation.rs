//! Soft bodies in a simulation: resting on a plane, stacking without tunnelling under two
//! integrators, and a free collision that conserves momentum.

use hooke_core::mesh::{TetMesh, shapes};
use hooke_core::{Body, CollisionSettings, IntegratorConfig, ModelBuilder, Simulation};
use nalgebra::Vector3;

/// A soft cube of side `size` centred at the origin: a conforming grid of 4^3 cubes, so its
/// boundary is flat and contact normals on it are exact.
fn cube(size: f64) -> TetMesh {
    shapes::tet_box([size; 3], [4, 4, 4]).unwrap()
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

/// A cube of side 0.12 dropped from 4 cm onto a cube of side 0.2 (`offset` off centre), on a
/// frictionless floor at y = 0, with Coulomb `friction` between the cubes.
fn stack(
    config: IntegratorConfig,
    dt: f64,
    seconds: f64,
    contact_damping: f64,
    offset: f64,
    friction: f64,
) -> (Simulation, Body, Body) {
    let mut b = ModelBuilder::new();
    b.add_plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1e5, contact_damping, 0.0).unwrap();
    let bottom =
        b.add_soft_body(&shifted(&cube(0.2), Vector3::new(0.0, 0.1, 0.0)), 300.0, 5e3, 2.0, None).unwrap();
    let top = b
        .add_soft_body(&shifted(&cube(0.12), Vector3::new(offset, 0.3, offset / 2.0)), 300.0, 5e3, 2.0, None)
        .unwrap();
    b.enable_collisions(CollisionSettings {
        stiffness: 2e4,
        damping: contact_damping,
        self_collisions: false,
        friction,
        ..Default::default()
    })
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
        let c = |b: &Body| {
            b.particles.iter().map(|&p| sim.state().x[p as usize]).sum::<Vector3<f64>>()
                / b.particles.len() as f64
        };
        assert!(
            lowest(&sim, &top) > mid,
            "tunnelled at t = {}: top centre {:?}, bottom {:?}, max speed {}",
            sim.state().t,
            c(&top),
            c(&bottom),
            max_speed(&sim)
        );
    }
    assert!(contacts > 0, "the cubes never touched");
    (sim, bottom, top)
}

fn check_rest(sim: &Simulation, bottom: &Body, top: &Body) {
    // the bottom cube rests on the floor (penalty: a little below it), the top on the bottom
    let floor = lowest(sim, bottom);
    assert!(floor > -0.005 && floor < 0.002, "bottom cube's lowest point at {floor}");
    let gap = lowest(sim, top) - highest(sim, bottom);
    assert!(gap > -0.005 && gap < 0.002, "top cube sits {gap} from the bottom cube's top");
    assert!(max_speed(sim) < 0.05, "still moving at {} m/s", max_speed(sim));
    // and on it, not beside it
    let centre = |b: &Body| {
        b.particles.iter().map(|&p| sim.state().x[p as usize]).sum::<Vector3<f64>>()
            / b.particles.len() as f64
    };
    let off = centre(top) - centre(bottom);
    assert!(off.x.abs() < 0.08 && off.z.abs() < 0.08, "top cube is {off:?} from the bottom one");
}

#[test]
fn two_soft_cubes_stack_with_implicit_euler_at_240_hz() {
    let (sim, bottom, top) =
        stack(IntegratorConfig::ImplicitEuler(Default::default()), 1.0 / 240.0, 2.0, 20.0, 0.01, 0.0);
    check_rest(&sim, &bottom, &top);
}

#[test]
fn two_soft_cubes_stack_with_symplectic_euler_at_a_small_step() {
    // explicit: the dampers must stay below 2 m / h on the lightest (corner) vertices, and the
    // floor's 1e5 N/m penalty below 4 m / h^2. A frictionless stack is only neutrally stable
    // (the interpolated normals tilt near the bottom cube's edges and push the top one
    // sideways, and no numerical damping holds it, as implicit Euler's does): with friction
    // between the cubes it stays put, off centre as well.
    for offset in [0.0, 0.01] {
        let (sim, bottom, top) =
            stack(IntegratorConfig::from_name("symplectic_euler").unwrap(), 5e-5, 2.0, 10.0, offset, 0.5);
        check_rest(&sim, &bottom, &top);
    }
}

#[test]
fn a_soft_cube_dropped_on_a_plane_comes_to_rest_on_it() {
    let c = cube(0.2);
    let (lo, _) = c.bounds().unwrap();
    let mut b = ModelBuilder::new();
    b.add_plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1e5, 50.0, 0.0).unwrap();
    let body =
        b.add_soft_body(&shifted(&c, Vector3::new(0.0, -lo.y + 0.2, 0.0)), 300.0, 5e3, 2.0, None).unwrap();
    let mut sim =
        Simulation::new(b.build().unwrap(), IntegratorConfig::ImplicitEuler(Default::default()), 1.0 / 240.0)
            .unwrap();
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
    b.enable_collisions(CollisionSettings { stiffness: 2e4, damping: 5.0, ..Default::default() }).unwrap();
    let model = b.build().unwrap();
    let mut sim =
        Simulation::new(model, IntegratorConfig::from_name("velocity_verlet").unwrap(), 2e-4).unwrap();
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
    let vl: f64 = left.particles.iter().map(|&p| sim.state().v[p as usize].x).sum::<f64>()
        / left.particles.len() as f64;
    assert!(vl < 0.9, "left cube's mean x velocity {vl}");
}

#[test]
fn cholesky_factorises_the_coupled_contact_system_exactly() {
    // with contacts, the Cholesky solver (and CG with multigrid, on a small system)
    // factorises the pattern plus the contact coupling blocks: one solve with a residual at
    // rounding, the same step as conjugate gradients iterated to 1e-13 on the same state
    use hooke_core::{ImplicitOptions, LinearSolver, Preconditioner};
    let build = |options: ImplicitOptions| {
        let mut b = ModelBuilder::new();
        b.add_plane([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 1e5, 20.0, 0.0).unwrap();
        b.add_soft_body(&shifted(&cube(0.2), Vector3::new(0.0, 0.1, 0.0)), 300.0, 5e3, 2.0, None).unwrap();
        b.add_soft_body(&shifted(&cube(0.12), Vector3::new(0.01, 0.26, 0.0)), 300.0, 5e3, 2.0, None).unwrap();
        b.enable_collisions(CollisionSettings {
            stiffness: 2e4,
            damping: 20.0,
            self_collisions: false,
            ..Default::default()
        })
        .unwrap();
        let mut sim =
            Simulation::new(b.build().unwrap(), IntegratorConfig::ImplicitEuler(options), 1.0 / 240.0)
                .unwrap();
        hooke_collide::model::attach(&mut sim).unwrap();
        sim
    };
    // the Cholesky solver, and the default (CG with multigrid, on a system this small)
    let direct = ImplicitOptions { solver: LinearSolver::Cholesky, ..Default::default() };
    let run = |options: ImplicitOptions| {
        let mut sim = build(options);
        let mut solved = 0;
        for _ in 0..60 {
            sim.step().unwrap();
            // contacts between the cubes (last_step's count has the floor's too)
            if !hooke_collide::model::last_contacts(&sim).unwrap().is_empty() {
                assert_eq!(sim.last_step().iterations, 1, "{options:?}");
                assert!(sim.last_step().residual < 1e-12, "residual {}", sim.last_step().residual);
                solved += 1;
            }
        }
        assert!(solved > 20, "{solved} steps with contacts");
        sim
    };
    // the default solver at a tolerance of 1e-8 (the default, 1e-5, would loosen the bound below)
    let default = run(ImplicitOptions { tolerance: 1e-8, ..Default::default() });
    let mut a = run(direct);
    // the steps before the cubes touch are solved by CG to its tolerance (1e-8 of each step's
    // change of velocity, which gravity bounds over the run by g t)
    let bound = 1e-8 * 9.81 * 60.0 / 240.0;
    for (va, vd) in a.state().v.iter().zip(&default.state().v) {
        assert!((va - vd).norm() < bound, "{va:?} vs {vd:?}");
    }
    // one more step from this state, both ways
    let iterated = ImplicitOptions {
        solver: LinearSolver::Cg,
        preconditioner: Preconditioner::BlockJacobi,
        tolerance: 1e-13,
        max_iterations: 20_000,
        ..Default::default()
    };
    let mut b = build(iterated);
    b.set_positions(&a.state().x).unwrap();
    b.set_velocities(&a.state().v).unwrap();
    a.step().unwrap();
    b.step().unwrap();
    assert!(a.last_step().contacts > 0 && a.last_step().contacts == b.last_step().contacts);
    let scale = a.state().v.iter().map(|v| v.norm()).fold(0.0, f64::max).max(1e-3);
    for (p, (va, vb)) in a.state().v.iter().zip(&b.state().v).enumerate() {
        assert!((va - vb).norm() < 1e-8 * scale, "particle {p}: {va:?} vs {vb:?}");
    }
}

/// A cube of side 0.12 closing at `speed` on a cube of side 0.2 from 2 cm, without gravity,
/// with stiff frictionless contacts, under implicit Euler at 240 Hz.
fn stiff_collision(speed: f64) -> (Simulation, Body, Body) {
    let mut b = ModelBuilder::new();
    b.set_gravity([0.0; 3]).unwrap();
    let bottom = b.add_soft_body(&cube(0.2), 500.0, 2e4, 0.5, None).unwrap();
    let top = b
        .add_soft_body(&shifted(&cube(0.12), Vector3::new(0.013, 0.18, 0.007)), 500.0, 2e4, 0.5, None)
        .unwrap();
    b.enable_collisions(CollisionSettings {
        stiffness: 2e5,
        damping: 0.0,
        self_collisions: false,
        friction: 0.0,
        ..Default::default()
    })
    .unwrap();
    let config = IntegratorConfig::from_name("implicit_euler").unwrap();
    let mut sim = Simulation::new(b.build().unwrap(), config, 1.0 / 240.0).unwrap();
    let mut v = sim.state().v.clone();
    for &p in &top.particles {
        v[p as usize] = Vector3::new(0.0, -speed, 0.0);
    }
    sim.set_velocities(&v).unwrap();
    hooke_collide::model::attach(&mut sim).unwrap();
    (sim, bottom, top)
}

#[test]
fn a_fast_stiff_collision_under_implicit_euler_gains_no_energy() {
    // at 3 m/s a step closes 1.25 cm: contacts found only at each step's start would wait a
    // step and then store k d^2 / 2 of centimetres at k = 2e5 (the total rose from 3.9 J to
    // 77 J); the contacts that start within a step act in its system from the start
    for speed in [3.0, 10.0] {
        let (mut sim, bottom, top) = stiff_collision(speed);
        let e0 = sim.energy().unwrap().total();
        let mut gap = f64::INFINITY;
        for _ in 0..48 {
            sim.step().unwrap();
            gap = gap.min(lowest(&sim, &top) - highest(&sim, &bottom));
            let e = sim.energy().unwrap().total();
            assert!(
                e <= e0 * (1.0 + 1e-9),
                "at {speed} m/s the energy rose from {e0} to {e} J at t = {}",
                sim.state().t
            );
        }
        // they met: the top cube stopped closing in (it moves no faster down than the cube it
        // hit), within a step's travel of it (the cushion of contacts found ahead)
        let mean_vy =
            |ps: &[u32]| ps.iter().map(|&p| sim.state().v[p as usize].y).sum::<f64>() / ps.len() as f64;
        let (vt, vb) = (mean_vy(&top.particles), mean_vy(&bottom.particles));
        assert!(vt >= vb - 0.05 * speed, "at {speed} m/s: top {vt}, bottom {vb} m/s");
        assert!(gap < speed * sim.dt(), "at {speed} m/s the cubes stayed {gap} m apart");
    }
}

#[test]
fn stiffness_matrix_leaves_out_the_contacts_that_have_not_started() {
    // closing, 2 cm apart: implicit Euler's refresh holds contacts found ahead, but the true
    // derivatives (jacobians) have none: they equal those of the same state without collisions
    let (mut sim, _, _) = stiff_collision(10.0);
    sim.energy().unwrap(); // refreshes the contacts, ahead included
    let with = sim.jacobians().unwrap();
    let mut plain = Simulation::new(
        sim.model().clone(),
        IntegratorConfig::from_name("implicit_euler").unwrap(),
        sim.dt(),
    )
    .unwrap();
    plain.set_velocities(&sim.state().v.clone()).unwrap();
    let without = plain.jacobians().unwrap();
    let dense = |t: &hooke_core::forces::jacobian::Triplets| {
        let n = 3 * sim.model().particle_count();
        let mut m = nalgebra::DMatrix::<f64>::zeros(n, n);
        for ((&i, &j), &v) in t.rows.iter().zip(&t.cols).zip(&t.values) {
            m[(i, j)] += v;
        }
        m
    };
    assert_eq!(dense(&with.0), dense(&without.0));
    assert_eq!(dense(&with.1), dense(&without.1));
    // the next step still finds them ahead: it starts the contact within itself
    sim.step().unwrap();
    assert_eq!(sim.last_step().contacts, 0);
}
