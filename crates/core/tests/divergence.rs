//! Test 10: the divergence guard. A stiff spring (`k = 1e6 N/m`, `m = 1 kg`, `w = 1000 /s`)
//! stepped at `dt = 0.1 s` (`w h = 100`, fifty times the critical step) grows by about 100
//! per step until it overflows (~150 steps). The failing step must be reported as
//! `Error::Divergence` naming that step, the time before it and the free end (not the pinned
//! pivot, whose `0 * inf` velocity is only a symptom, nor the idle particle), and the
//! simulation must keep the last finite state, bit for bit.

mod common;

use hooke_core::{Error, IntegratorConfig, ModelBuilder, Simulation};

/// Particle 0 idle and free, 1 the pinned pivot, 2 the free end of the stiff spring.
fn stiff_sim(config: IntegratorConfig) -> Simulation {
    let mut b = ModelBuilder::new();
    b.set_gravity([0.0; 3]).unwrap();
    b.add_particle([-5.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
    let pivot = b.add_particle([0.0; 3], 1.0, [0.0; 3]).unwrap();
    let end = b.add_particle([1.1, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
    b.add_spring(pivot, end, 1e6, 0.0, Some(1.0)).unwrap();
    b.fix(pivot).unwrap();
    Simulation::new(b.build().unwrap(), config, 0.1).unwrap()
}

#[test]
fn divergence_is_reported_and_the_last_finite_state_kept() {
    for config in common::all_integrators() {
        let mut sim = stiff_sim(config);
        let critical = sim.critical_dt();
        assert!((critical - 2e-3).abs() < 1e-15, "critical dt {critical}");
        assert!(sim.dt_exceeds_critical());
        let mut ok_steps = 0u64;
        let err = loop {
            let before = sim.state().clone();
            match sim.step() {
                Ok(_) => {
                    ok_steps += 1;
                    assert!(ok_steps < 1000, "{}: did not diverge", config.name());
                }
                Err(e) => {
                    // the failed step changed nothing
                    assert_eq!(sim.state(), &before, "{}: state changed by the failed step", config.name());
                    let bits = |s: &hooke_core::State| -> Vec<u64> {
                        s.x.iter()
                            .chain(&s.v)
                            .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
                            .collect()
                    };
                    assert_eq!(bits(sim.state()), bits(&before));
                    assert_eq!(sim.steps(), ok_steps);
                    assert!(
                        sim.state().x.iter().chain(&sim.state().v).all(|p| p.iter().all(|c| c.is_finite()))
                    );
                    break e;
                }
            }
        };
        match &err {
            Error::Divergence { step, time, particle, quantity, critical_dt } => {
                assert_eq!(*step, ok_steps + 1, "{}", config.name());
                assert_eq!(time.to_bits(), sim.state().t.to_bits());
                assert!((*time - 0.1 * ok_steps as f64).abs() < 1e-9);
                assert_eq!(*particle, 2, "{}: blamed particle {particle} ({quantity})", config.name());
                assert!(*quantity == "position" || *quantity == "velocity");
                assert_eq!(*critical_dt, critical * config.stability_factor());
            }
            e => panic!("{}: expected Divergence, got {e:?}", config.name()),
        }
        let msg = err.to_string();
        assert!(msg.contains(&format!("step {}", ok_steps + 1)) && msg.contains("particle 2"), "{msg}");
        eprintln!("{:>16}: {msg}", config.name());
        // the kept state is a real state: the pivot never moved, the idle particle is where it was
        assert_eq!(sim.state().x[1], nalgebra::Vector3::zeros());
        assert_eq!(sim.state().v[1], nalgebra::Vector3::zeros());
        assert_eq!(sim.state().x[0], nalgebra::Vector3::new(-5.0, 0.0, 0.0));
        // stepping again from it fails the same way (nothing half-updated was kept)
        let again = sim.step().unwrap_err();
        assert_eq!(again, err, "{}", config.name());
    }
}
