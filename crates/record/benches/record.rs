//! Recording 200 frames of a 32 x 32 cloth (one step between frames) to an MCAP file, per
//! compression: the writer thread's encoding and compression against the simulation.

use criterion::{Criterion, criterion_group, criterion_main};
use hooke_core::{ClothSpec, IntegratorConfig, ModelBuilder, Simulation};
use hooke_record::{Compression, Draw, Recorder};

fn cloth() -> Simulation {
    let mut b = ModelBuilder::new();
    b.add_cloth(&ClothSpec { rows: 32, cols: 32, ..Default::default() }).expect("a cloth");
    Simulation::new(b.build().expect("a model"), IntegratorConfig::SymplecticEuler, 2e-4)
        .expect("a simulation")
}

fn record(c: &mut Criterion) {
    let path = std::env::temp_dir().join(format!("hooke-record-bench-{}.mcap", std::process::id()));
    let mut group = c.benchmark_group("record_200_frames");
    group.sample_size(10);
    for (name, compression) in
        [("zstd", Compression::Zstd), ("lz4", Compression::Lz4), ("none", Compression::None)]
    {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut sim = cloth();
                let mut rec = Recorder::create(&path, &sim, compression, Draw::DEFAULT).expect("a recorder");
                for _ in 0..200 {
                    sim.step().expect("a step");
                    rec.log(&mut sim, false).expect("a frame");
                }
                rec.finish().expect("a finished file");
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, record);
criterion_main!(benches);
