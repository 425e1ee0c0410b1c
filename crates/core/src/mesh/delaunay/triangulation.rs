//! The triangulation under construction (`Triangulation`): tets and their neighbour links in flat
//! arrays, closed by ghost tets through the vertex at infinity ([`INF`]), with point location
//! (`locate`, a visibility walk, and `locate_exhaustive`, its backstop) and Bowyer-Watson
//! insertion (`insert`), whose cavity-boundary edges are linked through a small hash table
//! (`EdgeTable`).

use super::order::{SEED, XorShift};
use super::predicates::{insphere, orient};
use super::{Point, duplicate};
use crate::error::{Error, Result};

/// The vertex at infinity of the ghost tets.
pub(super) const INF: u32 = u32::MAX;
/// The vertices of a tet slot that is free for reuse.
pub(super) const DEAD: u32 = u32::MAX - 1;
/// Tet indices are stored shifted left by 2 (the low bits name the face) in a `u32`, and the
/// largest packed value is kept free for [`TAKEN`].
const MAX_TETS: usize = (1 << 30) - 1;
/// An edge-table entry whose two faces are linked already.
const TAKEN: u32 = u32::MAX;
/// For a face slot `i` and another slot `j`, the two remaining slots of a tet.
const OTHER_TWO: [[(usize, usize); 4]; 4] = [
    [(0, 0), (2, 3), (1, 3), (1, 2)],
    [(2, 3), (0, 0), (0, 3), (0, 2)],
    [(1, 3), (0, 3), (0, 0), (0, 1)],
    [(1, 2), (0, 2), (0, 1), (0, 0)],
];

/// The face of `tet` opposite `slot`, its vertices sorted.
pub(super) fn sorted_face(tet: &[u32; 4], slot: usize) -> [u32; 3] {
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
pub(super) struct Tet {
    pub(super) v: [u32; 4],
    pub(super) n: [u32; 4],
}

/// A tetrahedralisation of the points inserted so far, closed by ghost tets through the vertex at
/// infinity ([`INF`]). Every tet, ghost or real, is positively oriented; for a ghost that means a
/// point put in place of [`INF`] makes a positive tet exactly when it is outside the hull face.
pub(super) struct Triangulation<'a> {
    /// The points, in insertion order; a vertex index is a rank in that order.
    pts: &'a [Point],
    /// The original index of each rank, for the output and error messages.
    order: &'a [u32],
    /// The tets, real, ghost and free.
    pub(super) tets: Vec<Tet>,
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
    pub(super) fn new(pts: &'a [Point], order: &'a [u32], simplex: [u32; 4]) -> Self {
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
    pub(super) fn point(&self, v: u32) -> &Point {
        &self.pts[v as usize]
    }

    /// The slot of the vertex at infinity, for a ghost tet.
    #[inline]
    pub(super) fn ghost_slot(&self, t: usize) -> Option<usize> {
        self.tets[t].v.iter().position(|&v| v == INF)
    }

    /// [`orient`] of tet `t` with the vertex in `slot` replaced by `p`: `> 0` when `p` is on the
    /// same side of the face opposite `slot` as that vertex. The other three must be real.
    #[inline]
    pub(super) fn orient_with(&self, t: usize, slot: usize, p: &Point) -> f64 {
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
    pub(super) fn in_conflict(&self, t: usize, p: &Point) -> bool {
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
    pub(super) fn locate(&mut self, v: u32) -> Result<usize> {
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
    pub(super) fn locate_exhaustive(&self, v: u32) -> Result<usize> {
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
    pub(super) fn insert(&mut self, v: u32) -> Result<()> {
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
    pub(super) fn real_tets(&self) -> Vec<[u32; 4]> {
        self.tets
            .iter()
            .filter(|t| t.v[0] != DEAD && !t.v.contains(&INF))
            .map(|t| t.v.map(|v| self.order[v as usize]))
            .collect()
    }
}
