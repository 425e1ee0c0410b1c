//! The body-centred cubic lattice both methods start from: cube corners and cube centres,
//! centred on the surface's bounding box (so that a surface with mirror symmetries gets a mesh
//! with them), its points classified inside or outside by the winding number.

use nalgebra::Vector3;

use super::Prepared;
use super::classify::{check_encloses, classify_grid, triangle_boxes};
use crate::error::Result;

/// A BCC lattice of `n` cubes of edge `h` a side: the corners `(i, j, k)`, `0 <= i <= n`,
/// first, then the centres `(i, j, k)`, `0 <= i < n`, each in `x`-fastest order.
pub(super) struct BccLattice {
    pub(super) origin: Vector3<f64>,
    pub(super) h: f64,
    pub(super) n: Vector3<usize>,
    /// Number of corners: the centres start there in `points`.
    pub(super) corners: usize,
    pub(super) points: Vec<Vector3<f64>>,
}

impl BccLattice {
    /// The lattice centred on `centre` (a cube centre there, corners half an edge off it), with
    /// `m` cube centres on either side of it along each axis (so `n = 2 m + 1`); `jitter(index)`
    /// moves the point of that index in `points`.
    pub(super) fn centred(
        centre: Vector3<f64>,
        m: Vector3<f64>,
        h: f64,
        jitter: impl Fn(u64) -> Vector3<f64>,
    ) -> Self {
        let origin = centre - (m.add_scalar(0.5)) * h;
        let n = m.map(|e| 2 * e as usize + 1);
        let corners = (n.x + 1) * (n.y + 1) * (n.z + 1);
        let mut points = Vec::with_capacity(corners + n.x * n.y * n.z);
        for (dims, shift) in [([n.x + 1, n.y + 1, n.z + 1], 0.0), ([n.x, n.y, n.z], 0.5)] {
            for k in 0..dims[2] {
                for j in 0..dims[1] {
                    for i in 0..dims[0] {
                        let cell = Vector3::new(i as f64, j as f64, k as f64).add_scalar(shift);
                        let index = points.len() as u64;
                        points.push(origin + h * cell + jitter(index));
                    }
                }
            }
        }
        Self { origin, h, n, corners, points }
    }

    /// The corners' lattice dimensions.
    pub(super) fn corner_dims(&self) -> [usize; 3] {
        [self.n.x + 1, self.n.y + 1, self.n.z + 1]
    }

    /// The centres' lattice dimensions.
    pub(super) fn centre_dims(&self) -> [usize; 3] {
        [self.n.x, self.n.y, self.n.z]
    }

    /// Whether each point lies inside the surface (points within `margin` of their lattice
    /// position along each axis), checked to enclose a volume ([`check_encloses`], naming the
    /// `spacing`).
    pub(super) fn classify(&self, s: &Prepared, margin: f64, spacing: f64) -> Result<Vec<bool>> {
        let boxes = triangle_boxes(s.surface);
        let (corners, centres) = self.points.split_at(self.corners);
        let a = classify_grid(&s.winding, &boxes, corners, self.origin, self.h, self.corner_dims(), margin);
        let centre_origin = self.origin + Vector3::repeat(0.5 * self.h);
        let b = classify_grid(&s.winding, &boxes, centres, centre_origin, self.h, self.centre_dims(), margin);
        let inside: Vec<bool> = a.inside.iter().chain(&b.inside).copied().collect();
        check_encloses(&inside, a.ambiguous + b.ambiguous, a.max.max(b.max), spacing, s.closed)?;
        Ok(inside)
    }
}
