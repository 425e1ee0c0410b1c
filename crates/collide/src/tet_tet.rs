//! Exact tet-tet intersection by the separating axis theorem, and the intersecting tet pairs
//! of a scene found through a spatial hash of the tets.
//!
//! Two convex polytopes are disjoint exactly when their projections on some axis are
//! disjoint, and for two tets it suffices to try 44 axes: the 4 + 4 face normals and the
//! 6 x 6 cross products of an edge of one with an edge of the other. Cross products of
//! (nearly) parallel edges, `|e1 x e2|^2 <= 1e-20 |e1|^2 |e2|^2`, are skipped (the face
//! normals cover those cases). [`tets_intersect`] also tries the three coordinate axes first
//! (a cheap box test; any axis that separates proves disjointness, so extra axes change
//! nothing but speed).
//!
//! Tolerance: touching counts as intersecting. The tets intersect when on every axis the
//! projections overlap by at least `-SAT_TOL * L`, with [`SAT_TOL`] `= 1e-12` and `L` the
//! largest extent of the two tets' common bounding box: separations below a relative
//! `1e-12` count as contact.
//!
//! [`tet_pairs`] puts every tet into the cells its bounding box covers (Teschner's hash and
//! cell size, see [`crate::hash`]); each tet then looks up the tets listed in its own cells.
//! A pair is considered once, in the lowest cell the two boxes share, and kept when the
//! tets belong to different bodies (or, with [`crate::Config::self_collisions`], to the same
//! body but share no vertex) and [`tets_intersect`] says so.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::hash::{average_edge_length, cell_hash, cell_of, next_prime};
use crate::{Bodies, Config, Result};

/// Relative tolerance of the separating-axis test (see the module docs).
pub const SAT_TOL: f64 = 1e-12;

/// The 6 edges of a tet as vertex index pairs.
const EDGES: [[usize; 2]; 6] = [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]];

#[inline]
fn project(t: &[Vector3<f64>; 4], n: &Vector3<f64>) -> (f64, f64) {
    let d = [t[0].dot(n), t[1].dot(n), t[2].dot(n), t[3].dot(n)];
    (d[0].min(d[1]).min(d[2].min(d[3])), d[0].max(d[1]).max(d[2].max(d[3])))
}

/// Overlap of the projections on unit axis `n / |n|`, or `None` for a (near) zero axis.
#[inline]
fn axis_overlap(a: &[Vector3<f64>; 4], b: &[Vector3<f64>; 4], n: &Vector3<f64>, tiny: f64) -> Option<f64> {
    let len2 = n.norm_squared();
    if len2.is_nan() || len2 <= tiny {
        return None;
    }
    let (amin, amax) = project(a, n);
    let (bmin, bmax) = project(b, n);
    Some((amax.min(bmax) - amin.max(bmin)) / len2.sqrt())
}

/// The face normals (not normalised) of a tet.
#[inline]
fn face_normals(t: &[Vector3<f64>; 4]) -> [Vector3<f64>; 4] {
    [
        (t[2] - t[1]).cross(&(t[3] - t[1])),
        (t[2] - t[0]).cross(&(t[3] - t[0])),
        (t[1] - t[0]).cross(&(t[3] - t[0])),
        (t[1] - t[0]).cross(&(t[2] - t[0])),
    ]
}

/// Runs `f` on the overlap \[m\] along each of the 44 axes until it returns `false`.
#[inline]
fn for_each_axis(a: &[Vector3<f64>; 4], b: &[Vector3<f64>; 4], mut f: impl FnMut(f64) -> bool) {
    for (t, o) in [(a, b), (b, a)] {
        for n in face_normals(t) {
            let e = (t[1] - t[0]).norm_squared().max((t[2] - t[0]).norm_squared());
            if let Some(ov) = axis_overlap(t, o, &n, 1e-30 * e * e)
                && !f(ov)
            {
                return;
            }
        }
    }
    for [i, j] in EDGES {
        let ea = a[j] - a[i];
        for [k, l] in EDGES {
            let eb = b[l] - b[k];
            let n = ea.cross(&eb);
            if let Some(ov) = axis_overlap(a, b, &n, 1e-20 * ea.norm_squared() * eb.norm_squared())
                && !f(ov)
            {
                return;
            }
        }
    }
}

/// The smallest projection overlap \[m\] of two tets over the 44 separating axes: positive
/// when they intersect (a penetration measure along the best axis), negative when they
/// are disjoint (a lower bound of minus their distance).
///
/// ```
/// use nalgebra::Vector3;
/// let t = [Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
/// let u = t.map(|p| p + Vector3::new(2.0, 0.0, 0.0));
/// assert!((hooke_collide::sat_overlap(&t, &u) + 1.0).abs() < 1e-15);
/// ```
pub fn sat_overlap(a: &[Vector3<f64>; 4], b: &[Vector3<f64>; 4]) -> f64 {
    let mut min = f64::INFINITY;
    for_each_axis(a, b, |ov| {
        min = min.min(ov);
        true
    });
    min
}

/// Whether two tets intersect (touching included, within the relative [`SAT_TOL`]).
///
/// ```
/// use nalgebra::Vector3;
/// let t = [Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
/// assert!(hooke_collide::tets_intersect(&t, &t.map(|p| p * 0.5 + Vector3::repeat(0.1))));
/// assert!(hooke_collide::tets_intersect(&t, &t.map(|p| p + Vector3::x()))); // touching at a vertex
/// assert!(!hooke_collide::tets_intersect(&t, &t.map(|p| p + Vector3::repeat(0.7))));
/// ```
pub fn tets_intersect(a: &[Vector3<f64>; 4], b: &[Vector3<f64>; 4]) -> bool {
    let lo = a[0].inf(&a[1]).inf(&a[2].inf(&a[3]));
    let hi = a[0].sup(&a[1]).sup(&a[2].sup(&a[3]));
    let blo = b[0].inf(&b[1]).inf(&b[2].inf(&b[3]));
    let bhi = b[0].sup(&b[1]).sup(&b[2].sup(&b[3]));
    let tol = SAT_TOL * (hi.sup(&bhi) - lo.inf(&blo)).max();
    if (0..3).any(|k| hi[k].min(bhi[k]) - lo[k].max(blo[k]) < -tol) {
        return false;
    }
    let mut hit = true;
    for_each_axis(a, b, |ov| {
        hit = ov >= -tol;
        hit
    });
    hit
}

/// Whether pair `(a, b)` of tets is a candidate: different bodies, or the same body with
/// self-collisions on and no shared vertex.
#[inline]
fn candidate(bodies: &Bodies, a: usize, b: usize, self_collisions: bool) -> bool {
    if bodies.tet_body[a] != bodies.tet_body[b] {
        return true;
    }
    self_collisions && !bodies.tets[a].iter().any(|v| bodies.tets[b].contains(v))
}

#[inline]
fn corners(bodies: &Bodies, t: usize) -> [Vector3<f64>; 4] {
    bodies.tets[t].map(|v| bodies.positions[v as usize])
}

/// Tets per parallel task (fixed: independent of the thread count).
const CHUNK: usize = 256;
const NONE: u32 = u32::MAX;

/// All intersecting tet pairs `[a, b]` (`a < b`) of different bodies (and of one body,
/// sharing no vertex, with self-collisions), sorted. Cell and table size as in
/// [`crate::Config`] (the default table has a prime `>= 2 x` the number of (tet, cell)
/// entries).
///
/// ```
/// use hooke_collide::{scenes::SceneBuilder, tet_pairs, Config};
/// use nalgebra::Vector3;
/// let mut s = SceneBuilder::new();
/// s.add_cube_grid([1, 1, 1], Vector3::zeros(), 1.0);
/// s.add_cube_grid([1, 1, 1], Vector3::new(0.999, 0.0, 0.0), 1.0); // thin overlap slab
/// let pairs = tet_pairs(&s.bodies(), &Config::default()).unwrap();
/// assert!(!pairs.is_empty() && pairs.iter().all(|&[a, b]| a < 6 && b >= 6));
/// ```
pub fn tet_pairs(bodies: &Bodies, config: &Config) -> Result<Vec<[u32; 2]>> {
    bodies.validate()?;
    config.validate()?;
    let nt = bodies.tets.len();
    if nt < 2 {
        return Ok(Vec::new());
    }
    let x = bodies.positions;
    let h = config.cell_size.unwrap_or_else(|| average_edge_length(x, bodies.tets));
    let h = if h.is_finite() && h > 0.0 { h } else { 1.0 };
    // boxes grown by a margin that covers every pair's tolerance
    let (mut lo, mut hi) = (x[bodies.tets[0][0] as usize], x[bodies.tets[0][0] as usize]);
    for t in bodies.tets {
        for &v in t {
            lo = lo.inf(&x[v as usize]);
            hi = hi.sup(&x[v as usize]);
        }
    }
    let margin = 2.0 * SAT_TOL * (hi - lo).max();
    // the output does not depend on the cell size: grow a cell size far below the tets' size
    // until the (tet, cell) entries stay within 64 per tet
    let mut h = h;
    loop {
        let entries: f64 = bodies
            .tets
            .iter()
            .map(|t| {
                let c = t.map(|v| x[v as usize]);
                let ext = c[0].sup(&c[1]).sup(&c[2].sup(&c[3])) - c[0].inf(&c[1]).inf(&c[2].inf(&c[3]));
                ext.map(|e| (e + 2.0 * margin) / h + 2.0).product()
            })
            .sum();
        if entries <= 64.0 * nt as f64 + 1024.0 {
            break;
        }
        h *= 2.0;
    }
    let cells: Vec<[[i64; 3]; 2]> = bodies
        .tets
        .par_iter()
        .with_min_len(1024)
        .map(|t| {
            let c = t.map(|v| x[v as usize]);
            let lo = c[0].inf(&c[1]).inf(&c[2].inf(&c[3])).add_scalar(-margin);
            let hi = c[0].sup(&c[1]).sup(&c[2].sup(&c[3])).add_scalar(margin);
            [cell_of(&lo, h), cell_of(&hi, h)]
        })
        .collect();
    let count = |r: &[[i64; 3]; 2]| (0..3).map(|k| (r[1][k] - r[0][k] + 1) as usize).product::<usize>();
    let entries: usize = cells.iter().map(count).sum();
    let n = config.table_size.unwrap_or_else(|| next_prime(2 * entries));
    let mut head = vec![NONE; n];
    let mut next = Vec::with_capacity(entries);
    let mut entry = Vec::with_capacity(entries);
    for (t, r) in cells.iter().enumerate() {
        for_cells(r, |c| {
            let b = cell_hash(c, n);
            next.push(head[b]);
            entry.push((t as u32, c));
            head[b] = (entry.len() - 1) as u32;
        });
    }
    let chunks: Vec<Vec<[u32; 2]>> = (0..nt)
        .collect::<Vec<_>>()
        .par_chunks(CHUNK)
        .map(|ts| {
            let mut out = Vec::new();
            for &a in ts {
                let ra = &cells[a];
                let ca = corners(bodies, a);
                for_cells(ra, |c| {
                    let mut e = head[cell_hash(c, n)];
                    while e != NONE {
                        let (b, cb) = entry[e as usize];
                        e = next[e as usize];
                        let b = b as usize;
                        if b <= a || cb != c {
                            continue;
                        }
                        let rb = &cells[b];
                        let first = [0, 1, 2].map(|k| ra[0][k].max(rb[0][k]));
                        if first != c || !candidate(bodies, a, b, config.self_collisions) {
                            continue;
                        }
                        if tets_intersect(&ca, &corners(bodies, b)) {
                            out.push([a as u32, b as u32]);
                        }
                    }
                });
            }
            out
        })
        .collect();
    let mut pairs = chunks.concat();
    pairs.sort_unstable();
    Ok(pairs)
}

fn for_cells(r: &[[i64; 3]; 2], mut f: impl FnMut([i64; 3])) {
    for i in r[0][0]..=r[1][0] {
        for j in r[0][1]..=r[1][1] {
            for k in r[0][2]..=r[1][2] {
                f([i, j, k]);
            }
        }
    }
}

/// The reference of [`tet_pairs`]: [`tets_intersect`] on every candidate pair. `O(T^2)`.
pub fn tet_pairs_brute_force(bodies: &Bodies, config: &Config) -> Result<Vec<[u32; 2]>> {
    bodies.validate()?;
    let nt = bodies.tets.len();
    let mut pairs = Vec::new();
    for a in 0..nt {
        let ca = corners(bodies, a);
        for b in a + 1..nt {
            if candidate(bodies, a, b, config.self_collisions) && tets_intersect(&ca, &corners(bodies, b)) {
                pairs.push([a as u32, b as u32]);
            }
        }
    }
    Ok(pairs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenes::{Lcg, overlapping_grids};

    #[test]
    fn known_configurations() {
        let t: [Vector3<f64>; 4] = [Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
        // face to face (shared face plane, mirrored): touching
        let m = t.map(|p| Vector3::new(p.x, p.y, -p.z));
        assert!(tets_intersect(&t, &m));
        assert!(sat_overlap(&t, &m).abs() < 1e-15);
        // edge-edge crossing that no vertex-in-tet test sees
        let a = [
            Vector3::new(-1.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, -0.1, 1.0),
            Vector3::new(0.0, 0.1, 1.0),
        ];
        let b = [
            Vector3::new(0.0, -1.0, 0.5),
            Vector3::new(0.0, 1.0, 0.5),
            Vector3::new(-0.1, 0.0, -0.5),
            Vector3::new(0.1, 0.0, -0.5),
        ];
        assert!(tets_intersect(&a, &b));
        // separated by the edge-edge axis only: two skew edges 0.01 apart, turned so that no
        // coordinate axis separates them either
        let c = [
            Vector3::new(-1.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, -0.1, -1.0),
            Vector3::new(0.0, 0.1, -1.0),
        ];
        let d = [
            Vector3::new(0.0, -1.0, 0.01),
            Vector3::new(0.0, 1.0, 0.01),
            Vector3::new(-0.1, 0.0, 1.0),
            Vector3::new(0.1, 0.0, 1.0),
        ];
        let rot = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::new(1.0, 2.0, 3.0)),
            0.7,
        );
        let (c, d) = (c.map(|p| rot * p), d.map(|p| rot * p));
        assert!(!tets_intersect(&c, &d));
        assert!((sat_overlap(&c, &d) + 0.01).abs() < 1e-12);
        // pushed 0.02 closer, they cross
        let d = d.map(|p| p - rot * Vector3::new(0.0, 0.0, 0.02));
        assert!(tets_intersect(&c, &d));
    }

    #[test]
    fn hashed_pairs_equal_brute_force() {
        for seed in 0..3 {
            let s = overlapping_grids(4, 2, 0.3, seed);
            for self_collisions in [false, true] {
                let cfg = Config { self_collisions, ..Default::default() };
                let got = tet_pairs(&s.bodies(), &cfg).unwrap();
                let want = tet_pairs_brute_force(&s.bodies(), &cfg).unwrap();
                assert!(!want.is_empty());
                assert_eq!(got, want);
                let small = Config { table_size: Some(5), cell_size: Some(0.07), ..cfg };
                assert_eq!(tet_pairs(&s.bodies(), &small).unwrap(), want);
                let tiny = Config { cell_size: Some(1e-9), ..cfg };
                assert_eq!(tet_pairs(&s.bodies(), &tiny).unwrap(), want);
            }
        }
    }

    #[test]
    fn sat_is_symmetric() {
        let mut rng = Lcg::new(5);
        for _ in 0..500 {
            let a = [rng.vec3(1.0), rng.vec3(1.0), rng.vec3(1.0), rng.vec3(1.0)];
            let off = rng.vec3(1.0);
            let b = [rng.vec3(1.0) + off, rng.vec3(1.0) + off, rng.vec3(1.0) + off, rng.vec3(1.0) + off];
            assert_eq!(tets_intersect(&a, &b), tets_intersect(&b, &a));
            assert!((sat_overlap(&a, &b) - sat_overlap(&b, &a)).abs() < 1e-12);
        }
    }
}
