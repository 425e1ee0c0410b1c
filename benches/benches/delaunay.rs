//! delaunay-N: time to tetrahedralise N uniform random points in the unit cube (its 8 corners
//! included), and points per second; `lattice-N`: a jittered N-point lattice, the kind of
//! Steiner points the tetrahedraliser feeds it; `grid-N`: an exact integer lattice, where most
//! in-sphere tests are exact ties and take the predicates' slow exact path.
//!
//! `cargo bench -p hooke-benches --bench delaunay`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hooke_core::mesh::delaunay::delaunay;
use nalgebra::Vector3;

/// A xorshift64 stream of uniform numbers in [0, 1): the same points every run.
fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed.max(1);
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn random_points(n: usize) -> Vec<Vector3<f64>> {
    let mut u = uniform(0x2545_F491_4F6C_DD1D);
    let mut points: Vec<Vector3<f64>> =
        (0..8).map(|k| Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64)).collect();
    while points.len() < n {
        points.push(Vector3::new(u(), u(), u()));
    }
    points
}

/// A side^3 lattice of spacing 1, each point moved by up to 0.1 along each axis.
fn jittered_lattice(side: usize) -> Vec<Vector3<f64>> {
    let mut u = uniform(0x9E37_79B9_7F4A_7C15);
    let mut points = Vec::with_capacity(side * side * side);
    for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                let jitter = Vector3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 0.2;
                points.push(Vector3::new(i as f64, j as f64, k as f64) + jitter);
            }
        }
    }
    points
}

fn bench_delaunay(c: &mut Criterion) {
    let mut group = c.benchmark_group("delaunay");
    group.sample_size(10);
    for n in [10_000usize, 100_000] {
        let points = random_points(n);
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("random-{n}"), |b| b.iter(|| delaunay(&points).expect("valid points")));
    }
    let points = jittered_lattice(46);
    group.throughput(Throughput::Elements(points.len() as u64));
    group.bench_function(format!("lattice-{}", points.len()), |b| {
        b.iter(|| delaunay(&points).expect("valid points"))
    });
    let grid: Vec<Vector3<f64>> = (0..30 * 30 * 30)
        .map(|k| Vector3::new((k % 30) as f64, (k / 30 % 30) as f64, (k / 900) as f64))
        .collect();
    group.throughput(Throughput::Elements(grid.len() as u64));
    group.bench_function(format!("grid-{}", grid.len()), |b| {
        b.iter(|| delaunay(&grid).expect("valid points"))
    });
    group.finish();
}

criterion_group!(benches, bench_delaunay);
criterion_main!(benches);
