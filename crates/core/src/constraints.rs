//! Position constraints projected after a Verlet step (seed part 6).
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

use crate::forces::obstacle::penetration;
use crate::integrate::VerletOptions;
use crate::model::{DistanceKind, Model};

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

/// Projects the model's constraints on `x` in place; returns the sweeps done and the largest
/// remaining violation [m].
pub fn project(model: &Model, x: &mut [Vector3<f64>], options: &VerletOptions) -> (u32, f64) {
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
            let corr = d * (e / (len * wsum));
            x[i] += corr * w[i];
            x[j] -= corr * w[j];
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
