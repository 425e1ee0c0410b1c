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

    /// The first particle whose position or velocity is not finite, with which one.
    pub fn first_non_finite(&self) -> Option<(usize, &'static str)> {
        let bad = |v: &Vector3<f64>| !(v.x.is_finite() && v.y.is_finite() && v.z.is_finite());
        // Fast path: one branch-free pass; sums of finite numbers can overflow to inf, so only
        // use it to skip the search when everything is finite.
        let all_ok = self
            .x
            .iter()
            .chain(self.v.iter())
            .all(|v| (v.x - v.x) + (v.y - v.y) + (v.z - v.z) == 0.0);
        if all_ok {
            return None;
        }
        for i in 0..self.x.len() {
            if bad(&self.x[i]) {
                return Some((i, "position"));
            }
            if bad(&self.v[i]) {
                return Some((i, "velocity"));
            }
        }
        None
    }
}
