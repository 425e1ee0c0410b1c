//! Shared scenes of hooke's benchmarks (`benches/benches/*.rs`, `benches/*.py`).

use hooke_core::{ClothSpec, IntegratorConfig, ModelBuilder, Simulation};

/// Spring stiffness of the benchmark cloth [N/m]: stable under symplectic Euler at
/// dt = 1e-4 s up to N = 512 (1 kg spread over N^2 particles).
pub const CLOTH_STIFFNESS: f64 = 50.0;

/// cloth-N: an N x N grid, 1 m sheet of 1 kg, structural, shear and bend springs, two corners
/// pinned, gravity, symplectic Euler at dt = 1e-4 s.
pub fn cloth(n: usize) -> Simulation {
    let mut b = ModelBuilder::new();
    let spec = ClothSpec {
        rows: n,
        cols: n,
        size: [1.0, 1.0],
        origin: [0.0, 1.0, 0.0],
        mass: 1.0,
        stiffness: CLOTH_STIFFNESS,
        damping: 0.0,
        ..Default::default()
    };
    let body = b.add_cloth(&spec).expect("valid cloth");
    b.fix(body.particles[0] as usize).expect("corner");
    b.fix(body.particles[n - 1] as usize).expect("corner");
    Simulation::new(b.build().expect("valid model"), IntegratorConfig::SymplecticEuler, 1e-4)
        .expect("valid dt")
}

/// The bytes a step of a one-stage explicit integrator must move at least: each particle's
/// position and velocity read and the next ones written (4 x 24 bytes) and each spring's two
/// indices and rest length read (16 bytes); materials, masses and the force scratch, which a
/// kernel may keep in cache or in registers, are not counted.
pub fn step_bytes(particles: usize, springs: usize) -> f64 {
    (particles * 4 * 24 + springs * 16) as f64
}

/// A STREAM-like triad `a = b + s c` over three arrays of `len` f64 on rayon's threads (in
/// chunks of 64 Ki elements): the best of `repeats` runs in bytes per second, counting 24
/// bytes an element as STREAM does (the write-allocate read of `a` not counted).
pub fn triad_bandwidth(len: usize, repeats: usize) -> f64 {
    use rayon::prelude::*;
    let b = vec![1.0f64; len];
    let c = vec![2.0f64; len];
    let mut a = vec![0.0f64; len];
    let s = std::hint::black_box(3.0);
    let mut best = f64::INFINITY;
    for _ in 0..repeats.max(1) {
        let t = std::time::Instant::now();
        a.par_chunks_mut(1 << 16).zip(b.par_chunks(1 << 16)).zip(c.par_chunks(1 << 16)).for_each(
            |((a, b), c)| {
                for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
                    *a = b + s * c;
                }
            },
        );
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(&a);
    }
    24.0 * len as f64 / best
}
