//! One spring with a pinned end (seed parts 3 to 5): every integrator against the analytic
//! solution, against its own exact discrete solution, its energy factor per step and its
//! measured order of convergence; the damped spring against its closed form with RK4.
//!
//! Notation: `w = sqrt(k/m)`, `z = w h`, `u = v / w` (so the energy is `k (x^2 + u^2) / 2`
//! with `x` the displacement from the rest length). The exact flow rotates `x + i u` by
//! `e^{-i w t}`; a Runge-Kutta step multiplies it by its stability polynomial `R(-i z)`.

mod common;

use common::{Oscillator, verlet};
use hooke_core::IntegratorConfig;

/// Multiplies two complex numbers `(re, im)`.
fn cmul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0)
}

/// Test 1: the free end follows `l0 + A cos(w t)` over three periods at `w h = 0.02`.
///
/// Tolerances are the leading term of each scheme's global error on the oscillator, doubled
/// (the next terms are smaller by a further factor `z = 0.02`, so 2 is ample yet a wrong
/// coefficient or a lost order breaks it):
/// - RK4: phase error `z^5 / 120` per step, so `A w t z^4 / 120` in position
///   (its amplitude error `w t z^5 / 144` is negligible).
/// - midpoint: phase `z^3 / 6` per step and amplitude growth `z^4 / 8` per step:
///   `A w t (z^2 / 6 + z^3 / 8)`.
/// - Verlet and velocity Verlet: `x_n = A cos(n theta)` with `cos theta = 1 - z^2 / 2`,
///   `theta = z + z^3 / 24 + ...`: a pure phase error `A w t z^2 / 24`.
///
/// Velocities (`-A w sin(w t)`) get the same bound, times `w`, except that velocity Verlet's
/// velocity amplitude is `A w sqrt(1 - z^2/4)` (adds `A w z^2 / 8`, doubled). Verlet's stored
/// velocity is the backward difference `(x_n - x_{n-1}) / h = -A w sin((n - 1/2) theta)` exactly
/// (as `2 sin(theta/2) = z`), the velocity at `t - h/2` with the same phase error; it is
/// compared there.
#[test]
fn free_end_follows_the_analytic_cosine() {
    let osc = Oscillator::undamped();
    let (w, a, z) = (osc.omega(), osc.a, 0.02_f64);
    let h = z / w;
    let steps = (3.0 * std::f64::consts::TAU / z).round() as u64; // three periods
    for config in
        [IntegratorConfig::Rk4, IntegratorConfig::Midpoint, verlet(), IntegratorConfig::VelocityVerlet]
    {
        let mut sim = osc.sim(config, z);
        let mut worst_x: f64 = 0.0;
        let mut worst_v: f64 = 0.0;
        for n in 1..=steps {
            sim.step().unwrap();
            let t = n as f64 * h;
            assert!((sim.state().t - t).abs() <= 1e-12 * t);
            let wt = w * t;
            let bound = 2.0
                * a
                * match config {
                    IntegratorConfig::Rk4 => wt * z.powi(4) / 120.0,
                    IntegratorConfig::Midpoint => wt * (z * z / 6.0 + z.powi(3) / 8.0),
                    _ => wt * z * z / 24.0,
                }
                + 1e-13;
            let x = osc.displacement(&sim);
            let ex = (x - a * wt.cos()).abs();
            assert!(ex <= bound, "{}: step {n}: x error {ex:e} > {bound:e}", config.name());
            let v = sim.state().v[1].x;
            let (ev, v_bound) = match config {
                IntegratorConfig::Verlet(_) => ((v + a * w * (w * (t - 0.5 * h)).sin()).abs(), w * bound),
                // velocity Verlet's velocity amplitude is `sqrt(1 - z^2/4) ~ 1 - z^2/8` too small
                IntegratorConfig::VelocityVerlet => {
                    ((v + a * w * wt.sin()).abs(), w * (bound + 2.0 * a * z * z / 8.0))
                }
                _ => ((v + a * w * wt.sin()).abs(), w * bound),
            };
            assert!(ev <= v_bound, "{}: step {n}: v error {ev:e} > {v_bound:e}", config.name());
            // the motion stays on the x axis
            assert_eq!(sim.state().x[1].y, 0.0);
            assert_eq!(sim.state().x[1].z, 0.0);
            worst_x = worst_x.max(ex);
            worst_v = worst_v.max(ev);
        }
        eprintln!("{:>16}: max |x - exact| = {worst_x:.3e}, max |v - exact| = {worst_v:.3e}", config.name());
    }
}

/// The step of every scheme is a fixed linear map on the oscillator, so each must reproduce
/// its exact discrete solution to rounding (1e-11 of the amplitude: ~250 steps of a few
/// roundings of 1e-16 on positions near 1.1). This pins each transcription down to every
/// coefficient; a wrong one shows at the level `z^p` per step (here `z = 0.05`), far above.
///
/// - Euler, midpoint, RK4: `x_n + i u_n = R(-i z)^n A` with `R(s) = 1 + s`,
///   `1 + s + s^2/2`, `1 + s + s^2/2 + s^3/6 + s^4/24`.
/// - velocity Verlet: `x_n = A cos(n theta)`, `u_n = -A sqrt(1 - z^2/4) sin(n theta)`,
///   `cos theta = 1 - z^2/2` (Taylor start `x_1 = A cos theta`, then the Stoermer recurrence).
/// - position Verlet: the same positions; stored `u_n = (x_n - x_{n-1}) / z`.
/// - symplectic Euler: same recurrence `x_{n+1} = (2 - z^2) x_n - x_{n-1}` but
///   `x_1 = A (1 - z^2)`: `x_n = A (cos(n theta) - (z^2/2) sin(n theta) / sin(theta))`,
///   `u_n = (x_n - x_{n-1}) / z`.
#[test]
fn each_scheme_matches_its_exact_discrete_solution() {
    let osc = Oscillator::undamped();
    let (w, a, z) = (osc.omega(), osc.a, 0.05_f64);
    let steps = 250;
    let theta = (1.0 - 0.5 * z * z).acos();
    let tol = 1e-11 * a;
    for config in common::all_integrators() {
        let mut sim = osc.sim(config, z);
        let r = match config {
            IntegratorConfig::Euler => Some((1.0, -z)),
            IntegratorConfig::Midpoint => Some((1.0 - 0.5 * z * z, -z)),
            IntegratorConfig::Rk4 => Some((1.0 - z * z / 2.0 + z.powi(4) / 24.0, -z + z.powi(3) / 6.0)),
            _ => None,
        };
        let sympl_x = |n: u64| {
            let nt = n as f64 * theta;
            a * (nt.cos() - 0.5 * z * z * nt.sin() / theta.sin())
        };
        let verlet_x = |n: u64| a * (n as f64 * theta).cos();
        let mut zeta = (a, 0.0);
        let mut worst: f64 = 0.0;
        for n in 1..=steps {
            sim.step().unwrap();
            let (x, u) = (osc.displacement(&sim), sim.state().v[1].x / w);
            let (ex, eu) = match config {
                IntegratorConfig::SymplecticEuler => (sympl_x(n), (sympl_x(n) - sympl_x(n - 1)) / z),
                IntegratorConfig::Verlet(_) => (verlet_x(n), (verlet_x(n) - verlet_x(n - 1)) / z),
                IntegratorConfig::VelocityVerlet => {
                    (verlet_x(n), -a * (1.0 - 0.25 * z * z).sqrt() * (n as f64 * theta).sin())
                }
                _ => {
                    zeta = cmul(zeta, r.unwrap());
                    zeta
                }
            };
            let err = (x - ex).abs().max((u - eu).abs());
            assert!(
                err <= tol,
                "{}: step {n}: (x, u) = ({x}, {u}), discrete solution ({ex}, {eu})",
                config.name()
            );
            worst = worst.max(err);
        }
        eprintln!("{:>16}: max deviation from the discrete solution {:.1e} A", config.name(), worst / a);
    }
}

/// Test 2: explicit Euler multiplies the energy by exactly `1 + z^2` every step:
/// `(x + z u)^2 + (u - z x)^2 = (1 + z^2)(x^2 + u^2)`, the cross terms cancel. Likewise the
/// midpoint factor is `|R|^2 = (1 - z^2/2)^2 + z^2 = 1 + z^4/4` and RK4's
/// `1 - z^6/72 + z^8/576`. Checked every step to 1e-9 relative: the energy is computed from
/// `L - l0` with `L ~ 1.1`, whose rounding (1e-16) is ~1e-15 of the displacement.
#[test]
fn energy_grows_by_the_amplification_factor_every_step() {
    let osc = Oscillator::undamped();
    for (config, z) in
        [(IntegratorConfig::Euler, 0.05_f64), (IntegratorConfig::Midpoint, 0.3), (IntegratorConfig::Rk4, 0.8)]
    {
        let factor = match config {
            IntegratorConfig::Euler => 1.0 + z * z,
            IntegratorConfig::Midpoint => 1.0 + z.powi(4) / 4.0,
            _ => 1.0 - z.powi(6) / 72.0 + z.powi(8) / 576.0,
        };
        let mut sim = osc.sim(config, z);
        let e0 = sim.energy().unwrap().total();
        assert!((e0 - 0.5 * osc.k * osc.a * osc.a).abs() <= 1e-12 * e0);
        let mut prev = e0;
        for n in 1..=100 {
            sim.step().unwrap();
            let e = sim.energy().unwrap().total();
            let ratio = e / prev;
            assert!(
                (ratio / factor - 1.0).abs() <= 1e-9,
                "{}: step {n}: E ratio {ratio}, expected {factor}",
                config.name()
            );
            prev = e;
        }
        eprintln!(
            "{:>16}: E_100 / E_0 = {:.6} (factor^100 = {:.6})",
            config.name(),
            prev / e0,
            factor.powi(100)
        );
    }
}

/// Error at a fixed time `w T = 8` rad (1.27 periods; `sin` and `cos` both far from zero, so
/// neither the phase nor the amplitude error can hide), measured in phase space
/// `sqrt(dx^2 + du^2)`, or in position alone for Verlet, whose stored velocity is a backward
/// difference (first order at `t`).
fn final_error(config: IntegratorConfig, steps: u64) -> f64 {
    let osc = Oscillator::undamped();
    let (w, a) = (osc.omega(), osc.a);
    let wt = 8.0;
    let mut sim = osc.sim(config, wt / steps as f64);
    sim.step_n(steps).unwrap();
    let dx = osc.displacement(&sim) - a * wt.cos();
    let du = sim.state().v[1].x / w + a * wt.sin();
    if matches!(config, IntegratorConfig::Verlet(_)) { dx.abs() } else { dx.hypot(du) }
}

/// Test 4: halving `dt` twice divides the error by `2^p`; the measured `p` of both halvings is
/// within 0.3 of the order. `z = 0.02` at the coarsest step (0.1 for RK4, whose error is
/// otherwise too close to rounding): the next error term is then a relative `O(z w T)` below
/// 0.1, shifting `p` by well under 0.3.
#[test]
fn measured_orders_of_convergence() {
    for config in common::all_integrators() {
        let expected = config.order() as f64;
        let coarse: u64 = if config == IntegratorConfig::Rk4 { 80 } else { 400 };
        let e: Vec<f64> = [1, 2, 4].iter().map(|&s| final_error(config, coarse * s)).collect();
        let p1 = (e[0] / e[1]).log2();
        let p2 = (e[1] / e[2]).log2();
        eprintln!(
            "{:>16}: errors {:.3e} {:.3e} {:.3e}, orders {p1:.3} {p2:.3}",
            config.name(),
            e[0],
            e[1],
            e[2]
        );
        for p in [p1, p2] {
            assert!(
                (p - expected).abs() <= 0.3,
                "{}: measured order {p}, expected {expected}",
                config.name()
            );
        }
    }
    // the declared orders themselves
    let orders: Vec<u32> = common::all_integrators().iter().map(|c| c.order()).collect();
    assert_eq!(orders, [1, 1, 2, 4, 2, 2]);
}

/// Test 5: the damped spring `m x'' = -k x - kd x'` (underdamped, `zeta = kd / (2 sqrt(k m)) =
/// 0.1`) from `x(0) = A`, `x'(0) = 0`:
/// `x(t) = A e^{-zeta w t} (cos(w_d t) + zeta w / w_d sin(w_d t))`,
/// `x'(t) = -A (w^2 / w_d) e^{-zeta w t} sin(w_d t)`, `w_d = w sqrt(1 - zeta^2)`.
/// RK4 at `z = w h = 0.01` over 5 periods: the eigenvalues have modulus `w`, so the global
/// error is at most `A w t z^4 / 120` (before the decay helps), 2.6e-9 A at the end; the
/// bound asserted is twice that, at every step. Dropping the `sin` term alone would be off by
/// up to `zeta A = 1e-2`.
#[test]
fn damped_oscillator_matches_the_closed_form() {
    let zeta = 0.1;
    let base = Oscillator::undamped();
    let osc = Oscillator { kd: 2.0 * zeta * (base.k * base.m).sqrt(), ..base };
    let (w, a, z) = (osc.omega(), osc.a, 0.01_f64);
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let h = z / w;
    let steps = (5.0 * std::f64::consts::TAU / z).round() as u64;
    let mut sim = osc.sim(IntegratorConfig::Rk4, z);
    let mut worst: f64 = 0.0;
    for n in 1..=steps {
        sim.step().unwrap();
        let t = n as f64 * h;
        let env = a * (-zeta * w * t).exp();
        let x = env * ((wd * t).cos() + zeta * w / wd * (wd * t).sin());
        let v = -env * w * w / wd * (wd * t).sin();
        let bound = 2.0 * a * w * t * z.powi(4) / 120.0 + 1e-13;
        let (ex, ev) = ((osc.displacement(&sim) - x).abs(), (sim.state().v[1].x - v).abs());
        assert!(ex <= bound && ev <= w * bound, "step {n}: errors x {ex:e}, v {ev:e}; bound {bound:e}");
        worst = worst.max(ex);
    }
    // it did decay: 5 periods at zeta = 0.1 leave e^{-pi} ~ 4% of the amplitude
    let env = (-zeta * w * steps as f64 * h).exp();
    assert!(osc.displacement(&sim).abs() <= 1.01 * a * env && env < 0.05);
    eprintln!("damped rk4: max |x - exact| = {worst:.3e} (A = {a})");
}
