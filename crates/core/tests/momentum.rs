//! Test 6: momenta of a free random network (no gravity, obstacles, anchors or pinned
//! particles; springs with dampers, random rest lengths, random initial velocities).
//!
//! **Linear momentum.** Every spring adds `+f` to one end and `-f` to the other (seed part 1),
//! so `sum f = 0`; each integrator's velocity update is a combination of force evaluations
//! with per-step weights shared by all particles, so `sum m v` is unchanged up to rounding.
//!
//! **Angular momentum.** Spring and damper forces are central (along `x_j - x_i`), so
//! `sum x_i x f_i = 0` at every configuration, and the exact flow conserves `L = sum m x x v`.
//! Which schemes keep it exactly (to rounding), step by step:
//! - symplectic Euler: `L' = sum m (x + h v') x v' = sum m x x v' = L + h sum x x f = L`.
//! - velocity Verlet = kick (at `x_n`), drift, kick (at `x_{n+1}`, also with the predicted
//!   velocity the damper sees: still a central force): each part keeps `L`.
//! - position Verlet with its stored `v_n = (x_n - x_{n-1}) / h`: after the Taylor start (a
//!   half kick and a drift) the update is `v' = v + h f / m`, `x' = x + h v'`: symplectic Euler.
//! - explicit Euler: `L' = L + h^2 sum v x f`, not conserved (`O(h)` globally);
//!   midpoint and RK4: not conserved (quadratic invariants are kept only by symplectic Runge-Kutta
//!   methods), drift of the order of their global error, `O(h^2)` and `O(h^4)`.
//!
//! Rounding: 1e-16 per operation; Verlet's velocity is a difference of positions,
//! `(x_{n+1} - x_n) / h`, whose rounding is `1e-16 |x| / (h |v|)`, about 1e-13 here. Hence
//! the bound 1e-12 (relative), where a real violation is `O(h)` or `O(h^2)` (1e-3 and more).

mod common;

use common::Lcg;
use hooke_core::{IntegratorConfig, Model, ModelBuilder, Simulation};
use nalgebra::Vector3;

/// A free network of `n` particles and about `3 n` springs, and random velocities with a
/// common drift (so the total momentum is far from zero).
fn free_network(n: usize, seed: u64) -> (Model, Vec<Vector3<f64>>) {
    let mut rng = Lcg::new(seed);
    let mut b = ModelBuilder::new();
    b.set_gravity([0.0; 3]).unwrap();
    for _ in 0..n {
        let x = rng.vec3(1.0);
        b.add_particle([x.x, x.y, x.z], rng.uniform(0.5, 2.0), [0.0; 3]).unwrap();
    }
    for s in 0..3 * n {
        let i = rng.index(n);
        let j = if s % 5 == 0 { rng.index(n) } else { (i + 1 + rng.index(6)) % n };
        if i == j {
            continue;
        }
        let len = (b.position(j).unwrap() - b.position(i).unwrap()).norm();
        b.add_spring(
            i,
            j,
            rng.uniform(10.0, 100.0),
            rng.uniform(0.0, 1.0),
            Some(len * rng.uniform(0.7, 1.3)),
        )
        .unwrap();
    }
    let model = b.build().unwrap();
    assert!(model.fixed().iter().all(|&f| !f) && model.obstacles().is_empty() && model.anchors().is_empty());
    let drift = Vector3::new(0.3, -0.2, 0.1);
    let v = (0..n).map(|_| rng.vec3(0.5) + drift).collect();
    (model, v)
}

/// Scales for relative errors: `sum m |v|` and `sum m |x| |v|` (what rounding acts on).
fn scales(sim: &Simulation) -> (f64, f64) {
    let (m, s) = (sim.model().masses(), sim.state());
    let p: f64 = (0..m.len()).map(|i| m[i] * s.v[i].norm()).sum();
    let l: f64 = (0..m.len()).map(|i| m[i] * s.x[i].norm() * s.v[i].norm()).sum();
    (p, l)
}

struct Drift {
    /// max over steps of `|P_n - P_0|` over the momentum scale
    linear: f64,
    /// max over steps of `|L_n - L_0|` over the angular-momentum scale
    angular: f64,
}

fn run(config: IntegratorConfig, dt: f64, steps: u64) -> Drift {
    let (model, v) = free_network(40, 11);
    let mut sim = Simulation::new(model, config, dt).unwrap();
    sim.set_velocities(&v).unwrap();
    let (p0, l0) = (sim.momentum(), sim.angular_momentum());
    let (mut linear, mut angular) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        sim.step().unwrap();
        let (sp, sl) = scales(&sim);
        linear = linear.max((sim.momentum() - p0).norm() / sp);
        angular = angular.max((sim.angular_momentum() - l0).norm() / sl);
    }
    Drift { linear, angular }
}

#[test]
fn every_integrator_conserves_linear_momentum() {
    let (model, v) = free_network(40, 11);
    let sim = Simulation::new(model, IntegratorConfig::Rk4, 1e-3).unwrap();
    // well inside every scheme's stability region (Euler and midpoint only grow slowly there)
    let dt = 0.1 * sim.critical_dt();
    let p: Vector3<f64> = sim.model().masses().iter().zip(&v).map(|(m, v)| v * *m).sum();
    assert!(p.norm() > 5.0, "the drift makes the total momentum large: {p}");
    for config in common::all_integrators() {
        let d = run(config, dt, 200);
        eprintln!(
            "{:>16}: dt {dt:.2e}: max |dP| / sum m|v| = {:.2e}, max |dL| / sum m|x||v| = {:.2e}",
            config.name(),
            d.linear,
            d.angular
        );
        assert!(d.linear <= 1e-12, "{}: linear momentum drifted by {:e}", config.name(), d.linear);
    }
}

/// Symplectic Euler, Verlet and velocity Verlet keep `L` to rounding (1e-12 of
/// `sum m |x| |v|` over 200 steps); explicit Euler demonstrably does not (so the measurement
/// can fail); RK4's drift is small and shrinks like `h^4`, midpoint's like `h^2` (measured
/// order within 0.5: the drift is a sum of local errors that partly cancel, less regular than
/// a state error).
#[test]
fn angular_momentum_is_conserved_where_the_scheme_guarantees_it() {
    let (model, _) = free_network(40, 11);
    let dt = 0.1 * Simulation::new(model, IntegratorConfig::Rk4, 1e-3).unwrap().critical_dt();
    for config in [IntegratorConfig::SymplecticEuler, common::verlet(), IntegratorConfig::VelocityVerlet] {
        let d = run(config, dt, 200);
        assert!(d.angular <= 1e-12, "{}: angular momentum drifted by {:e}", config.name(), d.angular);
    }
    let euler = run(IntegratorConfig::Euler, dt, 200).angular;
    assert!(euler > 1e-6, "explicit Euler should not conserve L: drift {euler:e}");
    for (config, order) in [(IntegratorConfig::Midpoint, 2.0), (IntegratorConfig::Rk4, 4.0)] {
        let coarse = run(config, dt, 200).angular;
        let fine = run(config, dt / 2.0, 400).angular;
        let p = (coarse / fine).log2();
        eprintln!("{:>16}: L drift {coarse:.3e} at dt, {fine:.3e} at dt/2: order {p:.2}", config.name());
        assert!((p - order).abs() <= 0.5, "{}: L drift order {p}, expected {order}", config.name());
        assert!(coarse > 1e-13, "{}: drift {coarse:e} is rounding, not an order", config.name());
    }
}
