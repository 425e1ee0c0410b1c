//! Projective dynamics (Liu et al. 2013): convergence to implicit Euler, the descent of `g`,
//! Chebyshev's gain, stability, statics, momentum, pins, anchors, the strain law, obstacles as hard constraints and friction.

use hooke_core::forces::ForceField;
use hooke_core::{
    Acceleration, ClothSpec, ImplicitOptions, Integrator, IntegratorConfig, LinearSolver, Model,
    ModelBuilder, ProjectiveDynamics, ProjectiveOptions, Simulation, SpringLaw, State, Step,
};
use nalgebra::Vector3;

fn pd(iterations: u32, acceleration: Acceleration) -> IntegratorConfig {
    IntegratorConfig::ProjectiveDynamics(ProjectiveOptions { iterations, acceleration, rho: None })
}

fn newton() -> IntegratorConfig {
    IntegratorConfig::ImplicitEuler(ImplicitOptions {
        solver: LinearSolver::Cholesky,
        tolerance: 1e-12,
        newton_iterations: 30,
        clamp_compression: false,
        ..Default::default()
    })
}

/// A 6x6 cloth without dampers, one corner pinned, stretched by 30 % and moving.
fn stretched_cloth() -> (Model, State) {
    let mut b = ModelBuilder::new();
    let spec = ClothSpec { rows: 6, cols: 6, stiffness: 400.0, damping: 0.0, ..Default::default() };
    b.add_cloth(&spec).unwrap();
    b.fix(0).unwrap();
    let model = b.build().unwrap();
    let mut state = model.initial_state();
    for (i, (x, v)) in state.x.iter_mut().zip(state.v.iter_mut()).enumerate() {
        if i != 0 {
            *x *= 1.3;
            *v = Vector3::new((i as f64).sin(), (0.3 * i as f64).cos(), 0.5);
        }
    }
    (model, state)
}

fn sim(model: &Model, state: &State, config: IntegratorConfig, dt: f64) -> Simulation {
    let mut s = Simulation::new(model.clone(), config, dt).unwrap();
    s.set_positions(&state.x).unwrap();
    s.set_velocities(&state.v).unwrap();
    s
}

fn max_diff(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max)
}

fn max_norm(a: &[Vector3<f64>]) -> f64 {
    a.iter().map(|a| a.norm()).fold(0.0, f64::max)
}

/// Runs one step of `pd` directly (for its objective history); returns the new state.
fn one_step(model: &Model, state: &State, pd: &mut ProjectiveDynamics, h: f64) -> State {
    let mut forces = ForceField::new(model);
    let mut next = state.clone();
    pd.step(&mut Step { model, forces: &mut forces, cur: state, next: &mut next, h }).unwrap();
    next
}

#[test]
fn many_plain_iterations_equal_newtons_implicit_euler() {
    let (model, state) = stretched_cloth();
    let h = 1.0 / 60.0;
    let mut a = sim(&model, &state, pd(3000, Acceleration::None), h);
    let mut b = sim(&model, &state, newton(), h);
    a.step().unwrap();
    b.step().unwrap();
    let (xa, xb) = (&a.state().x, &b.state().x);
    let dx = max_diff(xa, xb) / max_norm(xb);
    let dv = max_diff(&a.state().v, &b.state().v) / max_norm(&b.state().v);
    assert!(dx < 1e-8 && dv < 1e-8, "relative differences x {dx:.2e}, v {dv:.2e}");
}

#[test]
fn plain_iterations_never_raise_g_and_chebyshev_gets_closer() {
    let (model, state) = stretched_cloth();
    let h = 1.0 / 30.0;
    let opts = |iterations, acceleration| ProjectiveOptions { iterations, acceleration, rho: None };
    let mut plain = ProjectiveDynamics::new(&model, opts(10, Acceleration::None)).unwrap();
    plain.record_objective(true);
    let x_plain = one_step(&model, &state, &mut plain, h).x;
    let g = plain.objective_history();
    assert_eq!(g.len(), 11);
    for k in 1..g.len() {
        assert!(g[k] <= g[k - 1] * (1.0 + 1e-14), "g rose at iteration {k}: {} -> {}", g[k - 1], g[k]);
    }
    assert!(g[10] < g[0]);
    let mut exact = ProjectiveDynamics::new(&model, opts(5000, Acceleration::None)).unwrap();
    let x_star = one_step(&model, &state, &mut exact, h).x;
    let mut cheb = ProjectiveDynamics::new(&model, opts(10, Acceleration::Chebyshev)).unwrap();
    let x_cheb = one_step(&model, &state, &mut cheb, h).x;
    let (e_plain, e_cheb) = (max_diff(&x_plain, &x_star), max_diff(&x_cheb, &x_star));
    assert!(e_cheb < e_plain, "chebyshev {e_cheb:.3e} vs plain {e_plain:.3e}");
    let gc = cheb.objective_history();
    for k in 1..gc.len() {
        assert!(gc[k] <= gc[k - 1] * (1.0 + 1e-14), "the guard let g rise at iteration {k}");
    }
}

/// Unconditional stability, in the sense this integrator has it: a cloth of stiffness 1e6
/// (`h^2 k / m` = 1.6e5) at 30 Hz stays finite with bounded energy over 100 steps. It does
/// not keep its energy at or below the start's: with 10 iterations (Chebyshev) the stretch
/// the iterations leave, measured with the true stiffness, took it from 9.7 J to 125 J (100
/// plain iterations: 20 J; 1000: within 2 %), without growing further.
#[test]
fn a_stiff_cloth_at_30_hz_stays_bounded() {
    let mut b = ModelBuilder::new();
    let spec = ClothSpec { rows: 12, cols: 12, stiffness: 1e6, damping: 0.0, ..Default::default() };
    b.add_cloth(&spec).unwrap();
    b.fix(0).unwrap();
    b.fix(11).unwrap();
    let model = b.build().unwrap();
    let mut s = Simulation::new(model, pd(10, Acceleration::Chebyshev), 1.0 / 30.0).unwrap();
    let e0 = s.energy().unwrap().total();
    let mut late = 0.0f64;
    for step in 0..100 {
        s.step().unwrap();
        let e = s.energy().unwrap().total();
        assert!(e.is_finite() && e < 20.0 * e0, "step {step}: energy {e0} -> {e}");
        if step >= 50 {
            late = late.max(e);
        }
    }
    assert!(late < 20.0 * e0);
}

/// A chain of 8 particles hanging from a pin, under gravity.
fn chain(law: SpringLaw) -> Model {
    let mut b = ModelBuilder::new().with_spring_law(law);
    for i in 0..8 {
        b.add_particle([0.1 * i as f64, 0.0, 0.0], 0.1, [0.0; 3]).unwrap();
        if i > 0 {
            b.add_spring(i - 1, i, 50.0, 0.5, None).unwrap();
        }
    }
    b.fix(0).unwrap();
    b.build().unwrap()
}

#[test]
fn a_hanging_chain_settles_where_implicit_euler_does() {
    let model = chain(SpringLaw::Linear);
    let state = model.initial_state();
    let mut a = sim(&model, &state, pd(20, Acceleration::Chebyshev), 1.0 / 30.0);
    let mut b = sim(&model, &state, newton(), 1.0 / 30.0);
    a.step_n(3000).unwrap();
    b.step_n(3000).unwrap();
    let d = max_diff(&a.state().x, &b.state().x);
    assert!(d < 1e-7, "equilibria differ by {d:.2e} m");
    assert!(max_norm(&a.state().v) < 1e-7);
    assert_eq!(a.state().x[0], state.x[0], "the pin moved");
}

#[test]
fn the_strain_law_hangs_a_mass_by_m_g_r_over_k() {
    let mut b = ModelBuilder::new().with_spring_law(SpringLaw::Strain);
    b.add_particle([0.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
    b.add_particle([0.0, -0.5, 0.0], 0.2, [0.0; 3]).unwrap();
    b.add_spring(0, 1, 30.0, 1.0, None).unwrap();
    b.fix(0).unwrap();
    let model = b.build().unwrap();
    let g = model.gravity().norm();
    let mut s = Simulation::new(model, pd(10, Acceleration::Chebyshev), 1.0 / 30.0).unwrap();
    s.step_n(2000).unwrap();
    let want = -0.5 - 0.2 * g * 0.5 / 30.0;
    let y = s.state().x[1].y;
    assert!((y - want).abs() < 1e-9, "y {y} vs {want}");
}

#[test]
fn an_anchor_holds_a_mass_at_m_g_over_k_below_its_target() {
    let mut b = ModelBuilder::new();
    b.add_particle([0.0, 0.0, 0.0], 0.5, [0.0; 3]).unwrap();
    b.add_anchor(0, Some([0.0, 1.0, 0.0]), 200.0, 2.0).unwrap();
    let model = b.build().unwrap();
    let g = model.gravity();
    let mut s = Simulation::new(model, pd(10, Acceleration::Chebyshev), 1.0 / 30.0).unwrap();
    s.step_n(2000).unwrap();
    let want = Vector3::new(0.0, 1.0, 0.0) + g * (0.5 / 200.0);
    let d = (s.state().x[0] - want).norm();
    assert!(d < 1e-9, "anchored particle {:?} vs {want:?}", s.state().x[0]);
}

#[test]
fn momentum_is_conserved_without_external_forces_or_pins() {
    let mut b = ModelBuilder::new().with_gravity([0.0; 3]).unwrap();
    let spec = ClothSpec { rows: 7, cols: 5, stiffness: 1e4, damping: 3.0, ..Default::default() };
    b.add_cloth(&spec).unwrap();
    let model = b.build().unwrap();
    let mut state = model.initial_state();
    for (i, (x, v)) in state.x.iter_mut().zip(state.v.iter_mut()).enumerate() {
        *x *= 1.0 + 0.05 * (i % 3) as f64;
        *v = Vector3::new((i as f64).sin(), (0.7 * i as f64).cos(), 0.1 * i as f64);
    }
    let mut s = sim(&model, &state, pd(10, Acceleration::Chebyshev), 1.0 / 30.0);
    let p0 = s.momentum();
    s.step_n(50).unwrap();
    let p = s.momentum();
    let scale: f64 = state.v.iter().zip(model.masses()).map(|(v, m)| v.norm() * m).sum();
    // each solve conserves momentum up to its rounding times the matrix's condition (1e-10 of
    // the momentum scale after 50 steps here)
    assert!((p - p0).norm() <= 1e-9 * scale, "momentum {p0:?} -> {p:?}");
}

#[test]
fn obstacles_are_hard_constraints_a_particle_never_ends_a_step_inside() {
    for (shape, stiff) in [("plane", 1e4), ("plane", 1e9), ("sphere", 1e4), ("sphere", 1e9)] {
        let mut b = ModelBuilder::new();
        b.add_particle([0.1, 0.8, 0.0], 1.0, [0.0, -3.0, 0.0]).unwrap();
        if shape == "plane" {
            b.add_plane([0.0; 3], [0.0, 1.0, 0.0], stiff, 50.0, 0.0).unwrap();
        } else {
            b.add_sphere([0.0; 3], 0.5, stiff, 50.0, 0.0).unwrap();
        }
        let model = b.build().unwrap();
        let mut s = Simulation::new(model, pd(5, Acceleration::Chebyshev), 1.0 / 30.0).unwrap();
        for _ in 0..300 {
            s.step().unwrap();
            let x = s.state().x[0];
            let inside = if shape == "plane" { -x.y } else { 0.5 - x.norm() };
            assert!(inside <= 1e-12, "{shape} k={stiff}: {inside} inside after step {}", s.steps());
        }
        // on the plane it rests; on the frictionless sphere it slides off and falls past it
        let x = s.state().x[0];
        if shape == "plane" {
            assert!(x.y.abs() < 1e-12 && s.state().v[0].norm() < 1e-9, "{x:?}");
        } else {
            assert!(x.y < -1.0, "slid off the sphere: {x:?}");
        }
    }
}

#[test]
fn friction_holds_a_particle_on_a_slope_and_lets_it_slide_on_a_steep_one() {
    // a plane tilted by 20 degrees: tan 20 = 0.36; mu = 0.5 holds, mu = 0.2 lets it slide
    let a = 20f64.to_radians();
    let normal = [-a.sin(), a.cos(), 0.0];
    for (mu, slides) in [(0.5, false), (0.2, true)] {
        let mut b = ModelBuilder::new();
        b.add_particle([0.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
        b.add_plane([0.0; 3], normal, 1e4, 10.0, mu).unwrap();
        let mut s = Simulation::new(b.build().unwrap(), pd(5, Acceleration::None), 1.0 / 60.0).unwrap();
        s.step_n(120).unwrap();
        let moved = s.state().x[0].norm();
        if slides {
            // g (sin a - mu cos a) t^2 / 2 = 0.83 m after 2 s, to first order in h
            let want = 0.5 * 9.81 * (a.sin() - mu * a.cos()) * 4.0;
            assert!((moved - want).abs() < 0.1 * want, "mu={mu}: slid {moved} m, want {want}");
        } else {
            assert!(moved < 1e-9, "mu={mu}: crept {moved} m");
        }
    }
}

#[test]
fn bad_options_are_refused_by_name() {
    let (model, _) = stretched_cloth();
    let bad = |o| Simulation::new(model.clone(), IntegratorConfig::ProjectiveDynamics(o), 0.01).unwrap_err();
    let e = bad(ProjectiveOptions { iterations: 0, ..Default::default() });
    assert!(e.to_string().contains("iterations"), "{e}");
    let e = bad(ProjectiveOptions { rho: Some(1.5), ..Default::default() });
    assert!(e.to_string().contains("rho"), "{e}");
    assert_eq!(IntegratorConfig::from_name("projective_dynamics").unwrap().name(), "projective_dynamics");
}
