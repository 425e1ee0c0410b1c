//! Verlet's constraint projection (seed part 6): a rigid pendulum (test 7) and an
//! inextensible string, the `max` distance constraint (test 8).

mod common;

use common::verlet;
use hooke_core::{
    DistanceKind, Error, IntegratorConfig, ModelBuilder, Projection, Simulation, VerletOptions,
};
use nalgebra::Vector3;

/// Complete elliptic integral of the first kind `K(k)` by the arithmetic-geometric mean.
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    while (a - b).abs() > 1e-16 * a {
        (a, b) = (0.5 * (a + b), (a * b).sqrt());
    }
    std::f64::consts::PI / (2.0 * a)
}

/// A bob of mass 0.7 on a rigid rod of length `L = 1` (an `equal` constraint to a pinned
/// pivot, no springs), gravity (0, -9.81, 0), released from rest at `theta0`.
struct Pendulum {
    l: f64,
    g: f64,
    theta0: f64,
}

/// What a run of the pendulum measured.
struct Swing {
    /// Mean period from the first to the last zero crossing of `x` [s].
    period: f64,
    /// Zero crossings of `x` (linearly interpolated) [s].
    crossings: Vec<f64>,
    /// Amplitude (asin of the largest `x / L`) over the last full period.
    final_amplitude: f64,
    /// Largest `| |x_bob - x_pivot| - L |` after any step [m].
    worst_length: f64,
}

impl Pendulum {
    const PIVOT: usize = 0;
    const BOB: usize = 1;

    fn new() -> Self {
        Self { l: 1.0, g: 9.81, theta0: 0.2 }
    }

    /// The exact period `4 sqrt(L/g) K(sin(theta0/2))`.
    fn exact_period(&self) -> f64 {
        4.0 * (self.l / self.g).sqrt() * elliptic_k((0.5 * self.theta0).sin())
    }

    /// Runs `periods` (approximately) at step `h`, checking the rod length after every step.
    fn swing(&self, h: f64, periods: f64, projection: Projection) -> Swing {
        let (l, theta0) = (self.l, self.theta0);
        let mut b = ModelBuilder::new();
        b.set_gravity([0.0, -self.g, 0.0]).unwrap();
        let pivot = b.add_particle([0.0; 3], 1.0, [0.0; 3]).unwrap();
        let bob = b.add_particle([l * theta0.sin(), -l * theta0.cos(), 0.0], 0.7, [0.0; 3]).unwrap();
        assert_eq!((pivot, bob), (Self::PIVOT, Self::BOB));
        b.fix(pivot).unwrap();
        b.add_distance_constraint(pivot, bob, None, DistanceKind::Equal).unwrap();
        let model = b.build().unwrap();
        assert_eq!(model.spring_count(), 0);
        assert!((model.constraints()[0].length - l).abs() < 1e-15);

        let t_exact = self.exact_period();
        let steps = (periods * t_exact / h) as u64;
        let last_period_from = steps - (t_exact / h) as u64;
        let options = VerletOptions { projection, ..VerletOptions::default() };
        let mut sim = Simulation::new(model, IntegratorConfig::Verlet(options), h).unwrap();
        let (mut crossings, mut worst_length, mut max_x) = (Vec::new(), 0.0f64, 0.0f64);
        let mut prev = (sim.state().t, sim.state().x[bob].x);
        for n in 1..=steps {
            let stats = sim.step().unwrap();
            let s = sim.state();
            assert_eq!(s.x[pivot], Vector3::zeros(), "the pivot moved");
            assert_eq!(s.x[bob].z, 0.0, "the bob left the plane of the swing");
            let dev = ((s.x[bob] - s.x[pivot]).norm() - l).abs();
            assert!(dev <= 1e-9, "step {n}: rod length off by {dev:e}");
            assert!(
                stats.constraint_error <= 1e-9,
                "step {n}: reported violation {:e}",
                stats.constraint_error
            );
            worst_length = worst_length.max(dev);
            let x = s.x[bob].x;
            if (prev.1 > 0.0) != (x > 0.0) {
                crossings.push(prev.0 + (s.t - prev.0) * prev.1 / (prev.1 - x));
            }
            if n >= last_period_from {
                max_x = max_x.max(x);
            }
            prev = (s.t, x);
        }
        let k = crossings.len();
        assert!(k >= 3, "{crossings:?}");
        // successive crossings are half a period apart
        let period = 2.0 * (crossings[k - 1] - crossings[0]) / (k - 1) as f64;
        Swing { period, crossings, final_amplitude: (max_x / l).asin(), worst_length }
    }
}

/// Test 7 at `h = 1e-3` over 10.3 periods (21 zero crossings, the first at `T/4`).
///
/// - The projection moves only the bob (the pivot has `w = 0`) straight onto the circle, so
///   the rod length is `L` to rounding (1e-15) after every step: asserted to 1e-9.
/// - The mean period is compared with `2 pi sqrt(L/g) (1 + theta0^2 / 16)` to 1e-3, which
///   resolves the amplitude correction `theta0^2 / 16 = 2.5e-3` (the small-angle period is
///   asserted to miss by more than 1e-3). Budget: series truncation `11 theta0^4 / 3072 =
///   5.7e-6`; Verlet's phase error `(w h)^2 / 24 = 4e-7`; interpolating the crossings
///   (`x'' ~ sin(theta) = 0` there, so `x` is nearly linear) below that; and the projection's
///   first-order drag (see the ignored test below): it lowers the amplitude by 10% over the run,
///   which shortens the period by up to `(theta0^2 / 16) (1 - 0.9^2) = 4.7e-4` at the end,
///   2.4e-4 on average (measured: -2.4e-4). Total under 3e-4.
#[test]
fn verlet_rigid_pendulum_keeps_its_length_and_period() {
    let p = Pendulum::new();
    let swing = p.swing(1e-3, 10.3, Projection::Seed);
    let small_angle = std::f64::consts::TAU * (p.l / p.g).sqrt();
    let t_series = small_angle * (1.0 + p.theta0 * p.theta0 / 16.0);
    let t_exact = p.exact_period();
    let rel_series = swing.period / t_series - 1.0;
    eprintln!(
        "pendulum h=1e-3: period {:.8} s; series {t_series:.8} (rel {rel_series:.2e}); exact {t_exact:.8} \
         (rel {:.2e}); small-angle {small_angle:.8}; amplitude {:.5} -> {:.5}; max |len - L| = {:.1e}",
        swing.period,
        swing.period / t_exact - 1.0,
        p.theta0,
        swing.final_amplitude,
        swing.worst_length
    );
    assert_eq!(swing.crossings.len(), 21, "{:?}", swing.crossings);
    assert!(rel_series.abs() <= 1e-3, "period {} vs series {t_series}", swing.period);
    assert!((swing.period / small_angle - 1.0).abs() > 1e-3, "the amplitude correction is not resolved");
}

/// Verlet is a second-order scheme, and with the constraint force applied along the rod at
/// the start of the step ([`Projection::Shake`]) the pendulum keeps its amplitude to `O(h^2)`:
/// a reference implementation of that variant loses 1.4e-7 of the amplitude over 10 periods
/// at `h = 1e-3`. Asserted: amplitude loss below 1e-4 (the sampled maximum itself is only
/// good to `(w h)^2 / 8 = 1e-6`), the period equal to the exact elliptic one to 1e-5
/// (Verlet's phase error is 4e-7), and the first zero crossing at `T/4` to 1e-5.
///
/// The seed's projection ([`Projection::Seed`]) fails all three: it loses 9.6%
/// of the amplitude in 10 periods at `h = 1e-3` and about half as much at `h = 5e-4` (first
/// order), the drag `gamma v` with `gamma = g h / L` that correcting along the predicted rod
/// direction amounts to; the last assertion pins that down, so the two rules stay distinct.
#[test]
fn verlet_rigid_pendulum_keeps_its_amplitude_to_second_order() {
    let p = Pendulum::new();
    for h in [1e-3, 5e-4] {
        let swing = p.swing(h, 10.3, Projection::Shake);
        let loss = 1.0 - swing.final_amplitude / p.theta0;
        let rel = swing.period / p.exact_period() - 1.0;
        eprintln!("pendulum h={h:e}: amplitude loss {loss:.3e}, period rel. error {rel:.2e}");
        assert!(loss.abs() <= 1e-4, "h = {h}: amplitude lost {loss:e} of itself");
        // a drag `gamma v` delays the first crossing by `gamma / (2 w^2)` (5e-4 s here)
        let first = swing.crossings[0] / (0.25 * p.exact_period()) - 1.0;
        assert!(first.abs() <= 1e-5, "h = {h}: first crossing off by {first:e} of T/4");
        assert!(rel.abs() <= 1e-5, "h = {h}: period off by {rel:e}");
    }
    // the seed's rule: a first-order drag, halving with h
    let loss = |h| 1.0 - p.swing(h, 10.3, Projection::Seed).final_amplitude / p.theta0;
    let (l1, l2) = (loss(1e-3), loss(5e-4));
    eprintln!("seed projection: amplitude loss {l1:.3e} at h=1e-3, {l2:.3e} at h=5e-4");
    assert!(l1 > 0.05 && (l1 / l2 - 2.0).abs() < 0.3, "seed rule: {l1:e}, {l2:e}");
}

/// `"verlet"` by name, `VerletOptions::default()` and `Projection::default()` are one
/// integrator: SHAKE. A rigid pendulum stepped 3000 times by the integrator built from the name
/// and by one built with SHAKE spelt out ends at the same bits, and the seed's rule does not.
#[test]
fn verlet_by_name_and_by_default_options_is_shake() {
    assert_eq!(VerletOptions::default().projection, Projection::Shake);
    assert_eq!(Projection::default(), Projection::Shake);
    let by_name = IntegratorConfig::from_name("verlet").unwrap();
    assert_eq!(by_name, IntegratorConfig::Verlet(VerletOptions::default()));
    let run = |config: IntegratorConfig| {
        let mut b = ModelBuilder::new();
        let pivot = b.add_particle([0.0; 3], 1.0, [0.0; 3]).unwrap();
        let bob = b.add_particle([0.6, -0.8, 0.0], 1.0, [0.0; 3]).unwrap();
        b.fix(pivot).unwrap();
        b.add_distance_constraint(pivot, bob, None, DistanceKind::Equal).unwrap();
        let mut sim = Simulation::new(b.build().unwrap(), config, 1e-3).unwrap();
        sim.step_n(3000).unwrap();
        sim.state().x[bob]
    };
    let shake = run(IntegratorConfig::Verlet(VerletOptions {
        projection: Projection::Shake,
        ..VerletOptions::default()
    }));
    let seed = run(IntegratorConfig::Verlet(VerletOptions {
        projection: Projection::Seed,
        ..VerletOptions::default()
    }));
    assert_eq!(run(by_name), shake);
    assert_ne!(shake, seed, "the two rules should differ on a swinging rod");
}

/// Distance constraints are a Verlet feature: the other integrators refuse such a model.
#[test]
fn only_verlet_accepts_constraints() {
    let mut b = ModelBuilder::new();
    let i = b.add_particle([0.0; 3], 1.0, [0.0; 3]).unwrap();
    let j = b.add_particle([1.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
    b.add_distance_constraint(i, j, None, DistanceKind::Max).unwrap();
    let model = b.build().unwrap();
    for config in common::all_integrators() {
        let r = Simulation::new(model.clone(), config, 1e-3);
        if matches!(config, IntegratorConfig::Verlet(_)) {
            assert!(r.is_ok());
        } else {
            assert!(matches!(r, Err(Error::Unsupported(_))), "{}: {r:?}", config.name());
        }
    }
}

/// Test 8: two free particles (masses 1 and 3, no gravity) joined by a `max` constraint of
/// length 1, first approaching (they pass each other, offset in y), then separating.
///
/// - While the free motion keeps them within the limit, the constraint must not act at all:
///   positions and velocities are bit-identical to a run without the constraint.
/// - Afterwards the distance never exceeds the limit (1e-9; one projection of a single
///   constraint is exact to rounding).
/// - The projection moves the ends in shares of their inverse masses, so it leaves the centre
///   of mass in place: it keeps its free, uniform motion, to 1e-10 over 1000 steps of
///   rounding (1e-16 per operation on positions of order 1; a mass-blind projection would be
///   off by `O(0.1)`).
#[test]
fn max_constraint_never_pushes_and_never_stretches() {
    let length = 1.0;
    let masses = [1.0, 3.0];
    let x0 = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.4, 0.1, 0.0)];
    let v0 = [Vector3::new(0.15, 0.0, 0.02), Vector3::new(-0.05, 0.0, 0.0)];
    let build = |constrained: bool| {
        let mut b = ModelBuilder::new();
        b.set_gravity([0.0; 3]).unwrap();
        for k in 0..2 {
            let (x, v) = (x0[k], v0[k]);
            b.add_particle([x.x, x.y, x.z], masses[k], [v.x, v.y, v.z]).unwrap();
        }
        if constrained {
            b.add_distance_constraint(0, 1, Some(length), DistanceKind::Max).unwrap();
        }
        Simulation::new(b.build().unwrap(), verlet(), 0.01).unwrap()
    };
    let (mut free, mut tied) = (build(false), build(true));
    let mtot = masses[0] + masses[1];
    let cm = |x: &[Vector3<f64>]| (x[0] * masses[0] + x[1] * masses[1]) / mtot;
    let (cm0, vcm) = (cm(&x0), (v0[0] * masses[0] + v0[1] * masses[1]) / mtot);
    let (mut min_dist, mut reached) = (f64::INFINITY, None);
    for n in 1..=1000u64 {
        free.step().unwrap();
        tied.step().unwrap();
        let (xf, xt) = (&free.state().x, &tied.state().x);
        let d_free = (xf[1] - xf[0]).norm();
        let d_tied = (xt[1] - xt[0]).norm();
        min_dist = min_dist.min(d_tied);
        if reached.is_none() && d_free > length {
            reached = Some(n);
        }
        if reached.is_none() {
            assert_eq!(
                free.state(),
                tied.state(),
                "step {n}: the slack constraint acted (distance {d_tied})"
            );
        }
        assert!(d_tied <= length + 1e-9, "step {n}: distance {d_tied} exceeds the limit");
        let drift = (cm(xt) - (cm0 + vcm * tied.state().t)).norm();
        assert!(drift <= 1e-10, "step {n}: centre of mass off its free motion by {drift:e}");
    }
    let reached = reached.expect("the particles never reached the limit");
    eprintln!("max constraint: closest approach {min_dist:.4}, taut from step {reached}");
    // they did come close first (the constraint stayed slack far below its length) and the
    // string then held them: the tied pair ends taut while the free pair is far apart
    assert!(min_dist < 0.2 && reached > 100);
    let (xf, xt) = (&free.state().x, &tied.state().x);
    assert!((xf[1] - xf[0]).norm() > 1.5 * length);
    assert!(((xt[1] - xt[0]).norm() - length).abs() < 1e-6);
}
