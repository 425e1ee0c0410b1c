//! Smoothed-aggregation algebraic multigrid on 3x3 blocks: implicit Euler's
//! `Preconditioner::Multigrid` for conjugate gradients.
//!
//! Built once from the free particles' spring graph (the system's sparsity pattern):
//!
//! - aggregates: the usual three greedy passes (a particle whose neighbours are all free
//!   starts an aggregate with them; leftovers join the neighbouring aggregate they touch most;
//!   what is still left starts aggregates of its own), in index order. On the fine level they
//!   follow the strong springs only ([`strong_graph`]: no longer than [`STRONG`] times the
//!   shortest spring at either end), so that a cloth's bend springs, which reach two
//!   particles away, do not make aggregates of radius two (fewer iterations on cloth);
//! - prolongation: the piecewise-constant (per aggregate, per axis) tentative prolongation
//!   `P0` smoothed by one damped block-Jacobi step. On the fine level that step follows the
//!   matrix, refreshed every step: `P = (I - 2/3 D_f^-1 A_f) P0`, `A_f` the system with only
//!   the strong springs (the others' blocks moved onto the diagonal, so that `P`'s pattern is
//!   the strong graph's), whose 3x3 blocks follow each spring's direction (fewer iterations
//!   than the graph's weights on cloth). On the coarse
//!   levels it is the graph Laplacian's, `P = (I - 2/3 D^-1 L) P0`, scalar weights fixed at
//!   setup (the matrix's step there took 398 iterations);
//! - levels until at most [`COARSEST`] nodes are left, whose matrix is factorised densely
//!   (or, when coarsening stalls above [`DENSE_LIMIT`] nodes, inverted block by block).
//!
//! Every step refreshes the values: the fine prolongation, the Galerkin coarse matrices
//! `P^T A P` (as `A P`, then `P^T (A P)`, each output block written by one task in a fixed
//! order), the inverses of the diagonal blocks, the largest eigenvalue of `D^-1 A` of each
//! level (a few power iterations) and the dense Cholesky factor of the coarsest level. The
//! smoother's vector updates run in parallel too (fused, one pass per Chebyshev term).
//!
//! One application is a W-cycle (each coarse level but the last visited twice) with the same
//! Chebyshev smoother (degree [`DEGREE`], block Jacobi inside, on `[lmax / RATIO, lmax]`)
//! before and after the coarse correction: a symmetric positive definite preconditioner, as
//! conjugate gradients needs. On the fine level `lmax = 2`: `x^T A x <= 2 x^T D x` holds when
//! every spring's block is positive semi-definite (the clamp) and so are the per-particle
//! terms (mass, obstacles, anchors), since `(a - b)^T B (a - b) <= 2 (a^T B a + b^T B b)`.
//! With the fine aggregates along strong springs, degree 2 on `[lmax / 10, lmax]`, W-cycles
//! and the fine bound measured best on the cloth benchmark (fewer iterations than degree 3
//! pays for, and a small fraction of block Jacobi's).
//!
//! Files: this one (the levels, the refresh, the W-cycle), `setup.rs` (strong graph,
//! aggregates, prolongation), `smooth.rs` (Galerkin products, eigenvalue bound, Chebyshev).

use nalgebra::{DMatrix, DVector, Dyn, Matrix3, Vector3};
use rayon::prelude::*;

use super::cg::BlockPrecond;
use super::operator::{BlockOp, Bsr, SpringOperator, block_inverse, dot};

mod setup;
mod smooth;

pub(crate) use setup::strong_graph;
use setup::{aggregate, smooth_from_matrix, smoothed_prolongation};
use smooth::{chebyshev, galerkin, largest_eigenvalue};

/// Coarsening stops at this many nodes; that level is solved by dense Cholesky.
const COARSEST: usize = 64;
/// A coarsest level larger than this (coarsening stalled: particles without free
/// neighbours) is solved by block Jacobi instead of dense Cholesky.
const DENSE_LIMIT: usize = 400;
/// The degree of the Chebyshev smoother.
const DEGREE: usize = 2;

/// The smoother damps `D^-1 A`'s eigenvalues in `[lmax / RATIO, lmax]`.
const RATIO: f64 = 10.0;
/// Power iterations estimating `lmax`, and the safety factor on the estimate.
const POWER_ITERATIONS: usize = 10;
const SAFETY: f64 = 1.1;
/// Rows per parallel task.
const ROWS: usize = 128;
/// Rows per parallel task of the smoother's vector updates.
const VECTOR_ROWS: usize = 1024;
/// A spring is strong when its rest length is at most this many times the shortest rest
/// length at either of its ends (1.5: a cloth's structural and shear springs, not its bend
/// springs; every edge of a BCC tet mesh).
pub(crate) const STRONG: f64 = 1.5;

/// A node graph: sorted neighbours of each node, itself excluded.
pub(crate) type Graph = Vec<Vec<u32>>;

/// The prolongation from a coarse level to the next finer one, by rows and by columns: 3x3
/// blocks, scalar multiples of the identity except on the fine level, whose blocks follow the
/// matrix ([`Smoothing`]).
#[derive(Debug, Clone, Default)]
struct Prolong {
    row_start: Vec<u32>,
    /// (coarse node, block), ascending.
    row: Vec<(u32, Matrix3<f64>)>,
    col_start: Vec<u32>,
    /// (fine node, index of the block in `row`), ascending.
    col: Vec<(u32, u32)>,
}

impl Prolong {
    fn row(&self, i: usize) -> &[(u32, Matrix3<f64>)] {
        &self.row[self.row_start[i] as usize..self.row_start[i + 1] as usize]
    }
    fn col(&self, j: usize) -> &[(u32, u32)] {
        &self.col[self.col_start[j] as usize..self.col_start[j + 1] as usize]
    }
    fn coarse_size(&self) -> usize {
        self.col_start.len() - 1
    }
}

/// What refreshes the fine level's prolongation blocks from its matrix: `P = (I - w D_f^-1 A_f) P0`
/// of the filtered matrix `A_f`: the level's matrix with only the blocks between neighbours
/// that the aggregation followed (on the fine level, the strong springs), the dropped blocks
/// added to the diagonal so that row sums stay.
#[derive(Debug, Clone, Default)]
struct Smoothing {
    /// Each node's aggregate.
    agg: Vec<u32>,
    /// Per off-diagonal block of each row, in `row_blocks` order (rows one after another):
    /// whether it is kept in `A_f`; empty when all are.
    kept: Vec<bool>,
    /// Where each row's flags start in `kept`.
    kept_start: Vec<u32>,
}

/// `A P` of one level: block rows of the fine level, columns coarse nodes.
#[derive(Debug, Clone, Default)]
struct Rect {
    start: Vec<u32>,
    col: Vec<u32>,
    val: Vec<Matrix3<f64>>,
}

impl Rect {
    fn row_cols(&self, i: usize) -> &[u32] {
        &self.col[self.start[i] as usize..self.start[i + 1] as usize]
    }
}

/// Work vectors of one level.
#[derive(Debug, Clone, Default)]
struct Work {
    b: Vec<Vector3<f64>>,
    x: Vec<Vector3<f64>>,
    r: Vec<Vector3<f64>>,
    d: Vec<Vector3<f64>>,
    t: Vec<Vector3<f64>>,
    /// The W-cycle's copies of `b` and `x`.
    s: Vec<Vector3<f64>>,
    u: Vec<Vector3<f64>>,
}

impl Work {
    fn new(n: usize) -> Self {
        let z = vec![Vector3::zeros(); n];
        Self { b: z.clone(), x: z.clone(), r: z.clone(), d: z.clone(), t: z.clone(), s: z.clone(), u: z }
    }
}

/// The hierarchy; level 0 is the fine [`SpringOperator`], held by the caller.
#[derive(Debug, Clone)]
pub(crate) struct Multigrid {
    prolong: Vec<Prolong>,
    /// How the fine level's prolongation follows the matrix (`None`: no levels); the coarse
    /// levels' are fixed, from the graph.
    fine_smoothing: Option<Smoothing>,
    ap: Vec<Rect>,
    /// The coarse matrices, levels 1 and up.
    coarse: Vec<Bsr>,
    /// Per smoothed level (all but the coarsest): inverse diagonal blocks and `lmax`.
    dinv: Vec<Vec<Matrix3<f64>>>,
    lmax: Vec<f64>,
    dense: Option<nalgebra::Cholesky<f64, Dyn>>,
    dense_rhs: DVector<f64>,
    /// The coarsest level's inverse diagonal blocks, when it is too large for `dense`.
    coarsest_dinv: Vec<Matrix3<f64>>,
    work: Vec<Work>,
}

impl Multigrid {
    /// The hierarchy of `fine`'s pattern (values come with [`Multigrid::refresh`]), the fine
    /// level aggregated along `strong` (a subgraph of the pattern's; the whole pattern where
    /// aggregating along `strong` coarsens too little).
    pub fn new(fine: &SpringOperator, strong: Option<Graph>) -> Self {
        let n = fine.size();
        let mut graph: Graph = (0..n)
            .map(|a| {
                let mut g: Vec<u32> = Vec::new();
                fine.row_blocks(a, &mut |j, _| {
                    if j != a {
                        g.push(j as u32)
                    }
                });
                g.sort_unstable();
                g.dedup();
                g
            })
            .collect();
        let (mut prolong, mut ap, mut coarse) = (Vec::new(), Vec::new(), Vec::new());
        let mut work = vec![Work::new(n)];
        let stalled = |count: usize, n: usize| count as f64 > 0.8 * n as f64;
        let mut strong = strong;
        let mut fine_smoothing = None;
        while graph.len() > COARSEST && prolong.len() < 12 {
            let strong_level = strong.take().and_then(|s| {
                let a = aggregate(&s);
                (!stalled(a.1, s.len())).then_some((s, a))
            });
            let (along_strong, (agg, count)) = match strong_level {
                Some((s, a)) => (Some(s), a),
                None => (None, aggregate(&graph)),
            };
            let along = along_strong.as_ref().unwrap_or(&graph);
            if stalled(count, graph.len()) {
                break; // coarsening stalled
            }
            let p = smoothed_prolongation(along, &agg, count);
            if prolong.is_empty() {
                let (mut kept, mut kept_start) = (Vec::new(), vec![0u32]);
                if along_strong.is_some() {
                    for (a, nb) in along.iter().enumerate() {
                        fine.row_blocks(a, &mut |b, _| {
                            if b != a {
                                kept.push(nb.binary_search(&(b as u32)).is_ok());
                            }
                        });
                        kept_start.push(kept.len() as u32);
                    }
                }
                fine_smoothing = Some(Smoothing { agg: agg.clone(), kept, kept_start });
            }
            // A P: fine row i reaches the coarse nodes of itself and its neighbours
            let mut rect = Rect { start: vec![0], ..Default::default() };
            for (i, nb) in graph.iter().enumerate() {
                let mut cols: Vec<u32> = p.row(i).iter().map(|e| e.0).collect();
                for &j in nb {
                    cols.extend(p.row(j as usize).iter().map(|e| e.0));
                }
                cols.sort_unstable();
                cols.dedup();
                rect.col.extend_from_slice(&cols);
                rect.start.push(rect.col.len() as u32);
            }
            rect.val = vec![Matrix3::zeros(); rect.col.len()];
            // P^T A P: coarse row J reaches what A P reaches from J's fine nodes
            let rows: Vec<Vec<u32>> = (0..count)
                .map(|c| {
                    let mut cols: Vec<u32> = p
                        .col(c)
                        .iter()
                        .flat_map(|&(i, _)| rect.row_cols(i as usize).iter().copied())
                        .collect();
                    cols.sort_unstable();
                    cols.dedup();
                    cols
                })
                .collect();
            graph = rows
                .iter()
                .enumerate()
                .map(|(c, r)| r.iter().copied().filter(|&j| j as usize != c).collect())
                .collect();
            coarse.push(Bsr::with_pattern(&rows));
            work.push(Work::new(count));
            prolong.push(p);
            ap.push(rect);
        }
        let levels = prolong.len();
        let dense_rhs = DVector::zeros(if graph.len() > DENSE_LIMIT { 0 } else { 3 * graph.len() });
        Self {
            prolong,
            fine_smoothing,
            ap,
            coarse,
            dinv: (0..levels).map(|l| vec![Matrix3::zeros(); work[l].b.len()]).collect(),
            lmax: vec![2.0; levels],
            dense: None,
            dense_rhs,
            coarsest_dinv: Vec::new(),
            work,
        }
    }

    /// The node count of each level, finest first.
    #[cfg(test)]
    pub fn sizes(&self) -> Vec<usize> {
        self.work.iter().map(|w| w.b.len()).collect()
    }

    /// The fine level's aggregates, prolongation and first coarse matrix, dense (3n x 3m,
    /// 3m x 3m).
    #[cfg(test)]
    pub fn fine_level_dense(&self) -> (Vec<u32>, DMatrix<f64>, DMatrix<f64>) {
        let p = &self.prolong[0];
        let (n, m) = (p.row_start.len() - 1, p.coarse_size());
        let mut pd = DMatrix::zeros(3 * n, 3 * m);
        for i in 0..n {
            for (c, b) in p.row(i) {
                pd.fixed_view_mut::<3, 3>(3 * i, 3 * *c as usize).copy_from(b);
            }
        }
        let mut ad = DMatrix::zeros(3 * m, 3 * m);
        for i in 0..m {
            self.coarse[0].row_blocks(i, &mut |j, b| ad.fixed_view_mut::<3, 3>(3 * i, 3 * j).copy_from(&b));
        }
        let agg = self.fine_smoothing.as_ref().expect("the fine level follows the matrix").agg.clone();
        (agg, pd, ad)
    }

    /// Recomputes every level's values from `fine`'s; fails when the coarsest matrix is not
    /// positive definite.
    pub fn refresh(&mut self, fine: &SpringOperator) -> Result<(), String> {
        let levels = self.prolong.len();
        for l in 0..levels {
            let (done, rest) = self.coarse.split_at_mut(l);
            let op: &dyn BlockOp = if l == 0 { fine } else { &done[l - 1] };
            let dinv = &mut self.dinv[l];
            dinv.par_iter_mut().enumerate().with_min_len(ROWS).for_each(|(i, d)| {
                *d = block_inverse(&op.diag_block(i));
            });
            // the fine level's bound: x^T A x <= 2 x^T D x when every spring block and every
            // diagonal extra (mass, obstacles, anchors) is positive semi-definite
            self.lmax[l] =
                if l == 0 { 2.0 } else { SAFETY * largest_eigenvalue(op, dinv, &mut self.work[l]) };
            if l == 0
                && let Some(sm) = &self.fine_smoothing
            {
                smooth_from_matrix(op, sm, 4.0 / (3.0 * self.lmax[l]), &mut self.prolong[l]);
            }
            galerkin(op, &self.prolong[l], &mut self.ap[l], &mut rest[0]);
        }
        let op: &dyn BlockOp = if levels == 0 { fine } else { &self.coarse[levels - 1] };
        let n = op.size();
        if n > DENSE_LIMIT {
            self.coarsest_dinv = (0..n).map(|i| block_inverse(&op.diag_block(i))).collect();
            return Ok(());
        }
        let mut m = DMatrix::zeros(3 * n, 3 * n);
        for i in 0..n {
            op.row_blocks(i, &mut |j, block| {
                for c in 0..3 {
                    for r in 0..3 {
                        m[(3 * i + r, 3 * j + c)] += block[(r, c)];
                    }
                }
            });
        }
        self.dense = Some(
            nalgebra::Cholesky::new(m)
                .ok_or_else(|| "the coarsest multigrid level is not positive definite".to_string())?,
        );
        Ok(())
    }

    /// One V-cycle at level `l` for `work[l].b`, into `work[l].x`.
    fn cycle(&mut self, fine: &dyn BlockOp, l: usize) {
        if l == self.prolong.len() {
            let w = &mut self.work[l];
            if self.dense.is_none() {
                for ((x, b), d) in w.x.iter_mut().zip(&w.b).zip(&self.coarsest_dinv) {
                    *x = d * b;
                }
                return;
            }
            for (k, b) in w.b.iter().enumerate() {
                self.dense_rhs.fixed_rows_mut::<3>(3 * k).copy_from(b);
            }
            self.dense.as_ref().expect("refreshed before use").solve_mut(&mut self.dense_rhs);
            for (k, x) in w.x.iter_mut().enumerate() {
                *x = self.dense_rhs.fixed_rows::<3>(3 * k).into_owned();
            }
            return;
        }
        let (here, below) = self.work.split_at_mut(l + 1);
        let w = &mut here[l];
        let op: &dyn BlockOp = if l == 0 { fine } else { &self.coarse[l - 1] };
        let (dinv, lmax) = (&self.dinv[l], self.lmax[l]);
        chebyshev(op, dinv, lmax, w, true);
        op.apply(&w.x, &mut w.t);
        for ((r, b), t) in w.r.iter_mut().zip(&w.b).zip(&w.t) {
            *r = b - t;
        }
        let p = &self.prolong[l];
        let r = &w.r;
        below[0].b.par_iter_mut().enumerate().with_min_len(ROWS).for_each(|(c, bc)| {
            *bc = p
                .col(c)
                .iter()
                .fold(Vector3::zeros(), |acc, &(i, k)| acc + p.row[k as usize].1.tr_mul(&r[i as usize]));
        });
        self.cycle(fine, l + 1);
        if l + 1 < self.prolong.len() {
            // W-cycle: a second coarse cycle for what the first left of the coarse residual
            let wc = &mut self.work[l + 1];
            self.coarse[l].apply(&wc.x, &mut wc.t);
            for (((b, t), keep_b), (x, keep_x)) in
                wc.b.iter_mut().zip(&wc.t).zip(wc.s.iter_mut()).zip(wc.x.iter().zip(wc.u.iter_mut()))
            {
                *keep_b = *b;
                *keep_x = *x;
                *b -= t;
            }
            self.cycle(fine, l + 1);
            let wc = &mut self.work[l + 1];
            for ((x, keep_x), (b, keep_b)) in wc.x.iter_mut().zip(&wc.u).zip(wc.b.iter_mut().zip(&wc.s)) {
                *x += keep_x;
                *b = *keep_b;
            }
        }
        let (here, below) = self.work.split_at_mut(l + 1);
        let (w, xc) = (&mut here[l], &below[0].x);
        let p = &self.prolong[l];
        w.x.par_iter_mut().enumerate().with_min_len(ROWS).for_each(|(i, x)| {
            *x += p.row(i).iter().fold(Vector3::zeros(), |acc, &(c, wt)| acc + wt * xc[c as usize]);
        });
        let op: &dyn BlockOp = if l == 0 { fine } else { &self.coarse[l - 1] };
        chebyshev(op, &self.dinv[l], self.lmax[l], w, false);
    }
}

impl BlockPrecond for Multigrid {
    fn apply(&mut self, op: &dyn BlockOp, r: &[Vector3<f64>], z: &mut [Vector3<f64>]) {
        self.work[0].b.copy_from_slice(r);
        self.cycle(op, 0);
        z.copy_from_slice(&self.work[0].x);
    }
}
