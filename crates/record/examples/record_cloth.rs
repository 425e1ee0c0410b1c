//! Records a second of a 24 x 24 cloth pinned at two corners to `cloth.mcap` (or the path
//! given as the first argument), drawing its surface, springs and particles; open the file in
//! Foxglove (the 3D panel shows `/hooke/scene`, a plot `/hooke/energy`).
//!
//! `cargo run --release -p hooke-record --example record_cloth [out.mcap]`

use std::path::PathBuf;

use hooke_core::{ClothSpec, IntegratorConfig, ModelBuilder, Simulation};
use hooke_record::{Compression, Draw, Recorder};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "cloth.mcap".into()));
    let (rows, cols) = (24, 24);
    let mut b = ModelBuilder::new();
    b.add_cloth(&ClothSpec { rows, cols, origin: [0.0, 1.5, 0.0], ..Default::default() })?;
    b.fix(0)?;
    b.fix(cols - 1)?;
    let mut sim = Simulation::new(b.build()?, IntegratorConfig::SymplecticEuler, 2e-4)?;
    let draw = Draw::from_names(&["surfaces", "springs", "particles"])?;
    let mut rec = Recorder::create(&path, &sim, Compression::Zstd, draw)?;
    rec.log(&mut sim, true)?;
    for _ in 0..200 {
        for _ in 0..25 {
            sim.step()?;
        }
        rec.log(&mut sim, false)?;
    }
    rec.finish()?;
    println!("{}: {} frames", path.display(), rec.frames());
    Ok(())
}
