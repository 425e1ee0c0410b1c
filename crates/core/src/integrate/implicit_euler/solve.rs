//! Implicit Euler's linear solves: on the fixed pattern (conjugate gradients on the spring
//! operator, or the pattern's Cholesky factor) and, when external forces couple particles,
//! on the whole system ([`FullSystem`]: factorised afresh or iterated on).

use super::*;

impl ImplicitEuler {
    /// Solves the assembled system for `self.rhs`, writing `self.dv`; returns (iterations,
    /// relative residual).
    pub(super) fn solve(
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
        let pre: &mut dyn BlockPrecond = match &mut self.multigrid {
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
    pub(super) fn solve_coupled(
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
    /// the pattern's lower triangle plus the coupling blocks, factorised afresh each step and
    /// analysed (AMD, symbolic factorisation) only when the sparsity differs from the last
    /// coupled step's (a resting contact keeps it for many steps; the same pattern gives the
    /// same analysis, so reusing it changes no bit). `None` when a coupling force does not
    /// list its blocks. (Iterating on the coupled system with the pattern's factor as
    /// the preconditioner took 28 iterations a step on the demo scene with contact friction,
    /// 4 without.)
    pub(super) fn solve_coupled_directly(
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
        let reuse = self.coupled.as_ref().is_some_and(|c| c.fits(&lower));
        if !reuse {
            self.coupled = Some(CoupledFactor::analyse(&lower)?);
        }
        let c = self.coupled.as_mut().expect("analysed above");
        factorize_and_solve(&c.sym, &mut c.l, lower.as_ref(), &self.rhs, &mut self.dv, &mut c.buffer)?;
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
}

/// The symbolic Cholesky factorisation of one coupled system's lower triangle, with the
/// pattern it was made for and the numeric factor's storage and scratch.
pub(super) struct CoupledFactor {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    sym: SymbolicCholesky<usize>,
    l: Vec<f64>,
    buffer: MemBuffer,
}

impl CoupledFactor {
    /// AMD ordering and symbolic factorisation of `lower`'s pattern.
    fn analyse(lower: &SparseColMat<usize, f64>) -> Result<Self> {
        let sym = factorize_symbolic_cholesky(
            lower.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            Default::default(),
        )
        .map_err(|e| {
            Error::Solver(format!("symbolic Cholesky analysis of the coupled system failed: {e:?}"))
        })?;
        let buffer = MemBuffer::new(StackReq::any_of(&[
            sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
            sym.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]));
        let l = vec![0.0; sym.len_val()];
        let (col_ptr, row_idx) = (lower.symbolic().col_ptr().to_vec(), lower.symbolic().row_idx().to_vec());
        Ok(Self { col_ptr, row_idx, sym, l, buffer })
    }

    /// Whether `lower` has exactly the pattern this analysis was made for.
    fn fits(&self, lower: &SparseColMat<usize, f64>) -> bool {
        lower.symbolic().col_ptr() == self.col_ptr.as_slice()
            && lower.symbolic().row_idx() == self.row_idx.as_slice()
    }
}

/// Conjugate gradients on the coupled system `op` from the guess in `dv`, preconditioned by
/// `pre`; returns (iterations, relative residual).
pub(super) fn coupled_cg(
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

/// The whole implicit system `A = M - h D - h^2 K`: the assembled pattern (which holds the
/// external forces' diagonal blocks) plus their coupling blocks, applied matrix-free.
#[derive(Debug)]
pub(super) struct FullSystem<'a> {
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

/// `|b - A x| / |b|` of the spring operator.
pub(super) fn operator_residual(op: &SpringOperator, x: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    let mut ax = vec![Vector3::zeros(); x.len()];
    op.apply(x, &mut ax);
    let (num, den) = ax
        .iter()
        .zip(b)
        .fold((0.0, 0.0), |(n, d), (ax, b)| (n + (b - ax).norm_squared(), d + b.norm_squared()));
    num.sqrt() / den.sqrt()
}
