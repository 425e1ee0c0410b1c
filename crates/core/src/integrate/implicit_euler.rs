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
//! spring by spring (`block_ops.rs`: each spring's symmetric block stored once, gathered per
//! free particle) without assembling it, preconditioned by none, Jacobi, 3x3 block Jacobi or
//! (the default) smoothed-aggregation multigrid on 3x3 blocks (`multigrid.rs`). On the
//! cloth-81 benchmark multigrid takes about 20 iterations per step at tolerance 1e-8 where
//! block Jacobi takes about 400, and beats the Cholesky factorisation per step.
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
//! factorisation measured slower here, 141 ms against 80 ms on cloth-81). The results do not
//! depend on the thread count.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::matrix_free::conjugate_gradient::{
    CgError, CgParams, conjugate_gradient, conjugate_gradient_scratch,
};
use faer::matrix_free::{InitialGuessStatus, LinOp, Precond};
use faer::prelude::ReborrowMut;
use faer::sparse::linalg::cholesky::{SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, Triplet};
use faer::{ColMut, ColRef, Conj, MatMut, MatRef, Par, Side};
use nalgebra::{Matrix3, Vector3};

use super::block_ops::{BlockJacobi, BlockOp, CgEnd, CgWork, SpringOperator, Sym3, block_inverse, pcg};
use super::multigrid::Multigrid;
use super::{Integrator, Step, StepStats, zeros};
use crate::error::{Error, Result};
use crate::forces::ForceField;
use crate::forces::jacobian::{Jacobian, obstacle_blocks, spring_blocks};
use crate::forces::spring::{SpringEnds, SpringParams};
use crate::forces::obstacle::penetration;
use crate::model::Model;
use crate::state::State;

/// Up to this many unknowns, conjugate gradients with the multigrid preconditioner solve a
/// system coupled by contacts with its whole Cholesky factorisation (analysed afresh each
/// step) rather than with block Jacobi, whose iterations the contacts' friction multiplies:
/// two soft boxes of 511 particles stacked took 180 block-Jacobi iterations a step, 7.2 s for
/// 2 s simulated, against 1.8 s factorised. Above it the fill-in of a 3D mesh's factor makes
/// the factorisation the dearer one.
pub const DIRECT_COUPLED_MAX_DOF: usize = 12_000;

/// The linear solver of each Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// Preconditioned conjugate gradients (faer), warm-started.
    #[default]
    Cg,
    /// Sparse Cholesky `L L^T` (faer), symbolic analysis reused every step.
    Cholesky,
}

/// The preconditioner of conjugate gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Preconditioner {
    /// None.
    None,
    /// The inverse of the diagonal.
    Jacobi,
    /// The inverse of each particle's 3x3 diagonal block.
    BlockJacobi,
    /// Smoothed-aggregation algebraic multigrid on 3x3 blocks, one V-cycle per iteration
    /// (`integrate/multigrid.rs`). With external forces that couple particles (contacts
    /// between bodies), the coupled system is factorised whole instead (its exact inverse as
    /// the preconditioner: one iteration) up to [`DIRECT_COUPLED_MAX_DOF`] unknowns, and
    /// preconditioned by block Jacobi above.
    #[default]
    Multigrid,
}

impl LinearSolver {
    /// Parses "cg" or "cholesky".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "cg" => Ok(Self::Cg),
            "cholesky" => Ok(Self::Cholesky),
            _ => Err(Error::UnknownName { what: "solver", name: name.into(), expected: "cg, cholesky" }),
        }
    }
    /// The name accepted by [`LinearSolver::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Cg => "cg",
            Self::Cholesky => "cholesky",
        }
    }
}

impl Preconditioner {
    /// Parses "none", "jacobi", "block_jacobi" or "multigrid".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "none" => Ok(Self::None),
            "jacobi" => Ok(Self::Jacobi),
            "block_jacobi" => Ok(Self::BlockJacobi),
            "multigrid" => Ok(Self::Multigrid),
            _ => Err(Error::UnknownName {
                what: "preconditioner",
                name: name.into(),
                expected: "none, jacobi, block_jacobi, multigrid",
            }),
        }
    }
    /// The name accepted by [`Preconditioner::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Jacobi => "jacobi",
            Self::BlockJacobi => "block_jacobi",
            Self::Multigrid => "multigrid",
        }
    }
}

/// Options of implicit Euler.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplicitOptions {
    /// Linear solver.
    pub solver: LinearSolver,
    /// Relative residual at which conjugate gradients stop.
    pub tolerance: f64,
    /// Iteration cap of conjugate gradients (per Newton iteration).
    pub max_iterations: u32,
    /// Newton iterations per step (1: the Baraff-Witkin step).
    pub newton_iterations: u32,
    /// Clamp compressed springs' negative transverse stiffness at zero (keeps the system SPD).
    pub clamp_compression: bool,
    /// Preconditioner of conjugate gradients.
    pub preconditioner: Preconditioner,
    /// What a step whose solve ends above `tolerance` does.
    pub on_unconverged: Unconverged,
}

/// What a step does when its linear solve ends above the tolerance (conjugate gradients that
/// reached `max_iterations`, or a factorisation whose solve is less accurate than asked).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Unconverged {
    /// Keep the step, mark it in [`StepStats::unconverged`] (the Python binding warns with a
    /// `RuntimeWarning` naming the residual). The default.
    #[default]
    Warn,
    /// Refuse the step with [`Error::Solver`]; the state stays the last one.
    Raise,
    /// Keep the step, and only record the residual in [`StepStats`].
    Ignore,
}

impl Unconverged {
    /// Parses "warn", "raise" or "ignore".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "warn" => Ok(Self::Warn),
            "raise" => Ok(Self::Raise),
            "ignore" => Ok(Self::Ignore),
            _ => Err(Error::UnknownName {
                what: "on_unconverged",
                name: name.into(),
                expected: "warn, raise, ignore",
            }),
        }
    }

    /// The name accepted by [`Unconverged::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Warn => "warn",
            Self::Raise => "raise",
            Self::Ignore => "ignore",
        }
    }
}

impl Default for ImplicitOptions {
    fn default() -> Self {
        Self {
            solver: LinearSolver::Cg,
            tolerance: 1e-8,
            max_iterations: 500,
            newton_iterations: 1,
            clamp_compression: true,
            preconditioner: Preconditioner::Multigrid,
            on_unconverged: Unconverged::Warn,
        }
    }
}

impl ImplicitOptions {
    /// Checks the options, naming the bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidParameter { name, reason });
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad("tolerance", format!("must be finite and > 0, got {}", self.tolerance));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", "must be >= 1, got 0".into());
        }
        if self.newton_iterations == 0 {
            return bad("newton_iterations", "must be >= 1, got 0".into());
        }
        Ok(())
    }
}

/// The sparsity pattern of `M - h D - h^2 K` over the free degrees of freedom, built once.
#[derive(Debug)]
struct Pattern {
    /// The particle of each free index.
    particle: Vec<u32>,
    /// The free index of each particle (`u32::MAX` for a fixed one).
    free: Vec<u32>,
    symbolic: SymbolicSparseColMat<usize>,
    /// Block rows of each block column (free indices, ascending); block column `a` holds
    /// `9 rows[a].len()` consecutive values.
    rows: Vec<Vec<u32>>,
    /// The global number of each block column's first block.
    entry_start: Vec<usize>,
    /// Springs adding to each block (block `e` is entry `rank` of column `a`, numbered
    /// column by column): `springs[offsets[e]..offsets[e + 1]]`, in spring order. A diagonal
    /// block lists every spring at that particle.
    offsets: Vec<u32>,
    springs: Vec<u32>,
    /// Anchors of each free particle: `anchors[anchor_offsets[a]..anchor_offsets[a + 1]]`.
    anchor_offsets: Vec<u32>,
    anchors: Vec<u32>,
}

impl Pattern {
    fn new(model: &Model) -> Self {
        let n = model.particle_count();
        let mut free = vec![u32::MAX; n];
        let mut particle = Vec::new();
        for (p, (slot, &fixed)) in free.iter_mut().zip(model.fixed()).enumerate() {
            if !fixed {
                *slot = particle.len() as u32;
                particle.push(p as u32);
            }
        }
        let nf = particle.len();
        // block rows of each block column: itself and its free spring neighbours, ascending
        let mut rows: Vec<Vec<u32>> = (0..nf as u32).map(|a| vec![a]).collect();
        for &[i, j] in &model.springs().ends {
            let (a, b) = (free[i as usize], free[j as usize]);
            if a != u32::MAX && b != u32::MAX {
                rows[a as usize].push(b);
                rows[b as usize].push(a);
            }
        }
        for r in &mut rows {
            r.sort_unstable();
            r.dedup();
        }
        let mut col_ptr = Vec::with_capacity(3 * nf + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0usize);
        for r in &rows {
            for _c in 0..3 {
                for &q in r {
                    row_idx.extend_from_slice(&[3 * q as usize, 3 * q as usize + 1, 3 * q as usize + 2]);
                }
                col_ptr.push(row_idx.len());
            }
        }

        // the springs of every block, column by column, in spring order
        let mut entry_start = Vec::with_capacity(nf + 1);
        entry_start.push(0usize);
        for r in &rows {
            entry_start.push(entry_start.last().copied().unwrap_or(0) + r.len());
        }
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); entry_start[nf]];
        for (s, &[i, j]) in model.springs().ends.iter().enumerate() {
            let (a, b) = (free[i as usize], free[j as usize]);
            for (end, other) in [(a, b), (b, a)] {
                if end == u32::MAX {
                    continue;
                }
                let col = end as usize;
                let rank = |q: u32| rows[col].binary_search(&q).expect("block in the pattern");
                lists[entry_start[col] + rank(end)].push(s as u32);
                if other != u32::MAX {
                    lists[entry_start[col] + rank(other)].push(s as u32);
                }
            }
        }
        let (mut offsets, mut springs) = (vec![0u32], Vec::new());
        for l in &lists {
            springs.extend_from_slice(l);
            offsets.push(springs.len() as u32);
        }
        let mut per_particle: Vec<Vec<u32>> = vec![Vec::new(); nf];
        for (k, a) in model.anchors().iter().enumerate() {
            let f = free[a.particle as usize];
            if f != u32::MAX {
                per_particle[f as usize].push(k as u32);
            }
        }
        let (mut anchor_offsets, mut anchors) = (vec![0u32], Vec::new());
        for l in &per_particle {
            anchors.extend_from_slice(l);
            anchor_offsets.push(anchors.len() as u32);
        }
        let symbolic = SymbolicSparseColMat::new_checked(3 * nf, 3 * nf, col_ptr, None, row_idx);
        Self { particle, free, symbolic, rows, entry_start, offsets, springs, anchor_offsets, anchors }
    }

    /// The springs of block `e`.
    fn block_springs(&self, e: usize) -> &[u32] {
        &self.springs[self.offsets[e] as usize..self.offsets[e + 1] as usize]
    }

    fn ndof(&self) -> usize {
        3 * self.particle.len()
    }

    /// The global number of the block at `rank` in block column `a`.
    fn entry(&self, a: usize, rank: usize) -> usize {
        self.entry_start[a] + rank
    }

    /// The global number of particle `a`'s diagonal block.
    fn diag_entry(&self, a: usize) -> usize {
        let rank = self.rows[a].binary_search(&(a as u32)).expect("diagonal block");
        self.entry(a, rank)
    }
}

/// A block-diagonal preconditioner: the inverse of each particle's 3x3 diagonal block (or of
/// its diagonal only, for Jacobi).
#[derive(Debug, Clone, Default)]
struct BlockDiagonal {
    inverse: Vec<Matrix3<f64>>,
}

impl LinOp<f64> for BlockDiagonal {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        3 * self.inverse.len()
    }
    fn ncols(&self) -> usize {
        3 * self.inverse.len()
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        for k in 0..rhs.ncols() {
            let (src, mut dst) = (rhs.col(k), out.rb_mut().col_mut(k));
            match (src.try_as_col_major(), dst.rb_mut().try_as_col_major_mut()) {
                (Some(src), Some(dst)) => {
                    let (src, dst) = (src.as_slice(), dst.as_slice_mut());
                    for ((inv, s), d) in
                        self.inverse.iter().zip(src.chunks_exact(3)).zip(dst.chunks_exact_mut(3))
                    {
                        let y = inv * Vector3::new(s[0], s[1], s[2]);
                        d.copy_from_slice(y.as_slice());
                    }
                }
                _ => {
                    for (p, inv) in self.inverse.iter().enumerate() {
                        let r = Vector3::new(*src.get(3 * p), *src.get(3 * p + 1), *src.get(3 * p + 2));
                        let y = inv * r;
                        for d in 0..3 {
                            *dst.rb_mut().get_mut(3 * p + d) = y[d];
                        }
                    }
                }
            }
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack)
    }
}

impl Precond<f64> for BlockDiagonal {}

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
            .then(|| {
                Multigrid::new(&op, Some(super::multigrid::strong_graph(&op, &model.springs().rest_length)))
            });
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
        })
    }

    /// Refills `M - h D - h^2 K` at `(x, v)`, and `K v` per particle, in three parallel passes
    /// that each write only their own outputs (spring blocks; per-particle terms; block
    /// columns gathering their springs in spring order): the same bits on any thread count.
    /// `self.f` must hold the force at `(x, v)` (for the obstacles' contacts that start within
    /// the step).
    fn assemble(
        &mut self,
        model: &Model,
        forces: &ForceField,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        h: f64,
    ) {
        use rayon::prelude::*;
        let external = forces.external_jacobian_diagonals(x, v, &mut self.ext_k, &mut self.ext_d);
        let coupled = external && forces.externals_couple();
        if coupled {
            // the coupling blocks' share of K v, so that the right-hand side's K v stays exact
            let mut dv_unused = zeros(x.len());
            forces.external_coupling_product(x, v, v, &mut self.ext_kv, &mut dv_unused);
        }
        let (ext_k, ext_d, ext_kv) = (&self.ext_k, &self.ext_d, &self.ext_kv);
        let mode = Jacobian::System { clamp: self.options.clamp_compression };
        let h2 = h * h;
        let (sp, law) = (model.springs(), model.spring_law());
        // 1. per spring: B and the diagonal contribution h C + h^2 B
        self.spring_b.par_iter_mut().zip(self.op.on.par_iter_mut()).enumerate().with_min_len(1024).for_each(
            |(s, (b_out, on_out))| {
                let [i, j] = sp.ends[s];
                let (i, j) = (i as usize, j as usize);
                let (b, c) = spring_blocks(&SpringEnds::of(x, v, i, j), &SpringParams::of(model, s), mode);
                *b_out = b;
                *on_out = Sym3::from_matrix(&(c * h + b * h2));
            },
        );
        // 2. per free particle: mass, obstacles and anchors on the diagonal, and K v
        let p = &self.pattern;
        let (spring_b, spring_on) = (&self.spring_b, &self.op.on);
        // the force at (x, v), evaluated before the assembly: with it, where a particle would be
        // at the step's end if nothing changed (explicit Euler's prediction)
        let (f, inv_mass) = (&self.f, model.inv_masses());
        self.diag_extra
            .par_iter_mut()
            .zip(self.kv_free.par_iter_mut())
            .zip(self.op.diag.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(a, ((extra, kv), diag))| {
                let i = p.particle[a] as usize;
                let mut block = Matrix3::identity() * model.masses()[i];
                let mut acc = Vector3::zeros();
                if external {
                    block -= ext_d[i] * h + ext_k[i] * h2;
                    acc += ext_k[i] * v[i];
                    if coupled {
                        acc += ext_kv[i];
                    }
                }
                for o in model.obstacles() {
                    let (mut k, mut d) = obstacle_blocks(o, x[i], v[i], mode);
                    if k == Matrix3::zeros()
                        && d == Matrix3::zeros()
                        && let Some((_, n)) =
                            penetration(&o.shape, x[i] + (v[i] + f[i] * (h * inv_mass[i])) * h)
                    {
                        // outside now, inside by the step's end: the penalty's spring and damper
                        // act in this step's system already (see the module's notes on contacts
                        // that start within a step)
                        let nn = n * n.transpose();
                        k = -nn * o.stiffness;
                        d = -nn * o.damping;
                    }
                    block -= d * h + k * h2;
                    acc += k * v[i];
                }
                for &an in &p.anchors[p.anchor_offsets[a] as usize..p.anchor_offsets[a + 1] as usize] {
                    let anchor = &model.anchors()[an as usize];
                    let ends = SpringEnds::to_point(x[i], v[i], anchor.target);
                    let (b, c) = spring_blocks(&ends, &SpringParams::anchor(anchor), mode);
                    block += c * h + b * h2; // the anchor's K = -B, D = -C
                    acc -= b * v[i];
                }
                let diag_entry = p.diag_entry(a);
                let mut full = block;
                for &s in p.block_springs(diag_entry) {
                    let [si, sj] = sp.ends[s as usize];
                    let other = if si as usize == i { sj } else { si } as usize;
                    acc += spring_b[s as usize] * (v[other] - v[i]);
                    full += spring_on[s as usize].to_matrix(); // -h D_ii - h^2 K_ii with K_ii = -B
                }
                *extra = block;
                *kv = acc;
                *diag = full;
            });
        for (a, &i) in p.particle.iter().enumerate() {
            self.kv[i as usize] = self.kv_free[a];
        }
        // conjugate gradients on the spring operator need no assembled matrix
        if self.cholesky.is_none() && !coupled {
            return;
        }
        // 3. per block column: every block gathers its springs
        let diag_full = &self.op.diag;
        let mut columns = Vec::with_capacity(p.rows.len());
        let mut rest: &mut [f64] = &mut self.values;
        for r in &p.rows {
            let (head, tail) = rest.split_at_mut(9 * r.len());
            columns.push(head);
            rest = tail;
        }
        columns.into_par_iter().enumerate().with_min_len(64).for_each(|(a, vals)| {
            let len = p.rows[a].len();
            for (rank, &q) in p.rows[a].iter().enumerate() {
                let e = p.entry(a, rank);
                let m = if q as usize == a {
                    diag_full[a]
                } else {
                    let mut m = Matrix3::zeros();
                    for &s in p.block_springs(e) {
                        m -= spring_on[s as usize].to_matrix(); // -h D_ij - h^2 K_ij with K_ij = B
                    }
                    m
                };
                for c in 0..3 {
                    for r in 0..3 {
                        vals[c * 3 * len + 3 * rank + r] = m[(r, c)];
                    }
                }
            }
        });
    }

    /// Solves the assembled system for `self.rhs`, writing `self.dv`; returns (iterations,
    /// relative residual).
    fn solve(
        &mut self,
        forces: &ForceField,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        h: f64,
    ) -> Result<(u32, f64)> {
        let b_norm = self.rhs.iter().map(|v| v * v).sum::<f64>().sqrt();
        // a system at rest: squares of such tiny values underflow inside the solvers
        if b_norm < 1e-150 {
            self.dv.fill(0.0);
            return Ok((0, 0.0));
        }
        if self.cholesky.is_none() {
            self.update_preconditioner();
        }
        if forces.externals_couple() {
            return self.solve_coupled(forces, x, v, h);
        }
        if let Some((sym, l)) = &mut self.cholesky {
            let a = SparseColMatRef::new(self.pattern.symbolic.as_ref(), &self.values);
            factorize_and_solve(sym, l, a, &self.rhs, &mut self.dv, &mut self.buffer)?;
            return Ok((1, relative_residual(a, &self.dv, &self.rhs, b_norm)));
        }
        // conjugate gradients on the spring operator
        for (a, (r, d)) in self.rhs3.iter_mut().zip(self.dv3.iter_mut()).enumerate() {
            *r = Vector3::new(self.rhs[3 * a], self.rhs[3 * a + 1], self.rhs[3 * a + 2]);
            *d = Vector3::new(self.dv[3 * a], self.dv[3 * a + 1], self.dv[3 * a + 2]);
        }
        let pre: &mut dyn super::block_ops::BlockPrecond = match &mut self.multigrid {
            Some(mg) => {
                mg.refresh(&self.op).map_err(not_positive_definite)?;
                mg
            }
            None => &mut self.jacobi,
        };
        let (tol, max) = (self.options.tolerance, self.options.max_iterations);
        let end = pcg(&self.op, pre, &self.rhs3, &mut self.dv3, tol, max, &mut self.cg_work);
        for (a, d) in self.dv3.iter().enumerate() {
            self.dv[3 * a..3 * a + 3].copy_from_slice(d.as_slice());
        }
        match end {
            CgEnd::Done(it, res) => Ok((it, res)),
            CgEnd::Breakdown(it, _) => {
                // p^T A p = 0 happens when the residual is already at rounding level; a truly
                // indefinite matrix leaves a large residual
                let res = operator_residual(&self.op, &self.dv3, &self.rhs3);
                if res <= self.options.tolerance.max(1e-10) {
                    Ok((it, res))
                } else {
                    Err(not_positive_definite(format!(
                        "conjugate gradients broke down at relative residual {res:.2e}"
                    )))
                }
            }
        }
    }

    /// Solves with the whole system matrix when external forces (contacts) couple particles
    /// that the fixed pattern does not: factorised whole where [`Self::solve_coupled_directly`]
    /// applies (solver "cholesky", or "cg" with multigrid up to [`DIRECT_COUPLED_MAX_DOF`]
    /// unknowns), otherwise conjugate gradients on the pattern plus the external coupling
    /// blocks, preconditioned by the pattern's Cholesky factor (solver "cholesky") or its block
    /// diagonal (solver "cg"). The pattern already holds the external diagonal blocks, so the
    /// factor is a close, positive definite approximation.
    fn solve_coupled(
        &mut self,
        forces: &ForceField,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        h: f64,
    ) -> Result<(u32, f64)> {
        let direct = self.cholesky.is_some()
            || (self.options.preconditioner == Preconditioner::Multigrid
                && self.pattern.ndof() <= DIRECT_COUPLED_MAX_DOF);
        if direct && let Some(solved) = self.solve_coupled_directly(forces, x, v, h)? {
            return Ok(solved);
        }
        let a = SparseColMatRef::new(self.pattern.symbolic.as_ref(), &self.values);
        let op = FullSystem { a, forces, x, v, particle: &self.pattern.particle, h };
        let params = self.cg_params();
        match &mut self.cholesky {
            Some((sym, l)) => {
                // the factor's own solution is the first guess
                let llt = factorize_and_solve(sym, l, a, &self.rhs, &mut self.dv, &mut self.buffer)?;
                let pre = LltPrecond { llt, sym, n: self.dv.len() };
                coupled_cg(&pre, &op, &self.rhs, &mut self.dv, params)
            }
            None => coupled_cg(&self.precond, &op, &self.rhs, &mut self.dv, params),
        }
    }

    /// The Cholesky solver with coupling external forces (contacts) that list their blocks:
    /// the pattern's lower triangle plus the coupling blocks, analysed (AMD) and factorised
    /// afresh, since the contacts change the sparsity every step. `None` when a coupling force
    /// does not list its blocks. (Iterating on the coupled system with the pattern's factor as
    /// the preconditioner took 28 iterations a step on the demo scene with contact friction,
    /// 4 without.)
    fn solve_coupled_directly(
        &mut self,
        forces: &ForceField,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        h: f64,
    ) -> Result<Option<(u32, f64)>> {
        let ndof = self.pattern.ndof();
        let (col_ptr, row_idx) = (self.pattern.symbolic.col_ptr(), self.pattern.symbolic.row_idx());
        let mut triplets = Vec::with_capacity(self.values.len() / 2 + ndof);
        for c in 0..ndof {
            let range = col_ptr[c]..col_ptr[c + 1];
            for (&r, &value) in row_idx[range.clone()].iter().zip(&self.values[range]) {
                if r >= c {
                    triplets.push(Triplet::new(r, c, value));
                }
            }
        }
        let (free, h2) = (&self.pattern.free, h * h);
        let listed = forces.external_coupling_blocks(x, v, &mut |i, j, k, d| {
            let (a, b) = (free[i as usize], free[j as usize]);
            if a == u32::MAX || b == u32::MAX {
                return; // a fixed particle has no unknowns
            }
            let m = -(d * h + k * h2);
            for cc in 0..3 {
                for rr in 0..3 {
                    let (row, col) = (3 * a as usize + rr, 3 * b as usize + cc);
                    if row >= col {
                        triplets.push(Triplet::new(row, col, m[(rr, cc)]));
                    }
                }
            }
        });
        if !listed {
            return Ok(None);
        }
        let lower = SparseColMat::<usize, f64>::try_new_from_triplets(ndof, ndof, &triplets)
            .map_err(|e| Error::Solver(format!("assembling the coupled system failed: {e:?}")))?;
        let sym = factorize_symbolic_cholesky(
            lower.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
        .map_err(|e| {
            Error::Solver(format!("symbolic Cholesky analysis of the coupled system failed: {e:?}"))
        })?;
        let mut buffer = MemBuffer::new(StackReq::any_of(&[
            sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            sym.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]));
        let mut l = vec![0.0; sym.len_val()];
        factorize_and_solve(&sym, &mut l, lower.as_ref(), &self.rhs, &mut self.dv, &mut buffer)?;
        // the residual on the whole system, applied as conjugate gradients would
        let a = SparseColMatRef::new(self.pattern.symbolic.as_ref(), &self.values);
        let op = FullSystem { a, forces, x, v, particle: &self.pattern.particle, h };
        let mut ax = vec![0.0; ndof];
        op.apply(
            ColMut::from_slice_mut(&mut ax).as_mat_mut(),
            ColRef::from_slice(&self.dv).as_mat(),
            Par::Seq,
            MemStack::new(&mut MemBuffer::new(StackReq::EMPTY)),
        );
        let b_norm = self.rhs.iter().map(|v| v * v).sum::<f64>().sqrt();
        let r = ax.iter().zip(&self.rhs).map(|(a, b)| (b - a) * (b - a)).sum::<f64>().sqrt();
        Ok(Some((1, r / b_norm)))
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

/// Conjugate gradients on the coupled system `op` from the guess in `dv`, preconditioned by
/// `pre`; returns (iterations, relative residual).
fn coupled_cg(
    pre: &impl Precond<f64>,
    op: &FullSystem<'_>,
    rhs: &[f64],
    dv: &mut [f64],
    params: CgParams<f64>,
) -> Result<(u32, f64)> {
    let mut buf = MemBuffer::new(conjugate_gradient_scratch(pre, op, 1, Par::Seq));
    let mut count = 0u32;
    let result = conjugate_gradient(
        ColMut::from_slice_mut(dv).as_mat_mut(),
        pre,
        op,
        ColRef::from_slice(rhs).as_mat(),
        params,
        |_| count += 1,
        Par::Seq,
        MemStack::new(&mut buf),
    );
    match result {
        Ok(info) => Ok((info.iter_count as u32, info.rel_residual)),
        Err(CgError::NoConvergence { rel_residual, .. }) => Ok((count, rel_residual)),
        Err(e) => Err(not_positive_definite(format!(
            "conjugate gradients on the coupled system broke down ({e:?})"
        ))),
    }
}

/// Factorises the pattern `a` numerically (into `l`, with the symbolic analysis `sym`) and
/// writes the factor's solution of `a dv = rhs` into `dv`; returns the factor.
fn factorize_and_solve<'a>(
    sym: &'a SymbolicCholesky<usize>,
    l: &'a mut [f64],
    a: SparseColMatRef<'_, usize, f64>,
    rhs: &[f64],
    dv: &mut [f64],
    buffer: &mut MemBuffer,
) -> Result<faer::sparse::linalg::cholesky::LltRef<'a, usize, f64>> {
    let llt = sym
        .factorize_numeric_llt(
            l,
            a,
            Side::Lower,
            Default::default(),
            Par::Seq,
            MemStack::new(buffer),
            Default::default(),
        )
        .map_err(|e| not_positive_definite(format!("{e:?}")))?;
    dv.copy_from_slice(rhs);
    llt.solve_in_place_with_conj(
        Conj::No,
        ColMut::from_slice_mut(dv).as_mat_mut(),
        Par::Seq,
        MemStack::new(buffer),
    );
    Ok(llt)
}

/// The whole implicit system `A = M - h D - h^2 K`: the assembled pattern (which holds the
/// external forces' diagonal blocks) plus their coupling blocks, applied matrix-free.
#[derive(Debug)]
struct FullSystem<'a> {
    a: SparseColMatRef<'a, usize, f64>,
    forces: &'a ForceField,
    x: &'a [Vector3<f64>],
    v: &'a [Vector3<f64>],
    particle: &'a [u32],
    h: f64,
}

impl LinOp<f64> for FullSystem<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.a.nrows()
    }
    fn ncols(&self) -> usize {
        self.a.ncols()
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        let n = self.x.len();
        let (sym, val) = self.a.parts();
        let (col_ptr, row_idx) = (sym.col_ptr(), sym.row_idx());
        let (mut y, mut ky, mut dy) = (zeros(n), zeros(n), zeros(n));
        for k in 0..rhs.ncols() {
            let src = rhs.col(k);
            let mut dst = out.rb_mut().col_mut(k);
            for r in 0..dst.nrows() {
                *dst.rb_mut().get_mut(r) = 0.0;
            }
            for c in 0..self.a.ncols() {
                let xc = *src.get(c);
                for e in col_ptr[c]..col_ptr[c + 1] {
                    *dst.rb_mut().get_mut(row_idx[e]) += val[e] * xc;
                }
            }
            y.fill(Vector3::zeros());
            for (a, &p) in self.particle.iter().enumerate() {
                y[p as usize] = Vector3::new(*src.get(3 * a), *src.get(3 * a + 1), *src.get(3 * a + 2));
            }
            self.forces.external_coupling_product(self.x, self.v, &y, &mut ky, &mut dy);
            let (h, h2) = (self.h, self.h * self.h);
            for (a, &p) in self.particle.iter().enumerate() {
                let i = p as usize;
                let corr = -(dy[i] * h + ky[i] * h2);
                for d in 0..3 {
                    *dst.rb_mut().get_mut(3 * a + d) += corr[d];
                }
            }
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack)
    }
}

/// The pattern's Cholesky factor as a preconditioner of [`FullSystem`].
#[derive(Debug)]
struct LltPrecond<'a> {
    llt: faer::sparse::linalg::cholesky::LltRef<'a, usize, f64>,
    sym: &'a SymbolicCholesky<usize>,
    n: usize,
}

impl LinOp<f64> for LltPrecond<'_> {
    fn apply_scratch(&self, rhs_ncols: usize, par: Par) -> StackReq {
        self.sym.solve_in_place_scratch::<f64>(rhs_ncols, par)
    }
    fn nrows(&self) -> usize {
        self.n
    }
    fn ncols(&self) -> usize {
        self.n
    }
    fn apply(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        out.copy_from(rhs);
        self.llt.solve_in_place_with_conj(Conj::No, out, par, stack);
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack)
    }
}

impl Precond<f64> for LltPrecond<'_> {}

fn not_positive_definite(detail: String) -> Error {
    Error::NotPositiveDefinite { detail }
}

/// `|b - A x| / |b|` of the spring operator.
fn operator_residual(op: &SpringOperator, x: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    let mut ax = vec![Vector3::zeros(); x.len()];
    op.apply(x, &mut ax);
    let (num, den) = ax
        .iter()
        .zip(b)
        .fold((0.0, 0.0), |(n, d), (ax, b)| (n + (b - ax).norm_squared(), d + b.norm_squared()));
    num.sqrt() / den.sqrt()
}

fn relative_residual(a: SparseColMatRef<'_, usize, f64>, x: &[f64], b: &[f64], b_norm: f64) -> f64 {
    // r = b - A x, column by column of the CSC matrix
    let mut r = b.to_vec();
    let (sym, val) = a.parts();
    let (col_ptr, row_idx) = (sym.col_ptr(), sym.row_idx());
    for (c, &xc) in x.iter().enumerate() {
        for k in col_ptr[c]..col_ptr[c + 1] {
            r[row_idx[k]] -= val[k] * xc;
        }
    }
    r.iter().map(|v| v * v).sum::<f64>().sqrt() / b_norm
}

impl Integrator for ImplicitEuler {
    fn name(&self) -> &'static str {
        "implicit_euler"
    }

    fn step(&mut self, s: &mut Step<'_>) -> Result<StepStats> {
        let Step { model, forces, cur, next, h } = s;
        let (model, cur, h): (&Model, &State, f64) = (model, cur, *h);
        let w = model.inv_masses();
        let m = model.masses();
        let mut stats = StepStats::default();
        // Newton iteration 1 (Baraff-Witkin): linearised at (x0, v0)
        forces.eval(model, &cur.x, &cur.v, &mut self.f);
        self.assemble(model, forces, &cur.x, &cur.v, h);
        for (a, &p) in self.pattern.particle.iter().enumerate() {
            let p = p as usize;
            let r = (self.f[p] + self.kv[p] * h) * h;
            self.rhs[3 * a..3 * a + 3].copy_from_slice(r.as_slice());
        }
        let (it, res) = self.solve(forces, &cur.x, &cur.v, h)?;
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
            let (it, res) = solved?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::random_network;

    /// The spring operator's product equals the assembled matrix's to rounding, on a
    /// network with pinned particles, anchors, obstacles, duplicate and crossing springs.
    #[test]
    fn spring_operator_equals_the_assembled_matrix() {
        let (model, state) = random_network(400, 1600, 23, true);
        let (x, v, h) = (&state.x, &state.v, 1.0 / 60.0);
        let options = ImplicitOptions { solver: LinearSolver::Cholesky, ..Default::default() };
        let mut ie = ImplicitEuler::new(&model, options).unwrap();
        let mut forces = ForceField::new(&model);
        forces.eval(&model, x, v, &mut ie.f);
        ie.assemble(&model, &forces, x, v, h);
        let nf = ie.pattern.particle.len();
        let y: Vec<Vector3<f64>> = (0..nf)
            .map(|a| Vector3::new((a as f64).sin(), (0.7 * a as f64).cos(), 1.0 - (a % 5) as f64))
            .collect();
        let mut got = vec![Vector3::zeros(); nf];
        ie.op.apply(&y, &mut got);
        let flat: Vec<f64> = y.iter().flat_map(|p| p.iter().copied()).collect();
        let mut want = vec![0.0; 3 * nf];
        let (sym, val) = (ie.pattern.symbolic.as_ref(), &ie.values);
        for (c, &yc) in flat.iter().enumerate() {
            for k in sym.col_ptr()[c]..sym.col_ptr()[c + 1] {
                want[sym.row_idx()[k]] += val[k] * yc;
            }
        }
        let scale = want.iter().fold(0.0f64, |m, w| m.max(w.abs()));
        for (a, g) in got.iter().enumerate() {
            for d in 0..3 {
                let w = want[3 * a + d];
                assert!((g[d] - w).abs() <= 1e-13 * scale, "row {}: {} vs {w}", 3 * a + d, g[d]);
            }
        }
        // and the same bits on one and three threads
        let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let mut again = vec![Vector3::zeros(); nf];
        three.install(|| ie.op.apply(&y, &mut again));
        assert_eq!(got, again);
    }

    /// The multigrid's fine aggregates follow a cloth's structural and shear springs, not its
    /// bend springs (twice the structural length); a zero-length spring is strong, and a
    /// particle keeps its shortest spring however long.
    #[test]
    fn strong_graph_drops_a_cloths_bend_springs_only() {
        use crate::{ClothSpec, ModelBuilder};
        let mut b = ModelBuilder::new();
        let spec = ClothSpec { rows: 7, cols: 7, ..Default::default() }; // square cells
        b.add_cloth(&spec).unwrap();
        let p = b.add_particle([5.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
        let q = b.add_particle([5.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
        let far = b.add_particle([9.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
        b.add_spring(p, q, 1.0, 0.0, None).unwrap(); // zero length
        b.add_spring(q, far, 1.0, 0.0, None).unwrap(); // 4 m: the far particle's only spring
        let model = b.build().unwrap();
        let ie = ImplicitEuler::new(&model, ImplicitOptions::default()).unwrap();
        let sp = model.springs();
        let g = super::super::multigrid::strong_graph(&ie.op, &sp.rest_length);
        // the cloth's spacing: its shortest spring
        let h = sp.rest_length.iter().copied().filter(|&l| l > 0.0).fold(f64::INFINITY, f64::min);
        let mut bend = 0;
        for (s, &[i, j]) in sp.ends.iter().enumerate() {
            let (i, j, l) = (i as usize, j as usize, sp.rest_length[s]);
            let want = if i >= p {
                // p-q (zero length) and q-far (far's only spring) are strong
                true
            } else {
                bend += usize::from(l > 1.9 * h);
                l < 1.9 * h // structural (h) and shear (1.41 h), not bend (2 h)
            };
            assert_eq!(g[i].contains(&(j as u32)), want, "spring {s} ({i}-{j}, {l} m)");
            assert_eq!(g[j].contains(&(i as u32)), want, "spring {s} ({j}-{i}, {l} m)");
        }
        assert!(bend > 0);
    }

    /// The fine prolongation is `(I - 2/3 D_f^-1 A_f) P0`, `A_f` the system with only the
    /// strong springs (the others' blocks moved onto the diagonal), and the first coarse
    /// matrix is `P^T A P`: against dense products on a stretched, sheared cloth.
    #[test]
    fn fine_prolongation_follows_the_strong_springs_matrix() {
        use crate::{ClothSpec, ModelBuilder};
        use nalgebra::DMatrix;
        let mut b = ModelBuilder::new();
        let body =
            b.add_cloth(&ClothSpec { rows: 12, cols: 12, stiffness: 1e3, ..Default::default() }).unwrap();
        b.fix(body.particles[0] as usize).unwrap();
        let model = b.build().unwrap();
        let mut rng = crate::testing::Lcg::new(3);
        let x: Vec<Vector3<f64>> = model.initial().x.iter().map(|p| p * 1.1 + rng.vec3(0.01)).collect();
        let v: Vec<Vector3<f64>> = x.iter().map(|_| rng.vec3(1.0)).collect();
        let mut ie = ImplicitEuler::new(&model, ImplicitOptions::default()).unwrap();
        let mut forces = ForceField::new(&model);
        forces.eval(&model, &x, &v, &mut ie.f);
        ie.assemble(&model, &forces, &x, &v, 1.0 / 60.0);
        let mg = ie.multigrid.as_mut().unwrap();
        mg.refresh(&ie.op).unwrap();
        let (agg, p, coarse) = mg.fine_level_dense();
        let n = ie.op.size();
        let strong = super::super::multigrid::strong_graph(&ie.op, &model.springs().rest_length);
        let (mut a, mut af) = (DMatrix::zeros(3 * n, 3 * n), DMatrix::zeros(3 * n, 3 * n));
        for (i, strong_i) in strong.iter().enumerate() {
            ie.op.row_blocks(i, &mut |j, blk| {
                let mut view = a.fixed_view_mut::<3, 3>(3 * i, 3 * j);
                view += blk;
                let col = if j == i || strong_i.contains(&(j as u32)) { j } else { i };
                let mut view = af.fixed_view_mut::<3, 3>(3 * i, 3 * col);
                view += blk;
            });
        }
        let m = coarse.nrows() / 3;
        let mut p0 = DMatrix::zeros(3 * n, 3 * m);
        let mut dinv = DMatrix::zeros(3 * n, 3 * n);
        for (i, &c) in agg.iter().enumerate() {
            p0.fixed_view_mut::<3, 3>(3 * i, 3 * c as usize).copy_from(&Matrix3::identity());
            let d = af.fixed_view::<3, 3>(3 * i, 3 * i).into_owned().try_inverse().unwrap();
            dinv.fixed_view_mut::<3, 3>(3 * i, 3 * i).copy_from(&d);
        }
        let want = (DMatrix::identity(3 * n, 3 * n) - dinv * &af * (2.0 / 3.0)) * &p0;
        assert!((&p - &want).amax() <= 1e-12 * want.amax(), "P off by {:e}", (&p - &want).amax());
        // a bend spring moved onto the diagonal: A_f differs from A
        assert!((&af - &a).amax() > 1e-3 * a.amax());
        let galerkin = p.transpose() * &a * &p;
        assert!((&coarse - &galerkin).amax() <= 1e-12 * galerkin.amax());
    }

    /// Particles without springs: coarsening stalls, the coarsest level is too large for a
    /// dense factor and is inverted block by block (exact here: one iteration).
    #[test]
    fn multigrid_without_springs_falls_back_to_block_jacobi() {
        use crate::{IntegratorConfig, ModelBuilder, Simulation};
        let mut b = ModelBuilder::new();
        for p in 0..1000 {
            b.add_particle([p as f64, 0.0, 0.0], 1.0, [0.0, 1.0, 0.0]).unwrap();
        }
        let model = b.build().unwrap();
        let options = ImplicitOptions { preconditioner: Preconditioner::Multigrid, ..Default::default() };
        let ie = ImplicitEuler::new(&model, options).unwrap();
        assert_eq!(ie.multigrid.as_ref().unwrap().sizes(), vec![1000]);
        let mut sim = Simulation::new(model, IntegratorConfig::ImplicitEuler(options), 0.01).unwrap();
        let s = sim.step().unwrap();
        assert!(s.iterations <= 1 && s.residual <= 1e-8, "{s:?}");
    }

    #[test]
    fn parallel_assembly_matches_a_dense_reference() {
        // pinned particles, anchors, obstacles with friction, duplicate and crossing springs
        let (model, state) = random_network(400, 1600, 17, true);
        let (x, v, h) = (&state.x, &state.v, 1.0 / 60.0);
        let options = ImplicitOptions { solver: LinearSolver::Cholesky, ..Default::default() };
        let mut ie = ImplicitEuler::new(&model, options).unwrap();
        let mut forces = ForceField::new(&model);
        forces.eval(&model, x, v, &mut ie.f);
        ie.assemble(&model, &forces, x, v, h);
        let p = &ie.pattern;
        let nf = p.particle.len();
        let mut free = vec![usize::MAX; model.particle_count()];
        for (a, &i) in p.particle.iter().enumerate() {
            free[i as usize] = a;
        }
        // the reference, straight from the definition A = M - h D - h^2 K
        let mode = Jacobian::System { clamp: true };
        let mut dense = vec![0.0; 9 * nf * nf];
        let mut add = |a: usize, b: usize, m: Matrix3<f64>| {
            for r in 0..3 {
                for c in 0..3 {
                    dense[(3 * a + r) * 3 * nf + 3 * b + c] += m[(r, c)];
                }
            }
        };
        for (a, &i) in p.particle.iter().enumerate() {
            let i = i as usize;
            add(a, a, Matrix3::identity() * model.masses()[i]);
            for o in model.obstacles() {
                let (mut k, mut d) = obstacle_blocks(o, x[i], v[i], mode);
                // a contact that starts within the step acts from its start
                if k == Matrix3::zeros() && d == Matrix3::zeros() {
                    let end = x[i] + (v[i] + ie.f[i] * (h * model.inv_masses()[i])) * h;
                    if let Some((_, n)) = crate::forces::obstacle::penetration(&o.shape, end) {
                        (k, d) = (-n * n.transpose() * o.stiffness, -n * n.transpose() * o.damping);
                    }
                }
                add(a, a, -(d * h + k * h * h));
            }
        }
        for an in model.anchors() {
            let i = an.particle as usize;
            if free[i] != usize::MAX {
                let ends = SpringEnds::to_point(x[i], v[i], an.target);
                let (b, c) = spring_blocks(&ends, &SpringParams::anchor(an), mode);
                add(free[i], free[i], c * h + b * h * h);
            }
        }
        let sp = model.springs();
        for (s, &[i, j]) in sp.ends.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let k = model.spring_law().effective_stiffness(sp.stiffness[s], sp.rest_length[s]);
            let (b, c) = spring_blocks(&SpringEnds::of(x, v, i, j), &SpringParams { rest: sp.rest_length[s], k, kd: sp.damping[s] }, mode);
            let on = c * h + b * h * h;
            for (e, o) in [(i, j), (j, i)] {
                if free[e] != usize::MAX {
                    add(free[e], free[e], on);
                    if free[o] != usize::MAX {
                        add(free[e], free[o], -on);
                    }
                }
            }
        }
        let mut got = vec![0.0; 9 * nf * nf];
        let (col_ptr, row_idx) = (p.symbolic.col_ptr(), p.symbolic.row_idx());
        for c in 0..3 * nf {
            for k in col_ptr[c]..col_ptr[c + 1] {
                got[row_idx[k] * 3 * nf + c] += ie.values[k];
            }
        }
        let scale = dense.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (k, (a, b)) in got.iter().zip(&dense).enumerate() {
            assert!((a - b).abs() <= 1e-12 * scale, "entry {k}: {a} vs {b}");
        }
    }
}
