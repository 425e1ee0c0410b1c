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
//!   particles away, do not make aggregates of radius two: on the cloth-81 benchmark that
//!   took 354 iterations over its first 20 steps instead of 393, in about 6% less time;
//! - prolongation: the piecewise-constant (per aggregate, per axis) tentative prolongation
//!   `P0` smoothed by one damped block-Jacobi step. On the fine level that step follows the
//!   matrix, refreshed every step: `P = (I - 2/3 D_f^-1 A_f) P0`, `A_f` the system with only
//!   the strong springs (the others' blocks moved onto the diagonal, so that `P`'s pattern is
//!   the strong graph's), whose 3x3 blocks follow each spring's direction: on the cloth-81
//!   benchmark that took 360 iterations over the first 20 steps instead of 400, and 522 ms for
//!   them against 554 ms with the graph's weights (4 alternating runs each). On the coarse
//!   levels it is the graph Laplacian's, `P = (I - 2/3 D^-1 L) P0`, scalar weights fixed at
//!   setup (the matrix's step there took 398 iterations);
//! - levels until at most [`COARSEST`] nodes are left, whose matrix is factorised densely
//!   (or, when coarsening stalls above [`DENSE_LIMIT`] nodes, inverted block by block).
//!
//! Every step refreshes the values: the fine prolongation, the Galerkin coarse matrices
//! `P^T A P` (as `A P`, then `P^T (A P)`, each output block written by one task in a fixed
//! order), the inverses of the diagonal blocks, the largest eigenvalue of `D^-1 A` of each
//! level (a few power iterations) and the dense Cholesky factor of the coarsest level. The
//! smoother's vector updates run in parallel too (fused, one pass per Chebyshev term: the 20
//! steps took 554 ms against 611 ms with them sequential).
//!
//! One application is a W-cycle (each coarse level but the last visited twice) with the same
//! Chebyshev smoother (degree [`DEGREE`], block Jacobi inside, on `[lmax / RATIO, lmax]`)
//! before and after the coarse correction: a symmetric positive definite preconditioner, as
//! conjugate gradients needs. On the fine level `lmax = 2`: `x^T A x <= 2 x^T D x` holds when
//! every spring's block is positive semi-definite (the clamp) and so are the per-particle
//! terms (mass, obstacles, anchors), since `(a - b)^T B (a - b) <= 2 (a^T B a + b^T B b)`.
//! With the fine aggregates along strong springs, degree 2 on `[lmax / 10, lmax]`, W-cycles
//! and the fine bound measured best on the cloth-81 benchmark: 400 iterations over its first
//! 20 steps at tolerance 1e-8 (against ~9 000 for block Jacobi), in 537-591 ms for the 20
//! steps, against 340 iterations and 624-686 ms with degree 3 (4 alternating runs each; 417
//! and 354 iterations on `[lmax / 6, lmax]`). Before the strong aggregates, degree 3 on
//! `[lmax / 6, lmax]` had been best, and degree 2 took 25 to 45 iterations a step.

use nalgebra::{DMatrix, DVector, Dyn, Matrix3, Vector3};
use rayon::prelude::*;

use super::block_ops::{BlockOp, BlockPrecond, Bsr, SpringOperator, block_inverse, dot};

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

/// The strong part of `op`'s graph: particles `a` and `b` joined by a spring of rest length
/// `l <= STRONG * max(s_a, s_b)`, where `s_p` is the shortest positive rest length among `p`'s
/// springs (infinite without one, so zero-length springs and particles with only those keep
/// all their springs); every particle keeps its shortest spring. `rest` is indexed by spring.
pub(crate) fn strong_graph(op: &SpringOperator, rest: &[f64]) -> Graph {
    let n = op.size();
    let shortest: Vec<f64> = (0..n)
        .map(|a| {
            op.neighbours(a)
                .iter()
                .map(|&(s, _)| rest[s as usize])
                .filter(|&l| l > 0.0)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    (0..n)
        .map(|a| {
            let mut g: Vec<u32> = op
                .neighbours(a)
                .iter()
                .filter(|&&(s, b)| rest[s as usize] <= STRONG * shortest[a].max(shortest[b as usize]))
                .map(|&(_, b)| b)
                .collect();
            g.sort_unstable();
            g.dedup();
            g
        })
        .collect()
}

/// Greedy aggregation of `graph` (in index order): each node's aggregate, and their number.
fn aggregate(graph: &Graph) -> (Vec<u32>, usize) {
    let n = graph.len();
    let none = u32::MAX;
    let mut agg = vec![none; n];
    let mut count = 0u32;
    // 1. a node whose neighbours are all unaggregated starts an aggregate with them
    for i in 0..n {
        if agg[i] == none && graph[i].iter().all(|&j| agg[j as usize] == none) {
            agg[i] = count;
            for &j in &graph[i] {
                agg[j as usize] = count;
            }
            count += 1;
        }
    }
    // 2. a leftover joins the neighbouring aggregate it touches most (the first on ties)
    let first = agg.clone();
    for i in 0..n {
        if first[i] != none {
            continue;
        }
        let mut best = (0usize, none);
        for &j in &graph[i] {
            let a = first[j as usize];
            if a == none {
                continue;
            }
            let touches = graph[i].iter().filter(|&&k| first[k as usize] == a).count();
            if touches > best.0 {
                best = (touches, a);
            }
        }
        agg[i] = best.1;
    }
    // 3. what is still left (no aggregated neighbour) starts aggregates of its own
    for i in 0..n {
        if agg[i] == none {
            agg[i] = count;
            for &j in &graph[i] {
                if agg[j as usize] == none {
                    agg[j as usize] = count;
                }
            }
            count += 1;
        }
    }
    (agg, count as usize)
}

/// `P = (I - 2/3 D^-1 L) P0` of the graph Laplacian `L` (unit weights), `P0` the aggregates'
/// indicator: row `i` weighs its own aggregate 1/3 and each neighbour's aggregate 2/3 over
/// its degree (rows sum to one: constants are kept).
fn smoothed_prolongation(graph: &Graph, agg: &[u32], count: usize) -> Prolong {
    let mut p = Prolong { row_start: vec![0], ..Default::default() };
    let mut entries: Vec<(u32, f64)> = Vec::new();
    for (i, nb) in graph.iter().enumerate() {
        entries.clear();
        if nb.is_empty() {
            entries.push((agg[i], 1.0));
        } else {
            entries.push((agg[i], 1.0 / 3.0));
            let w = 2.0 / 3.0 / nb.len() as f64;
            for &j in nb {
                entries.push((agg[j as usize], w));
            }
        }
        entries.sort_by_key(|e| e.0);
        let start = p.row.len();
        for &(c, w) in &entries {
            match p.row[start..].last_mut() {
                Some(last) if last.0 == c => last.1 += Matrix3::from_diagonal_element(w),
                _ => p.row.push((c, Matrix3::from_diagonal_element(w))),
            }
        }
        p.row_start.push(p.row.len() as u32);
    }
    let mut cols: Vec<Vec<(u32, u32)>> = vec![Vec::new(); count];
    for i in 0..graph.len() {
        for k in p.row_start[i]..p.row_start[i + 1] {
            cols[p.row[k as usize].0 as usize].push((i as u32, k));
        }
    }
    p.col_start.push(0);
    for c in cols {
        p.col.extend_from_slice(&c);
        p.col_start.push(p.col.len() as u32);
    }
    debug_assert_eq!(p.coarse_size(), count);
    p
}

/// A level's prolongation blocks `P = (I - omega D_f^-1 A_f) P0` ([`Smoothing`]): row `i` of
/// `A_f P0` sums, per aggregate, `A_f`'s blocks of row `i` whose columns are in it.
fn smooth_from_matrix(op: &dyn BlockOp, sm: &Smoothing, omega: f64, p: &mut Prolong) {
    let mut rows: Vec<&mut [(u32, Matrix3<f64>)]> = Vec::with_capacity(p.row_start.len() - 1);
    let mut rest: &mut [(u32, Matrix3<f64>)] = &mut p.row;
    for i in 0..p.row_start.len() - 1 {
        let (head, tail) = rest.split_at_mut((p.row_start[i + 1] - p.row_start[i]) as usize);
        rows.push(head);
        rest = tail;
    }
    rows.into_par_iter().enumerate().with_min_len(ROWS).for_each(|(i, row)| {
        let kept = if sm.kept.is_empty() {
            &[][..]
        } else {
            &sm.kept[sm.kept_start[i] as usize..sm.kept_start[i + 1] as usize]
        };
        for e in row.iter_mut() {
            e.1 = Matrix3::zeros();
        }
        let slot =
            |row: &[(u32, Matrix3<f64>)], c: u32| row.binary_search_by_key(&c, |e| e.0).expect("P pattern");
        let own = slot(row, sm.agg[i]);
        let mut diag = Matrix3::zeros();
        let mut k = 0;
        op.row_blocks(i, &mut |j, block| {
            if j == i {
                diag += block;
                return;
            }
            if kept.is_empty() || kept[k] {
                row[slot(row, sm.agg[j])].1 += block;
            } else {
                diag += block;
            }
            k += 1;
        });
        row[own].1 += diag;
        let inv = block_inverse(&diag) * omega;
        for e in row.iter_mut() {
            e.1 = -(inv * e.1);
        }
        row[own].1 += Matrix3::identity();
    });
}

/// `coarse = P^T A P`, through `ap = A P`; each output block summed by one task in a fixed
/// order.
fn galerkin(op: &dyn BlockOp, p: &Prolong, ap: &mut Rect, coarse: &mut Bsr) {
    let mut rows: Vec<&mut [Matrix3<f64>]> = Vec::with_capacity(ap.start.len() - 1);
    let mut rest: &mut [Matrix3<f64>] = &mut ap.val;
    for i in 0..ap.start.len() - 1 {
        let (head, tail) = rest.split_at_mut((ap.start[i + 1] - ap.start[i]) as usize);
        rows.push(head);
        rest = tail;
    }
    let (ap_start, ap_col) = (&ap.start, &ap.col);
    rows.into_par_iter().enumerate().with_min_len(ROWS).for_each(|(i, vals)| {
        let cols = &ap_col[ap_start[i] as usize..ap_start[i + 1] as usize];
        vals.fill(Matrix3::zeros());
        op.row_blocks(i, &mut |j, block| {
            for (c, w) in p.row(j) {
                let k = cols.binary_search(c).expect("A P pattern");
                vals[k] += block * w;
            }
        });
    });
    let ap = &*ap;
    let mut rows: Vec<&mut [Matrix3<f64>]> = Vec::with_capacity(coarse.diag.len());
    let mut rest: &mut [Matrix3<f64>] = &mut coarse.val;
    for i in 0..coarse.diag.len() {
        let (head, tail) = rest.split_at_mut((coarse.start[i + 1] - coarse.start[i]) as usize);
        rows.push(head);
        rest = tail;
    }
    let (c_start, c_col) = (&coarse.start, &coarse.col);
    rows.into_par_iter().enumerate().with_min_len(8).for_each(|(c, vals)| {
        let cols = &c_col[c_start[c] as usize..c_start[c + 1] as usize];
        vals.fill(Matrix3::zeros());
        for &(i, e) in p.col(c) {
            let (i, w) = (i as usize, &p.row[e as usize].1);
            for (k, &d) in (ap.start[i] as usize..ap.start[i + 1] as usize).zip(ap.row_cols(i)) {
                let slot = cols.binary_search(&d).expect("P^T A P pattern");
                vals[slot] += w.tr_mul(&ap.val[k]);
            }
        }
    });
}

/// The largest eigenvalue of `D^-1 A` by power iteration from a fixed start (the Rayleigh
/// quotient `x^T A x / x^T D x` of the last iterate).
fn largest_eigenvalue(op: &dyn BlockOp, dinv: &[Matrix3<f64>], w: &mut Work) -> f64 {
    for (i, x) in w.d.iter_mut().enumerate() {
        let s = 1.0 + ((i * 7919) % 17) as f64 / 17.0;
        *x = Vector3::new(s, -0.6 * s, 0.3 + s * s);
    }
    let mut lambda = 1.0;
    for _ in 0..POWER_ITERATIONS {
        op.apply(&w.d, &mut w.t);
        let xax = dot(&w.d, &w.t);
        let xdx: f64 = w.d.iter().enumerate().map(|(i, x)| x.dot(&(op.diag_block(i) * x))).sum();
        if xdx > 0.0 && xax.is_finite() {
            lambda = xax / xdx;
        }
        for ((x, t), di) in w.d.iter_mut().zip(&w.t).zip(dinv) {
            *x = di * t;
        }
        let norm = dot(&w.d, &w.d).sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            break;
        }
        for x in &mut w.d {
            *x /= norm;
        }
    }
    lambda
}

/// Chebyshev smoothing of `A x = b` (`w.b`, `w.x`; from zero when `zero`), preconditioned by
/// the inverse diagonal blocks, on `[lmax / RATIO, lmax]`.
fn chebyshev(op: &dyn BlockOp, dinv: &[Matrix3<f64>], lmax: f64, w: &mut Work, zero: bool) {
    let lmin = lmax / RATIO;
    let (theta, delta) = ((lmax + lmin) / 2.0, (lmax - lmin) / 2.0);
    let sigma = theta / delta;
    let mut rho = 1.0 / sigma;
    if !zero {
        op.apply(&w.x, &mut w.t);
    }
    // r = b - A x (b from zero), d = D^-1 r / theta, x += d
    let first = 1.0 / theta;
    (&mut w.r, &mut w.d, &mut w.x, &w.b, &w.t, dinv).into_par_iter().with_min_len(VECTOR_ROWS).for_each(
        |(r, d, x, b, t, di)| {
            *r = if zero { *b } else { b - t };
            *d = di * *r * first;
            *x = if zero { *d } else { *x + *d };
        },
    );
    for _ in 1..DEGREE {
        op.apply(&w.d, &mut w.t);
        let rho_new = 1.0 / (2.0 * sigma - rho);
        let (a, b) = (rho_new * rho, 2.0 * rho_new / delta);
        (&mut w.r, &mut w.d, &mut w.x, &w.t, dinv).into_par_iter().with_min_len(VECTOR_ROWS).for_each(
            |(r, d, x, t, di)| {
                *r -= t;
                *d = *d * a + di * *r * b;
                *x += *d;
            },
        );
        rho = rho_new;
    }
}
