//! Teschner's table on this machine, and the cost of the penetration depth.
//!
//! - `hash/T`: ms per frame of the spatial hash (pass 1 + pass 2, with validation) on a
//!   scene of about T tets: jittered 5 x 5 x 5 cube-grid bodies (750 tets, 216 vertices each,
//!   3.5 tets per vertex as in Teschner's scenes) overlapping their neighbours.
//! - `cell/F`: the 20k scene with the cell size F times the average edge length.
//! - `table/F`: the 20k scene with a table of the smallest prime `>= F x` the vertex count.
//! - `tet_pairs/T`: the hashed exact tet-tet pairs.
//! - `depth/T`: the penetration depth stage alone (given the hits): throughput = colliding
//!   points per second.
//!
//! `cargo bench -p hooke-benches --bench collide`

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hooke_collide::hash::{average_edge_length, next_prime};
use hooke_collide::scenes::{SceneBuilder, overlapping_grids};
use hooke_collide::{Config, Penetration, SpatialHash, tet_pairs};

/// (label, bodies) of about 1k, 4k, 10k, 20k and 50k tets.
const SCENES: [(&str, usize); 5] = [("1k", 2), ("4k", 5), ("10k", 13), ("20k", 27), ("50k", 67)];

fn scene(bodies: usize) -> SceneBuilder {
    overlapping_grids(bodies, 5, 0.1, 42)
}

fn bench_collide(c: &mut Criterion) {
    let mut group = c.benchmark_group("collide");
    group.sample_size(20).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    let cfg = Config::default();
    for (label, bodies) in SCENES {
        let s = scene(bodies);
        let b = s.bodies();
        let mut hash = SpatialHash::new();
        let hits = hash.detect(&b, &cfg).unwrap();
        eprintln!(
            "scene {label}: {} tets, {} vertices, {} colliding points",
            b.tets.len(),
            b.positions.len(),
            hits.len()
        );
        group.throughput(Throughput::Elements(b.tets.len() as u64));
        group.bench_function(format!("hash/{label}"), |bch| bch.iter(|| hash.detect(&b, &cfg).unwrap()));
        if bodies <= 27 {
            let pairs = tet_pairs(&b, &cfg).unwrap().len();
            eprintln!("scene {label}: {pairs} intersecting tet pairs");
            group.bench_function(format!("tet_pairs/{label}"), |bch| {
                bch.iter(|| tet_pairs(&b, &cfg).unwrap())
            });
        }
        let mut depth = Penetration::try_new(b.tets, b.tet_body, b.vertex_body).unwrap();
        group.throughput(Throughput::Elements(hits.len() as u64));
        group.bench_function(format!("depth/{label}"), |bch| bch.iter(|| depth.compute(&b, &hits).unwrap()));
    }
    let s = scene(27);
    let b = s.bodies();
    let edge = average_edge_length(b.positions, b.tets);
    group.throughput(Throughput::Elements(b.tets.len() as u64));
    for f in [0.5, 1.0, 2.0] {
        let cfg = Config { cell_size: Some(f * edge), ..Default::default() };
        let mut hash = SpatialHash::new();
        group.bench_function(format!("cell/{f}"), |bch| bch.iter(|| hash.detect(&b, &cfg).unwrap()));
    }
    for f in [1, 2, 4] {
        let cfg = Config { table_size: Some(next_prime(f * b.positions.len())), ..Default::default() };
        let mut hash = SpatialHash::new();
        group.bench_function(format!("table/{f}"), |bch| bch.iter(|| hash.detect(&b, &cfg).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, bench_collide);
criterion_main!(benches);
