//! Implicit Euler: Jacobians against finite differences, statics, stiffness, momentum, the
//! two solvers against each other, and the order of convergence.

mod common;

use common::{Lcg, Oscillator};
use hooke_core::{
    ClothSpec, Error, ImplicitOptions, IntegratorConfig, LinearSolver, Model, ModelBuilder, Preconditioner,
    Simulation, SpringLaw,
};
use nalgebra::{DMatrix, Vector3};

fn implicit(solver: LinearSolver, tolerance: f64) -> IntegratorConfig {
    IntegratorConfig::ImplicitEuler(ImplicitOptions {
        solver,
        tolerance,
        max_iterations: 2000,
        ..Default::default()
    })
}

fn dense(t: &hooke_core::forces::jacobian::Triplets, n: usize) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(n, n);
    for ((&r, &c), &v) in t.rows.iter().zip(&t.cols).zip(&t.values) {
        m[(r, c)] += v;
    }
    m
}

/// A random network with stretched and compressed springs, anchors, obstacles and friction.
fn network(law: SpringLaw, seed: u64) -> (Model, Vec<Vector3<f64>>) {
    let mut rng = Lcg::new(seed);
    let mut b = ModelBuilder::new().with_spring_law(law);
    let n = 12;
    for _ in 0..n {
        let x = rng.vec3(0.5);
        b.add_particle([x.x, x.y, x.z], rng.uniform(0.5, 2.0), [0.0; 3]).unwrap();
    }
    for s in 0..30 {
        let (i, j) = (rng.index(n), rng.index(n));
        if i == j {
            continue;
        }
        let len = (b.position(j).unwrap() - b.position(i).unwrap()).norm();
        let rest = len * if s % 2 == 0 { 0.7 } else { 1.4 };
        b.add_spring(i, j, rng.uniform(10.0, 100.0), rng.uniform(0.0, 2.0), Some(rest)).unwrap();
    }
    b.add_anchor(3, Some([0.1, 0.2, 0.3]), 40.0, 1.5).unwrap();
    b.add_plane([0.0, -0.2, 0.0], [0.1, 1.0, 0.0], 2e3, 3.0, 0.4).unwrap();
    b.add_sphere([0.2, 0.1, 0.0], 0.35, 1e3, 2.0, 0.3).unwrap();
    b.fix(5).unwrap();
    let v = (0..n).map(|_| rng.vec3(0.7)).collect();
    (b.build().unwrap(), v)
}

/// `K` and `D` of `Simulation::jacobians` equal central differences of `Simulation::forces`,
/// for both laws, stretched and compressed springs, anchors and obstacles with friction.
#[test]
fn jacobians_match_finite_differences_of_the_forces() {
    for (law, seed) in [(SpringLaw::Linear, 1), (SpringLaw::Strain, 2), (SpringLaw::Linear, 3)] {
        let (model, v) = network(law, seed);
        let n = model.particle_count();
        let mut sim = Simulation::new(model, IntegratorConfig::Rk4, 1e-3).unwrap();
        sim.set_velocities(&v).unwrap();
        let (kt, dt) = sim.jacobians().unwrap();
        let (k, d) = (dense(&kt, 3 * n), dense(&dt, 3 * n));
        let x0 = sim.state().x.clone();
        let v0 = sim.state().v.clone();
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for col in 0..3 * n {
            let (p, c) = (col / 3, col % 3);
            for (which, base, matrix) in [(0, &x0, &k), (1, &v0, &d)] {
                let mut probe = |delta: f64| {
                    let mut y = base.clone();
                    y[p][c] += delta;
                    if which == 0 {
                        sim.set_positions(&y).unwrap()
                    } else {
                        sim.set_velocities(&y).unwrap()
                    }
                    let f = sim.forces().unwrap();
                    sim.set_positions(&x0).unwrap();
                    sim.set_velocities(&v0).unwrap();
                    f
                };
                let (fp, fm) = (probe(h), probe(-h));
                if which == 1 && sim.model().fixed()[p] {
                    continue; // a pinned particle's velocity is always zero
                }
                for row in 0..3 * n {
                    let fd = (fp[row / 3][row % 3] - fm[row / 3][row % 3]) / (2.0 * h);
                    let err = (fd - matrix[(row, col)]).abs() / (1.0 + matrix[(row, col)].abs());
                    worst = worst.max(err);
                    assert!(
                        err < 1e-5,
                        "{law:?}: {} ({row}, {col}) = {} vs FD {fd}",
                        ["K", "D"][which],
                        matrix[(row, col)]
                    );
                }
            }
        }
        eprintln!("{law:?} seed {seed}: worst relative FD mismatch {worst:.1e}");
    }
}

/// Without dampers, velocities or obstacles, `K` is symmetric and every block column sums to
/// zero (internal forces: momentum is conserved by the linearised step too).
#[test]
fn stiffness_is_symmetric_and_its_columns_sum_to_zero() {
    let mut rng = Lcg::new(9);
    let mut b = ModelBuilder::new();
    b.set_gravity([0.0; 3]).unwrap();
    for _ in 0..10 {
        let x = rng.vec3(1.0);
        b.add_particle([x.x, x.y, x.z], 1.0, [0.0; 3]).unwrap();
    }
    for s in 0..25 {
        let (i, j) = (s % 10, (s * 7 + 3) % 10);
        if i != j {
            let len = (b.position(j).unwrap() - b.position(i).unwrap()).norm();
            b.add_spring(i, j, 50.0, 0.0, Some(len * rng.uniform(0.6, 1.4))).unwrap();
        }
    }
    let mut sim = Simulation::new(b.build().unwrap(), IntegratorConfig::Rk4, 1e-3).unwrap();
    let k = dense(&sim.jacobians().unwrap().0, 30);
    assert!((&k - k.transpose()).amax() < 1e-12);
    for col in 0..30 {
        for c in 0..3 {
            let sum: f64 = (0..10).map(|p| k[(3 * p + c, col)]).sum();
            assert!(sum.abs() < 1e-10, "column {col}: {sum}");
        }
    }
}

/// A chain hanging from a pinned top reaches the exact static extensions
/// `(weight below the spring) / k` with both solvers.
#[test]
fn hanging_chain_reaches_the_exact_static_extensions() {
    let (n, m, k, g, l0) = (10usize, 0.1, 1e3, 9.81, 0.1);
    for (solver, pre) in [
        (LinearSolver::Cg, Preconditioner::BlockJacobi),
        (LinearSolver::Cg, Preconditioner::Multigrid),
        (LinearSolver::Cholesky, Preconditioner::BlockJacobi),
    ] {
        let mut b = ModelBuilder::new();
        b.set_gravity([0.0, -g, 0.0]).unwrap();
        for p in 0..=n {
            b.add_particle([0.0, -(p as f64) * l0, 0.0], m, [0.0; 3]).unwrap();
        }
        for p in 0..n {
            b.add_spring(p, p + 1, k, 2.0, Some(l0)).unwrap();
        }
        b.fix(0).unwrap();
        let config = IntegratorConfig::ImplicitEuler(ImplicitOptions {
            solver,
            preconditioner: pre,
            tolerance: 1e-13,
            max_iterations: 2000,
            ..Default::default()
        });
        let mut sim = Simulation::new(b.build().unwrap(), config, 1.0 / 60.0).unwrap();
        sim.step_n(600).unwrap();
        let x = &sim.state().x;
        for s in 0..n {
            let weight_below = (n - s) as f64 * m * g;
            let ext = (x[s] - x[s + 1]).norm() - l0;
            let exact = weight_below / k;
            assert!((ext / exact - 1.0).abs() <= 1e-6, "{solver:?} {pre:?} spring {s}: {ext} vs {exact}");
        }
    }
}

/// k = 1e6, m = 0.01 at 60 Hz (w h = 167): implicit Euler stays bounded and never gains
/// energy; symplectic Euler at the same step diverges.
#[test]
fn stiff_spring_at_60_hz_is_stable_only_implicitly() {
    let osc = Oscillator { m: 0.01, k: 1e6, kd: 0.0, l0: 1.0, a: 0.1 };
    let h = 1.0 / 60.0;
    for solver in [LinearSolver::Cg, LinearSolver::Cholesky] {
        let mut sim = Simulation::new(osc.model(), implicit(solver, 1e-12), h).unwrap();
        let mut e = sim.energy().unwrap().total();
        for step in 0..300 {
            sim.step().unwrap();
            let e1 = sim.energy().unwrap().total();
            assert!(e1 <= e * (1.0 + 1e-12), "{solver:?} step {step}: energy rose from {e} to {e1}");
            assert!(osc.displacement(&sim).abs() <= osc.a);
            e = e1;
        }
    }
    let mut sim = Simulation::new(osc.model(), IntegratorConfig::SymplecticEuler, h).unwrap();
    let err = sim.step_n(300).unwrap_err();
    assert!(matches!(err, Error::Divergence { .. }), "{err}");
}

/// A free random network conserves linear momentum under implicit Euler.
#[test]
fn free_network_conserves_momentum() {
    let mut rng = Lcg::new(4);
    let mut b = ModelBuilder::new();
    b.set_gravity([0.0; 3]).unwrap();
    for _ in 0..30 {
        let x = rng.vec3(1.0);
        b.add_particle([x.x, x.y, x.z], rng.uniform(0.5, 2.0), [0.0; 3]).unwrap();
    }
    for s in 0..90 {
        let (i, j) = (rng.index(30), (s + 1 + rng.index(5)) % 30);
        if i != j {
            let len = (b.position(j).unwrap() - b.position(i).unwrap()).norm();
            b.add_spring(
                i,
                j,
                rng.uniform(100.0, 1e4),
                rng.uniform(0.0, 5.0),
                Some(len * rng.uniform(0.8, 1.2)),
            )
            .unwrap();
        }
    }
    let v: Vec<_> = (0..30).map(|_| rng.vec3(1.0)).collect();
    for solver in [LinearSolver::Cg, LinearSolver::Cholesky] {
        let mut sim = Simulation::new(b.build().unwrap(), implicit(solver, 1e-14), 1.0 / 60.0).unwrap();
        sim.set_velocities(&v).unwrap();
        let p0 = sim.momentum();
        sim.step_n(50).unwrap();
        let drift = (sim.momentum() - p0).norm() / p0.norm();
        assert!(drift < 1e-10, "{solver:?}: momentum drifted by {drift:e}");
    }
}

fn cloth(n: usize, stiffness: f64) -> Model {
    let mut b = ModelBuilder::new();
    let body =
        b.add_cloth(&ClothSpec { rows: n, cols: n, stiffness, damping: 1.0, ..Default::default() }).unwrap();
    b.fix(body.particles[0] as usize).unwrap();
    b.fix(body.particles[n - 1] as usize).unwrap();
    b.add_sphere([0.5, 0.5, 0.6], 0.3, 1e4, 10.0, 0.2).unwrap();
    b.build().unwrap()
}

/// Conjugate gradients (each preconditioner) and Cholesky give the same trajectory.
#[test]
fn cg_and_cholesky_agree() {
    let model = cloth(12, 1e4);
    let run = |solver, preconditioner| {
        let config = IntegratorConfig::ImplicitEuler(ImplicitOptions {
            solver,
            preconditioner,
            tolerance: 1e-14,
            max_iterations: 5000,
            ..Default::default()
        });
        let mut sim = Simulation::new(model.clone(), config, 1.0 / 60.0).unwrap();
        sim.step_n(40).unwrap();
        (sim.state().x.clone(), *sim.last_step())
    };
    let (xc, stats) = run(LinearSolver::Cholesky, Preconditioner::None);
    assert!(stats.residual < 1e-12, "{stats:?}");
    for pre in
        [Preconditioner::None, Preconditioner::Jacobi, Preconditioner::BlockJacobi, Preconditioner::Multigrid]
    {
        let (xg, s) = run(LinearSolver::Cg, pre);
        let diff = xg.iter().zip(&xc).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
        assert!(diff < 1e-8, "{pre:?}: {diff:e}");
        assert!(s.iterations > 0 && s.residual <= 1e-14, "{pre:?}: {s:?}");
    }
}

/// A 40 x 40 cloth (a multigrid of three levels), 30 steps: at tolerance 1e-8 conjugate
/// gradients with multigrid take under a tenth of block Jacobi's iterations and give the same
/// bits on one, two and three threads; at 1e-13 they stay within 1e-8 of Cholesky.
#[test]
fn multigrid_agrees_with_cholesky_in_few_iterations_on_any_thread_count() {
    let model = cloth(40, 1e4);
    let run = |solver, preconditioner, threads, tolerance| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let config = IntegratorConfig::ImplicitEuler(ImplicitOptions {
                solver,
                preconditioner,
                tolerance,
                max_iterations: 5000,
                ..Default::default()
            });
            let mut sim = Simulation::new(model.clone(), config, 1.0 / 60.0).unwrap();
            let iterations: u32 = (0..30).map(|_| sim.step().unwrap().iterations).sum();
            (sim.state().clone(), iterations)
        })
    };
    let (xc, _) = run(LinearSolver::Cholesky, Preconditioner::None, 1, 1e-8);
    let (tight, _) = run(LinearSolver::Cg, Preconditioner::Multigrid, 1, 1e-13);
    let diff = tight.x.iter().zip(&xc.x).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    let (mg, mg_iterations) = run(LinearSolver::Cg, Preconditioner::Multigrid, 1, 1e-8);
    let (_, bj_iterations) = run(LinearSolver::Cg, Preconditioner::BlockJacobi, 1, 1e-8);
    eprintln!(
        "30 steps: multigrid {mg_iterations} iterations, block Jacobi {bj_iterations}; |x - x_cholesky| {diff:.1e}"
    );
    assert!(diff < 1e-8, "{diff:e}");
    assert!(mg_iterations * 10 < bj_iterations, "{mg_iterations} vs {bj_iterations}");
    for threads in [2, 3] {
        let (other, it) = run(LinearSolver::Cg, Preconditioner::Multigrid, threads, 1e-8);
        assert_eq!(it, mg_iterations);
        assert!(other.x == mg.x && other.v == mg.v, "{threads} threads differ from 1");
    }
}

/// Halving dt halves the error on a smooth problem: order 1.
#[test]
fn converges_with_order_one() {
    let osc = Oscillator { m: 1.0, k: 100.0, kd: 0.5, l0: 1.0, a: 0.1 };
    let t_end = 1.0;
    let exact = {
        let w0 = osc.omega();
        let zeta = osc.kd / (2.0 * (osc.k * osc.m).sqrt());
        let wd = w0 * (1.0 - zeta * zeta).sqrt();
        osc.a * (-zeta * w0 * t_end).exp() * ((wd * t_end).cos() + zeta * w0 / wd * (wd * t_end).sin())
    };
    let err = |steps: u64| {
        let mut sim =
            Simulation::new(osc.model(), implicit(LinearSolver::Cholesky, 1e-12), t_end / steps as f64)
                .unwrap();
        sim.step_n(steps).unwrap();
        (osc.displacement(&sim) - exact).abs()
    };
    let (e1, e2, e3) = (err(2000), err(4000), err(8000));
    let (o1, o2) = ((e1 / e2).log2(), (e2 / e3).log2());
    eprintln!("implicit Euler errors {e1:.3e} {e2:.3e} {e3:.3e}: orders {o1:.3} {o2:.3}");
    assert!((o1 - 1.0).abs() < 0.1 && (o2 - 1.0).abs() < 0.1, "orders {o1} {o2}");
}

/// Extra Newton iterations solve the nonlinear backward Euler equations: the residual
/// `M (v1 - v0) - h f(x0 + h v1, v1)` falls quadratically. The scene keeps every spring in
/// tension and has no dampers or obstacles, so the system matrix is the exact Jacobian.
#[test]
fn newton_iterations_converge_to_backward_euler() {
    let (n, m, k, l0) = (8usize, 0.05, 2e3, 0.1);
    let mut b = ModelBuilder::new();
    for p in 0..=n {
        // stretched to twice the rest length, swinging sideways
        b.add_particle([0.0, -(p as f64) * 2.0 * l0, 0.0], m, [0.3 * p as f64, 0.0, 0.1]).unwrap();
    }
    for p in 0..n {
        b.add_spring(p, p + 1, k, 0.0, Some(l0)).unwrap();
    }
    b.fix(0).unwrap();
    let model = b.build().unwrap();
    let h = 1.0 / 30.0;
    let residual = |iterations: u32| {
        let config = IntegratorConfig::ImplicitEuler(ImplicitOptions {
            solver: LinearSolver::Cholesky,
            newton_iterations: iterations,
            ..Default::default()
        });
        let mut sim = Simulation::new(model.clone(), config, h).unwrap();
        let v0 = sim.state().v.clone();
        sim.step().unwrap();
        let v1 = sim.state().v.clone();
        let f = sim.forces().unwrap(); // at (x0 + h v1, v1)
        (1..v1.len()).map(|i| ((v1[i] - v0[i]) * m - f[i] * h).norm()).fold(0.0, f64::max)
    };
    let r: Vec<f64> = (1..=4).map(residual).collect();
    eprintln!("backward Euler residual after 1..4 Newton iterations: {r:?}");
    assert!(r[1] < 0.1 * r[0] && r[2] < 0.1 * r[1] && r[3] < 1e-10, "{r:?}");
}

/// Without the clamp, a strongly compressed spring makes `M - h^2 K` indefinite at a big step:
/// Cholesky says so; with the clamp (the default) the same step works.
#[test]
fn unclamped_compression_is_reported_not_solved_wrongly() {
    let mut b = ModelBuilder::new();
    b.set_gravity([0.0; 3]).unwrap();
    b.add_particle([0.0; 3], 1.0, [0.0; 3]).unwrap();
    b.add_particle([0.5, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
    b.add_spring(0, 1, 1e4, 0.0, Some(1.0)).unwrap();
    let model = b.build().unwrap();
    let opts = |clamp_compression| {
        IntegratorConfig::ImplicitEuler(ImplicitOptions {
            solver: LinearSolver::Cholesky,
            clamp_compression,
            ..Default::default()
        })
    };
    let mut sim = Simulation::new(model.clone(), opts(false), 0.1).unwrap();
    let before = sim.state().clone();
    let err = sim.step().unwrap_err();
    assert!(matches!(err, Error::NotPositiveDefinite { .. }), "{err}");
    assert!(err.to_string().contains("clamp_compression"), "{err}");
    assert_eq!(sim.state(), &before, "a failed step must not change the state");
    let mut sim = Simulation::new(model, opts(true), 0.1).unwrap();
    sim.step_n(10).unwrap();
}

#[test]
fn bad_options_are_rejected() {
    let model = Oscillator::undamped().model();
    for (opts, msg) in [
        (
            ImplicitOptions { tolerance: 0.0, ..Default::default() },
            "invalid tolerance: must be finite and > 0, got 0",
        ),
        (
            ImplicitOptions { max_iterations: 0, ..Default::default() },
            "invalid max_iterations: must be >= 1, got 0",
        ),
        (
            ImplicitOptions { newton_iterations: 0, ..Default::default() },
            "invalid newton_iterations: must be >= 1, got 0",
        ),
    ] {
        let err = Simulation::new(model.clone(), IntegratorConfig::ImplicitEuler(opts), 1e-2).unwrap_err();
        assert_eq!(err.to_string(), msg);
    }
}
