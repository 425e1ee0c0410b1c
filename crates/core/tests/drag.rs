//! The mouse spring and the live parameter changes: a dragged particle reaches its target
//! (analytic: a critically damped oscillator), the pull is an external force of exactly its
//! size (momentum balance), its Jacobians and energy match finite differences, no blow-up at
//! the defaults under any integrator; parameter changes give the bits of a model built with
//! them, reset gives the first run's bits again, pins hold.

use hooke_core::{
    ClothSpec, ContactUpdate, IntegratorConfig, Model, ModelBuilder, Simulation, SpringSelection,
};
use nalgebra::Vector3;

const ALL: [&str; 9] = [
    "euler",
    "symplectic_euler",
    "midpoint",
    "rk4",
    "verlet",
    "velocity_verlet",
    "implicit_euler",
    "projective_dynamics",
    "rk2",
];

fn config(name: &str) -> IntegratorConfig {
    IntegratorConfig::from_name(name).unwrap()
}

fn cloth(rows: usize, damping: f64) -> Model {
    let mut b = ModelBuilder::new();
    let spec = ClothSpec { rows, cols: rows, stiffness: 300.0, damping, mass: 0.5, ..Default::default() };
    b.add_cloth(&spec).unwrap();
    b.fix(0).unwrap();
    b.build().unwrap()
}

fn lone_particle(mass: f64) -> Model {
    let mut b = ModelBuilder::new().with_gravity([0.0; 3]).unwrap();
    b.add_particle([0.0, 0.0, 0.0], mass, [0.0; 3]).unwrap();
    b.build().unwrap()
}

#[test]
fn a_dragged_particle_settles_on_the_target_like_a_critically_damped_oscillator() {
    let target = Vector3::new(0.3, -0.2, 0.1);
    for name in ALL {
        let mut sim = Simulation::new(lone_particle(0.2), config(name), 1e-3).unwrap();
        sim.set_drag(&[0], &[1.0], target, None, None, Some(f64::INFINITY)).unwrap();
        let d = sim.drag().unwrap().clone();
        // k = m w^2, c = 2 m w with w = 2 pi 4 Hz: x(t) = target - d0 (1 + w t) e^{-w t}
        let w = 2.0 * std::f64::consts::PI * hooke_core::forces::drag::DRAG_FREQUENCY;
        assert!((d.stiffness - 0.2 * w * w).abs() < 1e-9 * d.stiffness, "{name}: k = {}", d.stiffness);
        assert!((d.damping - 0.4 * w).abs() < 1e-9 * d.damping, "{name}: c = {}", d.damping);
        sim.step_n(250).unwrap();
        let t = sim.state().t;
        let expected = target * (1.0 - (1.0 + w * t) * (-w * t).exp());
        let err = (sim.state().x[0] - expected).norm();
        // first order schemes are O(h): w h = 0.025, so a few percent of the 0.37 m path; Verlet
        // too, as its damping sees the backward difference (x_n - x_{n-1}) / h as the velocity
        let first_order = ["euler", "symplectic_euler", "implicit_euler", "projective_dynamics", "verlet"];
        let tol = if first_order.contains(&name) { 0.02 } else { 2e-4 };
        assert!(err < tol * target.norm(), "{name}: {err:e} from the analytic path at t = {t}");
        sim.step_n(1250).unwrap();
        let left = (sim.state().x[0] - target).norm();
        assert!(left < 1e-4 * target.norm(), "{name}: still {left:e} from the target after 1.5 s");
    }
}

#[test]
fn the_pull_is_an_external_force_of_exactly_its_size() {
    let model = cloth(6, 0.5);
    let mut sim = Simulation::new(model, config("rk4"), 1e-3).unwrap();
    let target = Vector3::new(0.4, 1.5, 0.7);
    let before = sim.forces().unwrap().iter().sum::<Vector3<f64>>();
    sim.set_drag(&[14, 15, 21], &[0.2, 0.5, 0.3], target, None, None, None).unwrap();
    let after = sim.forces().unwrap().iter().sum::<Vector3<f64>>();
    let d = sim.drag().unwrap().clone();
    let pull = d.pull(&sim.state().x, &sim.state().v);
    assert!(pull.norm() > 0.1);
    // spring forces cancel in pairs, so the total force changes by the pull alone (the pinned
    // corner's reaction is in neither sum: its particle takes no force either way)
    assert!(
        (after - before - pull).norm() < 1e-12 * pull.norm().max(1.0),
        "{:?} vs {pull:?}",
        after - before
    );
    let point = d.point(&sim.state().x);
    let expected = (target - point) * d.stiffness;
    let expected =
        if expected.norm() > d.max_force { expected * (d.max_force / expected.norm()) } else { expected };
    assert!((pull - expected).norm() < 1e-12 * expected.norm());
}

#[test]
fn jacobians_and_energy_match_finite_differences() {
    let model = cloth(5, 0.0);
    let n = model.particle_count();
    let mut sim = Simulation::new(model, config("implicit_euler"), 1e-3).unwrap();
    let ps = [6u32, 7, 11];
    for (target, max_force) in
        [(Vector3::new(0.3, 1.2, 0.4), f64::INFINITY), (Vector3::new(3.0, 4.0, 1.0), 5.0)]
    {
        sim.set_drag(&ps, &[0.5, 0.3, 0.2], target, Some(80.0), Some(2.0), Some(max_force)).unwrap();
        let (k, d) = sim.jacobians().unwrap();
        let dense = |t: &hooke_core::forces::jacobian::Triplets| {
            let mut m = vec![0.0; 9 * n * n];
            for ((&r, &c), &v) in t.rows.iter().zip(&t.cols).zip(&t.values) {
                m[r * 3 * n + c] += v;
            }
            m
        };
        let (k, d) = (dense(&k), dense(&d));
        let x0 = sim.state().x.clone();
        let v0 = sim.state().v.clone();
        let force_at = |sim: &mut Simulation, x: &[Vector3<f64>], v: &[Vector3<f64>]| {
            sim.set_positions(x).unwrap();
            sim.set_velocities(v).unwrap();
            sim.forces().unwrap()
        };
        let eps = 1e-6;
        for &p in &ps {
            for a in 0..3 {
                let (mut xp, mut xm) = (x0.clone(), x0.clone());
                xp[p as usize][a] += eps;
                xm[p as usize][a] -= eps;
                let (fp, fm) = (force_at(&mut sim, &xp, &v0), force_at(&mut sim, &xm, &v0));
                let (mut vp, mut vm) = (v0.clone(), v0.clone());
                vp[p as usize][a] += eps;
                vm[p as usize][a] -= eps;
                let (gp, gm) = (force_at(&mut sim, &x0, &vp), force_at(&mut sim, &x0, &vm));
                for &q in &ps {
                    for b in 0..3 {
                        let row = 3 * q as usize + b;
                        let col = 3 * p as usize + a;
                        let fd_k = (fp[q as usize][b] - fm[q as usize][b]) / (2.0 * eps);
                        let fd_d = (gp[q as usize][b] - gm[q as usize][b]) / (2.0 * eps);
                        // clamped, the true derivative differs from the linearisation: skip K there
                        if max_force.is_infinite() {
                            assert!((k[row * 3 * n + col] - fd_k).abs() < 1e-4, "K[{row},{col}]");
                        }
                        assert!(
                            (d[row * 3 * n + col] - fd_d).abs() < 1e-4 || max_force.is_finite(),
                            "D[{row},{col}]"
                        );
                    }
                }
            }
        }
        // the energy's gradient is minus the pull's share on each particle (clamped or not)
        sim.set_positions(&x0).unwrap();
        sim.set_velocities(&vec![Vector3::zeros(); n]).unwrap();
        let f = sim.forces().unwrap();
        let base: Vec<Vector3<f64>> = {
            sim.clear_drag();
            sim.forces().unwrap()
        };
        sim.set_drag(&ps, &[0.5, 0.3, 0.2], target, Some(80.0), Some(2.0), Some(max_force)).unwrap();
        for &p in &ps {
            for a in 0..3 {
                let e = |sim: &mut Simulation, s: f64| {
                    let mut x = x0.clone();
                    x[p as usize][a] += s;
                    sim.set_positions(&x).unwrap();
                    sim.energy().unwrap().contact
                };
                let grad = (e(&mut sim, eps) - e(&mut sim, -eps)) / (2.0 * eps);
                let drag_f = f[p as usize][a] - base[p as usize][a];
                assert!((grad + drag_f).abs() < 1e-5 * drag_f.abs().max(1.0), "dE/dx = {grad}, f = {drag_f}");
            }
        }
        sim.set_positions(&x0).unwrap();
    }
}

#[test]
fn defaults_do_not_blow_up_under_any_integrator() {
    for name in ALL {
        let model = cloth(12, 0.5);
        let dt = if matches!(name, "implicit_euler" | "projective_dynamics") { 1.0 / 240.0 } else { 2e-4 };
        let mut sim = Simulation::new(model, config(name), dt).unwrap();
        let far = sim.model().particle_count() as u32 - 1;
        let start = sim.state().x[far as usize];
        // pull the free corner up and away, then move the pointer around for a simulated second
        let steps = (1.0 / dt) as usize;
        sim.set_drag(&[far, far - 1], &[0.7, 0.3], start + Vector3::new(0.5, 0.8, 0.0), None, None, None)
            .unwrap();
        for k in 0..steps {
            if k % 50 == 0 {
                let t = k as f64 * dt;
                let target = start + Vector3::new(0.5 * (3.0 * t).cos(), 0.8, 0.5 * (3.0 * t).sin());
                sim.set_drag_target(target).unwrap();
            }
            sim.step().unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let e = sim.energy().unwrap();
        assert!(e.kinetic.is_finite() && e.kinetic < 50.0, "{name}: kinetic energy {}", e.kinetic);
        let d = sim.drag().unwrap();
        let gap = (d.target - d.point(&sim.state().x)).norm();
        assert!(gap < 0.6, "{name}: the grabbed point is {gap} m from the pointer");
        sim.clear_drag();
        assert!(sim.drag().is_none());
    }
}

#[test]
fn changed_parameters_give_the_bits_of_a_model_built_with_them() {
    for name in ["symplectic_euler", "implicit_euler", "projective_dynamics"] {
        let built = |k: f64, c: f64| {
            let mut b = ModelBuilder::new();
            let spec =
                ClothSpec { rows: 8, cols: 8, stiffness: k, damping: c, mass: 0.5, ..Default::default() };
            b.add_cloth(&spec).unwrap();
            b.fix(0).unwrap();
            b.build().unwrap()
        };
        let dt = if name == "symplectic_euler" { 5e-4 } else { 1.0 / 120.0 };
        let mut a = Simulation::new(built(300.0, 0.5), config(name), dt).unwrap();
        a.step_n(20).unwrap();
        let n = a.set_spring_params(SpringSelection::All, Some(900.0), Some(1.5)).unwrap();
        assert_eq!(n, a.model().spring_count());
        let mut b = Simulation::new(built(900.0, 1.5), config(name), dt).unwrap();
        b.set_positions(&a.state().x.clone()).unwrap();
        b.set_velocities(&a.state().v.clone()).unwrap();
        a.set_positions(&a.state().x.clone()).unwrap(); // the same restart for both
        a.step_n(30).unwrap();
        b.step_n(30).unwrap();
        assert_eq!(a.state().x, b.state().x, "{name}: stiffness change differs from a rebuilt model");
        // back to the start: the same bits as a fresh run with the new parameters
        a.reset();
        assert_eq!(a.state().x, a.model().initial_state().x);
        a.step_n(25).unwrap();
        let mut c = Simulation::new(built(900.0, 1.5), config(name), dt).unwrap();
        c.step_n(25).unwrap();
        assert_eq!(a.state().x, c.state().x, "{name}: reset");
        assert_eq!(a.steps(), 25);
    }
}

#[test]
fn gravity_integrator_and_body_selection_changes() {
    let mut b = ModelBuilder::new();
    let s1 = ClothSpec { rows: 4, cols: 4, stiffness: 100.0, ..Default::default() };
    b.add_cloth(&s1).unwrap();
    let s2 = ClothSpec { rows: 3, cols: 3, stiffness: 50.0, origin: [3.0, 1.0, 0.0], ..Default::default() };
    b.add_cloth(&s2).unwrap();
    let model = b.build().unwrap();
    let mut sim = Simulation::new(model.clone(), config("rk4"), 1e-3).unwrap();
    let changed = sim.set_spring_params(SpringSelection::Body(1), Some(70.0), None).unwrap();
    let second: Vec<usize> =
        (0..model.spring_count()).filter(|&s| model.springs().ends[s].iter().all(|&p| p >= 16)).collect();
    assert_eq!(changed, second.len());
    for s in 0..model.spring_count() {
        let k = sim.model().springs().stiffness[s];
        assert_eq!(k, if second.contains(&s) { 70.0 } else { 100.0 });
    }
    assert!(sim.set_spring_params(SpringSelection::Body(2), Some(1.0), None).is_err());
    assert!(sim.set_spring_params(SpringSelection::All, Some(-1.0), None).is_err());
    // no gravity: the free fall stops
    sim.set_gravity(Vector3::zeros()).unwrap();
    sim.set_integrator(config("velocity_verlet")).unwrap();
    sim.step_n(100).unwrap();
    assert!(sim.momentum().norm() < 1e-12, "no force, no momentum: {}", sim.momentum().norm());
    assert!(sim.set_contact_params(ContactUpdate { stiffness: Some(1.0), ..Default::default() }).is_err());
    assert!(sim.set_gravity(Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
}

#[test]
fn pins_hold_and_unpin_all_restores_the_built_pins() {
    for name in ["rk4", "implicit_euler", "projective_dynamics"] {
        let mut sim = Simulation::new(cloth(6, 0.5), config(name), 1.0 / 240.0).unwrap();
        if name == "rk4" {
            sim.set_dt(1e-3).unwrap();
        }
        let corner = 5;
        let at = Vector3::new(1.2, 1.0, 0.0);
        sim.pin(corner, Some(at)).unwrap();
        sim.step_n(200).unwrap();
        assert_eq!(sim.state().x[corner], at, "{name}");
        assert_eq!(sim.state().x[0], sim.model().initial_state().x[0], "{name}: the built pin");
        assert_eq!(sim.unpin_all().unwrap(), 1);
        assert!(sim.model().fixed()[0] && !sim.model().fixed()[corner]);
        sim.step_n(50).unwrap();
        assert_ne!(sim.state().x[corner], at, "{name}: freed, it falls");
        assert!(sim.pin(99, None).is_err());
    }
}

#[test]
fn the_coupled_cholesky_analysis_kept_between_steps_gives_the_bits_of_a_fresh_one() {
    // a drag over three particles couples them: implicit Euler's Cholesky solver factorises
    // the pattern plus the coupling blocks, and keeps that system's analysis while its sparsity
    // repeats. A simulation whose integrator is rebuilt before every step analyses afresh
    // each time; the two must agree to the bit.
    use hooke_core::{ImplicitOptions, LinearSolver};
    let cholesky = || {
        IntegratorConfig::ImplicitEuler(ImplicitOptions {
            solver: LinearSolver::Cholesky,
            ..Default::default()
        })
    };
    let start = |model: Model| {
        let mut sim = Simulation::new(model, cholesky(), 1.0 / 120.0).unwrap();
        sim.set_drag(&[40, 41, 52], &[0.2, 0.3, 0.5], Vector3::new(0.3, 0.4, 0.2), None, None, None).unwrap();
        sim
    };
    let (mut kept, mut fresh) = (start(cloth(12, 0.5)), start(cloth(12, 0.5)));
    for step in 0..60 {
        if step == 30 {
            // the pointer moves: same particles, same sparsity
            for sim in [&mut kept, &mut fresh] {
                sim.set_drag_target(Vector3::new(-0.2, 0.1, 0.4)).unwrap();
            }
        }
        kept.step().unwrap();
        fresh.set_integrator(cholesky()).unwrap();
        fresh.step().unwrap();
        assert!(kept.last_step().residual < 1e-12, "step {step}: residual {}", kept.last_step().residual);
    }
    assert_eq!(kept.state().x, fresh.state().x);
    assert_eq!(kept.state().v, fresh.state().v);
    // and the drag moved the cloth (the coupled path ran)
    assert!((kept.state().x[52] - cloth(12, 0.5).initial_state().x[52]).norm() > 0.05);
}
