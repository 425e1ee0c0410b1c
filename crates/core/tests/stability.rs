//! Test 3: stability limits on the one-spring oscillator (pinned end, `z = w h`).
//!
//! The symplectic schemes have `x_{n+1} = (2 - z^2) x_n - x_{n-1}`: bounded for `z < 2`,
//! eigenvalues `-1.88` and `-0.53` at `z = 2.1` (energy x3.5 per step). Their energy
//! `E = k (x^2 + u^2) / 2`, `u = v / w`, is not conserved but each conserves a quadratic
//! form, which bounds `E` exactly (starting at rest from displacement `A`, `E_0 = k A^2 / 2`):
//! - symplectic Euler (`u' = u - z x`, `x' = x + z u'`): `Q = x^2 + u^2 - z x u`, eigenvalues
//!   `1 +- z/2`, `Q_0 = A^2`: `E_0 / (1 + z/2) <= E <= E_0 / (1 - z/2)` (20 `E_0` at `z = 1.9`).
//! - position Verlet: its state `(x_n, (x_n - x_{n-1}) / h)` evolves by symplectic Euler after
//!   the Taylor start, which gives `Q_1 = A^2 (1 - z^2/4)`: `(1 - z/2) E_0 <= E <= (1 + z/2) E_0`.
//! - velocity Verlet: `Q = (1 - z^2/4) x^2 + u^2` with `Q_0 = (1 - z^2/4) A^2`:
//!   `(1 - z^2/4) E_0 <= E <= E_0`.
//!
//! RK4 multiplies the energy by `|R(iz)|^2 = 1 - z^6/72 + z^8/576` per step: 0.52 at
//! `z = 2.7`, 1.42 at `z = 2.9` (limit `2 sqrt 2 = 2.83`).
//!
//! The amplitude stays below `sqrt(20) A = 0.45 l0`, so the free end never reaches the pivot
//! and the spring stays exactly linear in the stable runs.

mod common;

use common::{Oscillator, verlet};
use hooke_core::{Error, IntegratorConfig, Simulation};

/// Energies after each of `steps` steps, or the divergence error.
fn energies(sim: &mut Simulation, steps: u64) -> Result<Vec<f64>, Error> {
    let mut e = Vec::with_capacity(steps as usize);
    for _ in 0..steps {
        sim.step()?;
        e.push(sim.energy().unwrap().total());
    }
    Ok(e)
}

/// Unstable: from a displacement of `1e-4 l0`, the energy passes `1e6 E_0` (the amplitude
/// 0.1 `l0`, still the linear regime) within 2000 steps (or the divergence guard fires).
/// Started small on purpose: once the amplitude passes `l0` the free end swings through the
/// pivot, where the pinned spring (`|f| = k (|x| - l0)`) is no longer linear, and RK4's growth
/// at `z = 2.9` stalls there (about x600 in 2000 steps from `A = 0.1 l0`).
fn assert_unstable(config: IntegratorConfig, z: f64) {
    let osc = Oscillator { a: 1e-4, ..Oscillator::undamped() };
    let mut sim = osc.sim(config, z);
    let e0 = sim.energy().unwrap().total();
    for n in 1..=2000 {
        match sim.step() {
            Ok(_) => {}
            Err(Error::Divergence { step, .. }) => {
                eprintln!("{:>16} at z = {z}: diverged at step {step}", config.name());
                return;
            }
            Err(e) => panic!("{}: unexpected error {e}", config.name()),
        }
        let growth = sim.energy().unwrap().total() / e0;
        if growth > 1e6 {
            eprintln!("{:>16} at z = {z}: energy x{growth:.2e} after {n} steps", config.name());
            return;
        }
    }
    panic!("{} at z = {z}: energy grew by less than 1e6 in 2000 steps", config.name());
}

#[test]
fn symplectic_schemes_are_stable_below_two_and_unstable_above() {
    let osc = Oscillator::undamped();
    let z = 1.9;
    let steps = 20_000;
    for config in [IntegratorConfig::SymplecticEuler, verlet(), IntegratorConfig::VelocityVerlet] {
        let mut sim = osc.sim(config, z);
        let e0 = sim.energy().unwrap().total();
        let (lo, hi) = match config {
            IntegratorConfig::SymplecticEuler => (1.0 / (1.0 + z / 2.0), 1.0 / (1.0 - z / 2.0)),
            IntegratorConfig::Verlet(_) => (1.0 - z / 2.0, 1.0 + z / 2.0),
            _ => (1.0 - z * z / 4.0, 1.0),
        };
        let e = energies(&mut sim, steps).unwrap();
        let (min, max) = e.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        eprintln!(
            "{:>16} at z = {z}: E / E0 in [{:.5}, {:.5}], invariant bounds [{lo:.5}, {hi:.5}]",
            config.name(),
            min / e0,
            max / e0
        );
        // bounded by the invariant (to rounding) ...
        assert!(
            min >= lo * e0 * (1.0 - 1e-9) && max <= hi * e0 * (1.0 + 1e-9),
            "{}: energy left its bounds",
            config.name()
        );
        // ... which the orbit fills (the rotation angle, acos(1 - z^2/2) = 2.50 rad, is not a
        // rational multiple of pi, so 20000 steps come close to both extremes), and which
        // does not drift: the second half reaches the same maximum as the first
        assert!(max >= 0.99 * hi * e0 && min <= 1.01 * lo * e0, "{}: bounds not approached", config.name());
        let half = |r: std::ops::Range<usize>| e[r].iter().cloned().fold(0.0, f64::max);
        let (m1, m2) = (half(0..steps as usize / 2), half(steps as usize / 2..steps as usize));
        assert!((m2 / m1 - 1.0).abs() < 1e-3, "{}: max energy drifts: {m1} then {m2}", config.name());
    }
    for config in [IntegratorConfig::SymplecticEuler, verlet(), IntegratorConfig::VelocityVerlet] {
        assert_unstable(config, 2.1);
    }
}

#[test]
fn rk4_is_stable_below_two_sqrt_two_and_unstable_above() {
    let osc = Oscillator::undamped();
    let z: f64 = 2.7;
    let factor = 1.0 - z.powi(6) / 72.0 + z.powi(8) / 576.0;
    assert!(factor < 1.0);
    let mut sim = osc.sim(IntegratorConfig::Rk4, z);
    let e0 = sim.energy().unwrap().total();
    let e = energies(&mut sim, 2000).unwrap();
    // the first steps shrink by exactly |R|^2 (later the energy reaches the rounding floor)
    let mut prev = e0;
    for (n, &en) in e.iter().take(10).enumerate() {
        assert!((en / prev / factor - 1.0).abs() < 1e-9, "step {}: ratio {}", n + 1, en / prev);
        prev = en;
    }
    assert!(e.iter().all(|&en| en <= e0), "RK4 at z = 2.7 gained energy");
    assert!(*e.last().unwrap() < 1e-20 * e0);
    eprintln!("rk4 at z = {z}: energy factor {factor:.4} per step");
    // just past the limit 2 sqrt 2 = 2.83: unstable
    assert_unstable(IntegratorConfig::Rk4, 2.9);
}

/// The documented limits agree: `critical_dt` is `2 / w` for this spring, and the simulation
/// flags exactly the steps past it (times `sqrt 2` for RK4).
#[test]
fn critical_dt_matches_the_measured_limits() {
    let osc = Oscillator::undamped();
    let w = osc.omega();
    let sim = osc.sim(IntegratorConfig::SymplecticEuler, 1.9);
    assert!((sim.critical_dt() - 2.0 / w).abs() <= 1e-15 * (2.0 / w));
    assert!(!sim.dt_exceeds_critical());
    assert!(osc.sim(IntegratorConfig::SymplecticEuler, 2.1).dt_exceeds_critical());
    assert!(!osc.sim(IntegratorConfig::Rk4, 2.7).dt_exceeds_critical());
    assert!(osc.sim(IntegratorConfig::Rk4, 2.9).dt_exceeds_critical());
}
