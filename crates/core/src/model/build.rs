//! [`ModelBuilder::build`]: validates the builder's arrays once more as a whole and freezes
//! them into a [`Model`] (inverse masses, fixed particles at rest).

use nalgebra::Vector3;

use super::{Model, ModelBuilder, SpringLaw};
use crate::error::{Error, Result, non_negative};
use crate::state::State;

impl ModelBuilder {
    /// Validates everything and returns the immutable model.
    pub fn build(&self) -> Result<Model> {
        let n = self.masses.len();
        for (i, &m) in self.masses.iter().enumerate() {
            if !(m.is_finite() && m > 0.0) {
                return Err(Error::InvalidParticle {
                    particle: i,
                    reason: format!("mass must be finite and > 0, got {m}"),
                });
            }
        }
        for (s, ends) in self.springs.ends.iter().enumerate() {
            let bad = |reason| Error::InvalidSpring { spring: s, reason };
            for &e in ends {
                if e as usize >= n {
                    return Err(Error::IndexOutOfRange { what: "particle", index: e as usize, len: n });
                }
            }
            if ends[0] == ends[1] {
                return Err(bad(format!("both ends are particle {}", ends[0])));
            }
            non_negative(self.springs.stiffness[s], "stiffness").map_err(bad)?;
            non_negative(self.springs.damping[s], "damping").map_err(bad)?;
            let rest = self.springs.rest_length[s];
            non_negative(rest, "rest length").map_err(bad)?;
            if self.law == SpringLaw::Strain && rest == 0.0 {
                return Err(bad("rest length must be > 0 under the strain law (it divides by l0)".into()));
            }
        }
        let inv_masses =
            self.masses.iter().zip(&self.fixed).map(|(&m, &f)| if f { 0.0 } else { 1.0 / m }).collect();
        let mut v = self.velocities.clone();
        for (vi, &f) in v.iter_mut().zip(&self.fixed) {
            if f {
                *vi = Vector3::zeros();
            }
        }
        Ok(Model {
            masses: self.masses.clone(),
            inv_masses,
            fixed: self.fixed.clone(),
            springs: self.springs.clone(),
            law: self.law,
            anchors: self.anchors.clone(),
            gravity: self.gravity,
            obstacles: self.obstacles.clone(),
            constraints: self.constraints.clone(),
            bodies: self.bodies.clone(),
            collisions: self.collisions,
            obstacle_meshes: self.obstacle_meshes.clone(),
            initial: State::new(self.positions.clone(), v),
        })
    }
}
