//! The one weight of the consistent penetration depth (seed part 13, collision response;
//! Heidelberger et al. 2004): `w = 1 / |x - p|^2`, and the weighted mean that stage 3 (border
//! points, from surface crossings `x_i`) and stage 4 (propagation, from visited neighbours
//! `p_i`) both take with it:
//!
//! ```text
//! d(p) = max(sum_i w_i d_i / sum_i w_i, 0),   r(p) = normalise(sum_i w_i n_i)
//! ```
//!
//! where `d_i` is a sample's depth estimate at `p` and `n_i` its unit direction.

use nalgebra::Vector3;

/// Squared distances up to this are zero: stage 3 treats such a crossing as coinciding with
/// its point, stage 4 clamps a neighbour's squared distance to it.
pub(super) const TINY_R2: f64 = 1e-300;

/// The weight `w = 1 / r2` of a sample at squared distance `r2 = |x - p|^2` from the point.
#[inline]
pub(super) fn weight(r2: f64) -> f64 {
    1.0 / r2
}

/// The running weighted sums of one point's samples, and its nearest sample's direction (the
/// fallback where the weighted directions cancel).
#[derive(Debug, Clone, Copy)]
pub(super) struct WeightedMean {
    sw: f64,
    swd: f64,
    swn: Vector3<f64>,
    nearest: Option<(f64, Vector3<f64>)>,
}

impl WeightedMean {
    /// No samples yet.
    pub(super) fn new() -> Self {
        Self { sw: 0.0, swd: 0.0, swn: Vector3::zeros(), nearest: None }
    }

    /// Adds a sample at squared distance `r2` with depth estimate `d` and unit direction `n`.
    #[inline]
    pub(super) fn add(&mut self, r2: f64, d: f64, n: Vector3<f64>) {
        if self.nearest.is_none_or(|(best, _)| r2 < best) {
            self.nearest = Some((r2, n));
        }
        let w = weight(r2);
        self.sw += w;
        self.swd += w * d;
        self.swn += n * w;
    }

    /// `(depth, direction)`: the weighted mean depth clamped to `>= 0` and the normalised
    /// weighted direction (the nearest sample's where that sum vanishes); `None` without
    /// samples.
    pub(super) fn mean(&self) -> Option<(f64, Vector3<f64>)> {
        let (_, n0) = self.nearest?;
        Some(((self.swd / self.sw).max(0.0), self.swn.try_normalize(0.0).unwrap_or(n0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mean_weights_by_inverse_squared_distance() {
        // two samples at distances 1 and 2: weights 1 and 1/4
        let mut m = WeightedMean::new();
        assert!(m.mean().is_none());
        m.add(4.0, 2.0, Vector3::y());
        m.add(1.0, 1.0, Vector3::x());
        let (d, r) = m.mean().unwrap();
        assert!((d - (1.0 + 0.25 * 2.0) / 1.25).abs() < 1e-15);
        assert!((r - Vector3::new(1.0, 0.25, 0.0).normalize()).norm() < 1e-15);
        // opposite directions cancel: the nearest sample's direction, and depths clamp at 0
        let mut m = WeightedMean::new();
        m.add(1.0, -1.0, Vector3::z());
        m.add(1.0, -1.0, -Vector3::z());
        assert_eq!(m.mean(), Some((0.0, Vector3::z())));
    }
}
