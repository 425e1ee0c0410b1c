//! Implicit (backward) Euler with the Baraff-Witkin linearisation (seed parts 7 to 9):
//!
//! ```text
//! (M - h D - h^2 K) dv = h (f(x, v) + h K v),   v += dv,   x += h v
//! ```
//!
//! with `K = df/dx` and `D = df/dv` at the start of the step (their symmetric, negative
//! semi-definite part: see [`crate::forces::jacobian`]). `newton_iterations > 1` goes on with
//! Newton's method on the full backward Euler equations `M (v1 - v0) = h f(x0 + h v1, v1)`,
//! refreshing `K` and `D` at each iterate. Pinned particles are removed from the system: it
//! has three unknowns per free particle.
//!
//! The matrix's sparsity pattern (a 3x3 block for every free particle and for both
//! orientations of every spring between free particles) is built once, when the simulation
//! starts; each step refills its values in place. Two solvers work on it: preconditioned
//! conjugate gradients (warm-started with the previous step's `dv`) and faer's sparse
//! Cholesky (`L L^T`, the symbolic analysis done once). Conjugate gradients apply the system
//! spring by spring (`linear/operator.rs`: each spring's symmetric block stored once, gathered
//! per free particle) without assembling it, preconditioned by none, Jacobi, 3x3 block Jacobi
//! or (the default) smoothed-aggregation multigrid on 3x3 blocks (`linear/multigrid`), which
//! takes a small fraction of block Jacobi's iterations.
//!
//! External forces that couple particles (contacts between bodies) add blocks the fixed
//! pattern lacks. Conjugate gradients apply them matrix-free on top of the pattern (with
//! block Jacobi); Cholesky factorises the pattern plus the blocks the forces list
//! ([`crate::ExternalForce::coupling_blocks`]), analysed afresh at each such step, since the
//! contacts change the sparsity.
//!
//! Contacts with planes and spheres that start within a step: linearised at the step's start,
//! where a particle is still outside, the penalty would be off for the whole step, and the
//! particle would come out of it as deep as its speed takes it (1.25 cm at 3 m/s and 240 Hz)
//! with `k d^2 / 2` stored, 8 J at k = 1e5 for a vertex whose fall brought a thousandth of
//! that (even from rest, gravity alone takes a particle `g h^2` = 0.17 mm in). So a particle
//! outside that explicit Euler's prediction `x + h (v + h f / m)` puts inside gets the
//! penalty's spring and damper in the system from the start: it stops near where the step
//! began, at most a step's travel short of the surface, a cushion that closes over the next
//! steps. With this and the Coulomb friction linearised by its secant (see
//! [`crate::forces::jacobian`]), a soft torus dropped on a floor of k = 1e5 never exceeds the
//! 11.0 J it starts with, where it had reached 4.8 kJ. External forces get the same chance
//! through [`crate::ExternalForce::begin_step_ahead`], which the simulation calls for this
//! integrator with where the step heads, `x + h (v + h g)`: hooke-collide's contacts between
//! bodies and its mesh obstacles look there.
//!
//! First order, unconditionally stable (on linear springs), with numerical damping that grows
//! with `h`. The assembly, the spring operator and the multigrid's products run on several
//! threads, each output written by one task summing in a fixed order (dot products are
//! sequential); the Cholesky factorisation runs on one (`Par::Seq`: faer's parallel
//! factorisation measured slower here). The results do not depend on the thread count.
//!
//! Files: `options.rs` (the options), `pattern.rs` (the sparsity pattern, built once),
//! `assemble.rs` (the values, each step), `solve.rs` (the linear solves), this file (the
//! integrator and its Newton loop); the linear algebra lives in `crate::linear`.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::matrix_free::conjugate_gradient::{
    CgError, CgParams, conjugate_gradient, conjugate_gradient_scratch,
};
use faer::matrix_free::{InitialGuessStatus, LinOp, Precond};
use faer::prelude::ReborrowMut;
use faer::sparse::linalg::cholesky::{SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, Triplet};
use faer::{ColMut, ColRef, MatMut, MatRef, Par, Side};
use nalgebra::{Matrix3, Vector3};

use super::{Integrator, Step, StepStats, zeros};
use crate::error::{Error, Result};
use crate::forces::ForceField;
use crate::forces::jacobian::{Jacobian, obstacle_blocks, spring_blocks};
use crate::forces::obstacle::penetration;
use crate::forces::spring::{SpringEnds, SpringParams};
use crate::linear::cg::{BlockJacobi, BlockPrecond, CgEnd, CgWork, pcg};
use crate::linear::multigrid::{Multigrid, strong_graph};
use crate::linear::operator::{BlockOp, SpringOperator, Sym3, block_inverse};
use crate::model::Model;
use crate::state::State;

mod assemble;
mod options;
mod pattern;
mod solve;
#[cfg(test)]
mod tests;

use crate::linear::cholesky::{LltPrecond, factorize_and_solve, not_positive_definite, relative_residual};
pub use options::{ImplicitOptions, LinearSolver, Preconditioner, Unconverged};
use pattern::{BlockDiagonal, Pattern};

/// Up to this many unknowns, conjugate gradients with the multigrid preconditioner solve a
/// system coupled by contacts with its whole Cholesky factorisation (analysed afresh each
/// step) rather than with block Jacobi, whose iterations the contacts' friction multiplies:
/// two soft boxes of 511 particles stacked took 180 block-Jacobi iterations a step, 7.2 s for
/// 2 s simulated, against 1.8 s factorised. Above it the fill-in of a 3D mesh's factor makes
/// the factorisation the dearer one.
pub const DIRECT_COUPLED_MAX_DOF: usize = 12_000;

/// Implicit Euler; owns the pattern, the values, the factorisation and every buffer.
pub struct ImplicitEuler {
    options: ImplicitOptions,
    pattern: Pattern,
    values: Vec<f64>,
    f: Vec<Vector3<f64>>,
    /// `K v` per particle.
    kv: Vec<Vector3<f64>>,
    /// `K v` per free particle (written in parallel, then spread to `kv`).
    kv_free: Vec<Vector3<f64>>,
    /// Per spring: `B`.
    spring_b: Vec<Matrix3<f64>>,
    /// The system spring by spring (each spring's `h C + h^2 B`, each free particle's
    /// diagonal block): the operator of conjugate gradients.
    op: SpringOperator,
    /// The preconditioners of conjugate gradients on `op`.
    jacobi: BlockJacobi,
    multigrid: Option<Multigrid>,
    cg_work: CgWork,
    /// `rhs` and `dv` as 3-vectors, for conjugate gradients on `op`.
    rhs3: Vec<Vector3<f64>>,
    dv3: Vec<Vector3<f64>>,
    /// Per free particle: mass, obstacle and anchor terms of its diagonal block.
    diag_extra: Vec<Matrix3<f64>>,
    /// Per particle: the external forces' (contacts') diagonal blocks of df/dx and df/dv.
    ext_k: Vec<Matrix3<f64>>,
    ext_d: Vec<Matrix3<f64>>,
    /// The external forces' coupling (off-diagonal) blocks times `v`, when they couple particles.
    ext_kv: Vec<Vector3<f64>>,
    rhs: Vec<f64>,
    /// The unknown of the linear solve (kept between steps: CG's warm start).
    dv: Vec<f64>,
    /// The velocity iterate of Newton's method.
    v1: Vec<Vector3<f64>>,
    x1: Vec<Vector3<f64>>,
    precond: BlockDiagonal,
    cholesky: Option<(SymbolicCholesky<usize>, Vec<f64>)>,
    buffer: MemBuffer,
    /// The last coupled system's analysis (contacts), reused while its pattern repeats.
    coupled: Option<solve::CoupledFactor>,
}

impl std::fmt::Debug for ImplicitEuler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ImplicitEuler")
            .field("options", &self.options)
            .field("dof", &self.pattern.ndof())
            .field("nonzeros", &self.values.len())
            .finish_non_exhaustive()
    }
}

impl ImplicitEuler {
    /// A failed solve of a system whose values overflowed is that overflow, not the solver's
    /// complaint about it (an indefinite matrix, a breakdown at a NaN residual).
    fn explain(&self, e: Error) -> Error {
        let blocks = self.spring_b.iter().flat_map(|b| b.iter());
        // squares of values beyond 1e150 overflow inside the solvers
        if self.values.iter().chain(&self.rhs).chain(blocks).all(|v| v.abs() < 1e150) {
            return e;
        }
        Error::Solver(
            "the implicit Euler system overflows (values whose squares are beyond the range of float64): a stiffness or damping too \
             large for dt (k dt^2, c dt), or positions or velocities too large"
                .into(),
        )
    }

    /// Marks `stats` when a solve ended above the tolerance (and refuses the step when the
    /// options say so).
    fn check_converged(&self, stats: &mut StepStats, iterations: u32, residual: f64) -> Result<()> {
        let tolerance = self.options.tolerance;
        if residual <= tolerance {
            return Ok(());
        }
        stats.unconverged = true;
        if self.options.on_unconverged == Unconverged::Raise {
            return Err(Error::Solver(format!(
                "the {} solve ended at relative residual {residual:.2e} after {iterations} iterations, above the \
                 tolerance {tolerance:.0e} (raise max_iterations, choose preconditioner=\"multigrid\" or \
                 solver=\"cholesky\", or loosen the tolerance)",
                self.options.solver.name()
            )));
        }
        Ok(())
    }

    /// Builds the pattern (and, for Cholesky, the symbolic factorisation) of `model`.
    pub fn new(model: &Model, options: ImplicitOptions) -> Result<Self> {
        options.validate()?;
        let pattern = Pattern::new(model);
        let n = model.particle_count();
        let nf = pattern.particle.len();
        let ndof = pattern.ndof();
        let values = vec![0.0; pattern.symbolic.row_idx().len()];
        let precond = BlockDiagonal { inverse: vec![Matrix3::identity(); pattern.particle.len()] };
        let free = {
            let mut free = vec![u32::MAX; n];
            for (a, &p) in pattern.particle.iter().enumerate() {
                free[p as usize] = a as u32;
            }
            free
        };
        let ends: Vec<[u32; 2]> =
            model.springs().ends.iter().map(|&[i, j]| [free[i as usize], free[j as usize]]).collect();
        let op = SpringOperator::new(&ends, nf);
        let multigrid = (options.solver == LinearSolver::Cg
            && options.preconditioner == Preconditioner::Multigrid)
            .then(|| Multigrid::new(&op, Some(strong_graph(&op, &model.springs().rest_length))));
        let (cholesky, buffer) = match options.solver {
            LinearSolver::Cholesky => {
                let sym = factorize_symbolic_cholesky(
                    pattern.symbolic.as_ref(),
                    Side::Lower,
                    SymmetricOrdering::Amd,
                    Default::default(),
                )
                .map_err(|e| Error::Solver(format!("symbolic Cholesky analysis failed: {e:?}")))?;
                let req = StackReq::any_of(&[
                    sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
                    sym.solve_in_place_scratch::<f64>(1, Par::Seq),
                ]);
                let l = vec![0.0; sym.len_val()];
                (Some((sym, l)), MemBuffer::new(req))
            }
            LinearSolver::Cg => {
                let a = SparseColMatRef::new(pattern.symbolic.as_ref(), &values);
                (None, MemBuffer::new(conjugate_gradient_scratch(&precond, a, 1, Par::Seq)))
            }
        };
        Ok(Self {
            options,
            pattern,
            values,
            f: zeros(n),
            kv: zeros(n),
            kv_free: vec![Vector3::zeros(); nf],
            spring_b: vec![Matrix3::zeros(); model.spring_count()],
            op,
            jacobi: BlockJacobi { inverse: vec![Matrix3::identity(); nf] },
            multigrid,
            cg_work: CgWork::default(),
            rhs3: vec![Vector3::zeros(); nf],
            dv3: vec![Vector3::zeros(); nf],
            diag_extra: vec![Matrix3::zeros(); nf],
            ext_k: vec![Matrix3::zeros(); model.particle_count()],
            ext_d: vec![Matrix3::zeros(); model.particle_count()],
            ext_kv: zeros(model.particle_count()),
            rhs: vec![0.0; ndof],
            dv: vec![0.0; ndof],
            v1: zeros(n),
            x1: zeros(n),
            precond,
            cholesky,
            buffer,
            coupled: None,
        })
    }

    /// Conjugate gradients' settings from the options.
    fn cg_params(&self) -> CgParams<f64> {
        CgParams {
            // faer 0.24 leaves the residual unset with `Zero`: always pass MaybeNonZero
            initial_guess: InitialGuessStatus::MaybeNonZero,
            abs_tolerance: 0.0,
            rel_tolerance: self.options.tolerance,
            max_iters: self.options.max_iterations as usize,
            ..Default::default()
        }
    }

    /// The block-diagonal preconditioners from the diagonal blocks (block Jacobi also stands
    /// in for multigrid in the coupled solve).
    fn update_preconditioner(&mut self) {
        let pre = self.options.preconditioner;
        for ((inv, inv3), block) in
            self.precond.inverse.iter_mut().zip(&mut self.jacobi.inverse).zip(&self.op.diag)
        {
            *inv = match pre {
                Preconditioner::None => Matrix3::identity(),
                Preconditioner::Jacobi => Matrix3::from_diagonal(&block.diagonal().map(|d| 1.0 / d)),
                Preconditioner::BlockJacobi | Preconditioner::Multigrid => block_inverse(block),
            };
            *inv3 = *inv;
        }
    }
}

/// Beyond this coordinate magnitude [m] the squared lengths of the springs' Jacobians overflow.
const MAX_POSITION: f64 = 1e100;

/// The error that names the first particle whose position is too large for the implicit solve
/// (checked before each step: otherwise the solve fails, blaming compressed springs, or the
/// state turns non-finite); `None` when all are within range.
fn huge_position(x: &[Vector3<f64>]) -> Option<Error> {
    let (i, p) = x.iter().enumerate().find(|(_, p)| p.amax() > MAX_POSITION)?;
    Some(Error::Solver(format!(
        "particle {i}'s position [{:e}, {:e}, {:e}] m is too large for implicit Euler: positions must \
         be within {MAX_POSITION:e} m of the origin (squared lengths overflow beyond)",
        p.x, p.y, p.z
    )))
}

impl Integrator for ImplicitEuler {
    fn name(&self) -> &'static str {
        "implicit_euler"
    }

    /// Forgets the warm start of conjugate gradients (the previous step's `dv`), so that a
    /// state set from outside steps to the same bits as a fresh simulation from it.
    fn reset(&mut self) {
        self.dv.fill(0.0);
        self.dv3.fill(Vector3::zeros());
    }

    fn step(&mut self, s: &mut Step<'_>) -> Result<StepStats> {
        let Step { model, forces, cur, next, h } = s;
        let (model, cur, h): (&Model, &State, f64) = (model, cur, *h);
        let w = model.inv_masses();
        let m = model.masses();
        let mut stats = StepStats::default();
        if let Some(e) = huge_position(&cur.x) {
            return Err(e);
        }
        // Newton iteration 1 (Baraff-Witkin): linearised at (x0, v0)
        forces.eval(model, &cur.x, &cur.v, &mut self.f);
        self.assemble(model, forces, &cur.x, &cur.v, h);
        for (a, &p) in self.pattern.particle.iter().enumerate() {
            let p = p as usize;
            let r = (self.f[p] + self.kv[p] * h) * h;
            self.rhs[3 * a..3 * a + 3].copy_from_slice(r.as_slice());
        }
        let (it, res) = self.solve(forces, &cur.x, &cur.v, h).map_err(|e| self.explain(e))?;
        stats.iterations += it;
        stats.residual = res;
        self.check_converged(&mut stats, it, res)?;
        self.v1.copy_from_slice(&cur.v);
        for (a, &p) in self.pattern.particle.iter().enumerate() {
            self.v1[p as usize] += Vector3::new(self.dv[3 * a], self.dv[3 * a + 1], self.dv[3 * a + 2]);
        }
        // further Newton iterations on M (v1 - v0) = h f(x0 + h v1, v1)
        for _ in 1..self.options.newton_iterations {
            for i in 0..cur.x.len() {
                self.x1[i] = cur.x[i] + self.v1[i] * h;
            }
            forces.eval(model, &self.x1, &self.v1, &mut self.f);
            let (x1, v1) = (std::mem::take(&mut self.x1), std::mem::take(&mut self.v1));
            self.assemble(model, forces, &x1, &v1, h);
            for (a, &p) in self.pattern.particle.iter().enumerate() {
                let p = p as usize;
                let r = self.f[p] * h - (v1[p] - cur.v[p]) * m[p];
                self.rhs[3 * a..3 * a + 3].copy_from_slice(r.as_slice());
            }
            self.dv.fill(0.0); // the Newton correction has no useful warm start
            let solved = self.solve(forces, &x1, &v1, h);
            (self.x1, self.v1) = (x1, v1);
            let (it, res) = solved.map_err(|e| self.explain(e))?;
            stats.iterations += it;
            stats.residual = res;
            self.check_converged(&mut stats, it, res)?;
            for (a, &p) in self.pattern.particle.iter().enumerate() {
                self.v1[p as usize] += Vector3::new(self.dv[3 * a], self.dv[3 * a + 1], self.dv[3 * a + 2]);
            }
        }
        // warm start of the next step's first solve: this step's whole dv
        for (a, &p) in self.pattern.particle.iter().enumerate() {
            let d = self.v1[p as usize] - cur.v[p as usize];
            self.dv[3 * a..3 * a + 3].copy_from_slice(d.as_slice());
        }
        for (i, ((x, v), &wi)) in next.x.iter_mut().zip(next.v.iter_mut()).zip(w).enumerate() {
            *v = if wi == 0.0 { Vector3::zeros() } else { self.v1[i] };
            *x = cur.x[i] + *v * h;
        }
        next.t = cur.t + h;
        Ok(stats)
    }
}
