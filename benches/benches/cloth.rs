//! cloth-N: time per symplectic Euler step of an N x N cloth, and spring updates per second;
//! `forces-N`: the force evaluation alone. Before criterion's runs, the physical limit: for
//! each N the bytes a step must move ([`hooke_benches::step_bytes`]), the bandwidth the
//! measured step achieves with them, and a STREAM-like triad measured in the same run.
//!
//! `cargo bench -p hooke-benches --bench cloth`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hooke_benches::{cloth, step_bytes, triad_bandwidth};
use hooke_core::ForceField;
use nalgebra::Vector3;

const SIZES: [usize; 4] = [64, 128, 256, 512];

/// Median seconds a step of cloth-`n` over batches of steps, for about a second.
fn median_step(n: usize) -> f64 {
    let mut sim = cloth(n);
    let batch = (2_000_000 / sim.model().spring_count()).max(1);
    let mut times = Vec::new();
    let start = std::time::Instant::now();
    while times.len() < 5 || start.elapsed().as_secs_f64() < 1.0 {
        let t = std::time::Instant::now();
        for _ in 0..batch {
            sim.step().expect("stable");
        }
        times.push(t.elapsed().as_secs_f64() / batch as f64);
    }
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn print_limit() {
    // 3 x 16 Mi f64 = 384 MiB: far beyond any cache
    let triad = triad_bandwidth(1 << 24, 10);
    println!(
        "memory limit: STREAM-like triad {:.1} GB/s on {} threads",
        triad * 1e-9,
        rayon::current_num_threads()
    );
    println!(
        "{:>5} {:>9} {:>10} {:>9} {:>9} {:>12} {:>10}",
        "N", "springs", "MB/step", "ms/step", "GB/s", "of triad", "limit ms"
    );
    for n in SIZES {
        let sim = cloth(n);
        let bytes = step_bytes(sim.model().particle_count(), sim.model().spring_count());
        let t = median_step(n);
        println!(
            "{n:>5} {:>9} {:>10.2} {:>9.3} {:>9.2} {:>11.0}% {:>10.3}",
            sim.model().spring_count(),
            bytes * 1e-6,
            t * 1e3,
            bytes / t * 1e-9,
            bytes / t / triad * 100.0,
            bytes / triad * 1e3
        );
    }
}

fn bench_cloth(c: &mut Criterion) {
    // `cargo bench` passes --bench; `cargo test --all-targets` runs each bench once without it
    if std::env::args().any(|a| a == "--bench") {
        print_limit();
    }
    let mut group = c.benchmark_group("cloth");
    group.sample_size(20);
    for n in SIZES {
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
