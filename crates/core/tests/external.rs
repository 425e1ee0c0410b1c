//! The ExternalForce hook: a force supplied from outside core must act exactly like the same
//! force built in, in every integrator (explicit stages, fused updates, implicit diagonals).

use hooke_core::{ExternalForce, ExternalStats, IntegratorConfig, Model, ModelBuilder, Result, Simulation};
use nalgebra::{Matrix3, Vector3};

/// A zero-length spring of stiffness `k` from every particle to the origin.
#[derive(Debug)]
struct ToOrigin {
    k: f64,
    begun: u32,
}

impl ExternalForce for ToOrigin {
    fn begin_step(&mut self, _model: &Model, _x: &[Vector3<f64>], _v: &[Vector3<f64>]) -> Result<()> {
        self.begun += 1;
        Ok(())
    }
    fn add_forces(&self, x: &[Vector3<f64>], _v: &[Vector3<f64>], f: &mut [Vector3<f64>]) {
        for (fi, xi) in f.iter_mut().zip(x) {
            *fi -= self.k * xi;
        }
    }
    fn add_jacobian_diagonals(
        &self,
        _x: &[Vector3<f64>],
        _v: &[Vector3<f64>],
        k: &mut [Matrix3<f64>],
        _d: &mut [Matrix3<f64>],
    ) {
        for b in k {
            *b -= Matrix3::identity() * self.k;
        }
    }
    fn energy(&self, x: &[Vector3<f64>]) -> f64 {
        x.iter().map(|xi| 0.5 * self.k * xi.norm_squared()).sum()
    }
    fn stats(&self) -> ExternalStats {
        ExternalStats { contacts: self.begun, seconds: 0.0 }
    }
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

fn model(anchored: bool, k: f64) -> Model {
    let mut b = ModelBuilder::new();
    b.set_gravity([0.0, -9.81, 0.0]).unwrap();
    let a = b.add_particle([0.3, 0.1, -0.2], 0.5, [0.0, 1.0, 0.0]).unwrap();
    let c = b.add_particle([0.5, -0.2, 0.1], 0.7, [0.2, 0.0, 0.0]).unwrap();
    b.add_spring(a, c, 50.0, 0.3, None).unwrap();
    if anchored {
        b.add_anchor(a, Some([0.0; 3]), k, 0.0).unwrap();
        b.add_anchor(c, Some([0.0; 3]), k, 0.0).unwrap();
    }
    b.build().unwrap()
}

#[test]
fn an_external_force_acts_like_the_same_built_in_force_in_every_integrator() {
    let k = 20.0;
    let configs = [
        IntegratorConfig::from_name("euler").unwrap(),
        IntegratorConfig::from_name("symplectic_euler").unwrap(),
        IntegratorConfig::from_name("midpoint").unwrap(),
        IntegratorConfig::from_name("rk4").unwrap(),
        IntegratorConfig::from_name("verlet").unwrap(),
        IntegratorConfig::from_name("velocity_verlet").unwrap(),
        IntegratorConfig::from_name("implicit_euler").unwrap(),
    ];
    for config in configs {
        let mut built_in = Simulation::new(model(true, k), config, 1e-3).unwrap();
        let mut external = Simulation::new(model(false, k), config, 1e-3).unwrap();
        external.add_external_force(Box::new(ToOrigin { k, begun: 0 }));
        built_in.step_n(500).unwrap();
        external.step_n(500).unwrap();
        for (a, b) in built_in.state().x.iter().zip(&external.state().x) {
            assert!((a - b).norm() < 1e-9, "{}: {a:?} vs {b:?}", config.name());
        }
        assert!(
            (built_in.energy().unwrap().total() - external.energy().unwrap().total()).abs() < 1e-9,
            "{}",
            config.name()
        );
        // refreshed once per step
        assert_eq!(external.last_step().contacts, 500, "{}", config.name());
    }
}
