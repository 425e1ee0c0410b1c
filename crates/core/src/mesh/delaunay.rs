//! 3D Delaunay triangulation of a point set with exact geometric predicates.
//!
//! Map of this file:
//! - [`delaunay`]: the entry point. Validates the points, orders them, builds the first tet and
//!   inserts the other points one at a time (incremental Bowyer-Watson).
//! - Insertion order (`insertion_order`): a BRIO (biased randomised insertion order: rounds
//!   growing 8x, membership drawn by a fixed-seed xorshift) with each round sorted along a 3D
//!   Hilbert curve (`hilbert_key`), so that consecutive points are close and the walk is short.
//! - `Triangulation`: flat arrays of tets (four vertex indices) and their neighbours (four per
//!   tet, the one opposite each vertex). The hull is closed by a vertex at infinity: every hull
//!   face carries a "ghost" tet made of the face and that vertex, so the real tets cover the
//!   convex hull exactly, with no far super-tetrahedron to remove and no hole it could leave.
//! - Point location (`Triangulation::locate`): a remembering visibility walk from the last
//!   created tet, the face tried first drawn by the same seeded xorshift (so a co-spherical
//!   configuration cannot make it cycle), with an exhaustive search as a backstop.
//! - Insertion (`Triangulation::insert`): the cavity is every tet whose open circumball contains
//!   the new point, grown by a depth-first search from the located tet; it is replaced by the tets
//!   joining its boundary faces to the point, linked to each other through a small hash table of
//!   cavity-boundary edges (which also checks that the boundary is a closed surface, as exact
//!   predicates guarantee); the cavity's slots are reused, so an insertion allocates nothing.
//! - Predicates: [`robust`]'s adaptive exact `orient3d` and `insphere`, signs turned to this
//!   crate's convention (`orient`, `insphere`).
//!
//! Co-spherical points (lattices) need no symbolic perturbation: a point *on* a circumsphere is
//! outside it. Then every tet joining a cavity boundary face to the point has a strictly positive
//! volume, because a point in the plane of a face is inside both circumballs through that face or
//! in neither. On the hull the vertex at infinity plays the same game: a ghost tet is in conflict
//! with a point strictly outside its hull face, and with a point in the plane of the face exactly
//! when the real tet under the face is.

use nalgebra::Vector3;
use robust::Coord3D;

use crate::error::{Error, Result};

/// A point as three coordinates, the layout the predicates read.
type Point = [f64; 3];

/// The largest coordinate magnitude accepted: the in-sphere determinant is of degree 5 in
/// coordinate differences, which must not overflow f64.
const MAX_COORDINATE: f64 = 1e50;
/// The smallest extent of the point set accepted (when it is not a single point), so that the
/// predicates' products of differences do not underflow.
const MIN_EXTENT: f64 = 1e-50;
/// The vertex at infinity of the ghost tets.
const INF: u32 = u32::MAX;
/// The vertices of a tet slot that is free for reuse.
const DEAD: u32 = u32::MAX - 1;
/// The most points accepted: vertex indices stay below [`DEAD`], and the tet count of a
/// well-spread point set (about 6.5 per point) leaves neighbour links ample room.
const MAX_POINTS: usize = 1 << 26;
/// Tet indices are stored shifted left by 2 (the low bits name the face) in a `u32`, and the
/// largest packed value is kept free for [`TAKEN`].
const MAX_TETS: usize = (1 << 30) - 1;
/// An edge-table entry whose two faces are linked already.
const TAKEN: u32 = u32::MAX;
/// Most bits per axis of the Hilbert key (3 x 21 = 63 bits).
const HILBERT_BITS: u32 = 21;
/// The first BRIO round holds between this and 8 times this many points (all of them when
/// there are fewer); each later round is 8 times the one before.
const FIRST_ROUND: usize = 1000;
/// Seed of the xorshift generator that draws BRIO rounds and walk directions.
const SEED: u64 = 0x9E37_79B9_7F4A_7C15;
/// For a face slot `i` and another slot `j`, the two remaining slots of a tet.
const OTHER_TWO: [[(usize, usize); 4]; 4] = [
    [(0, 0), (2, 3), (1, 3), (1, 2)],
    [(2, 3), (0, 0), (0, 3), (0, 2)],
    [(1, 3), (0, 3), (0, 0), (0, 1)],
    [(1, 2), (0, 2), (0, 1), (0, 0)],
];

/// The Delaunay tetrahedralisation of `points`: positively oriented tets
/// (`(b - a) . ((c - a) x (d - a)) > 0`, indices into `points`) that cover the convex hull of
/// the points, each with no point strictly inside its circumsphere, and every point a vertex of
/// some tet. Where points are co-spherical (a lattice) the Delaunay tetrahedralisation is not
/// unique; this returns one of them, still with no flat tet. Deterministic: the same points
/// give the same tets, in the same order.
///
/// Exact predicates (Shewchuk's adaptive `orient3d` and `insphere`) decide every geometric
/// question, so the result is valid for any accepted input, however close to degenerate.
///
/// Cost: about O(n log n) for well-spread points (the tetrahedraliser's jittered lattices,
/// uniform clouds); 1e5 uniform points take a few tenths of a second on one core. Memory is
/// about 400 bytes per point, the result included.
///
/// # Errors
/// [`Error::InvalidParameter`] named `points` when there are fewer than 4 points, when a
/// coordinate is not finite or beyond +-1e50, when the points span less than 1e-50 (both limits
/// keep the exact predicates clear of f64 overflow and underflow), when a point duplicates
/// another one (the message names both: "point 12 duplicates point 3"), when all points are
/// collinear or coplanar, or when there are more than 2^26 points. [`Error::Mesh`] if the
/// tet count outgrows the 2^30 that neighbour links can address (only adversarial point sets
/// come near it).
///
/// # Example
/// ```
/// use hooke_core::mesh::delaunay::delaunay;
/// use nalgebra::Vector3;
///
/// // The 8 corners of a unit cube: co-spherical, so any split into tets is Delaunay.
/// let corners: Vec<Vector3<f64>> = (0..8)
///     .map(|k| Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64))
///     .collect();
/// let tets = delaunay(&corners).unwrap();
/// let volume: f64 = tets
///     .iter()
///     .map(|t| hooke_core::mesh::tet_volume6(
///         &corners[t[0] as usize], &corners[t[1] as usize],
///         &corners[t[2] as usize], &corners[t[3] as usize]) / 6.0)
///     .sum();
/// assert!((volume - 1.0).abs() < 1e-12);
/// ```
pub fn delaunay(points: &[Vector3<f64>]) -> Result<Vec<[u32; 4]>> {
    let n = points.len();
    if n < 4 {
        return Err(invalid(format!("a tetrahedralisation needs at least 4 points, got {n}")));
    }
    if n > MAX_POINTS {
        return Err(invalid(format!("at most {MAX_POINTS} points are supported, got {n}")));
    }
    for (i, p) in points.iter().enumerate() {
        if !p.iter().all(|c| c.is_finite()) {
            return Err(invalid(format!(
                "point {i} has a non-finite coordinate: [{}, {}, {}]",
                p.x, p.y, p.z
            )));
        }
        if let Some(c) = p.iter().find(|c| c.abs() > MAX_COORDINATE) {
            return Err(invalid(format!(
                "point {i} has a coordinate beyond +-{MAX_COORDINATE:e} ({c:e}), where the exact predicates could overflow"
            )));
        }
    }
    let extent = points.iter().fold(0.0f64, |e, p| e.max((p - points[0]).amax()));
    if extent > 0.0 && extent < MIN_EXTENT {
        return Err(invalid(format!(
            "the points span only {extent:e}; below {MIN_EXTENT:e} the exact predicates could underflow"
        )));
    }
    let order = insertion_order(points);
    let pts: Vec<Point> = order.iter().map(|&i| points[i as usize].into()).collect();
    let simplex = initial_simplex(&pts)?;
    let mut tri = Triangulation::new(&pts, &order, simplex);
    for v in 0..n as u32 {
        if !simplex.contains(&v) {
            tri.insert(v)?;
        }
    }
    Ok(tri.real_tets())
}

fn invalid(reason: String) -> Error {
    Error::InvalidParameter { name: "points", reason }
}

fn duplicate(i: u32, j: u32) -> Error {
    invalid(format!("point {} duplicates point {}", i.max(j), i.min(j)))
}

#[inline]
fn coord(p: &Point) -> Coord3D<f64> {
    Coord3D { x: p[0], y: p[1], z: p[2] }
}

/// Exact orientation of `abcd`, with this crate's sign: `> 0` when
/// `(b - a) . ((c - a) x (d - a)) > 0`, `0` when coplanar. Only the sign is meaningful.
#[inline]
fn orient(a: &Point, b: &Point, c: &Point, d: &Point) -> f64 {
    // robust's orient3d is positive when d is below the counter-clockwise abc: the opposite sign.
    -robust::orient3d(coord(a), coord(b), coord(c), coord(d))
}

/// Exact in-sphere test for a positively oriented (by [`orient`]) tet `abcd`: `> 0` when `e` is
/// strictly inside its circumsphere, `0` on it. Only the sign is meaningful.
#[inline]
fn insphere(a: &Point, b: &Point, c: &Point, d: &Point, e: &Point) -> f64 {
    // robust's insphere wants robust's positive orientation: swap a and b.
    robust::insphere(coord(b), coord(a), coord(c), coord(d), coord(e))
}

/// Exact collinearity of three points: every coordinate-plane projection is collinear.
fn collinear(a: &Point, b: &Point, c: &Point) -> bool {
    let proj = |p: &Point, i: usize, j: usize| robust::Coord { x: p[i], y: p[j] };
    [(0, 1), (1, 2), (2, 0)]
        .iter()
        .all(|&(i, j)| robust::orient2d(proj(a, i, j), proj(b, i, j), proj(c, i, j)) == 0.0)
}

/// A xorshift64 generator with a fixed seed: the only randomness here, so results are reproducible.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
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
fn hilbert_key(mut x: [u32; 3], bits: u32) -> u64 {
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
fn spread3(x: u32) -> u64 {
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
fn insertion_order(points: &[Vector3<f64>]) -> Vec<u32> {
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

/// The first tet: the first point, the first one distinct from it, the first one off their
/// line and the first one off their plane, as ranks in the insertion order.
fn initial_simplex(pts: &[Point]) -> Result<[u32; 4]> {
    let n = pts.len();
    let p0 = &pts[0];
    let Some(i1) = (1..n).find(|&i| pts[i] != *p0) else {
        // All points coincide, so original points 0 and 1 do too.
        return Err(duplicate(0, 1));
    };
    let Some(i2) = (i1 + 1..n).find(|&i| !collinear(p0, &pts[i1], &pts[i])) else {
        return Err(invalid(format!(
            "all {n} points are collinear; a tetrahedralisation needs 4 points off one plane"
        )));
    };
    let Some(i3) = (i2 + 1..n).find(|&i| orient(p0, &pts[i1], &pts[i2], &pts[i]) != 0.0) else {
        return Err(invalid(format!(
            "all {n} points are coplanar; a tetrahedralisation needs 4 points off one plane"
        )));
    };
    Ok([0, i1 as u32, i2 as u32, i3 as u32])
}

/// The face of `tet` opposite `slot`, its vertices sorted.
fn sorted_face(tet: &[u32; 4], slot: usize) -> [u32; 3] {
    let mut f = [0u32; 3];
    for (k, j) in (0..4).filter(|&j| j != slot).enumerate() {
        f[k] = tet[j];
    }
    f.sort_unstable();
    f
}

/// A boundary face of the cavity: the new tet built on it (the cavity tet's vertices with the
/// new point in `slot`) and the tet beyond it, packed `tet << 2 | face slot`.
#[derive(Clone, Copy)]
struct BoundaryFace {
    verts: [u32; 4],
    slot: u8,
    outer: u32,
}

/// An open-addressing table from an undirected edge to the new tet face waiting for its partner,
/// cleared in O(1) by a generation stamp; sized to each cavity, so a small one stays in cache.
#[derive(Default)]
struct EdgeTable {
    /// (edge key, packed face, stamp) per bucket.
    buckets: Vec<(u64, u32, u32)>,
    stamp: u32,
    mask: usize,
    shift: u32,
}

impl EdgeTable {
    /// Empties the table and makes room for the edges of `faces` boundary faces.
    fn reset(&mut self, faces: usize) {
        let need = (4 * faces).next_power_of_two().max(64);
        if need > self.buckets.len() || self.stamp == u32::MAX {
            self.buckets = vec![(0, 0, 0); need.max(self.buckets.len())];
            self.stamp = 0;
        }
        self.stamp += 1;
        self.mask = need - 1;
        self.shift = 64 - need.trailing_zeros();
    }

    /// The face stored under `key` (then [`TAKEN`]: a third face on one edge gets that), or
    /// `None` after storing `val` under it.
    #[inline]
    fn match_or_insert(&mut self, key: u64, val: u32) -> Option<u32> {
        let mut h = (key.wrapping_mul(SEED) >> self.shift) as usize;
        loop {
            let bucket = &mut self.buckets[h];
            if bucket.2 != self.stamp {
                *bucket = (key, val, self.stamp);
                return None;
            }
            if bucket.0 == key {
                return Some(std::mem::replace(&mut bucket.1, TAKEN));
            }
            h = (h + 1) & self.mask;
        }
    }
}

/// One tet: four vertex ranks ([`DEAD`] for a free slot) and, across the face opposite each,
/// the neighbour packed `tet << 2 | slot`, `slot` being the same face's slot in the neighbour.
/// Vertices and neighbours share a cache line.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct Tet {
    v: [u32; 4],
    n: [u32; 4],
}

/// A tetrahedralisation of the points inserted so far, closed by ghost tets through the vertex at
/// infinity ([`INF`]). Every tet, ghost or real, is positively oriented; for a ghost that means a
/// point put in place of [`INF`] makes a positive tet exactly when it is outside the hull face.
struct Triangulation<'a> {
    /// The points, in insertion order; a vertex index is a rank in that order.
    pts: &'a [Point],
    /// The original index of each rank, for the output and error messages.
    order: &'a [u32],
    /// The tets, real, ghost and free.
    tets: Vec<Tet>,
    /// Per tet, the insertion stamp of its last conflict test (`stamp`: in the cavity,
    /// `stamp + 1`: not).
    marks: Vec<u32>,
    stamp: u32,
    /// Free tet slots, from cavities that had more tets than boundary faces.
    free: Vec<u32>,
    /// Where the next walk starts.
    last: u32,
    rng: XorShift,
    // Scratch reused by every insertion.
    stack: Vec<u32>,
    cavity: Vec<u32>,
    boundary: Vec<BoundaryFace>,
    edges: EdgeTable,
}

impl<'a> Triangulation<'a> {
    /// One real tet on the four ranks `simplex` (not coplanar) and its four ghosts.
    fn new(pts: &'a [Point], order: &'a [u32], simplex: [u32; 4]) -> Self {
        let mut first = simplex;
        let p = |v: u32| &pts[v as usize];
        if orient(p(first[0]), p(first[1]), p(first[2]), p(first[3])) < 0.0 {
            first.swap(0, 1);
        }
        let mut verts = vec![first];
        for i in 0..4 {
            let mut ghost = first;
            ghost[i] = INF;
            // The ghost sees the face from outside: the opposite orientation.
            ghost.swap((i + 1) % 4, (i + 2) % 4);
            verts.push(ghost);
        }
        let mut nbrs = vec![[0u32; 4]; 5];
        for (t, links) in nbrs.iter_mut().enumerate() {
            for (s, link) in links.iter_mut().enumerate() {
                let f = sorted_face(&verts[t], s);
                let (u, r) = (0..5)
                    .filter(|&u| u != t)
                    .flat_map(|u| (0..4).map(move |r| (u, r)))
                    .find(|&(u, r)| sorted_face(&verts[u], r) == f)
                    .expect("the five tets of a simplex and its ghosts are pairwise adjacent");
                *link = (u as u32) << 2 | r as u32;
            }
        }
        let expected = 7 * pts.len();
        let mut tri = Triangulation {
            pts,
            order,
            tets: verts.iter().zip(&nbrs).map(|(&v, &n)| Tet { v, n }).collect(),
            marks: vec![0; 5],
            stamp: 0,
            free: Vec::new(),
            last: 0,
            rng: XorShift(SEED),
            stack: Vec::new(),
            cavity: Vec::new(),
            boundary: Vec::new(),
            edges: EdgeTable::default(),
        };
        tri.tets.reserve(expected);
        tri.marks.reserve(expected);
        tri
    }

    #[inline]
    fn point(&self, v: u32) -> &Point {
        &self.pts[v as usize]
    }

    /// The slot of the vertex at infinity, for a ghost tet.
    #[inline]
    fn ghost_slot(&self, t: usize) -> Option<usize> {
        self.tets[t].v.iter().position(|&v| v == INF)
    }

    /// [`orient`] of tet `t` with the vertex in `slot` replaced by `p`: `> 0` when `p` is on the
    /// same side of the face opposite `slot` as that vertex. The other three must be real.
    #[inline]
    fn orient_with(&self, t: usize, slot: usize, p: &Point) -> f64 {
        let v = self.tets[t].v;
        let q = |k: usize| if k == slot { p } else { self.point(v[k]) };
        orient(q(0), q(1), q(2), q(3))
    }

    /// [`insphere`] of the real tet `t` and `p`.
    #[inline]
    fn insphere_of(&self, t: usize, p: &Point) -> f64 {
        let v = self.tets[t].v;
        insphere(self.point(v[0]), self.point(v[1]), self.point(v[2]), self.point(v[3]), p)
    }

    /// Whether `p` is strictly inside the circumball of tet `t`. For a ghost that ball is the
    /// open half-space outside its hull face, plus, on the face's plane, the open circumdisc of
    /// the face, which is where the real tet under the face has `p` strictly inside.
    #[inline]
    fn in_conflict(&self, t: usize, p: &Point) -> bool {
        match self.ghost_slot(t) {
            None => self.insphere_of(t, p) > 0.0,
            Some(k) => {
                let side = self.orient_with(t, k, p);
                if side != 0.0 {
                    side > 0.0
                } else {
                    self.insphere_of((self.tets[t].n[k] >> 2) as usize, p) > 0.0
                }
            }
        }
    }

    /// A tet in conflict with the point of rank `v`: the real tet whose closure holds it, or a
    /// ghost whose hull face it is strictly outside of. Errors when the point is a vertex already.
    fn locate(&mut self, v: u32) -> Result<usize> {
        let p = self.pts[v as usize];
        let p = &p;
        let mut t = self.last as usize;
        if let Some(k) = self.ghost_slot(t) {
            t = (self.tets[t].n[k] >> 2) as usize;
        }
        let mut came_from = usize::MAX;
        let limit = 64 + 2 * self.tets.len();
        let mut steps = 0;
        'walk: loop {
            steps += 1;
            if steps > limit {
                return self.locate_exhaustive(v);
            }
            let first = (self.rng.next() >> 32) as usize;
            for k in 0..4 {
                let i = (first + k) & 3;
                let n = (self.tets[t].n[i] >> 2) as usize;
                // `p` is known to be on the inner side of the face just crossed.
                if n != came_from && self.orient_with(t, i, p) < 0.0 {
                    came_from = t;
                    t = n;
                    if self.ghost_slot(t).is_some() {
                        return Ok(t);
                    }
                    continue 'walk;
                }
            }
            break;
        }
        self.check_not_vertex(t, v)?;
        Ok(t)
    }

    /// [`Self::locate`] by trying every tet: the backstop of a walk that took too long.
    fn locate_exhaustive(&self, v: u32) -> Result<usize> {
        let p = self.point(v);
        for t in 0..self.tets.len() {
            if self.tets[t].v[0] != DEAD
                && self.ghost_slot(t).is_none()
                && (0..4).all(|i| self.orient_with(t, i, p) >= 0.0)
            {
                self.check_not_vertex(t, v)?;
                return Ok(t);
            }
        }
        (0..self.tets.len())
            .find(|&t| {
                self.tets[t].v[0] != DEAD
                    && self.ghost_slot(t).is_some_and(|k| self.orient_with(t, k, p) > 0.0)
            })
            .ok_or_else(|| Error::Mesh("delaunay: no tet holds a point (a bug in point location)".into()))
    }

    /// The point of rank `v`, in the closure of the real tet `t`, is a duplicate if it coincides
    /// with one of the tet's vertices.
    fn check_not_vertex(&self, t: usize, v: u32) -> Result<()> {
        let p = self.point(v);
        match self.tets[t].v.iter().find(|&&w| self.point(w) == p) {
            Some(&w) => Err(duplicate(self.order[w as usize], self.order[v as usize])),
            None => Ok(()),
        }
    }

    /// A fresh tet slot: a free one, or a new one at the end.
    fn new_slot(&mut self) -> Result<u32> {
        if let Some(t) = self.free.pop() {
            return Ok(t);
        }
        let t = self.tets.len();
        if t >= MAX_TETS {
            return Err(Error::Mesh(format!("delaunay: more than {MAX_TETS} tets")));
        }
        self.tets.push(Tet { v: [DEAD; 4], n: [0; 4] });
        self.marks.push(0);
        Ok(t as u32)
    }

    /// Inserts the point of rank `v` (not yet inserted): Bowyer-Watson.
    fn insert(&mut self, v: u32) -> Result<()> {
        let p = self.pts[v as usize];
        let start = self.locate(v)?;
        self.stamp += 2;
        let (inside, outside) = (self.stamp, self.stamp + 1);
        self.cavity.clear();
        self.boundary.clear();
        debug_assert!(self.in_conflict(start, &p));
        self.marks[start] = inside;
        self.stack.push(start as u32);
        while let Some(t) = self.stack.pop() {
            let t = t as usize;
            self.cavity.push(t as u32);
            for i in 0..4 {
                let outer = self.tets[t].n[i];
                let n = (outer >> 2) as usize;
                let mark = self.marks[n];
                if mark == inside {
                    continue;
                }
                if mark != outside {
                    if self.in_conflict(n, &p) {
                        self.marks[n] = inside;
                        self.stack.push(n as u32);
                        continue;
                    }
                    self.marks[n] = outside;
                }
                let mut verts = self.tets[t].v;
                verts[i] = v;
                self.boundary.push(BoundaryFace { verts, slot: i as u8, outer });
            }
        }

        self.edges.reset(self.boundary.len());
        let mut linked = 0;
        for k in 0..self.boundary.len() {
            let face = self.boundary[k];
            let t = if k < self.cavity.len() { self.cavity[k] } else { self.new_slot()? };
            let slot = face.slot as usize;
            let tu = t as usize;
            self.tets[tu].v = face.verts;
            self.tets[tu].n[slot] = face.outer;
            self.tets[(face.outer >> 2) as usize].n[(face.outer & 3) as usize] = t << 2 | slot as u32;
            for (j, &(a, b)) in OTHER_TWO[slot].iter().enumerate() {
                if j == slot {
                    continue;
                }
                let (a, b) = (face.verts[a], face.verts[b]);
                let key = u64::from(a.min(b)) << 32 | u64::from(a.max(b));
                let here = t << 2 | j as u32;
                if let Some(there) = self.edges.match_or_insert(key, here) {
                    if there == TAKEN {
                        return Err(self.inconsistent(v));
                    }
                    self.tets[tu].n[j] = there;
                    self.tets[(there >> 2) as usize].n[(there & 3) as usize] = here;
                    linked += 1;
                }
            }
        }
        // The cavity boundary is a closed surface: each of its edges is in exactly two faces.
        // Exact predicates guarantee it; f64 overflow or underflow inside them could break it.
        if 2 * linked != 3 * self.boundary.len() {
            return Err(self.inconsistent(v));
        }
        for k in self.boundary.len()..self.cavity.len() {
            let t = self.cavity[k];
            self.tets[t as usize].v = [DEAD; 4];
            self.free.push(t);
        }
        self.last = self.cavity[0];
        Ok(())
    }

    /// The error for a cavity that is not a ball, which only broken predicates can make.
    fn inconsistent(&self, v: u32) -> Error {
        Error::Mesh(format!(
            "delaunay: the geometric predicates failed while inserting point {} (coordinates too \
             large or too small for exact f64 arithmetic?)",
            self.order[v as usize]
        ))
    }

    /// The real tets, as original point indices, in slot order.
    fn real_tets(&self) -> Vec<[u32; 4]> {
        self.tets
            .iter()
            .filter(|t| t.v[0] != DEAD && !t.v.contains(&INF))
            .map(|t| t.v.map(|v| self.order[v as usize]))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;
    use std::time::Instant;

    use super::*;
    use crate::testing::Lcg;

    fn pt(p: &Vector3<f64>) -> Point {
        (*p).into()
    }

    /// `n` points: the 8 corners of the unit cube, then uniform ones inside.
    fn cube_points(n: usize, seed: u64) -> Vec<Vector3<f64>> {
        let mut rng = Lcg::new(seed);
        let mut points: Vec<Vector3<f64>> = (0..8)
            .map(|k| Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64))
            .collect();
        while points.len() < n {
            points.push(Vector3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()));
        }
        points
    }

    /// An `nx x ny x nz` grid of integer points: heavily co-spherical and coplanar.
    fn grid(nx: usize, ny: usize, nz: usize) -> Vec<Vector3<f64>> {
        let mut points = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    points.push(Vector3::new(i as f64, j as f64, k as f64));
                }
            }
        }
        points
    }

    fn corners(points: &[Vector3<f64>], t: &[u32; 4]) -> [Point; 4] {
        t.map(|v| pt(&points[v as usize]))
    }

    /// The O(n log n) checks: indices in range, every tet strictly positive (exact), every point
    /// used, every face in one or two tets, the boundary faces a closed surface. Returns the sum of
    /// 6 x volume and the boundary faces as (tet, slot of the opposite vertex).
    fn check_valid(points: &[Vector3<f64>], tets: &[[u32; 4]]) -> (f64, Vec<(usize, usize)>) {
        let n = points.len();
        let mut used = vec![false; n];
        let mut volume6 = 0.0;
        let mut faces = Vec::with_capacity(4 * tets.len());
        for (t, tet) in tets.iter().enumerate() {
            for &v in tet {
                assert!((v as usize) < n, "tet {t} has vertex {v} of {n}");
                used[v as usize] = true;
            }
            let [a, b, c, d] = corners(points, tet);
            assert!(orient(&a, &b, &c, &d) > 0.0, "tet {t} {tet:?} is not positively oriented");
            volume6 += crate::mesh::tet_volume6(
                &points[tet[0] as usize],
                &points[tet[1] as usize],
                &points[tet[2] as usize],
                &points[tet[3] as usize],
            );
            for s in 0..4 {
                faces.push((sorted_face(tet, s), t, s));
            }
        }
        if let Some(v) = used.iter().position(|&u| !u) {
            panic!("point {v} is a vertex of no tet");
        }
        faces.sort_unstable();
        let mut boundary = Vec::new();
        let mut i = 0;
        while i < faces.len() {
            let mut j = i + 1;
            while j < faces.len() && faces[j].0 == faces[i].0 {
                j += 1;
            }
            match j - i {
                1 => boundary.push((faces[i].1, faces[i].2)),
                2 => {
                    // The two tets are on opposite sides of the shared face.
                    let (t, s) = (faces[i].1, faces[i].2);
                    let (u, r) = (faces[i + 1].1, faces[i + 1].2);
                    let mut q = corners(points, &tets[t]);
                    q[s] = pt(&points[tets[u][r] as usize]);
                    assert!(orient(&q[0], &q[1], &q[2], &q[3]) < 0.0, "tets {t} and {u} overlap");
                }
                k => panic!("face {:?} is in {k} tets", faces[i].0),
            }
            i = j;
        }
        // Closed boundary: every boundary edge in exactly two boundary faces.
        let mut edges: Vec<[u32; 2]> = Vec::new();
        for &(t, s) in &boundary {
            let f: Vec<u32> = (0..4).filter(|&j| j != s).map(|j| tets[t][j]).collect();
            for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[0], f[2])] {
                edges.push([a.min(b), a.max(b)]);
            }
        }
        edges.sort_unstable();
        for pair in edges.chunks(2) {
            assert!(pair.len() == 2 && pair[0] == pair[1], "boundary edge {:?} is not in two faces", pair[0]);
        }
        for w in edges.windows(3) {
            assert!(!(w[0] == w[1] && w[1] == w[2]), "boundary edge {:?} in more than two faces", w[0]);
        }
        (volume6, boundary)
    }

    /// Brute force: no point strictly inside any tet's circumsphere.
    fn check_empty_spheres(points: &[Vector3<f64>], tets: &[[u32; 4]]) {
        for (t, tet) in tets.iter().enumerate() {
            let [a, b, c, d] = corners(points, tet);
            for (i, p) in points.iter().enumerate() {
                assert!(
                    insphere(&a, &b, &c, &d, &pt(p)) <= 0.0,
                    "point {i} is inside the circumsphere of tet {t} {tet:?}"
                );
            }
        }
    }

    /// Brute force: every boundary face lies on a supporting plane of the points, so the closed
    /// boundary surface is the hull's.
    fn check_boundary_on_hull(points: &[Vector3<f64>], tets: &[[u32; 4]], boundary: &[(usize, usize)]) {
        for &(t, s) in boundary {
            let mut q = corners(points, &tets[t]);
            for (i, p) in points.iter().enumerate() {
                q[s] = pt(p);
                assert!(
                    orient(&q[0], &q[1], &q[2], &q[3]) >= 0.0,
                    "point {i} is outside boundary face {s} of tet {t}"
                );
            }
        }
    }

    /// Brute-force convex hull of points in general position: the outward triangles with every
    /// other point strictly inside, as sorted index triples, and the hull volume.
    fn brute_hull(points: &[Vector3<f64>]) -> (Vec<[u32; 3]>, f64) {
        let n = points.len();
        let centre = points.iter().sum::<Vector3<f64>>() / n as f64;
        let mut facets = Vec::new();
        let mut volume = 0.0;
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    let (a, b, c) = (pt(&points[i]), pt(&points[j]), pt(&points[k]));
                    let sides: Vec<f64> = (0..n)
                        .filter(|&m| m != i && m != j && m != k)
                        .map(|m| orient(&a, &b, &c, &pt(&points[m])))
                        .collect();
                    if sides.iter().all(|&o| o > 0.0) || sides.iter().all(|&o| o < 0.0) {
                        facets.push([i as u32, j as u32, k as u32]);
                        volume +=
                            crate::mesh::tet_volume6(&centre, &points[i], &points[j], &points[k]).abs() / 6.0;
                    }
                }
            }
        }
        facets.sort_unstable();
        (facets, volume)
    }

    #[test]
    fn predicates_have_this_crates_signs() {
        let (a, b, c, d) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let v6 = crate::mesh::tet_volume6(&a.into(), &b.into(), &c.into(), &d.into());
        assert!(v6 > 0.0);
        assert!(orient(&a, &b, &c, &d) > 0.0);
        assert!(orient(&b, &a, &c, &d) < 0.0);
        assert_eq!(orient(&a, &b, &c, &[0.3, 0.3, 0.0]), 0.0);
        // Circumcentre (0.5, 0.5, 0.5), radius^2 0.75.
        assert!(insphere(&a, &b, &c, &d, &[0.5, 0.5, 0.5]) > 0.0);
        assert!(insphere(&a, &b, &c, &d, &[1.0, 1.0, 1.01]) < 0.0);
        assert_eq!(insphere(&a, &b, &c, &d, &[1.0, 1.0, 1.0]), 0.0);
        assert!(collinear(&a, &[1.0, 1.0, 1.0], &[3.0, 3.0, 3.0]));
        assert!(!collinear(&a, &[1.0, 1.0, 1.0], &[3.0, 3.0, 3.0 + 1e-15]));
    }

    #[test]
    fn hilbert_key_visits_every_cell_through_face_neighbours() {
        let bits = 3;
        let side = 1u32 << bits;
        let mut cells = vec![[0u32; 3]; (side * side * side) as usize];
        let mut seen = vec![false; cells.len()];
        for x in 0..side {
            for y in 0..side {
                for z in 0..side {
                    let key = hilbert_key([x, y, z], bits) as usize;
                    assert!(!seen[key], "key {key} twice");
                    seen[key] = true;
                    cells[key] = [x, y, z];
                }
            }
        }
        for w in cells.windows(2) {
            let d: u32 = (0..3).map(|i| w[0][i].abs_diff(w[1][i])).sum();
            assert_eq!(d, 1, "consecutive cells {:?} and {:?} are not face neighbours", w[0], w[1]);
        }
    }

    #[test]
    fn spread3_moves_bit_i_to_bit_3i() {
        for x in [0u32, 1, 0x1f_ffff, 0x15_5555, 0x0a_aaaa, 123_456, 0x10_0001] {
            let naive = (0..21).fold(0u64, |acc, i| acc | (u64::from((x >> i) & 1) << (3 * i)));
            assert_eq!(spread3(x), naive, "{x:#x}");
        }
    }

    #[test]
    fn insertion_order_is_a_permutation() {
        let points = cube_points(20_000, 3);
        let mut order = insertion_order(&points);
        order.sort_unstable();
        assert!(order.iter().enumerate().all(|(i, &v)| v as usize == i));
    }

    #[test]
    fn random_cube_points_are_delaunay_and_fill_the_cube() {
        for seed in 0..4 {
            let points = cube_points(200, seed);
            let tets = delaunay(&points).unwrap();
            let (volume6, boundary) = check_valid(&points, &tets);
            assert!((volume6 / 6.0 - 1.0).abs() < 1e-12, "volume {} != 1", volume6 / 6.0);
            check_empty_spheres(&points, &tets);
            check_boundary_on_hull(&points, &tets, &boundary);
            // The hull is the cube: boundary faces lie on its faces.
            for &(t, s) in &boundary {
                let f: Vec<Vector3<f64>> =
                    (0..4).filter(|&j| j != s).map(|j| points[tets[t][j] as usize]).collect();
                assert!(
                    (0..3).any(|ax| f.iter().all(|p| p[ax] == 0.0) || f.iter().all(|p| p[ax] == 1.0)),
                    "boundary face {f:?} is not on the cube"
                );
            }
        }
    }

    #[test]
    fn random_ball_points_have_the_brute_force_hull() {
        let mut rng = Lcg::new(11);
        let mut points = Vec::new();
        while points.len() < 40 {
            let p = rng.vec3(1.0);
            if p.norm() < 1.0 {
                points.push(p + Vector3::new(3.0, -2.0, 1.0));
            }
        }
        let tets = delaunay(&points).unwrap();
        let (volume6, boundary) = check_valid(&points, &tets);
        check_empty_spheres(&points, &tets);
        let (hull, hull_volume) = brute_hull(&points);
        let mut faces: Vec<[u32; 3]> = boundary.iter().map(|&(t, s)| sorted_face(&tets[t], s)).collect();
        faces.sort_unstable();
        assert_eq!(faces, hull);
        assert!(
            (volume6 / 6.0 - hull_volume).abs() < 1e-12 * hull_volume,
            "{} != {hull_volume}",
            volume6 / 6.0
        );
    }

    #[test]
    fn integer_grid_has_no_flat_tet_and_exact_volume() {
        let points = grid(6, 6, 6);
        let tets = delaunay(&points).unwrap();
        let (volume6, boundary) = check_valid(&points, &tets);
        // Integer coordinates: each 6 x volume is an exact integer, so is the sum.
        assert_eq!(volume6, 6.0 * 125.0);
        check_empty_spheres(&points, &tets);
        check_boundary_on_hull(&points, &tets, &boundary);
    }

    #[test]
    fn flat_and_thin_grids_work() {
        for (nx, ny, nz) in [(2, 2, 2), (8, 8, 2), (2, 2, 9), (12, 3, 3), (5, 4, 3)] {
            let points = grid(nx, ny, nz);
            let tets = delaunay(&points).unwrap();
            let (volume6, boundary) = check_valid(&points, &tets);
            assert_eq!(volume6, 6.0 * ((nx - 1) * (ny - 1) * (nz - 1)) as f64, "{nx}x{ny}x{nz}");
            check_empty_spheres(&points, &tets);
            check_boundary_on_hull(&points, &tets, &boundary);
        }
    }

    #[test]
    fn collinear_and_coplanar_runs_on_the_hull_work() {
        // 50 points on one edge of the hull, then the two that make it 3D.
        let mut points: Vec<Vector3<f64>> = (0..50).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        points.push(Vector3::new(0.0, 1.0, 0.0));
        points.push(Vector3::new(0.0, 0.0, 1.0));
        let tets = delaunay(&points).unwrap();
        let (volume6, boundary) = check_valid(&points, &tets);
        assert_eq!(volume6, 49.0);
        check_empty_spheres(&points, &tets);
        check_boundary_on_hull(&points, &tets, &boundary);

        // A 5 x 4 grid as the base of a pyramid, its apex last.
        let mut points = grid(5, 4, 1);
        points.push(Vector3::new(1.5, 1.0, 2.0));
        let tets = delaunay(&points).unwrap();
        let (volume6, boundary) = check_valid(&points, &tets);
        assert_eq!(volume6, 2.0 * 12.0 * 2.0);
        check_empty_spheres(&points, &tets);
        check_boundary_on_hull(&points, &tets, &boundary);
    }

    #[test]
    fn co_spherical_points_work() {
        // The 30 integer points with x^2 + y^2 + z^2 = 9: one common circumsphere.
        let mut points = Vec::new();
        for x in -3i32..=3 {
            for y in -3i32..=3 {
                for z in -3i32..=3 {
                    if x * x + y * y + z * z == 9 {
                        points.push(Vector3::new(x as f64, y as f64, z as f64));
                    }
                }
            }
        }
        assert_eq!(points.len(), 30);
        let tets = delaunay(&points).unwrap();
        let (_, boundary) = check_valid(&points, &tets);
        check_empty_spheres(&points, &tets);
        check_boundary_on_hull(&points, &tets, &boundary);
    }

    #[test]
    fn lattice_with_outer_layer_and_jitter_works() {
        // The tetrahedraliser's kind of input: a jittered lattice plus an exact one around it.
        let mut rng = Lcg::new(5);
        let mut points = Vec::new();
        for p in grid(12, 12, 12) {
            let inner = p.iter().all(|&c| c > 0.0 && c < 11.0);
            let jitter = if inner { rng.vec3(0.1) } else { Vector3::zeros() };
            points.push(p * 0.5 + jitter);
        }
        let tets = delaunay(&points).unwrap();
        let (volume6, boundary) = check_valid(&points, &tets);
        assert!((volume6 / 6.0 - 5.5f64.powi(3)).abs() < 1e-9);
        check_boundary_on_hull(&points, &tets, &boundary);
    }

    #[test]
    fn same_points_give_the_same_tets() {
        for points in [cube_points(3000, 7), grid(7, 5, 6)] {
            let first = delaunay(&points).unwrap();
            let second = delaunay(&points).unwrap();
            assert_eq!(first, second);
        }
    }

    /// The internal invariants: links are mutual and join equal faces, live tets link only to
    /// live tets, a ghost has one vertex at infinity, a real tet is positive, and the two tets on
    /// a face are on opposite sides of it.
    fn check_links(tri: &Triangulation) {
        let live = |t: usize| tri.tets[t].v[0] != DEAD;
        for t in (0..tri.tets.len()).filter(|&t| live(t)) {
            let v = tri.tets[t].v;
            let infinite = v.iter().filter(|&&x| x == INF).count();
            assert!(infinite <= 1, "tet {t} {v:?}");
            if infinite == 0 {
                let [a, b, c, d] = v.map(|x| *tri.point(x));
                assert!(orient(&a, &b, &c, &d) > 0.0, "tet {t} {v:?} is not positive");
            }
            for s in 0..4 {
                let link = tri.tets[t].n[s];
                let (u, r) = ((link >> 2) as usize, (link & 3) as usize);
                assert!(live(u), "tet {t} links to free slot {u}");
                assert_eq!(
                    tri.tets[u].n[r],
                    (t as u32) << 2 | s as u32,
                    "link {t}.{s} -> {u}.{r} is one-way"
                );
                assert_eq!(sorted_face(&v, s), sorted_face(&tri.tets[u].v, r), "{t}.{s} and {u}.{r}");
                // Opposite sides: the apex of u lies beyond face s of t, if both are real there.
                let apex = tri.tets[u].v[r];
                if !v.contains(&INF) && apex != INF {
                    assert!(tri.orient_with(t, s, tri.point(apex)) < 0.0, "{t} and {u} overlap");
                }
            }
        }
    }

    #[test]
    fn links_stay_consistent_during_insertion() {
        for points in [cube_points(400, 6), grid(5, 6, 4)] {
            let order = insertion_order(&points);
            let pts: Vec<Point> = order.iter().map(|&i| pt(&points[i as usize])).collect();
            let simplex = initial_simplex(&pts).unwrap();
            let mut tri = Triangulation::new(&pts, &order, simplex);
            check_links(&tri);
            for v in 0..pts.len() as u32 {
                if !simplex.contains(&v) {
                    tri.insert(v).unwrap();
                    if v % 7 == 0 {
                        check_links(&tri);
                    }
                }
            }
            check_links(&tri);
        }
    }

    #[test]
    fn walk_and_exhaustive_location_agree_on_containment() {
        let points = cube_points(300, 2);
        let order = insertion_order(&points);
        let pts: Vec<Point> = order.iter().map(|&i| pt(&points[i as usize])).collect();
        let simplex = initial_simplex(&pts).unwrap();
        let mut tri = Triangulation::new(&pts, &order, simplex);
        // Insert the first 250 ranks; locate the rest both ways.
        for v in 0..250 {
            if !simplex.contains(&v) {
                tri.insert(v).unwrap();
            }
        }
        for v in 250..300u32 {
            if simplex.contains(&v) {
                continue;
            }
            let p = *tri.point(v);
            for t in [tri.locate(v).unwrap(), tri.locate_exhaustive(v).unwrap()] {
                match tri.ghost_slot(t) {
                    None => assert!((0..4).all(|i| tri.orient_with(t, i, &p) >= 0.0)),
                    Some(k) => assert!(tri.orient_with(t, k, &p) > 0.0),
                }
                assert!(tri.in_conflict(t, &p));
            }
        }
    }

    #[test]
    fn many_random_points_are_valid() {
        let n = if cfg!(debug_assertions) { 10_000 } else { 100_000 };
        let points = cube_points(n, 1);
        let start = Instant::now();
        let tets = delaunay(&points).unwrap();
        let elapsed = start.elapsed();
        eprintln!("delaunay of {n} points: {} tets in {elapsed:?}", tets.len());
        let (volume6, _) = check_valid(&points, &tets);
        assert!((volume6 / 6.0 - 1.0).abs() < 1e-9, "volume {} != 1", volume6 / 6.0);
        // Empty spheres on a sample of tets against the points near them would need a grid;
        // check the local Delaunay property instead: for each interior face, the opposite vertex
        // of one tet is not inside the other's circumsphere.
        let mut faces: HashMap<[u32; 3], (usize, usize)> = HashMap::with_capacity(2 * tets.len());
        for (t, tet) in tets.iter().enumerate() {
            for s in 0..4 {
                let key = sorted_face(tet, s);
                if let Some(&(u, _)) = faces.get(&key) {
                    let [a, b, c, d] = corners(&points, &tets[u]);
                    let e = pt(&points[tet[s] as usize]);
                    assert!(
                        insphere(&a, &b, &c, &d, &e) <= 0.0,
                        "faces of tets {u} and {t} are not locally Delaunay"
                    );
                } else {
                    faces.insert(key, (t, s));
                }
            }
        }
    }

    #[test]
    fn extreme_scales_work_inside_the_limits() {
        for scale in [1e-45, 1e45] {
            let points: Vec<Vector3<f64>> = cube_points(200, 9).iter().map(|p| p * scale).collect();
            let tets = delaunay(&points).unwrap();
            let (volume6, boundary) = check_valid(&points, &tets);
            assert!((volume6 / 6.0 / scale.powi(3) - 1.0).abs() < 1e-12, "scale {scale:e}");
            check_boundary_on_hull(&points, &tets, &boundary);
            assert_eq!(tets, delaunay(&cube_points(200, 9)).unwrap(), "the same tets at scale {scale:e}");
        }
    }

    #[test]
    fn bad_points_are_rejected_with_a_reason() {
        let message = |points: &[Vector3<f64>]| delaunay(points).unwrap_err().to_string();
        let three = &cube_points(8, 0)[..3];
        assert_eq!(message(three), "invalid points: a tetrahedralisation needs at least 4 points, got 3");

        let plane: Vec<Vector3<f64>> = grid(5, 4, 1);
        assert_eq!(
            message(&plane),
            "invalid points: all 20 points are coplanar; a tetrahedralisation needs 4 points off one plane"
        );
        let line: Vec<Vector3<f64>> = (0..6).map(|i| Vector3::new(i as f64, 2.0 * i as f64, 0.5)).collect();
        assert_eq!(
            message(&line),
            "invalid points: all 6 points are collinear; a tetrahedralisation needs 4 points off one plane"
        );

        let mut nan = cube_points(50, 0);
        nan[17].y = f64::NAN;
        let expected = format!(
            "invalid points: point 17 has a non-finite coordinate: [{}, NaN, {}]",
            nan[17].x, nan[17].z
        );
        assert_eq!(message(&nan), expected);
        let mut inf = cube_points(50, 0);
        inf[3].z = f64::INFINITY;
        assert!(message(&inf).starts_with("invalid points: point 3 has a non-finite coordinate"));

        let mut huge = cube_points(50, 0);
        huge[8].x = -2e50;
        assert_eq!(
            message(&huge),
            "invalid points: point 8 has a coordinate beyond +-1e50 (-2e50), where the exact predicates could overflow"
        );
        let tiny: Vec<Vector3<f64>> = cube_points(50, 0).iter().map(|p| p * 1e-60).collect();
        assert_eq!(
            message(&tiny),
            "invalid points: the points span only 1e-60; below 1e-50 the exact predicates could underflow"
        );

        let mut dup = cube_points(200, 4);
        dup.push(dup[57]);
        assert_eq!(message(&dup), "invalid points: point 200 duplicates point 57");
        let mut dup = cube_points(200, 4);
        dup[12] = dup[150];
        assert_eq!(message(&dup), "invalid points: point 150 duplicates point 12");
        // A duplicate of a hull vertex (a cube corner), found on the hull rather than inside.
        let mut dup = cube_points(200, 4);
        dup.insert(30, dup[5]);
        assert_eq!(message(&dup), "invalid points: point 30 duplicates point 5");
        // A duplicate next to its original in the insertion order, around the first tet.
        for k in 0..8 {
            let mut dup = cube_points(8, 0);
            dup.push(dup[k]);
            assert_eq!(message(&dup), format!("invalid points: point 8 duplicates point {k}"));
        }
        let same = vec![Vector3::new(1.0, 2.0, 3.0); 5];
        assert_eq!(message(&same), "invalid points: point 1 duplicates point 0");
    }
}
