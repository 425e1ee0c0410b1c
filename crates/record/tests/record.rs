//! Recording a small cloth and reading it back: exact positions, truncated files, corrupt
//! bytes, and what `draw` puts in the scene.

use std::path::{Path, PathBuf};

use foxglove::Decode;
use foxglove::schemas::SceneUpdate;
use hooke_core::{ClothSpec, IntegratorConfig, ModelBuilder, Simulation};
use hooke_record::{Compression, Draw, Error, Recorder, read};

/// An 8 x 8 cloth pinned along its first row, stepped by symplectic Euler.
fn cloth() -> Simulation {
    let mut b = ModelBuilder::new();
    b.add_cloth(&ClothSpec { rows: 8, cols: 8, ..Default::default() }).unwrap();
    for i in 0..8 {
        b.fix(i).unwrap();
    }
    Simulation::new(b.build().unwrap(), IntegratorConfig::SymplecticEuler, 1e-3).unwrap()
}

/// A fresh path in the system's temporary folder.
fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hooke-record-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Records `frames` frames of `sim`, `every` steps apart; returns the positions logged.
fn record(
    path: &Path,
    sim: &mut Simulation,
    compression: Compression,
    draw: Draw,
    frames: usize,
) -> Vec<Vec<f64>> {
    let mut rec = Recorder::create(path, sim, compression, draw).unwrap();
    let mut logged = Vec::new();
    for _ in 0..frames {
        for _ in 0..5 {
            sim.step().unwrap();
        }
        rec.log(sim, false).unwrap();
        logged.push(sim.state().x.iter().flat_map(|p| [p.x, p.y, p.z]).collect());
    }
    rec.finish().unwrap();
    logged
}

#[test]
fn round_trip_is_bitwise_for_every_compression() {
    for (k, compression) in [Compression::Zstd, Compression::Lz4, Compression::None].into_iter().enumerate() {
        let path = temp(&format!("round_trip{k}.mcap"));
        let mut sim = cloth();
        let logged = record(&path, &mut sim, compression, Draw::DEFAULT, 40);
        let r = read(&path).unwrap();
        assert_eq!(r.truncated, None);
        assert_eq!(r.positions.len(), logged.len());
        for (a, b) in r.positions.iter().zip(&logged) {
            assert!(a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
        assert_eq!(r.times.len(), 40);
        assert_eq!(r.energy["total"].len(), 40);
        assert_eq!(r.metadata["hooke"]["particle_count"], "64");
        assert_eq!(r.message_counts["/tf"], 40);
        assert!(r.message_counts["/hooke/scene"] >= 1);
    }
}

#[test]
fn a_truncated_file_reads_up_to_its_last_complete_chunk_with_a_warning() {
    let path = temp("truncated.mcap");
    let mut sim = cloth();
    let logged = record(&path, &mut sim, Compression::None, Draw::DEFAULT, 400);
    let bytes = std::fs::read(&path).unwrap();
    let cut = temp("truncated_cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let r = read(&cut).unwrap();
    let why = r.truncated.as_deref().expect("a warning");
    assert!(why.contains("truncated"), "{why}");
    assert!(!r.positions.is_empty() && r.positions.len() < logged.len(), "{}", r.positions.len());
    for (a, b) in r.positions.iter().zip(&logged) {
        assert!(a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits()));
    }
}

#[test]
fn a_flipped_byte_is_an_error_not_a_panic() {
    let path = temp("flipped.mcap");
    let mut sim = cloth();
    record(&path, &mut sim, Compression::Zstd, Draw::DEFAULT, 20);
    let bytes = std::fs::read(&path).unwrap();
    let mut errors = 0;
    // bytes inside the data section (past the header) and some in the summary
    for at in (16..bytes.len() - 8).step_by(bytes.len() / 37) {
        let mut bad = bytes.clone();
        bad[at] ^= 0x5a;
        let flipped = temp("flipped_bad.mcap");
        std::fs::write(&flipped, &bad).unwrap();
        match read(&flipped) {
            Err(Error::Invalid { reason, .. }) => {
                assert!(!reason.is_empty());
                errors += 1;
            }
            Err(e) => panic!("byte {at}: {e}"),
            Ok(_) => {} // a byte the reader does not check (in a skipped index record)
        }
    }
    assert!(errors > 0);
}

#[test]
fn a_second_recorder_on_an_open_file_is_refused() {
    let path = temp("twice.mcap");
    let sim = cloth();
    let first = Recorder::create(&path, &sim, Compression::None, Draw::DEFAULT).unwrap();
    let e = Recorder::create(&path, &sim, Compression::None, Draw::DEFAULT).err().unwrap().to_string();
    assert!(e.contains("another Recorder"), "{e}");
    drop(first);
    assert!(Recorder::create(&path, &sim, Compression::None, Draw::DEFAULT).is_ok());
}

/// The line lists of every scene update in the file at `path`.
fn scene_line_lists(path: &Path) -> Vec<(usize, usize)> {
    let bytes = std::fs::read(path).unwrap();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/hooke/scene" {
            let update = SceneUpdate::decode(&m.data[..]).unwrap();
            for l in update.entities.iter().flat_map(|e| &e.lines) {
                out.push((l.points.len(), l.indices.len()));
            }
        }
    }
    out
}

#[test]
fn draw_springs_writes_every_spring_as_a_line_list() {
    let path = temp("springs.mcap");
    let mut sim = cloth();
    let springs = sim.model().spring_count();
    record(&path, &mut sim, Compression::Zstd, Draw::from_names(&["springs"]).unwrap(), 3);
    let lines = scene_line_lists(&path);
    assert!(!lines.is_empty());
    for (points, indices) in lines {
        assert_eq!(points, 64);
        assert_eq!(indices, 2 * springs);
    }
    // the default draws a cloth by its surface: no line list
    let path = temp("default.mcap");
    record(&path, &mut cloth(), Compression::Zstd, Draw::DEFAULT, 3);
    assert!(scene_line_lists(&path).is_empty());
}
