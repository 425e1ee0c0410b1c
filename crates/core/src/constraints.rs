//! Position constraints projected after a Verlet step (seed part 6), with the options of
//! that projection: [`VerletOptions`] and the direction rule [`Projection`]; [`project`] does
//! the Gauss-Seidel sweeps, [`max_violation`] measures what is left.
//!
//! With [`Projection::Shake`] the correction runs along the particles' difference at the
//! start of the step instead, `d_old`, by the amount that makes the length exact: with
//! `d~` the predicted difference, `mu` solves `|d~ + mu d_old| = l0` (the root nearest 0),
//! and the ends move by `w_i / (w_i + w_j) mu d_old` and `w_j / (w_i + w_j) mu d_old`.
//!
//! A distance constraint between `x1` and `x2` with target `l0` moves both ends along
//! `r12 = (x2 - x1) / |x2 - x1|` to remove the error `e = |x2 - x1| - l0`, in shares of their
//! inverse masses: `x1 += w1 / (w1 + w2) e r12`, `x2 -= w2 / (w1 + w2) e r12` (equal masses:
//! half each, as on the slide; a pinned particle has `w = 0` and does not move). A `max`
//! constraint only acts when `e > 0`. Obstacles are non-penetration constraints: a particle
//! inside is moved to the closest surface point. Several constraints on one particle are
//! resolved by Gauss-Seidel relaxation: sweep over all of them, in model order, up to
//! `constraint_iterations` times.

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::forces::obstacle::penetration;
use crate::model::{DistanceKind, Model};

/// Along which direction a distance constraint moves its two particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Projection {
    /// The seed's rule (Jakobsen's): along the predicted positions' difference, onto the
    /// closest configuration of the right length. Simple and robust, but it acts like a drag
    /// of order `g h / L` on a swinging rod: first order in `h` (a pendulum loses 9.6% of its
    /// amplitude in 10 periods at `h = 1e-3`).
    Seed,
    /// SHAKE: along the particles' difference at the start of the step, by the exact amount
    /// that restores the length (a quadratic per constraint). Keeps Verlet second order and
    /// symplectic: the same pendulum loses less than 1e-4 of its amplitude. Falls back to the
    /// seed's rule where the quadratic has no root (a rod turned by more than 90 degrees in one
    /// step). The default.
    #[default]
    Shake,
}

impl Projection {
    /// Parses "seed" or "shake".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "seed" => Ok(Self::Seed),
            "shake" => Ok(Self::Shake),
            _ => Err(Error::UnknownName { what: "projection", name: name.into(), expected: "seed, shake" }),
        }
    }

    /// The name accepted by [`Projection::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Seed => "seed",
            Self::Shake => "shake",
        }
    }
}

/// Options of position Verlet's constraint projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerletOptions {
    /// Gauss-Seidel sweeps over all constraints per step (at least 1).
    pub constraint_iterations: u32,
    /// Stop sweeping once the largest violation is at most this [m] (0: always do all sweeps).
    pub tolerance: f64,
    /// Also project particles out of obstacles (non-penetration constraints).
    pub project_obstacles: bool,
    /// The direction distance constraints correct along.
    pub projection: Projection,
}

impl Default for VerletOptions {
    fn default() -> Self {
        Self {
            constraint_iterations: 20,
            tolerance: 0.0,
            project_obstacles: true,
            // the same default as `Projection`'s, `hooke.Verlet()`'s and the docs': SHAKE
            projection: Projection::default(),
        }
    }
}

/// The violation of every constraint at `x`: `(largest violation [m])`.
pub fn max_violation(model: &Model, x: &[Vector3<f64>], obstacles: bool) -> f64 {
    let mut worst: f64 = 0.0;
    for c in model.constraints() {
        let [i, j] = c.ends;
        let e = (x[j as usize] - x[i as usize]).norm() - c.length;
        worst = worst.max(match c.kind {
            DistanceKind::Equal => e.abs(),
            DistanceKind::Max => e.max(0.0),
        });
    }
    if obstacles && !model.obstacles().is_empty() {
        for (i, xi) in x.iter().enumerate() {
            if model.fixed()[i] {
                continue;
            }
            for o in model.obstacles() {
                if let Some((d, _)) = penetration(&o.shape, *xi) {
                    worst = worst.max(d);
                }
            }
        }
    }
    worst
}

/// Projects the model's constraints on `x` in place (`start`: the positions at the start of
/// the step, which [`Projection::Shake`] corrects along); returns the sweeps done and the
/// largest remaining violation [m].
pub fn project(
    model: &Model,
    x: &mut [Vector3<f64>],
    start: &[Vector3<f64>],
    options: &VerletOptions,
) -> (u32, f64) {
    let obstacles = options.project_obstacles && !model.obstacles().is_empty();
    if model.constraints().is_empty() && !obstacles {
        return (0, 0.0);
    }
    let w = model.inv_masses();
    let sweeps = options.constraint_iterations.max(1);
    let mut done = 0;
    for _ in 0..sweeps {
        if options.tolerance > 0.0 && max_violation(model, x, obstacles) <= options.tolerance {
            break;
        }
        done += 1;
        for c in model.constraints() {
            let (i, j) = (c.ends[0] as usize, c.ends[1] as usize);
            let wsum = w[i] + w[j];
            if wsum == 0.0 {
                continue;
            }
            let d = x[j] - x[i];
            let len = d.norm();
            if len == 0.0 {
                continue; // no direction to push along
            }
            let e = len - c.length;
            if c.kind == DistanceKind::Max && e <= 0.0 {
                continue;
            }
            let shake = match options.projection {
                Projection::Seed => None,
                Projection::Shake => shake_step(d, start[j] - start[i], c.length),
            };
            // the difference d changes by `delta`, shared in proportion to the inverse masses
            let delta = shake.unwrap_or_else(|| d * (-e / len));
            x[i] -= delta * (w[i] / wsum);
            x[j] += delta * (w[j] / wsum);
        }
        if obstacles {
            for (i, xi) in x.iter_mut().enumerate() {
                if w[i] == 0.0 {
                    continue;
                }
                for o in model.obstacles() {
                    if let Some((d, n)) = penetration(&o.shape, *xi) {
                        *xi += n * d;
                    }
                }
            }
        }
    }
    (done, max_violation(model, x, obstacles))
}

/// The change `mu d_old` of the difference `d` that makes `|d + mu d_old| = length`, with the
/// root `mu` nearest zero; `None` if there is none (or `d_old` is zero).
fn shake_step(d: Vector3<f64>, d_old: Vector3<f64>, length: f64) -> Option<Vector3<f64>> {
    let a = d_old.norm_squared();
    let b = d.dot(&d_old);
    let c = d.norm_squared() - length * length;
    let disc = b * b - a * c;
    if a == 0.0 || disc < 0.0 {
        return None;
    }
    // -c / (b + sign(b) sqrt(disc)): the small root, without cancellation
    let q = b + disc.sqrt().copysign(b);
    if q == 0.0 {
        return None;
    }
    Some(d_old * (-c / q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shake_step_restores_the_length_along_the_old_direction() {
        let d_old = Vector3::new(1.0, 0.0, 0.0);
        let d = Vector3::new(1.2, 0.3, -0.1);
        let delta = shake_step(d, d_old, 1.0).unwrap();
        assert!(((d + delta).norm() - 1.0).abs() < 1e-14);
        assert!(delta.cross(&d_old).norm() < 1e-15, "must move along d_old");
        // the small root (1.2 + mu)^2 = 0.9, not the flip to the far side
        assert!((delta.x - (0.9f64.sqrt() - 1.2)).abs() < 1e-14, "{delta}");
        // perpendicular old direction that cannot reach the length: no root
        assert!(shake_step(Vector3::new(2.0, 0.0, 0.0), Vector3::new(0.0, 1.0, 0.0), 1.0).is_none());
    }
}
