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
