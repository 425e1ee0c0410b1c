//! Spatial hashing of vertices against tets (seed part 12, collision detection; Teschner et
//! al. 2003, "Optimized Spatial Hashing for Collision Detection of Deformable Objects").
//!
//! Map: the cell hash ([`cell_hash`], [`cell_of`], [`next_prime`], [`average_edge_length`]
//! for the default cell size), the table ([`SpatialHash`], both passes), and the one-shot
//! [`colliding_points`] with its brute-force reference [`colliding_points_brute_force`].
//! The inside test of a tet (barycentric weights, bounding boxes, [`PointHit`]) is in
//! [`crate::inside`]; the boundary faces and the surface rule described below are in
//! [`crate::boundary`] ([`PointHit`] and [`boundary_mask`] are re-exported here, their
//! former home).
//!
//! Space is cut into cubic cells of edge `h`; cell `(i, j, k) = floor(x / h)` goes to bucket
//! [`cell_hash`] of a table of `n` buckets (a prime). Buckets carry a timestamp instead of
//! being cleared: a bucket whose stamp is not the current frame's is empty, so a frame costs
//! nothing for the buckets it does not touch.
//! - Pass 1 ([`SpatialHash::detect`]): every vertex of a body goes into the bucket of its
//!   cell (a counting sort by bucket, so a bucket's vertices are contiguous), and every
//!   tet's bounding box is computed.
//! - Pass 2: every tet visits the cells its box covers and tests the vertices listed there.
//!   A vertex is skipped when it is a vertex of the tet, when it belongs to the tet's body
//!   (unless [`Config::self_collisions`]; buckets that hold only vertices of the tet's own
//!   body are not even scanned), when it lies in another cell than the one whose bucket is
//!   scanned (hash collisions: each entry keeps its cell's 64-bit key, so a vertex is
//!   tested at most once per tet, even where two cells of the box share a bucket), and when
//!   it lies outside the box. The rest get barycentric coordinates; in the tet means all four
//!   `>= -eps` ([`Config::eps`]). A vertex on the other body's surface (on a boundary face of
//!   a tet that contains it) is not inside that body.
//!
//! A point on a face shared by two tets of a body is inside both; each (vertex, body) is
//! reported once, in the tet where its smallest barycentric weight is largest (ties: the
//! lower tet index). Pass 2 runs in parallel over fixed chunks of tets, concatenated in chunk
//! order and sorted: the output is the same for any number of threads.

use nalgebra::Vector3;
use rayon::prelude::*;

pub use crate::boundary::boundary_mask;
use crate::boundary::finish;
pub use crate::inside::PointHit;
use crate::inside::{TetFrame, in_box, inside, min4, tet_aabb};
use crate::{Bodies, Config, NO_BODY, Result};

/// Tets per task of the parallel pass 2 (fixed, so the work split never depends on the
/// thread count).
const CHUNK: usize = 44 * GROUP;
/// Consecutive tets whose cells pass 2 scans together.
const GROUP: usize = 6;
/// Marks the end of a bucket's list.
const NONE: u32 = u32::MAX;

/// Teschner's hash of cell `(i, j, k)` into a table of `n` buckets:
/// `(i * 73856093 ^ j * 19349663 ^ k * 83492791) mod n`, the products wrapping in `i64`, the
/// xor read as `u64` (two's complement), so negative cells hash as well as positive ones.
///
/// ```
/// assert_eq!(hooke_collide::hash::cell_hash([1, 0, 0], 101), 73856093 % 101);
/// ```
#[inline]
pub fn cell_hash(c: [i64; 3], n: usize) -> usize {
    (cell_key(c) % n as u64) as usize
}

/// Teschner's hash of cell `c` before the reduction `mod n`.
#[inline]
fn cell_key(c: [i64; 3]) -> u64 {
    (c[0].wrapping_mul(73_856_093) ^ c[1].wrapping_mul(19_349_663) ^ c[2].wrapping_mul(83_492_791)) as u64
}

/// The cell of a point: `floor(x / h)` per axis (saturating at the `i64` range).
#[inline]
pub fn cell_of(x: &Vector3<f64>, h: f64) -> [i64; 3] {
    [floor_i64(x.x / h), floor_i64(x.y / h), floor_i64(x.z / h)]
}

/// `floor(v)` as an `i64`, saturating (NaN gives 0), without a call to libm's `floor` (the
/// baseline x86-64 target has no rounding instruction).
#[inline]
fn floor_i64(v: f64) -> i64 {
    let t = v as i64; // truncates towards zero, saturates
    if (t as f64) > v { t.saturating_sub(1) } else { t }
}

/// The smallest prime `>= n` (and `>= 2`).
pub fn next_prime(n: usize) -> usize {
    let is_prime = |m: usize| m >= 2 && (2..).take_while(|d| d * d <= m).all(|d| !m.is_multiple_of(d));
    (n.max(2)..).find(|&m| is_prime(m)).expect("primes are unbounded")
}

/// The average length of the six edges of every tet (an edge shared by several tets counts
/// once per tet) \[m\]; 1 when there are no tets. Summed in fixed chunks, in order.
pub fn average_edge_length(positions: &[Vector3<f64>], tets: &[[u32; 4]]) -> f64 {
    if tets.is_empty() {
        return 1.0;
    }
    let sums: Vec<f64> = tets
        .par_chunks(4096)
        .map(|c| {
            c.iter()
                .map(|t| {
                    let x = t.map(|v| positions[v as usize]);
                    (x[0] - x[1]).norm()
                        + (x[0] - x[2]).norm()
                        + (x[0] - x[3]).norm()
                        + (x[1] - x[2]).norm()
                        + (x[1] - x[3]).norm()
                        + (x[2] - x[3]).norm()
                })
                .sum::<f64>()
        })
        .collect();
    sums.iter().sum::<f64>() / (6 * tets.len()) as f64
}

/// One hashed vertex: its position (copied, so a bucket's scan reads contiguous memory),
/// index, body and the key of its cell ([`cell_key`], before the reduction to a bucket), so
/// that a scan of a bucket from one cell skips the other cells' vertices that share it.
#[derive(Debug, Clone, Copy)]
struct Entry {
    x: Vector3<f64>,
    vertex: u32,
    body: u32,
    key: u64,
}

/// A bucket of the table: valid when `stamp` is the current frame's.
#[derive(Debug, Clone, Copy, Default)]
struct Bucket {
    stamp: u32,
    /// The body of all of the bucket's vertices, or [`MIXED`]: without self-collisions, a tet
    /// skips the buckets that hold only its own body's vertices.
    body: u32,
    start: u32,
    len: u32,
}

/// [`SpatialHash`]'s summary of a bucket whose vertices belong to more than one body.
const MIXED: u32 = u32::MAX - 1;

/// The spatial hash table, kept between frames (its buckets are reused, never cleared).
///
/// Each bucket holds a timestamp, a start and a length into one array of entries, in which
/// the vertices of a bucket are contiguous (a counting sort of the frame's vertices by
/// bucket, over the buckets the frame touches only).
#[derive(Debug, Clone, Default)]
pub struct SpatialHash {
    stamp: u32,
    /// One record per bucket (one cache line holds four): timestamp, body summary, start and
    /// length in `entries`.
    buckets: Vec<Bucket>,
    /// Buckets touched this frame, in first-touch order.
    used: Vec<u32>,
    vertex_bucket: Vec<u32>,
    vertex_key: Vec<u64>,
    entries: Vec<Entry>,
    aabbs: Vec<[Vector3<f64>; 2]>,
    cell: f64,
    /// `(tet count, average edge length)` of the first detection with a default cell size.
    default_cell: Option<(usize, f64)>,
    /// `(vertex count, prime)` of the last default table size.
    prime_for: (usize, usize),
    /// The tets and bodies the boundary mask was computed for, and the mask.
    mask_for: (Vec<[u32; 4]>, Vec<u32>),
    mask: Vec<u8>,
}

impl SpatialHash {
    /// An empty table; it takes its size at the first detection.
    pub fn new() -> Self {
        Self::default()
    }

    /// The cell size of the last detection \[m\].
    pub fn cell_size(&self) -> f64 {
        self.cell
    }

    /// The number of buckets of the last detection.
    pub fn table_size(&self) -> usize {
        self.buckets.len()
    }

    /// The tets' bounding boxes of the last detection (`[min, max]`, grown by `4 eps` times
    /// their extent).
    pub fn tet_aabbs(&self) -> &[[Vector3<f64>; 2]] {
        &self.aabbs
    }

    /// Pass 1: the table of all body vertices at `bodies.positions`, and the tets' boxes.
    /// Returns the cell size used.
    fn pass1(&mut self, bodies: &Bodies, config: &Config) -> f64 {
        let nt = bodies.tets.len();
        let h = match (config.cell_size, self.default_cell) {
            (Some(h), _) => h,
            (None, Some((n, h))) if n == nt => h,
            (None, _) => {
                let h = average_edge_length(bodies.positions, bodies.tets);
                self.default_cell = Some((nt, h));
                h
            }
        };
        let h = if h.is_finite() && h > 0.0 { h } else { 1.0 };
        self.cell = h;
        let nv = bodies.positions.len();
        let n = match config.table_size {
            Some(n) => n,
            None => {
                if self.prime_for.0 != nv || self.prime_for.1 == 0 {
                    self.prime_for = (nv, next_prime(2 * nv));
                }
                self.prime_for.1
            }
        };
        if self.buckets.len() != n {
            self.buckets = vec![Bucket::default(); n];
            self.stamp = 0;
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.buckets.fill(Bucket::default());
            self.stamp = 1;
        }
        let stamp = self.stamp;
        self.vertex_bucket.resize(nv, NONE);
        self.vertex_key.resize(nv, 0);
        self.used.clear();
        for (v, x) in bodies.positions.iter().enumerate() {
            if bodies.vertex_body[v] == NO_BODY {
                self.vertex_bucket[v] = NONE;
                continue;
            }
            let key = cell_key(cell_of(x, h));
            let b = (key % n as u64) as usize;
            self.vertex_bucket[v] = b as u32;
            self.vertex_key[v] = key;
            let body = bodies.vertex_body[v];
            let bk = &mut self.buckets[b];
            if bk.stamp != stamp {
                *bk = Bucket { stamp, body, start: 0, len: 0 };
                self.used.push(b as u32);
            } else if bk.body != body {
                bk.body = MIXED;
            }
            bk.len += 1;
        }
        let mut acc = 0;
        for &b in &self.used {
            let bk = &mut self.buckets[b as usize];
            bk.start = acc;
            acc += bk.len;
            bk.len = 0;
        }
        self.entries.clear();
        self.entries.resize(acc as usize, Entry { x: Vector3::zeros(), vertex: NONE, body: NO_BODY, key: 0 });
        for (v, x) in bodies.positions.iter().enumerate() {
            let b = self.vertex_bucket[v];
            if b == NONE {
                continue;
            }
            let b = b as usize;
            let body = bodies.vertex_body[v];
            let bk = &mut self.buckets[b];
            let key = self.vertex_key[v];
            self.entries[(bk.start + bk.len) as usize] = Entry { x: *x, vertex: v as u32, body, key };
            bk.len += 1;
        }
        let eps = config.eps;
        self.aabbs.resize(nt, [Vector3::zeros(); 2]);
        self.aabbs
            .par_iter_mut()
            .zip(bodies.tets.par_iter())
            .with_min_len(1024)
            .for_each(|(b, t)| *b = tet_aabb(&t.map(|v| bodies.positions[v as usize]), eps));
        h
    }

    /// Visits the vertices listed in the cells that `aabb` covers, calling `f(vertex,
    /// position, body)` for those inside the box and not of body `skip` (`NO_BODY`: skip none),
    /// each once: a vertex in the box lies in one of its cells, and a cell takes from its
    /// bucket only the entries with its own key.
    #[inline]
    fn for_each_vertex_in(
        &self,
        aabb: &[Vector3<f64>; 2],
        skip: u32,
        mut f: impl FnMut(u32, &Vector3<f64>, u32),
    ) {
        let (h, n, stamp) = (self.cell, self.buckets.len() as u64, self.stamp);
        let lo = cell_of(&aabb[0], h);
        let hi = cell_of(&aabb[1], h);
        let span = (0..3).map(|k| hi[k] as f64 - lo[k] as f64 + 1.0).product::<f64>();
        if span > self.used.len() as f64 {
            // a box covering more cells than there are filled buckets (a cell size far
            // below the tets' size): scanning every filled bucket once is cheaper, and finds
            // the same vertices
            for &b in &self.used {
                let bk = self.buckets[b as usize];
                if bk.body == skip {
                    continue;
                }
                for e in &self.entries[bk.start as usize..(bk.start + bk.len) as usize] {
                    if (e.body != skip) & in_box(&e.x, aabb) {
                        f(e.vertex, &e.x, e.body);
                    }
                }
            }
            return;
        }
        // Each cell's vertices are taken from its bucket by their cell key: a vertex lies in
        // one cell, so it is visited at most once (two cells of one box with equal 64-bit
        // keys would visit theirs twice; `finish` keeps one hit per vertex and body anyway).
        for i in lo[0]..=hi[0] {
            for j in lo[1]..=hi[1] {
                for k in lo[2]..=hi[2] {
                    let key = cell_key([i, j, k]);
                    let bk = self.buckets[(key % n) as usize];
                    if bk.stamp != stamp || bk.body == skip {
                        continue;
                    }
                    let (s, l) = (bk.start as usize, bk.len as usize);
                    for e in &self.entries[s..s + l] {
                        if (e.key == key) & (e.body != skip) & in_box(&e.x, aabb) {
                            f(e.vertex, &e.x, e.body);
                        }
                    }
                }
            }
        }
    }

    /// Both passes: every vertex of a body that lies in a tet of another body (or, with
    /// [`Config::self_collisions`], in a tet of its own body that does not contain it as a
    /// vertex), once per (vertex, body), sorted by `(vertex, tet)`.
    ///
    /// ```
    /// use hooke_collide::{scenes::SceneBuilder, Config, SpatialHash};
    /// use nalgebra::Vector3;
    /// let mut s = SceneBuilder::new();
    /// s.add_cube_grid([1, 1, 1], Vector3::zeros(), 1.0);
    /// s.add_cube_grid([1, 1, 1], Vector3::new(0.5, 0.5, 0.5), 1.0);
    /// let mut hash = SpatialHash::new();
    /// let hits = hash.detect(&s.bodies(), &Config::default()).unwrap();
    /// // the corner (0.5, 0.5, 0.5) of the second cube (its vertex 8) is inside the first
    /// // cube, and the corner (1, 1, 1) of the first (vertex 7) inside the second
    /// assert_eq!(hits.iter().map(|h| h.vertex).collect::<Vec<_>>(), vec![7, 8]);
    /// ```
    pub fn detect(&mut self, bodies: &Bodies, config: &Config) -> Result<Vec<PointHit>> {
        bodies.validate()?;
        config.validate()?;
        Ok(self.detect_unchecked(bodies, config))
    }

    /// [`SpatialHash::detect`] on bodies already validated.
    pub(crate) fn detect_unchecked(&mut self, bodies: &Bodies, config: &Config) -> Vec<PointHit> {
        if bodies.tets.is_empty() {
            self.cell = 1.0;
            return Vec::new();
        }
        self.pass1(bodies, config);
        if self.mask_for.0 != bodies.tets || self.mask_for.1 != bodies.tet_body {
            self.mask = boundary_mask(bodies.tets, bodies.tet_body);
            self.mask_for = (bodies.tets.to_vec(), bodies.tet_body.to_vec());
        }
        let this = &*self;
        let (x, eps, selfc) = (bodies.positions, config.eps, config.self_collisions);
        let chunks: Vec<Vec<PointHit>> = bodies
            .tets
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(c, tets)| {
                let mut out = Vec::new();
                for (g, group) in tets.chunks(GROUP).enumerate() {
                    let first = c * CHUNK + g * GROUP;
                    let boxes = &this.aabbs[first..first + group.len()];
                    let skips: [u32; GROUP] = std::array::from_fn(|k| match k < group.len() {
                        true if !selfc => bodies.tet_body[first + k],
                        _ => NO_BODY,
                    });
                    // the inverses are computed at the first candidate only: most tets see
                    // no vertex of another body
                    let mut frames: [Option<Option<TetFrame>>; GROUP] = [None; GROUP];
                    let mut test = |k: usize, v: u32, p: &Vector3<f64>| {
                        let tet = &group[k];
                        if tet.contains(&v) {
                            return;
                        }
                        let Some(frame) =
                            frames[k].get_or_insert_with(|| TetFrame::new(tet.map(|v| x[v as usize])))
                        else {
                            return;
                        };
                        let w = frame.weights(p);
                        if inside(&w, eps) {
                            out.push(PointHit { vertex: v, tet: (first + k) as u32, weights: w });
                        }
                    };
                    // neighbouring tets of a mesh cover nearly the same cells: scan the cells
                    // of the group's box once and test each vertex against every tet's box,
                    // unless the group is spread out (then tet by tet)
                    let mut union = boxes[0];
                    for b in &boxes[1..] {
                        union = [union[0].inf(&b[0]), union[1].sup(&b[1])];
                    }
                    let span = |b: &[Vector3<f64>; 2]| {
                        let (lo, hi) = (cell_of(&b[0], this.cell), cell_of(&b[1], this.cell));
                        (0..3).map(|k| hi[k] as f64 - lo[k] as f64 + 1.0).product::<f64>()
                    };
                    let together = span(&union) <= boxes.iter().map(span).sum::<f64>();
                    if together {
                        let common = if skips[..group.len()].iter().all(|&b| b == skips[0]) {
                            skips[0]
                        } else {
                            NO_BODY
                        };
                        this.for_each_vertex_in(&union, common, |v, p, vb| {
                            for (k, b) in boxes.iter().enumerate() {
                                if (vb != skips[k]) & in_box(p, b) {
                                    test(k, v, p);
                                }
                            }
                        });
                    } else {
                        for (k, b) in boxes.iter().enumerate() {
                            this.for_each_vertex_in(b, skips[k], |v, p, _| test(k, v, p));
                        }
                    }
                }
                out
            })
            .collect();
        finish(chunks.concat(), bodies.tet_body, &self.mask, eps)
    }
}

/// One-shot detection with a fresh [`SpatialHash`]; see [`SpatialHash::detect`].
///
/// ```
/// use hooke_collide::{colliding_points, scenes::SceneBuilder, Config};
/// let mut s = SceneBuilder::new();
/// s.add_cube_grid([1, 1, 1], nalgebra::Vector3::zeros(), 1.0);
/// assert!(colliding_points(&s.bodies(), &Config::default()).unwrap().is_empty());
/// ```
pub fn colliding_points(bodies: &Bodies, config: &Config) -> Result<Vec<PointHit>> {
    SpatialHash::new().detect(bodies, config)
}

/// The reference of [`colliding_points`]: every body vertex against every tet, no hash, no
/// boxes, the same inside test and the same one-hit-per-(vertex, body) rule. `O(V T)`.
pub fn colliding_points_brute_force(bodies: &Bodies, config: &Config) -> Result<Vec<PointHit>> {
    bodies.validate()?;
    config.validate()?;
    let x = bodies.positions;
    let mask = boundary_mask(bodies.tets, bodies.tet_body);
    let mut hits = Vec::new();
    for (t, tet) in bodies.tets.iter().enumerate() {
        let Some(frame) = TetFrame::new(tet.map(|v| x[v as usize])) else { continue };
        for (v, p) in x.iter().enumerate() {
            let vb = bodies.vertex_body[v];
            if vb == NO_BODY
                || tet.contains(&(v as u32))
                || (!config.self_collisions && vb == bodies.tet_body[t])
            {
                continue;
            }
            let w = frame.weights(p);
            if min4(&w) >= -config.eps {
                hits.push(PointHit { vertex: v as u32, tet: t as u32, weights: w });
            }
        }
    }
    Ok(finish(hits, bodies.tet_body, &mask, config.eps))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::{SceneBuilder, overlapping_grids};

    #[test]
    fn cells_are_floors() {
        for v in [-2.5, -2.0, -1e-300, -0.0, 0.0, 0.3, 1.0, 7.99, -7.99, 1e300, -1e300, f64::NAN] {
            let want = if v.is_nan() { 0 } else { v.floor() as i64 };
            assert_eq!(floor_i64(v), want, "{v}");
        }
    }

    #[test]
    fn hash_matches_the_formula_and_handles_negative_cells() {
        assert_eq!(cell_hash([0, 0, 0], 7), 0);
        let h = (-1i64).wrapping_mul(73_856_093) ^ (2i64 * 19_349_663) ^ (-3i64).wrapping_mul(83_492_791);
        assert_eq!(cell_hash([-1, 2, -3], 1009), ((h as u64) % 1009) as usize);
        assert_eq!(next_prime(20), 23);
        assert_eq!(next_prime(0), 2);
        assert_eq!(next_prime(97), 97);
    }

    #[test]
    fn hash_equals_brute_force_on_random_scenes() {
        for seed in 0..4 {
            let s = overlapping_grids(5, 3, 0.2, seed);
            let cfg = Config::default();
            let got = colliding_points(&s.bodies(), &cfg).unwrap();
            let want = colliding_points_brute_force(&s.bodies(), &cfg).unwrap();
            assert!(got.len() > 10, "{}", got.len());
            assert_eq!(got, want);
            // tiny table (many hash collisions) and odd cell sizes change nothing
            for (h, n) in [(Some(0.05), Some(7)), (Some(0.9), Some(3)), (None, Some(1)), (Some(1e-7), None)] {
                let c = Config { cell_size: h, table_size: n, ..cfg };
                assert_eq!(colliding_points(&s.bodies(), &c).unwrap(), want);
            }
        }
    }

    #[test]
    fn loose_vertices_and_own_tets_are_skipped() {
        let mut s = SceneBuilder::new();
        s.add_cube_grid([2, 1, 1], Vector3::zeros(), 1.0);
        s.add_loose_vertex(Vector3::new(0.5, 0.5, 0.5));
        let with = Config { self_collisions: true, ..Default::default() };
        assert!(colliding_points(&s.bodies(), &Config::default()).unwrap().is_empty());
        assert!(colliding_points(&s.bodies(), &with).unwrap().is_empty());
        assert_eq!(colliding_points_brute_force(&s.bodies(), &with).unwrap(), vec![]);
    }
}
