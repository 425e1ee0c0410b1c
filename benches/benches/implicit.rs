//! Implicit Euler on the 81 x 81 cloth at 60 Hz: one step with each solver (conjugate
//! gradients with multigrid, the default, and with block Jacobi; sparse Cholesky).
//!
//! `cargo bench -p hooke-benches --bench implicit`

use criterion::{Criterion, criterion_group, criterion_main};
use hooke_core::{
    ClothSpec, ImplicitOptions, IntegratorConfig, LinearSolver, ModelBuilder, Preconditioner, Simulation,
};

fn cloth(n: usize, solver: LinearSolver, preconditioner: Preconditioner) -> Simulation {
    let mut b = ModelBuilder::new();
    let spec = ClothSpec { rows: n, cols: n, stiffness: 1e4, damping: 0.1, ..Default::default() };
    let body = b.add_cloth(&spec).expect("valid cloth");
    b.fix(body.particles[0] as usize).expect("corner");
    b.fix(body.particles[n - 1] as usize).expect("corner");
    let options = ImplicitOptions { solver, preconditioner, ..Default::default() };
    Simulation::new(b.build().expect("valid"), IntegratorConfig::ImplicitEuler(options), 1.0 / 60.0)
        .expect("valid")
}

fn bench_implicit(c: &mut Criterion) {
    let mut group = c.benchmark_group("implicit-cloth-81");
    group.sample_size(10);
    for (solver, pre) in [
        (LinearSolver::Cg, Preconditioner::Multigrid),
        (LinearSolver::Cholesky, Preconditioner::Multigrid),
        (LinearSolver::Cg, Preconditioner::BlockJacobi),
    ] {
        let mut sim = cloth(81, solver, pre);
        let name = match solver {
            LinearSolver::Cg => format!("step-cg-{}", pre.name()),
            LinearSolver::Cholesky => "step-cholesky".to_string(),
        };
        group.bench_function(name, |b| b.iter(|| sim.step().expect("solved")));
    }
    group.bench_function("setup-cholesky (pattern + symbolic)", |b| {
        b.iter(|| cloth(81, LinearSolver::Cholesky, Preconditioner::Multigrid))
    });
    group.bench_function("setup-cg-multigrid (pattern + aggregates)", |b| {
        b.iter(|| cloth(81, LinearSolver::Cg, Preconditioner::Multigrid))
    });
    group.finish();
}

criterion_group!(benches, bench_implicit);
criterion_main!(benches);
