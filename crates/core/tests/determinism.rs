//! Test 9: results do not depend on the number of threads. The force loop cuts particles
//! into chunks of a fixed size and sums every particle's forces in a fixed order, so an
//! 80 x 80 cloth (6400 particles, 4 chunks: the parallel path) must give the same bits on
//! 1, 2 and 3 threads, with every integrator.

use hooke_core::{ClothSpec, ForceField, IntegratorConfig, ModelBuilder, Simulation, State, VerletOptions};

/// An 80 x 80 cloth at y = 1 pinned at the two corners of row 0, draped on a sphere that
/// already cuts through it (contacts from the first step, with damping and friction, until
/// the penalty has pushed the cloth out).
fn cloth_model() -> hooke_core::Model {
    let mut b = ModelBuilder::new();
    let spec = ClothSpec { rows: 80, cols: 80, ..Default::default() };
    let body = b.add_cloth(&spec).unwrap();
    b.fix(body.particles[0] as usize).unwrap();
    b.fix(body.particles[spec.cols - 1] as usize).unwrap();
    b.add_sphere([0.5, 0.7, 0.5], 0.35, 1e3, 1.0, 0.3).unwrap();
    b.build().unwrap()
}

/// 50 steps at half the critical step in a pool of `threads` threads: the final state and
/// the number of particles in contact after each step.
fn run(config: IntegratorConfig, threads: usize) -> (State, Vec<u32>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let model = cloth_model();
        let probe = Simulation::new(model.clone(), config, 1.0).unwrap();
        let dt = 0.5 * probe.critical_dt();
        let mut sim = Simulation::new(model, config, dt).unwrap();
        let contacts = (0..50).map(|_| sim.step().unwrap().contacts).collect();
        (sim.state().clone(), contacts)
    })
}

fn same_bits(a: &State, b: &State) -> bool {
    let bits = |s: &State| -> Vec<u64> {
        s.x.iter().chain(&s.v).flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>()).collect()
    };
    a.t.to_bits() == b.t.to_bits() && bits(a) == bits(b)
}

#[test]
fn cloth_is_bit_identical_on_one_two_and_three_threads() {
    let model = cloth_model();
    assert_eq!(model.particle_count(), 6400);
    assert!(ForceField::new(&model).is_parallel(), "the model must exercise the parallel force loop");
    let initial = model.initial_state();
    let configs = [
        IntegratorConfig::SymplecticEuler,
        IntegratorConfig::Rk4,
        IntegratorConfig::Verlet(VerletOptions::default()),
        IntegratorConfig::VelocityVerlet,
    ];
    for config in configs {
        let (one, contacts) = run(config, 1);
        // the run did something: particles moved, none diverged, the sphere is in contact
        assert!(one.x.iter().zip(&initial.x).filter(|(a, b)| a != b).count() > 6000, "{}", config.name());
        assert!(one.x.iter().chain(&one.v).all(|p| p.iter().all(|c| c.is_finite())));
        assert!(contacts[0] > 0, "{}: contacts {contacts:?}", config.name());
        for threads in [2, 3] {
            let (other, c) = run(config, threads);
            assert!(same_bits(&one, &other), "{}: {threads} threads differ from 1", config.name());
            assert_eq!(c, contacts);
        }
        eprintln!(
            "{:>16}: 1, 2, 3 threads bit-identical (contacts {} .. {})",
            config.name(),
            contacts[0],
            contacts[49]
        );
    }
}
