//! The sparsity pattern of implicit Euler's system `M - h D - h^2 K` over the free degrees
//! of freedom ([`Pattern`], built once) and the block-diagonal preconditioner of faer's
//! conjugate gradients on it ([`BlockDiagonal`]).

use super::*;

/// The sparsity pattern of `M - h D - h^2 K` over the free degrees of freedom, built once.
#[derive(Debug)]
pub(super) struct Pattern {
    /// The particle of each free index.
    pub(super) particle: Vec<u32>,
    /// The free index of each particle (`u32::MAX` for a fixed one).
    pub(super) free: Vec<u32>,
    pub(super) symbolic: SymbolicSparseColMat<usize>,
    /// Block rows of each block column (free indices, ascending); block column `a` holds
    /// `9 rows[a].len()` consecutive values.
    pub(super) rows: Vec<Vec<u32>>,
    /// The global number of each block column's first block.
    pub(super) entry_start: Vec<usize>,
    /// Springs adding to each block (block `e` is entry `rank` of column `a`, numbered
    /// column by column): `springs[offsets[e]..offsets[e + 1]]`, in spring order. A diagonal
    /// block lists every spring at that particle.
    pub(super) offsets: Vec<u32>,
    pub(super) springs: Vec<u32>,
    /// Anchors of each free particle: `anchors[anchor_offsets[a]..anchor_offsets[a + 1]]`.
    pub(super) anchor_offsets: Vec<u32>,
    pub(super) anchors: Vec<u32>,
}

impl Pattern {
    pub(super) fn new(model: &Model) -> Self {
        let (free, particle) = model.free_numbering();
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
    pub(super) fn block_springs(&self, e: usize) -> &[u32] {
        &self.springs[self.offsets[e] as usize..self.offsets[e + 1] as usize]
    }

    pub(super) fn ndof(&self) -> usize {
        3 * self.particle.len()
    }

    /// The global number of the block at `rank` in block column `a`.
    pub(super) fn entry(&self, a: usize, rank: usize) -> usize {
        self.entry_start[a] + rank
    }

    /// The global number of particle `a`'s diagonal block.
    pub(super) fn diag_entry(&self, a: usize) -> usize {
        let rank = self.rows[a].binary_search(&(a as u32)).expect("diagonal block");
        self.entry(a, rank)
    }
}

/// A block-diagonal preconditioner: the inverse of each particle's 3x3 diagonal block (or of
/// its diagonal only, for Jacobi).
#[derive(Debug, Clone, Default)]
pub(super) struct BlockDiagonal {
    pub(super) inverse: Vec<Matrix3<f64>>,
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
