//! Projective dynamics for mass-spring systems (Liu, Bargteil, O'Brien and Kavan 2013, "Fast
//! Simulation of Mass-Spring Systems"): the implicit Euler step as a minimisation,
//!
//! ```text
//! g(x) = 1/2 (x - y)^T M (x - y) + h/2 (x - x_n)^T D (x - x_n) + h^2 E(x),
//! y = x_n + h v_n + h^2 M^-1 f_ext,
//! ```
//!
//! solved by block coordinate descent. Each spring `(i, j)` of rest length `r` and effective
//! stiffness `k` ([`crate::SpringLaw::effective_stiffness`]: `k / r` under the strain law)
//! contributes `k/2 (|p| - r)^2 = min over |d| = r of k/2 |p - d|^2` with `p = x_i - x_j`. The
//! **local step** sets every `d = r p / |p|` (in parallel, one spring per output); the
//! **global step** solves
//!
//! ```text
//! (M + h D + h^2 L) x = M y + h D x_n + h^2 J d
//! ```
//!
//! with `L` the stiffness-weighted graph Laplacian of the springs (an anchor, a zero-length
//! spring to a fixed point `t`, adds `k` to its particle's diagonal and `k t` to `J d`). The
//! matrix is the same scalar `n x n` matrix for x, y and z, over the free particles only
//! (pinned ones stay where they are: their terms move to the right-hand side): it is
//! factorised once (faer's sparse Cholesky, symbolic analysis at construction) and again only
//! when `h` changes; an iteration solves it for three right-hand sides. No iteration raises
//! `g`; iterated to convergence the step is implicit Euler's exact solution.
//!
//! Damping: `D` is the dampers' Laplacian (`kd` of every spring and anchor), Rayleigh-like:
//! it damps the whole relative velocity of a spring's ends, where the model's damper
//! (`kd ((v_j - v_i) . u) u`) damps only its component along the spring, so this integrator
//! damps transverse motion that the others leave. It keeps the matrix constant and the step
//! unconditionally stable.
//!
//! Everything else (gravity, obstacles' penalty and friction, external forces such as
//! hooke-collide's contacts) is explicit: evaluated once at the start of the step and put in
//! `y`. That is free in the constant factor, but an obstacle of stiffness `k_o` is only stable
//! while `h sqrt(k_o / m) < 2` (explicit Euler's limit on the penalty alone), and a contact
//! that starts within a step acts from the next one.
//!
//! Chebyshev acceleration (Wang 2015): after `S` plain iterations (`S = 3`, fewer when there
//! are fewer iterations), `x_{k+1} = omega_{k+1} (x^_{k+1} - x_{k-1}) + x_{k-1}` with
//! `omega_S = 2 / (2 - rho^2)`, `omega_{k+1} = 4 / (4 - rho^2 omega_k)`, `x^` the plain
//! iterate from `x_k`. `rho` is given, or estimated from the contraction
//! `|x_S - x_{S-1}| / |x_{S-1} - x_{S-2}|` of the plain iterates (clamped to 0.999). An
//! accelerated iterate that raises `g` is replaced by the plain one, and the step goes on
//! without acceleration.
//!
//! The new velocity is `v = (x_{n+1} - x_n) / h`; pinned particles keep their position with
//! zero velocity. Files: `options.rs` (the options), this file (the solver).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::cholesky::{
    LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMat, Triplet};
use faer::{Conj, MatMut, Par, Side};
use nalgebra::Vector3;
use rayon::prelude::*;

use super::{Integrator, Step, StepStats, zeros};
use crate::error::{Error, Result};
use crate::forces::obstacle::obstacle_force;
use crate::model::Model;
use crate::state::State;

mod options;

pub use options::{Acceleration, ProjectiveOptions};

/// Plain iterations before Chebyshev's acceleration starts.
const WARM_UP: u32 = 3;

/// The local/global solver; owns the factor and every buffer.
pub struct ProjectiveDynamics {
    options: ProjectiveOptions,
    /// The particle of each free index, and the free index of each particle (`u32::MAX`: pinned).
    particle: Vec<u32>,
    free: Vec<u32>,
    /// Per spring: effective stiffness and damping.
    k: Vec<f64>,
    c: Vec<f64>,
    /// Springs at each particle, `2 s + side` (side 1: end `j`), in spring order.
    inc_offsets: Vec<u32>,
    incident: Vec<u32>,
    /// Anchors of each particle.
    anchor_offsets: Vec<u32>,
    anchors: Vec<u32>,
    sym: Option<SymbolicCholesky<usize>>,
    l: Vec<f64>,
    factored_h: Option<f64>,
    buffer: MemBuffer,
    /// Per spring: the projection `d`.
    d: Vec<Vector3<f64>>,
    y: Vec<Vector3<f64>>,
    x: Vec<Vector3<f64>>,
    x_prev: Vec<Vector3<f64>>,
    x_hat: Vec<Vector3<f64>>,
    /// Per free particle: the constant part of the right-hand side.
    rhs0: Vec<Vector3<f64>>,
    /// The right-hand side and solution, `nf x 3` column-major.
    rhs: Vec<f64>,
    f_ext: Vec<Vector3<f64>>,
    history: Vec<f64>,
    /// Whether plain iterations record `g` (otherwise only the first and the last two).
    record: bool,
}

impl std::fmt::Debug for ProjectiveDynamics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ProjectiveDynamics")
            .field("options", &self.options)
            .field("free", &self.particle.len())
            .finish_non_exhaustive()
    }
}

/// A CSR adjacency from `(row, code)` pairs pushed in order.
fn adjacency(n: usize, pairs: impl Iterator<Item = (usize, u32)> + Clone) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; n + 1];
    for (r, _) in pairs.clone() {
        offsets[r + 1] += 1;
    }
    for r in 0..n {
        offsets[r + 1] += offsets[r];
    }
    let mut fill = offsets.clone();
    let mut list = vec![0u32; offsets[n] as usize];
    for (r, code) in pairs {
        list[fill[r] as usize] = code;
        fill[r] += 1;
    }
    (offsets, list)
}

impl ProjectiveDynamics {
    /// Lays out the springs and anchors of `model` and analyses the global matrix's sparsity.
    pub fn new(model: &Model, options: ProjectiveOptions) -> Result<Self> {
        options.validate()?;
        let n = model.particle_count();
        let (free, particle) = model.free_numbering();
        let sp = model.springs();
        let law = model.spring_law();
        let k: Vec<f64> = sp
            .stiffness
            .iter()
            .zip(&sp.rest_length)
            .map(|(&ks, &r)| law.effective_stiffness(ks, r))
            .collect();
        let ends = &sp.ends;
        let (inc_offsets, incident) = adjacency(
            n,
            ends.iter()
                .enumerate()
                .flat_map(|(s, &[i, j])| [(i as usize, 2 * s as u32), (j as usize, 2 * s as u32 + 1)]),
        );
        let (anchor_offsets, anchors) =
            adjacency(n, model.anchors().iter().enumerate().map(|(a, an)| (an.particle as usize, a as u32)));
        let mut me = Self {
            options,
            free,
            k,
            c: sp.damping.clone(),
            inc_offsets,
            incident,
            anchor_offsets,
            anchors,
            sym: None,
            l: Vec::new(),
            factored_h: None,
            buffer: MemBuffer::new(StackReq::EMPTY),
            d: zeros(sp.len()),
            y: zeros(n),
            x: zeros(n),
            x_prev: zeros(n),
            x_hat: zeros(n),
            rhs0: zeros(particle.len()),
            rhs: vec![0.0; 3 * particle.len()],
            f_ext: zeros(n),
            history: Vec::new(),
            record: false,
            particle,
        };
        if !me.particle.is_empty() {
            let a = me.matrix(model, 1.0)?;
            let sym = factorize_symbolic_cholesky(
                a.symbolic(),
                Side::Lower,
                SymmetricOrdering::Amd,
                Default::default(),
            )
            .map_err(|e| Error::Solver(format!("symbolic Cholesky analysis failed: {e:?}")))?;
            me.buffer = MemBuffer::new(StackReq::any_of(&[
                sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
                sym.solve_in_place_scratch::<f64>(3, Par::Seq),
            ]));
            me.l = vec![0.0; sym.len_val()];
            me.sym = Some(sym);
        }
        Ok(me)
    }

    /// The options.
    pub fn options(&self) -> &ProjectiveOptions {
        &self.options
    }

    /// `g` at the start and after iterations of the last step: after every one with
    /// Chebyshev acceleration or [`Self::record_objective`], else after the last two only
    /// (each costs a pass over the springs).
    pub fn objective_history(&self) -> &[f64] {
        &self.history
    }

    /// Makes plain iterations record `g` after every iteration (the test hook of the descent
    /// property).
    pub fn record_objective(&mut self, on: bool) {
        self.record = on;
    }

    /// The lower triangle of `M + h D + h^2 L` over the free particles.
    fn matrix(&self, model: &Model, h: f64) -> Result<SparseColMat<usize, f64>> {
        let (h2, m) = (h * h, model.masses());
        let mut t = Vec::with_capacity(self.particle.len() + self.k.len());
        for (a, &p) in self.particle.iter().enumerate() {
            let p = p as usize;
            let mut diag = m[p];
            for &an in &self.anchors[self.anchor_offsets[p] as usize..self.anchor_offsets[p + 1] as usize] {
                let an = &model.anchors()[an as usize];
                diag += h * an.damping + h2 * an.stiffness;
            }
            for &code in &self.incident[self.inc_offsets[p] as usize..self.inc_offsets[p + 1] as usize] {
                let s = (code / 2) as usize;
                diag += h * self.c[s] + h2 * self.k[s];
            }
            t.push(Triplet::new(a, a, diag));
        }
        for (s, &[i, j]) in model.springs().ends.iter().enumerate() {
            let (a, b) = (self.free[i as usize], self.free[j as usize]);
            if a != u32::MAX && b != u32::MAX && a != b {
                let (r, c) = (a.max(b) as usize, a.min(b) as usize);
                t.push(Triplet::new(r, c, -(h * self.c[s] + h2 * self.k[s])));
            }
        }
        let nf = self.particle.len();
        SparseColMat::try_new_from_triplets(nf, nf, &t)
            .map_err(|e| Error::Solver(format!("assembling the projective dynamics matrix failed: {e:?}")))
    }

    /// Factorises the matrix numerically for the step `h` (keeping the symbolic analysis);
    /// a step does it itself when `h` differs from the last one factorised.
    pub fn refactor(&mut self, model: &Model, h: f64) -> Result<()> {
        let a = self.matrix(model, h)?;
        let Some(sym) = &self.sym else { return Ok(()) };
        sym.factorize_numeric_llt(
            &mut self.l,
            a.as_ref(),
            Side::Lower,
            Default::default(),
            Par::Seq,
            MemStack::new(&mut self.buffer),
            Default::default(),
        )
        .map_err(|e| Error::NotPositiveDefinite { detail: format!("{e:?}") })?;
        self.factored_h = Some(h);
        Ok(())
    }

    /// `g(x)` of the current step (its constant pinned terms left out).
    pub fn objective(&self, model: &Model, xn: &[Vector3<f64>], x: &[Vector3<f64>], h: f64) -> f64 {
        let (h2, m) = (h * h, model.masses());
        let mut g = 0.0;
        for &p in &self.particle {
            let p = p as usize;
            g += 0.5 * m[p] * (x[p] - self.y[p]).norm_squared();
        }
        let sp = model.springs();
        // fixed chunks summed in order: the same bits on any thread count
        let springs: Vec<f64> = (0..sp.len())
            .into_par_iter()
            .step_by(4096)
            .map(|start| {
                let mut acc = 0.0;
                for s in start..(start + 4096).min(sp.len()) {
                    let [i, j] = sp.ends[s];
                    let (i, j) = (i as usize, j as usize);
                    let p = x[i] - x[j];
                    let e = p.norm() - sp.rest_length[s];
                    acc += 0.5 * h * self.c[s] * (p - (xn[i] - xn[j])).norm_squared()
                        + 0.5 * h2 * self.k[s] * e * e;
                }
                acc
            })
            .collect();
        g += springs.iter().sum::<f64>();
        for an in model.anchors() {
            let i = an.particle as usize;
            g += 0.5 * h * an.damping * (x[i] - xn[i]).norm_squared()
                + 0.5 * h2 * an.stiffness * (x[i] - an.target).norm_squared();
        }
        g
    }

    /// The constant part of the right-hand side: `M y + h D x_n`, the anchors' `h^2 k t` and
    /// the pinned neighbours' columns.
    fn constant_rhs(&mut self, model: &Model, xn: &[Vector3<f64>], h: f64) {
        let h2 = h * h;
        let (m, sp, anchors) = (model.masses(), model.springs(), model.anchors());
        let (y, k, c, free) = (&self.y, &self.k, &self.c, &self.free);
        let (off, inc, aoff, alist) =
            (&self.inc_offsets, &self.incident, &self.anchor_offsets, &self.anchors);
        let particle = &self.particle;
        self.rhs0.par_iter_mut().enumerate().with_min_len(256).for_each(|(a, out)| {
            let p = particle[a] as usize;
            let mut acc = y[p] * m[p];
            for &an in &alist[aoff[p] as usize..aoff[p + 1] as usize] {
                let an = &anchors[an as usize];
                acc += xn[p] * (h * an.damping) + an.target * (h2 * an.stiffness);
            }
            for &code in &inc[off[p] as usize..off[p + 1] as usize] {
                let s = (code / 2) as usize;
                let [i, j] = sp.ends[s];
                let other = if code % 2 == 0 { j } else { i } as usize;
                acc += (xn[p] - xn[other]) * (h * c[s]);
                if free[other] == u32::MAX {
                    acc += xn[other] * (h * c[s] + h2 * k[s]);
                }
            }
            *out = acc;
        });
    }

    /// One plain local/global iteration from `self.x` into `self.x_hat`.
    fn iterate(&mut self, model: &Model, h: f64) {
        let h2 = h * h;
        let sp = model.springs();
        let x = &self.x;
        // local step: project every spring onto its rest length
        self.d.par_iter_mut().enumerate().with_min_len(1024).for_each(|(s, d)| {
            let [i, j] = sp.ends[s];
            let p = x[i as usize] - x[j as usize];
            let len = p.norm();
            let r = sp.rest_length[s];
            // coincident ends: any direction is as close; take x
            *d = if len > 0.0 { p * (r / len) } else { Vector3::new(r, 0.0, 0.0) };
        });
        // global step: gather J d per free particle in spring order, then solve 3 columns
        let nf = self.particle.len();
        if nf == 0 {
            return;
        }
        let (d, k, off, inc, particle, rhs0) =
            (&self.d, &self.k, &self.inc_offsets, &self.incident, &self.particle, &self.rhs0);
        let (cx, rest) = self.rhs.split_at_mut(nf);
        let (cy, cz) = rest.split_at_mut(nf);
        cx.par_iter_mut()
            .zip(cy.par_iter_mut())
            .zip(cz.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(a, ((bx, by), bz))| {
                let p = particle[a] as usize;
                let mut acc = rhs0[a];
                for &code in &inc[off[p] as usize..off[p + 1] as usize] {
                    let s = (code / 2) as usize;
                    let jd = d[s] * (h2 * k[s]);
                    if code % 2 == 0 { acc += jd } else { acc -= jd }
                }
                (*bx, *by, *bz) = (acc.x, acc.y, acc.z);
            });
        if let Some(sym) = &self.sym {
            let llt = LltRef::new(sym, &self.l);
            llt.solve_in_place_with_conj(
                Conj::No,
                MatMut::from_column_major_slice_mut(&mut self.rhs, nf, 3),
                Par::Seq,
                MemStack::new(&mut self.buffer),
            );
        }
        self.x_hat.copy_from_slice(&self.x);
        for (a, &p) in self.particle.iter().enumerate() {
            self.x_hat[p as usize] = Vector3::new(self.rhs[a], self.rhs[nf + a], self.rhs[2 * nf + a]);
        }
    }
}

/// `|a - b|` over all particles.
fn distance(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(a, b)| (a - b).norm_squared()).sum::<f64>().sqrt()
}

impl Integrator for ProjectiveDynamics {
    fn name(&self) -> &'static str {
        "projective_dynamics"
    }

    /// New stiffnesses or dampings: the matrix changes, so the next step factorises it again
    /// (numerically; the symbolic analysis of its unchanged sparsity is kept).
    fn parameters_changed(&mut self, model: &Model) -> Result<()> {
        let (sp, law) = (model.springs(), model.spring_law());
        self.k = sp
            .stiffness
            .iter()
            .zip(&sp.rest_length)
            .map(|(&ks, &r)| law.effective_stiffness(ks, r))
            .collect();
        self.c.clone_from(&sp.damping);
        self.factored_h = None;
        self.reset();
        Ok(())
    }

    fn step(&mut self, s: &mut Step<'_>) -> Result<StepStats> {
        let Step { model, forces, cur, next, h } = s;
        let (model, cur, h): (&Model, &State, f64) = (model, cur, *h);
        if self.factored_h != Some(h) {
            self.refactor(model, h)?;
        }
        // the explicit forces at the start of the step: gravity, obstacles, external forces
        let (m, w, g) = (model.masses(), model.inv_masses(), model.gravity());
        for (i, f) in self.f_ext.iter_mut().enumerate() {
            *f = g * m[i];
            for o in model.obstacles() {
                *f += obstacle_force(o, cur.x[i], cur.v[i]);
            }
        }
        for e in forces.externals() {
            e.add_forces(&cur.x, &cur.v, &mut self.f_ext);
        }
        for (i, (y, f)) in self.y.iter_mut().zip(&self.f_ext).enumerate() {
            *y = if self.free[i] == u32::MAX { cur.x[i] } else { cur.x[i] + (cur.v[i] + f * (h * w[i])) * h };
        }
        self.constant_rhs(model, &cur.x, h);
        self.x.copy_from_slice(&self.y);
        self.x_prev.copy_from_slice(&self.y);
        self.history.clear();
        let mut g_k = self.objective(model, &cur.x, &self.x, h);
        self.history.push(g_k);
        let iterations = self.options.iterations;
        let mut accelerate = self.options.acceleration == Acceleration::Chebyshev;
        let warm_up = WARM_UP.min(iterations.saturating_sub(1)).max(1);
        let (mut rho, mut omega, mut last_step_len) = (self.options.rho.unwrap_or(0.0), 1.0, 0.0);
        for it in 0..iterations {
            self.iterate(model, h);
            let step_len = distance(&self.x_hat, &self.x);
            if accelerate && it + 1 < warm_up && self.options.rho.is_none() && last_step_len > 0.0 {
                rho = (step_len / last_step_len).min(0.999);
            }
            last_step_len = step_len;
            if !accelerate || it + 1 < warm_up {
                std::mem::swap(&mut self.x_prev, &mut self.x);
                std::mem::swap(&mut self.x, &mut self.x_hat);
                if self.record || accelerate || it + 2 >= iterations {
                    g_k = self.objective(model, &cur.x, &self.x, h);
                    self.history.push(g_k);
                }
                continue;
            }
            omega = if it + 1 == warm_up { 2.0 / (2.0 - rho * rho) } else { 4.0 / (4.0 - rho * rho * omega) };
            // x_prev <- omega (x_hat - x_prev) + x_prev, the accelerated iterate; then the
            // roles rotate (x_prev <- x, x <- accelerated)
            for (xp, xh) in self.x_prev.iter_mut().zip(&self.x_hat) {
                *xp += (xh - *xp) * omega;
            }
            let g_acc = self.objective(model, &cur.x, &self.x_prev, h);
            if g_acc.is_finite() && g_acc <= g_k {
                std::mem::swap(&mut self.x_prev, &mut self.x);
                g_k = g_acc;
            } else {
                // the accelerated iterate went uphill: keep the plain one and stop accelerating
                accelerate = false;
                self.x_prev.copy_from_slice(&self.x);
                std::mem::swap(&mut self.x, &mut self.x_hat);
                g_k = self.objective(model, &cur.x, &self.x, h);
            }
            self.history.push(g_k);
        }
        for (i, ((x, v), &wi)) in next.x.iter_mut().zip(next.v.iter_mut()).zip(w).enumerate() {
            if self.free[i] == u32::MAX || wi == 0.0 {
                (*x, *v) = (cur.x[i], Vector3::zeros());
            } else {
                *x = self.x[i];
                *v = (self.x[i] - cur.x[i]) / h;
            }
        }
        next.t = cur.t + h;
        let (g0, gk) = (self.history[0], g_k);
        let prev = self.history[self.history.len() - 2];
        let total = g0 - gk;
        Ok(StepStats {
            iterations,
            residual: if total > 0.0 { (prev - gk).max(0.0) / total } else { 0.0 },
            ..Default::default()
        })
    }
}
