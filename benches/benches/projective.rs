//! Projective dynamics on the curtain of Liu et al. 2013: the 81 x 81 cloth (6 561
//! particles) at h = 1/30 s, 10 iterations a frame, with and without Chebyshev acceleration;
//! the symbolic analysis and the numeric factorisation of `M + h D + h^2 L` on their own.
//!
//! `cargo bench -p hooke-benches --bench projective`

use criterion::{Criterion, criterion_group, criterion_main};
use hooke_core::{
    Acceleration, ClothSpec, IntegratorConfig, Model, ModelBuilder, ProjectiveDynamics, ProjectiveOptions,
    Simulation,
};

fn curtain() -> Model {
    let mut b = ModelBuilder::new();
    let spec = ClothSpec { rows: 81, cols: 81, stiffness: 1e3, damping: 0.1, ..Default::default() };
    let body = b.add_cloth(&spec).expect("valid cloth");
    b.fix(body.particles[0] as usize).expect("corner");
    b.fix(body.particles[80] as usize).expect("corner");
    b.build().expect("valid")
}

fn bench_projective(c: &mut Criterion) {
    let mut group = c.benchmark_group("projective-cloth-81");
    group.sample_size(10);
    let model = curtain();
    for acceleration in [Acceleration::Chebyshev, Acceleration::None] {
        let options = ProjectiveOptions { iterations: 10, acceleration, rho: None };
        let mut sim =
            Simulation::new(model.clone(), IntegratorConfig::ProjectiveDynamics(options), 1.0 / 30.0)
                .expect("valid");
        sim.step().expect("stepped"); // the factorisation
        group.bench_function(format!("frame-10-iterations-{}", acceleration.name()), |b| {
            b.iter(|| sim.step().expect("stepped"))
        });
    }
    group.bench_function("setup (layout + symbolic analysis)", |b| {
        b.iter(|| ProjectiveDynamics::new(&model, ProjectiveOptions::default()).expect("valid"))
    });
    let mut pd = ProjectiveDynamics::new(&model, ProjectiveOptions::default()).expect("valid");
    group.bench_function("prefactor (numeric Cholesky)", |b| {
        b.iter(|| pd.refactor(&model, 1.0 / 30.0).expect("SPD"))
    });
    group.finish();
}

criterion_group!(benches, bench_projective);
criterion_main!(benches);
