//! The sparse Cholesky pieces of implicit Euler's direct solves (faer's `L L^T`, numeric
//! factorisation on one thread): factorise and solve, the factor as a preconditioner, and
//! the residual of a sparse matrix.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::matrix_free::{LinOp, Precond};
use faer::sparse::SparseColMatRef;
use faer::sparse::linalg::cholesky::SymbolicCholesky;
use faer::{ColMut, Conj, MatMut, MatRef, Par, Side};

use crate::error::{Error, Result};

/// Factorises the pattern `a` numerically (into `l`, with the symbolic analysis `sym`) and
/// writes the factor's solution of `a dv = rhs` into `dv`; returns the factor.
pub(crate) fn factorize_and_solve<'a>(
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

/// The pattern's Cholesky factor as a preconditioner of implicit Euler's whole (coupled) system.
#[derive(Debug)]
pub(crate) struct LltPrecond<'a> {
    pub(crate) llt: faer::sparse::linalg::cholesky::LltRef<'a, usize, f64>,
    pub(crate) sym: &'a SymbolicCholesky<usize>,
    pub(crate) n: usize,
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

pub(crate) fn not_positive_definite(detail: String) -> Error {
    Error::NotPositiveDefinite { detail }
}

pub(crate) fn relative_residual(
    a: SparseColMatRef<'_, usize, f64>,
    x: &[f64],
    b: &[f64],
    b_norm: f64,
) -> f64 {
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
