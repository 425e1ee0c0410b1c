//! Penalty response between deformable bodies: [`ContactForces`], a
//! [`hooke_core::ExternalForce`].
//!
//! At the start of every step, [`ContactForces::begin_step`] runs the spatial hash and the
//! consistent penetration depth at the step's start positions `x0`. Each contact (point `p`
//! in tet `(j0..j3)` of another body, barycentric weights `w`, depth `d0`, direction `r`)
//! is then evaluated at any state `(x, v)` of the step with its depth linearised about `x0`:
//!
//! ```text
//! s(x)  = x_p - sum_j w_j x_j            (the point relative to where it sits in the tet)
//! d     = d0 - (s(x) - s(x0)) . r
//! u     = v_p - sum_j w_j v_j            (the relative velocity), u_n = u . r, u_t = u - u_n r
//! f_n   = max(k_c d - c_c u_n, 0)        (while d > 0: the damper never pulls)
//! F     = f_n r - mu max(f_n, 0) u_t / sqrt(|u_t|^2 + eps^2)
//! f_p  += F,   f_j -= w_j F
//! ```
//!
//! Under implicit Euler, which linearises the forces at the step's start, a contact found
//! only there would wait a step: a point just outside would come out of the step as deep as
//! its speed takes it (two cubes closing at 3 m/s with `k_c` = 2e5 went from 3.9 J to 77 J).
//! So [`ContactForces::begin_step_ahead`](hooke_core::ExternalForce::begin_step_ahead) also
//! detects where the step heads, `x~ = x + h (v + h g)`, and adds each point found there that
//! penetrates nothing at `x0`, linearised about `x~`, with its depth capped by how far the
//! point has moved along `-r` since the step's start:
//!
//! ```text
//! d = min(d~ - (s(x) - s(x~)) . r,  -(s(x) - s(x0)) . r)
//! ```
//!
//! zero at `x0`: no force and no energy until the point moves in, but the penalty's spring
//! and damper (`K_c`, `D_c` without friction) in the Jacobians from the start, so that the
//! step's system stops it, as if the surface were where the point starts. The prediction
//! leaves the springs' forces out: with them, the springs kept pulling a body's front vertices
//! into contacts found ahead, so that fast bodies turned back on a cushion up to a step's
//! travel thick (the cubes of that test 5 mm apart at 3 m/s and 240 Hz), and the demo took a
//! third longer. Without them, the front vertices a first contact has stopped can still be
//! pulled in by a step's worth of spring force: at `k_c` = 2e6 two boxes closing at 3 m/s
//! showed 12 J of contact energy for an instant (their kinetic energy did not rise). These
//! contacts are not reported
//! ([`ContactForces::contacts`]), and the true Jacobians of the simulation
//! (`Simulation::jacobians`) leave them out.
//!
//! The friction term is the regularised Coulomb law of the obstacles
//! ([`hooke_core::forces::obstacle::FRICTION_EPS`]); `mu = 0` (`ContactParams`' default; the
//! model's `CollisionSettings` default to 0.5) leaves it out.
//! Without friction a resting stack is only neutrally stable: the interpolated normals tilt
//! near the lower body's edges, and nothing stops the sideways drift they cause. What was
//! measured about resting, stacking, restitution and friction creep: `docs/contacts.md`.
//!
//! The reaction spread over the tet by the same weights makes the forces sum to
//! `F (1 - sum_j w_j) = 0` (to rounding): momentum is conserved, friction included. The
//! energy is `sum 0.5 k_c max(d, 0)^2`, whose negative gradient is the elastic part of `F`.
//! With `a = (1, -w_0, ..., -w_3)` over `(p, j0..j3)`, the Jacobians are `a a^T (x) K_c` and
//! `a a^T (x) D_c` with the 3x3 blocks `K_c = -k_c r r^T` and
//! `D_c = -c_c r r^T - (mu f_n / s) (I - r r^T)`: negative semidefinite, as implicit Euler
//! needs. The friction block is the law's secant (a viscous force with the coefficient of the
//! current sliding speed `s`), not its derivative: the derivative of this nearly
//! discontinuous law makes Newton's method overshoot and oscillate. (Friction's dependence on
//! the depth through `f_n` is left out of `K`: it is not symmetric.)
//!
//! Forces are added on fixed particles too (reactions included); hooke-core never moves a
//! fixed particle, so they have no effect there. Unresolved points
//! ([`Contacts::unresolved`]) get no force. Accumulation is sequential in contact order: the
//! same bits for any thread count.

use std::time::Instant;

use hooke_core::forces::obstacle::FRICTION_EPS;
use hooke_core::{ExternalForce, ExternalStats, Model};
use nalgebra::{Matrix3, Vector3};

use crate::hash::SpatialHash;
use crate::penetration::{Contacts, Penetration};
use crate::{Bodies, Config, Error, Result};

/// Parameters of [`ContactForces`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Contact stiffness `k_c` \[N/m\].
    pub stiffness: f64,
    /// Contact damping `c_c` along the direction \[N s/m\].
    pub damping: f64,
    /// Coulomb friction coefficient `mu` against the relative sliding (0: frictionless).
    pub friction: f64,
    /// Detection options (cell size, table size, self-collisions, tolerance).
    pub config: Config,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self { stiffness: 1e4, damping: 10.0, friction: 0.0, config: Config::default() }
    }
}

/// One contact, frozen at the step's start.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Contact {
    p: u32,
    tet: [u32; 4],
    w: [f64; 4],
    d0: f64,
    r: Vector3<f64>,
    /// `x_p - sum w_j x_j` where the contact was found (the step's start; for one found ahead,
    /// where the step is heading).
    s0: Vector3<f64>,
    /// For a contact found ahead (see the module docs): `x_p - sum w_j x_j` at the step's start.
    start: Option<Vector3<f64>>,
}

impl Contact {
    #[inline]
    fn rel(&self, x: &[Vector3<f64>]) -> Vector3<f64> {
        let mut s = x[self.p as usize];
        for k in 0..4 {
            s -= x[self.tet[k] as usize] * self.w[k];
        }
        s
    }
    /// The depth at `x`, linearised about where the contact was found; for one found ahead, at
    /// most how far the point has moved along `-r` since the step's start (zero there).
    #[inline]
    fn depth(&self, x: &[Vector3<f64>]) -> f64 {
        let s = self.rel(x);
        let d = self.d0 - (s - self.s0).dot(&self.r);
        match self.start {
            Some(start) => d.min(-(s - start).dot(&self.r)),
            None => d,
        }
    }
    /// The particles `(p, j0..j3)` and their coefficients `a = (1, -w_0, ..., -w_3)`.
    #[inline]
    fn ends(&self) -> ([u32; 5], [f64; 5]) {
        let (t, w) = (self.tet, self.w);
        ([self.p, t[0], t[1], t[2], t[3]], [1.0, -w[0], -w[1], -w[2], -w[3]])
    }
    /// The relative velocity `u = v_p - sum w_j v_j`.
    #[inline]
    fn rel_velocity(&self, v: &[Vector3<f64>]) -> Vector3<f64> {
        let mut u = v[self.p as usize];
        for k in 0..4 {
            u -= v[self.tet[k] as usize] * self.w[k];
        }
        u
    }
}

/// The force of one contact on its point (the tet takes `-w_j` times it), at depth `d > 0`
/// and relative velocity `u`.
#[inline]
fn contact_force(params: &ContactParams, r: Vector3<f64>, d: f64, u: Vector3<f64>) -> Vector3<f64> {
    let un = u.dot(&r);
    // the damper never pulls: a contact separating faster than `k_c d / c_c` pushes nothing
    let fn_ = (params.stiffness * d - params.damping * un).max(0.0);
    let mut force = r * fn_;
    if params.friction > 0.0 && fn_ > 0.0 {
        let ut = u - r * un;
        let s = (ut.norm_squared() + FRICTION_EPS * FRICTION_EPS).sqrt();
        force -= ut * (params.friction * fn_ / s);
    }
    force
}

/// The 3x3 blocks `(K_c, D_c)` of one contact (see the module docs).
#[inline]
fn contact_blocks(
    params: &ContactParams,
    r: Vector3<f64>,
    d: f64,
    u: Vector3<f64>,
) -> (Matrix3<f64>, Matrix3<f64>) {
    let un = u.dot(&r);
    let fn_ = params.stiffness * d - params.damping * un;
    if fn_ < 0.0 {
        // clamped (the damper would pull): no force, no derivative. A contact found ahead
        // (d = 0, u = 0) has f_n = 0 and keeps its spring and damper
        return (Matrix3::zeros(), Matrix3::zeros());
    }
    let rr = r * r.transpose();
    let kc = rr * -params.stiffness;
    let mut dc = rr * -params.damping;
    if params.friction > 0.0 && fn_ > 0.0 {
        // the secant of F_t = -(mu f_n / s) u_t, s = sqrt(|u_t|^2 + eps^2): the friction as a
        // viscous force with its coefficient frozen at (x, v), on the tangent plane. Its true
        // derivative (which vanishes along u_t once it slides faster than eps) makes Newton's
        // method overshoot this nearly discontinuous law step after step; the secant is
        // exact at (x, v), symmetric and negative semidefinite.
        let ut = u - r * un;
        let s = (ut.norm_squared() + FRICTION_EPS * FRICTION_EPS).sqrt();
        dc -= (Matrix3::identity() - rr) * (params.friction * fn_ / s);
    }
    (kc, dc)
}

/// Contact forces between deformable tet-mesh bodies: Teschner hashing, Heidelberger depth,
/// linearised penalty (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct ContactForces {
    tets: Vec<[u32; 4]>,
    tet_body: Vec<u32>,
    vertex_body: Vec<u32>,
    params: ContactParams,
    hash: SpatialHash,
    depth: Penetration,
    contacts: Vec<Contact>,
    last: Contacts,
    stats: ExternalStats,
}

impl ContactForces {
    /// Contact forces between the bodies of `tets` (vertex indices are particle indices),
    /// `tet_body` (one per tet) and `vertex_body` (one per particle, [`crate::NO_BODY`] for
    /// particles in no body). Checks the topology as [`Bodies::validate`] does and that
    /// stiffness and damping are finite and `>= 0`.
    ///
    /// ```
    /// use hooke_collide::{ContactForces, ContactParams, scenes::SceneBuilder};
    /// let mut s = SceneBuilder::new();
    /// s.add_cube_grid([1, 1, 1], nalgebra::Vector3::zeros(), 1.0);
    /// let f = ContactForces::try_new(s.tets.clone(), s.tet_body.clone(), s.vertex_body.clone(),
    ///     ContactParams::default()).unwrap();
    /// assert_eq!(f.contacts().len(), 0);
    /// ```
    pub fn try_new(
        tets: Vec<[u32; 4]>,
        tet_body: Vec<u32>,
        vertex_body: Vec<u32>,
        params: ContactParams,
    ) -> Result<Self> {
        for (name, value) in [
            ("contact stiffness", params.stiffness),
            ("contact damping", params.damping),
            ("contact friction", params.friction),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::InvalidParameter {
                    name,
                    reason: format!("must be finite and >= 0, got {value}"),
                });
            }
        }
        params.config.validate()?;
        let depth = Penetration::try_new(&tets, &tet_body, &vertex_body)?;
        Ok(Self {
            tets,
            tet_body,
            vertex_body,
            params,
            hash: SpatialHash::new(),
            depth,
            contacts: Vec::new(),
            last: Contacts::default(),
            stats: ExternalStats::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// The contacts found by the last [`ContactForces::detect`] (or `begin_step`).
    pub fn contacts(&self) -> &Contacts {
        &self.last
    }

    /// Every contact still penetrating at `(x, v)`: its particles `(p, j0..j3)`, their
    /// coefficients `a` and its blocks `(K_c, D_c)` (see the module docs), whose products
    /// `a_i a_j` make the Jacobians.
    fn active_blocks<'a>(
        &'a self,
        x: &'a [Vector3<f64>],
        v: &'a [Vector3<f64>],
    ) -> impl Iterator<Item = ([u32; 5], [f64; 5], Matrix3<f64>, Matrix3<f64>)> + 'a {
        self.contacts.iter().filter_map(move |c| {
            let depth = c.depth(x);
            let (kc, dc) = if depth > 0.0 {
                contact_blocks(&self.params, c.r, depth, c.rel_velocity(v))
            } else if c.start.is_some() {
                // found ahead, not yet touching: the penalty's spring and damper, no friction
                // (no normal force at zero depth and relative velocity)
                contact_blocks(&self.params, c.r, 0.0, Vector3::zeros())
            } else {
                return None;
            };
            let (ends, a) = c.ends();
            Some((ends, a, kc, dc))
        })
    }

    /// Runs detection and penetration depth at positions `x` (one per particle) and freezes
    /// the contacts about them.
    pub fn detect(&mut self, x: &[Vector3<f64>]) -> Result<()> {
        let start = Instant::now();
        let c = self.find(x)?;
        self.contacts = (0..c.len()).map(|i| self.contact(&c, i, x)).collect();
        self.last = c;
        self.stats =
            ExternalStats { contacts: self.contacts.len() as u32, seconds: start.elapsed().as_secs_f64() };
        Ok(())
    }

    /// Contact `i` of `c`, found at `x`, linearised about `x`.
    fn contact(&self, c: &Contacts, i: usize, x: &[Vector3<f64>]) -> Contact {
        let mut k = Contact {
            p: c.particles[i],
            tet: self.tets[c.tets[i] as usize],
            w: c.weights[i],
            d0: c.depths[i],
            r: c.directions[i],
            s0: Vector3::zeros(),
            start: None,
        };
        k.s0 = k.rel(x);
        k
    }

    /// The points that penetrate bodies at positions `x`, with their depths.
    fn find(&mut self, x: &[Vector3<f64>]) -> Result<Contacts> {
        let bodies = Bodies {
            positions: x,
            tets: &self.tets,
            tet_body: &self.tet_body,
            vertex_body: &self.vertex_body,
        };
        if x.len() != self.vertex_body.len() {
            return Err(Error::ShapeMismatch {
                what: "positions",
                expected: self.vertex_body.len(),
                got: x.len(),
            });
        }
        if let Some(v) = x.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(Error::InvalidParameter {
                name: "positions",
                reason: format!("vertex {v} is not finite"),
            });
        }
        let hits = self.hash.detect_unchecked(&bodies, &self.params.config);
        self.depth.compute(&bodies, &hits)
    }
}

impl ExternalForce for ContactForces {
    fn begin_step(
        &mut self,
        model: &Model,
        x: &[Vector3<f64>],
        _v: &[Vector3<f64>],
    ) -> hooke_core::Result<()> {
        if model.particle_count() != self.vertex_body.len() {
            return Err(hooke_core::Error::ShapeMismatch {
                what: "contact bodies' vertex_body (one per particle of the model)",
                expected: model.particle_count(),
                got: self.vertex_body.len(),
            });
        }
        Ok(self.detect(x)?)
    }

    fn begin_step_ahead(
        &mut self,
        model: &Model,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        heading: &[Vector3<f64>],
    ) -> hooke_core::Result<()> {
        self.begin_step(model, x, v)?;
        if heading.len() != x.len() || heading.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
            return Ok(());
        }
        let start = Instant::now();
        let c = self.find(heading)?;
        let mut touching = vec![false; x.len()];
        for k in &self.contacts {
            touching[k.p as usize] = true;
        }
        for i in 0..c.len() {
            if touching[c.particles[i] as usize] {
                continue;
            }
            let mut k = self.contact(&c, i, heading);
            k.start = Some(k.rel(x));
            self.contacts.push(k);
        }
        self.stats.seconds += start.elapsed().as_secs_f64();
        Ok(())
    }

    fn add_forces(&self, x: &[Vector3<f64>], v: &[Vector3<f64>], f: &mut [Vector3<f64>]) {
        for c in &self.contacts {
            let d = c.depth(x);
            if d <= 0.0 {
                continue;
            }
            let force = contact_force(&self.params, c.r, d, c.rel_velocity(v));
            f[c.p as usize] += force;
            for k in 0..4 {
                f[c.tet[k] as usize] -= force * c.w[k];
            }
        }
    }

    fn add_jacobian_diagonals(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        k: &mut [Matrix3<f64>],
        d: &mut [Matrix3<f64>],
    ) {
        for (ends, a, kc, dc) in self.active_blocks(x, v) {
            for i in 0..5 {
                let a2 = a[i] * a[i];
                k[ends[i] as usize] += kc * a2;
                d[ends[i] as usize] += dc * a2;
            }
        }
    }

    fn add_coupling_product(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        y: &[Vector3<f64>],
        ky: &mut [Vector3<f64>],
        dy: &mut [Vector3<f64>],
    ) {
        // K = (a a^T) (x) K_c over (p, tet): its off-diagonal blocks are a_i a_j K_c for
        // i != j, so row i of the coupling product is a_i K_c (sum_j a_j y_j - a_i y_i); the
        // same with D_c. The diagonal blocks are in add_jacobian_diagonals.
        for (ends, a, kc, dc) in self.active_blocks(x, v) {
            let sum: Vector3<f64> = (0..5).map(|i| y[ends[i] as usize] * a[i]).sum();
            for i in 0..5 {
                let e = ends[i] as usize;
                let others = (sum - y[e] * a[i]) * a[i];
                ky[e] += kc * others;
                dy[e] += dc * others;
            }
        }
    }

    fn coupling_blocks(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        f: &mut hooke_core::forces::external::BlockSink<'_>,
    ) -> bool {
        // a_i a_j K_c and a_i a_j D_c for i != j over (p, tet), as add_coupling_product applies
        for (ends, a, kc, dc) in self.active_blocks(x, v) {
            for i in 0..5 {
                for j in 0..5 {
                    if i != j {
                        let w = a[i] * a[j];
                        f(ends[i], ends[j], &(kc * w), &(dc * w));
                    }
                }
            }
        }
        true
    }

    fn couples(&self) -> bool {
        !self.contacts.is_empty()
    }

    fn energy(&self, x: &[Vector3<f64>]) -> f64 {
        let kc = self.params.stiffness;
        self.contacts.iter().map(|c| 0.5 * kc * c.depth(x).max(0.0).powi(2)).sum()
    }

    fn update_contacts(&mut self, update: &hooke_core::ContactUpdate) -> Option<[f64; 3]> {
        let p = &mut self.params;
        p.stiffness = update.stiffness.unwrap_or(p.stiffness);
        p.damping = update.damping.unwrap_or(p.damping);
        p.friction = update.friction.unwrap_or(p.friction);
        Some([p.stiffness, p.damping, p.friction])
    }

    fn stats(&self) -> ExternalStats {
        self.stats
    }
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}
