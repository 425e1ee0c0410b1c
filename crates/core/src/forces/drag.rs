//! The mouse spring (seed part 10's interactive demo): a damped spring between a grabbed
//! point of the model and a target in space (the pointer), which a person moves.
//!
//! The grabbed point is a weighted sum of particles, `p = sum_a w_a x_a` (a triangle's
//! barycentric weights, a tet's, or one particle with weight 1), and its velocity
//! `u = sum_a w_a v_a`. The spring pulls it with
//!
//! `F = k (target - p) - c u`, clamped to `|F| <= F_max`,
//!
//! and particle `a` gets `w_a F`, so the forces on the particles sum to `F`: the pull is an
//! external force of exactly that size (momentum balance). Its Jacobians, which implicit Euler
//! takes into its system, are `df_a/dx_b = -k w_a w_b I` and `df_a/dv_b = -c w_a w_b I`
//! (unclamped; couplings between the grabbed particles when there are several). Its potential
//! is `k |d|^2 / 2` for `|d| = |target - p| <= F_max / k`, and `F_max (|d| - F_max / (2 k))`
//! beyond (so that `F = -dE/dp` also where it is clamped); it counts as contact energy.
//!
//! [`Drag::with_defaults`] picks `k` and `c` as a person expects: the grabbed body (its whole
//! mass `m_eff`) follows the pointer like a critically damped oscillator of
//! [`DRAG_FREQUENCY`], `k = m_eff w^2`, `c = 2 m_eff w`, with `F_max = m_eff DRAG_MAX_ACCELERATION`;
//! under an integrator that takes the force explicitly (all but implicit Euler), `k` and `c`
//! are then capped so that each grabbed particle alone stays well inside the step's
//! stability limit (`k w_a^2 / m_a <= (DRAG_STEP_FRACTION / h)^2`,
//! `c w_a^2 h / m_a <= DRAG_STEP_FRACTION`).

use nalgebra::{Matrix3, Vector3};

use super::external::{BlockSink, ExternalForce, ExternalStats};
use crate::error::{Error, Result};
use crate::model::Model;

/// Frequency [Hz] of the grabbed body's oscillation about the pointer under the default
/// stiffness (critically damped: it settles in about `1 / (2 pi f)` = 40 ms, without overshoot).
pub const DRAG_FREQUENCY: f64 = 4.0;
/// Default clamp of the pull, as an acceleration of the grabbed body [m/s^2] (20 g).
pub const DRAG_MAX_ACCELERATION: f64 = 20.0 * 9.81;
/// Explicit integrators: the largest `w_a h` (and damping `c w_a^2 h / m_a`) a grabbed
/// particle's own oscillation on the mouse spring may reach under the default gains.
pub const DRAG_STEP_FRACTION: f64 = 0.5;

/// A mouse spring: which particles make the grabbed point, with what weights, the target and
/// the gains. See the module documentation for the force.
#[derive(Debug, Clone, PartialEq)]
pub struct Drag {
    /// The grabbed point's particles (distinct).
    pub particles: Vec<u32>,
    /// Their weights, `>= 0`, summing to 1.
    pub weights: Vec<f64>,
    /// Where the spring pulls the point [m].
    pub target: Vector3<f64>,
    /// Stiffness `k` [N/m].
    pub stiffness: f64,
    /// Damping `c` [N s/m] against the grabbed point's velocity.
    pub damping: f64,
    /// Largest force [N] (infinite: unclamped).
    pub max_force: f64,
}

impl Drag {
    /// A drag of `particles` with `weights` (normalised to sum 1) toward `target`, with the
    /// given gains. Refuses particles out of range or repeated, weights that are negative, not
    /// finite or all zero, a target that is not finite, gains that are negative or not finite
    /// (`max_force` may be infinite), naming what is wrong.
    pub fn new(
        model: &Model,
        particles: &[u32],
        weights: &[f64],
        target: Vector3<f64>,
        stiffness: f64,
        damping: f64,
        max_force: f64,
    ) -> Result<Self> {
        let bad = |name: &'static str, reason: String| Error::InvalidParameter { name, reason };
        if particles.is_empty() {
            return Err(bad("drag particles", "must name at least one particle".into()));
        }
        if particles.len() != weights.len() {
            return Err(Error::ShapeMismatch {
                what: "drag weights (one per particle)",
                expected: particles.len(),
                got: weights.len(),
            });
        }
        let n = model.particle_count();
        for (k, &p) in particles.iter().enumerate() {
            if p as usize >= n {
                return Err(bad("drag particles", format!("particle {p} out of range (the model has {n})")));
            }
            if particles[..k].contains(&p) {
                return Err(bad("drag particles", format!("particle {p} is given twice")));
            }
        }
        if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(bad("drag weights", format!("must be finite and >= 0, got {w}")));
        }
        let sum: f64 = weights.iter().sum();
        if !(sum.is_finite() && sum > 0.0) {
            return Err(bad("drag weights", format!("must have a positive, finite sum, got {sum}")));
        }
        if !target.iter().all(|c| c.is_finite()) {
            return Err(bad(
                "drag target",
                format!("must be finite, got [{}, {}, {}]", target.x, target.y, target.z),
            ));
        }
        for (name, v) in [("drag stiffness", stiffness), ("drag damping", damping)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, format!("must be finite and >= 0, got {v}")));
            }
        }
        if max_force.is_nan() || max_force <= 0.0 {
            return Err(bad("drag max_force", format!("must be > 0 (or infinite), got {max_force}")));
        }
        Ok(Self {
            particles: particles.to_vec(),
            weights: weights.iter().map(|w| w / sum).collect(),
            target,
            stiffness,
            damping,
            max_force,
        })
    }

    /// [`Drag::new`] with the gains a person expects (module documentation), each left `None`
    /// taken from the grabbed body's mass and, for an integrator that takes the force
    /// explicitly (`explicit`), capped by the step `h`.
    #[allow(clippy::too_many_arguments, reason = "the drag's parts, each optional")]
    pub fn with_defaults(
        model: &Model,
        particles: &[u32],
        weights: &[f64],
        target: Vector3<f64>,
        stiffness: Option<f64>,
        damping: Option<f64>,
        max_force: Option<f64>,
        h: f64,
        explicit: bool,
    ) -> Result<Self> {
        // checked once with placeholder gains, so that the defaults below index safely
        let mut d = Self::new(model, particles, weights, target, 0.0, 0.0, f64::INFINITY)?;
        let m_eff = grabbed_mass(model, &d.particles);
        let w = 2.0 * std::f64::consts::PI * DRAG_FREQUENCY;
        let (mut k, mut c) = (m_eff * w * w, 2.0 * m_eff * w);
        if explicit {
            // the lightest grabbed particle per unit weight^2 bounds its own oscillation
            let ratio = d
                .particles
                .iter()
                .zip(&d.weights)
                .filter(|&(&p, &wa)| wa > 0.0 && !model.fixed()[p as usize])
                .map(|(&p, &wa)| model.masses()[p as usize] / (wa * wa))
                .fold(f64::INFINITY, f64::min);
            if ratio.is_finite() {
                let f = DRAG_STEP_FRACTION;
                k = k.min(ratio * (f / h) * (f / h));
                c = c.min(ratio * f / h).min(2.0 * (k * m_eff).sqrt());
            }
        }
        d.stiffness = stiffness.unwrap_or(k);
        d.damping = damping.unwrap_or(c);
        d.max_force = max_force.unwrap_or(m_eff * DRAG_MAX_ACCELERATION);
        Self::new(model, &d.particles, &d.weights, target, d.stiffness, d.damping, d.max_force)
    }

    /// The grabbed point `sum_a w_a x_a` [m] at positions `x`.
    pub fn point(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        self.particles.iter().zip(&self.weights).map(|(&p, &w)| x[p as usize] * w).sum()
    }

    /// The pull `F` [N] at `(x, v)`, clamped.
    pub fn pull(&self, x: &[Vector3<f64>], v: &[Vector3<f64>]) -> Vector3<f64> {
        let f = (self.target - self.point(x)) * self.stiffness - self.point(v) * self.damping;
        let norm = f.norm();
        if norm > self.max_force { f * (self.max_force / norm) } else { f }
    }
}

/// The mass [kg] a drag of `particles` moves: the free mass of the body holding the first of
/// them, or of the whole model when it lies in no body.
fn grabbed_mass(model: &Model, particles: &[u32]) -> f64 {
    let (m, fixed) = (model.masses(), model.fixed());
    let free_mass = |ps: &mut dyn Iterator<Item = u32>| -> f64 {
        ps.filter(|&p| !fixed[p as usize]).map(|p| m[p as usize]).sum()
    };
    let first = particles[0];
    let body = model.bodies().iter().find(|b| b.particles.contains(&first));
    let mass = match body {
        Some(b) => free_mass(&mut b.particles.iter().copied()),
        None => free_mass(&mut (0..model.particle_count() as u32)),
    };
    if mass > 0.0 { mass } else { m[first as usize].max(f64::MIN_POSITIVE) }
}

/// The mouse spring as an [`ExternalForce`] (what [`crate::Simulation::set_drag`] adds).
#[derive(Debug, Clone)]
pub struct DragForce {
    /// The drag it applies.
    pub drag: Drag,
}

impl ExternalForce for DragForce {
    fn begin_step(&mut self, _: &Model, _: &[Vector3<f64>], _: &[Vector3<f64>]) -> Result<()> {
        Ok(())
    }

    fn add_forces(&self, x: &[Vector3<f64>], v: &[Vector3<f64>], f: &mut [Vector3<f64>]) {
        let pull = self.drag.pull(x, v);
        for (&p, &w) in self.drag.particles.iter().zip(&self.drag.weights) {
            f[p as usize] += pull * w;
        }
    }

    fn add_jacobian_diagonals(
        &self,
        _x: &[Vector3<f64>],
        _v: &[Vector3<f64>],
        k: &mut [Matrix3<f64>],
        d: &mut [Matrix3<f64>],
    ) {
        for (&p, &w) in self.drag.particles.iter().zip(&self.drag.weights) {
            k[p as usize] -= Matrix3::identity() * (self.drag.stiffness * w * w);
            d[p as usize] -= Matrix3::identity() * (self.drag.damping * w * w);
        }
    }

    fn add_coupling_product(
        &self,
        _x: &[Vector3<f64>],
        _v: &[Vector3<f64>],
        y: &[Vector3<f64>],
        ky: &mut [Vector3<f64>],
        dy: &mut [Vector3<f64>],
    ) {
        let d = &self.drag;
        for (&a, &wa) in d.particles.iter().zip(&d.weights) {
            for (&b, &wb) in d.particles.iter().zip(&d.weights) {
                if a != b {
                    ky[a as usize] -= y[b as usize] * (d.stiffness * wa * wb);
                    dy[a as usize] -= y[b as usize] * (d.damping * wa * wb);
                }
            }
        }
    }

    fn coupling_blocks(&self, _x: &[Vector3<f64>], _v: &[Vector3<f64>], f: &mut BlockSink<'_>) -> bool {
        let d = &self.drag;
        for (&a, &wa) in d.particles.iter().zip(&d.weights) {
            for (&b, &wb) in d.particles.iter().zip(&d.weights) {
                if a != b {
                    let i = Matrix3::identity();
                    f(a, b, &(i * (-d.stiffness * wa * wb)), &(i * (-d.damping * wa * wb)));
                }
            }
        }
        true
    }

    fn couples(&self) -> bool {
        self.drag.weights.iter().filter(|&&w| w > 0.0).count() > 1
    }

    fn energy(&self, x: &[Vector3<f64>]) -> f64 {
        let d = &self.drag;
        let dist = (d.target - d.point(x)).norm();
        let knee = if d.stiffness > 0.0 { d.max_force / d.stiffness } else { f64::INFINITY };
        if dist <= knee { 0.5 * d.stiffness * dist * dist } else { d.max_force * (dist - 0.5 * knee) }
    }

    fn stats(&self) -> ExternalStats {
        ExternalStats::default()
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
