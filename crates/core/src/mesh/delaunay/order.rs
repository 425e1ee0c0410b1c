//! The insertion order of [`super::delaunay`]: a BRIO (biased randomised insertion order, rounds
//! growing 8x, `insertion_order`) with each round sorted along a 3D Hilbert curve
//! (`hilbert_key`, `spread3`), and the fixed-seed xorshift generator (`XorShift`, `SEED`) that
//! draws the rounds here and the walk directions of point location.

use nalgebra::Vector3;

/// Most bits per axis of the Hilbert key (3 x 21 = 63 bits).
const HILBERT_BITS: u32 = 21;
/// The first BRIO round holds between this and 8 times this many points (all of them when
/// there are fewer); each later round is 8 times the one before.
const FIRST_ROUND: usize = 1000;
/// Seed of the xorshift generator that draws BRIO rounds and walk directions.
pub(super) const SEED: u64 = 0x9E37_79B9_7F4A_7C15;

/// A xorshift64 generator with a fixed seed: the only randomness here, so results are reproducible.
pub(super) struct XorShift(pub(super) u64);

impl XorShift {
    pub(super) fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        self.0 = x;
        x
    }

    /// Uniform-enough in `0..n` (`n > 0`).
    fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next() >> 11) * n as u128) >> 53) as usize
    }
}

/// Position along a 3D Hilbert curve of the grid cell `x` (each coordinate below `2^bits`,
/// `bits <= 21`), by Skilling's transpose method: undo the excess rotations and reflections
/// axis by axis, Gray encode, then interleave the bits, most significant first.
pub(super) fn hilbert_key(mut x: [u32; 3], bits: u32) -> u64 {
    let top = 1u32 << (bits - 1);
    let mut q = top;
    while q > 1 {
        let low = q - 1;
        for i in 0..3 {
            // Branch-free (the branch is a coin toss): if bit q of x[i] is set, invert the low
            // bits of x[0], else exchange them with those of x[i].
            let set = 0u32.wrapping_sub((x[i] >> (q.trailing_zeros())) & 1);
            x[0] ^= low & set;
            let t = (x[0] ^ x[i]) & low & !set;
            x[0] ^= t;
            x[i] ^= t;
        }
        q >>= 1;
    }
    x[1] ^= x[0];
    x[2] ^= x[1];
    let mut t = 0;
    q = top;
    while q > 1 {
        t ^= (q - 1) & 0u32.wrapping_sub((x[2] >> q.trailing_zeros()) & 1);
        q >>= 1;
    }
    (spread3(x[0] ^ t) << 2) | (spread3(x[1] ^ t) << 1) | spread3(x[2] ^ t)
}

/// The low 21 bits of `x` moved to every third bit (bit `i` to bit `3 i`).
pub(super) fn spread3(x: u32) -> u64 {
    let mut x = u64::from(x) & 0x1f_ffff;
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// The order in which to insert the points (indices into `points`): a BRIO whose rounds, each
/// 8 times the one before, are sorted along a Hilbert curve over the bounding box.
pub(super) fn insertion_order(points: &[Vector3<f64>]) -> Vec<u32> {
    let n = points.len();
    let mut lo = points[0];
    let mut hi = points[0];
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let extent = (hi - lo).max();
    // About 8^3 = 512 cells per point: finer would only order points that are close anyway.
    let bits = ((usize::BITS - n.leading_zeros()).div_ceil(3) + 3).clamp(2, HILBERT_BITS);
    let cells = f64::from((1u32 << bits) - 1);
    let scale = if extent > 0.0 { cells / extent } else { 0.0 };
    let quantise = |c: f64, lo: f64| (((c - lo) * scale) as u32).min((1 << bits) - 1);
    let keys: Vec<u64> = points
        .iter()
        .map(|p| hilbert_key([quantise(p.x, lo.x), quantise(p.y, lo.y), quantise(p.z, lo.z)], bits))
        .collect();

    let mut order: Vec<u32> = (0..n as u32).collect();
    let mut rng = XorShift(SEED);
    for i in (1..n).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let mut keyed: Vec<(u64, u32)> = order.iter().map(|&i| (keys[i as usize], i)).collect();
    let mut end = n;
    while end > 0 {
        let start = if end > 8 * FIRST_ROUND { end / 8 } else { 0 };
        keyed[start..end].sort_unstable();
        end = start;
    }
    keyed.iter().map(|&(_, i)| i).collect()
}
