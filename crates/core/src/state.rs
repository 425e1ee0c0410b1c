//! The state of a simulation: positions, velocities and time. Plain data.

use nalgebra::Vector3;

/// Positions [m], velocities [m/s] and time [s] of every particle.
///
/// Cheap to copy and compare; integrators read one `State` and write the next.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct State {
    /// Particle positions [m], one per particle.
    pub x: Vec<Vector3<f64>>,
    /// Particle velocities [m/s], one per particle.
    pub v: Vec<Vector3<f64>>,
    /// Simulated time [s].
    pub t: f64,
}

impl State {
    /// A state at time 0.
    pub fn new(x: Vec<Vector3<f64>>, v: Vec<Vector3<f64>>) -> Self {
        debug_assert_eq!(x.len(), v.len());
        Self { x, v, t: 0.0 }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Whether every position and velocity is finite (branch-free per chunk, chunks on
    /// several threads).
    pub fn all_finite(&self) -> bool {
        use rayon::prelude::*;
        let chunk_ok = |(xs, vs): (&[Vector3<f64>], &[Vector3<f64>])| {
            xs.iter().zip(vs).fold(true, |ok, (x, v)| ok & finite6(x, v))
        };
        use crate::parallel::CHUNK;
        if self.x.len() > CHUNK {
            self.x.par_chunks(CHUNK).zip(self.v.par_chunks(CHUNK)).all(chunk_ok)
        } else {
            chunk_ok((&self.x, &self.v))
        }
    }

    /// The first particle whose position or velocity is not finite, with which one; particles
    /// flagged in `skip_first` (pinned ones, whose NaN is only a symptom) are reported last.
    pub fn first_non_finite(&self, skip_first: &[bool]) -> Option<(usize, &'static str)> {
        let bad = |v: &Vector3<f64>| !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite());
        if self.all_finite() {
            return None;
        }
        let pass = |later: bool| {
            (0..self.x.len()).filter(|&i| skip_first.get(i).copied().unwrap_or(false) == later).find_map(
                |i| {
                    if bad(&self.x[i]) {
                        Some((i, "position"))
                    } else if bad(&self.v[i]) {
                        Some((i, "velocity"))
                    } else {
                        None
                    }
                },
            )
        };
        pass(false).or_else(|| pass(true))
    }
}

/// Whether all six components are finite, without branches (no short-circuit), so that
/// loops over particles stay free of dependency chains and mispredictions.
#[inline(always)]
pub(crate) fn finite6(x: &Vector3<f64>, v: &Vector3<f64>) -> bool {
    x.x.is_finite() & x.y.is_finite() & x.z.is_finite() & v.x.is_finite() & v.y.is_finite() & v.z.is_finite()
}
