//! Forces: springs with dampers, gravity, anchors and obstacle penalties, summed per particle
//! (seed part 3; their Jacobians, parts 7 and 8).
//!
//! - [`spring`], [`gravity`], [`obstacle`]: pure per-element kernels and their energies.
//! - [`field`]: [`ForceField`], the loop over elements, parallel and bit-for-bit deterministic,
//!   with the [`external`] forces ([`ExternalForce`](external::ExternalForce): contacts from
//!   outside core) added after the internal ones.
//! - [`drag`]: the mouse spring of the interactive viewer, an external force.
//! - [`energy`](mod@energy): [`Energy`] and [`energy()`], the energies of a state.
//! - [`jacobian`]: `K = df/dx` and `D = df/dv` as 3x3 blocks, exact or as implicit Euler's system.

pub mod drag;
pub mod energy;
pub mod external;
pub mod field;
pub mod gravity;
pub mod jacobian;
pub mod obstacle;
pub mod spring;

pub use crate::parallel::CHUNK;
pub use energy::{Energy, energy};
pub use field::ForceField;
