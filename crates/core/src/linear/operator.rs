//! Matrix-free pieces of implicit Euler's linear solve, on vectors of 3-vectors (one per free
//! particle):
//!
//! - [`SpringOperator`]: the system `A = M - h D - h^2 K` applied spring by spring. Each
//!   spring's block `h C + h^2 B` is stored once (6 numbers: it is symmetric) next to the
//!   full diagonal block of each free particle; a product gathers, for every free particle,
//!   its diagonal block times its own value minus each spring's block times the other end's
//!   value. Every output is written by one task summing in spring order: the same bits on
//!   any thread count.
//! - [`Bsr`]: a block-sparse matrix with 3x3 blocks (the coarse levels of the multigrid).
//! - [`BlockOp`]: what conjugate gradients and the multigrid need of either; [`block_inverse`]
//!   and the sequential [`dot`].

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

/// Rows per parallel task of the block products.
const ROWS_PER_TASK: usize = 256;

/// A symmetric 3x3 matrix stored as its upper triangle `[xx, xy, xz, yy, yz, zz]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Sym3(pub [f64; 6]);

impl Sym3 {
    /// The upper triangle of `m` (which should be symmetric).
    pub fn from_matrix(m: &Matrix3<f64>) -> Self {
        Self([m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 1)], m[(1, 2)], m[(2, 2)]])
    }
    /// The full matrix.
    pub fn to_matrix(self) -> Matrix3<f64> {
        let [a, b, c, d, e, f] = self.0;
        Matrix3::new(a, b, c, b, d, e, c, e, f)
    }
    /// `self * v`.
    #[inline]
    pub fn mul(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let [a, b, c, d, e, f] = self.0;
        Vector3::new(a * v.x + b * v.y + c * v.z, b * v.x + d * v.y + e * v.z, c * v.x + e * v.y + f * v.z)
    }
}

/// A symmetric linear operator on `n` 3-vectors with 3x3 block structure.
pub(crate) trait BlockOp: Sync {
    /// The number of block rows.
    fn size(&self) -> usize;
    /// `y = A x`.
    fn apply(&self, x: &[Vector3<f64>], y: &mut [Vector3<f64>]);
    /// The diagonal block of row `i`.
    fn diag_block(&self, i: usize) -> Matrix3<f64>;
    /// Calls `f(column, block)` for every block of row `i`, in a fixed order.
    fn row_blocks(&self, i: usize, f: &mut dyn FnMut(usize, Matrix3<f64>));
}

/// `M - h D - h^2 K` over the free particles, spring by spring.
#[derive(Debug, Clone, Default)]
pub(crate) struct SpringOperator {
    /// The full diagonal block of each free particle.
    pub diag: Vec<Matrix3<f64>>,
    /// Each spring's `h C + h^2 B`.
    pub on: Vec<Sym3>,
    /// The springs to other free particles of free particle `a`:
    /// `adj[adj_start[a]..adj_start[a + 1]]` as (spring, other free particle), in spring order.
    pub adj_start: Vec<u32>,
    pub adj: Vec<(u32, u32)>,
}

impl SpringOperator {
    /// The operator's structure: `ends` are the springs' free end indices (`u32::MAX` for a
    /// pinned end), `nf` the number of free particles; values are zero.
    pub fn new(ends: &[[u32; 2]], nf: usize) -> Self {
        let mut count = vec![0u32; nf + 1];
        for &[a, b] in ends {
            if a != u32::MAX && b != u32::MAX {
                count[a as usize + 1] += 1;
                count[b as usize + 1] += 1;
            }
        }
        for k in 0..nf {
            count[k + 1] += count[k];
        }
        let adj_start = count.clone();
        let mut fill = count;
        let mut adj = vec![(0u32, 0u32); adj_start[nf] as usize];
        for (s, &[a, b]) in ends.iter().enumerate() {
            if a != u32::MAX && b != u32::MAX {
                for (e, o) in [(a, b), (b, a)] {
                    adj[fill[e as usize] as usize] = (s as u32, o);
                    fill[e as usize] += 1;
                }
            }
        }
        Self { diag: vec![Matrix3::zeros(); nf], on: vec![Sym3::default(); ends.len()], adj_start, adj }
    }

    /// (spring, other free particle) of free particle `a`'s springs to free particles.
    pub fn neighbours(&self, a: usize) -> &[(u32, u32)] {
        &self.adj[self.adj_start[a] as usize..self.adj_start[a + 1] as usize]
    }
}

impl BlockOp for SpringOperator {
    fn size(&self) -> usize {
        self.diag.len()
    }
    fn apply(&self, x: &[Vector3<f64>], y: &mut [Vector3<f64>]) {
        y.par_iter_mut().enumerate().with_min_len(ROWS_PER_TASK).for_each(|(a, out)| {
            let mut acc = self.diag[a] * x[a];
            for &(s, b) in self.neighbours(a) {
                acc -= self.on[s as usize].mul(&x[b as usize]);
            }
            *out = acc;
        });
    }
    fn diag_block(&self, i: usize) -> Matrix3<f64> {
        self.diag[i]
    }
    fn row_blocks(&self, i: usize, f: &mut dyn FnMut(usize, Matrix3<f64>)) {
        f(i, self.diag[i]);
        for &(s, b) in self.neighbours(i) {
            f(b as usize, -self.on[s as usize].to_matrix());
        }
    }
}

/// A square block-sparse matrix with 3x3 blocks, rows stored in full (columns ascending).
#[derive(Debug, Clone, Default)]
pub(crate) struct Bsr {
    pub start: Vec<u32>,
    pub col: Vec<u32>,
    pub val: Vec<Matrix3<f64>>,
    /// The position of each row's diagonal block.
    pub diag: Vec<u32>,
}

impl Bsr {
    /// A matrix of the given pattern (sorted columns of each row, the diagonal included),
    /// values zero.
    pub fn with_pattern(rows: &[Vec<u32>]) -> Self {
        let mut start = vec![0u32];
        let (mut col, mut diag) = (Vec::new(), Vec::with_capacity(rows.len()));
        for (i, r) in rows.iter().enumerate() {
            let d = r.binary_search(&(i as u32)).expect("the diagonal is in the pattern");
            diag.push(col.len() as u32 + d as u32);
            col.extend_from_slice(r);
            start.push(col.len() as u32);
        }
        let val = vec![Matrix3::zeros(); col.len()];
        Self { start, col, val, diag }
    }
}

impl BlockOp for Bsr {
    fn size(&self) -> usize {
        self.diag.len()
    }
    fn apply(&self, x: &[Vector3<f64>], y: &mut [Vector3<f64>]) {
        y.par_iter_mut().enumerate().with_min_len(ROWS_PER_TASK).for_each(|(i, out)| {
            let (s, e) = (self.start[i] as usize, self.start[i + 1] as usize);
            let mut acc = Vector3::zeros();
            for k in s..e {
                acc += self.val[k] * x[self.col[k] as usize];
            }
            *out = acc;
        });
    }
    fn diag_block(&self, i: usize) -> Matrix3<f64> {
        self.val[self.diag[i] as usize]
    }
    fn row_blocks(&self, i: usize, f: &mut dyn FnMut(usize, Matrix3<f64>)) {
        for k in self.start[i] as usize..self.start[i + 1] as usize {
            f(self.col[k] as usize, self.val[k]);
        }
    }
}

/// The inverse of a diagonal block, or of its diagonal when the block is singular.
pub(crate) fn block_inverse(block: &Matrix3<f64>) -> Matrix3<f64> {
    block.try_inverse().unwrap_or_else(|| Matrix3::from_diagonal(&block.diagonal().map(|d| 1.0 / d)))
}

/// Sequential dot product (a fixed order: the same bits on any thread count).
pub(crate) fn dot(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x.dot(y)).sum()
}
