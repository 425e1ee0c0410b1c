//! cloth-N: time per symplectic Euler step of an N x N cloth, and spring updates per second;
//! `forces-N`: the force evaluation alone.
//!
//! `cargo bench -p hooke-benches --bench cloth`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hooke_benches::cloth;
use hooke_core::ForceField;
use nalgebra::Vector3;

fn bench_cloth(c: &mut Criterion) {
    let mut group = c.benchmark_group("cloth");
    group.sample_size(20);
    for n in [64usize, 128, 256, 512] {
        let mut sim = cloth(n);
        group.throughput(Throughput::Elements(sim.model().spring_count() as u64));
        group.bench_function(format!("step-{n}"), |b| b.iter(|| sim.step().expect("stable")));
        let model = sim.model().clone();
        let state = sim.state().clone();
        let mut forces = ForceField::new(&model);
        let mut f = vec![Vector3::zeros(); model.particle_count()];
        group.bench_function(format!("forces-{n}"), |b| {
            b.iter(|| forces.eval(&model, &state.x, &state.v, &mut f))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_cloth);
criterion_main!(benches);
