//! Boundary faces of tet-mesh bodies, and the rule of detection (seed part 12, collision
//! detection) that a point on a body's surface is not inside it.
//!
//! - [`boundary_faces`]: per body, the faces of its tets that no other tet of the body has;
//!   the penetration depth takes them as the body's surface.
//! - [`boundary_mask`], `on_boundary`: per tet, which of its faces are on the boundary, and
//!   whether a point with given barycentric weights lies on one of them.
//! - `finish`: the spatial hash's (and the brute force's) raw hits reduced to one hit per
//!   (vertex, body), the deepest; a vertex on the body's surface is dropped.

use rayon::prelude::*;

use crate::inside::{PointHit, min4};

/// The boundary faces of every body: `(tet, k)` for the face of `tet` opposite its vertex `k`
/// that no other tet of the same body has, ordered by body, then by the face's sorted vertices.
pub(crate) fn boundary_faces(tets: &[[u32; 4]], tet_body: &[u32]) -> Vec<(u32, u32)> {
    let mut keyed: Vec<(u32, [u32; 3], u32)> = Vec::with_capacity(4 * tets.len());
    for (t, tet) in tets.iter().enumerate() {
        for k in 0..4 {
            let mut f = [tet[(k + 1) % 4], tet[(k + 2) % 4], tet[(k + 3) % 4]];
            f.sort_unstable();
            keyed.push((tet_body[t], f, (4 * t + k) as u32));
        }
    }
    keyed.par_sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < keyed.len() {
        let mut j = i + 1;
        while j < keyed.len() && keyed[j].0 == keyed[i].0 && keyed[j].1 == keyed[i].1 {
            j += 1;
        }
        if j - i == 1 {
            out.push((keyed[i].2 / 4, keyed[i].2 % 4));
        }
        i = j;
    }
    out
}

/// Per tet, bit `k` set when its face opposite vertex `k` is on its body's boundary.
pub fn boundary_mask(tets: &[[u32; 4]], tet_body: &[u32]) -> Vec<u8> {
    let mut mask = vec![0u8; tets.len()];
    for (t, k) in boundary_faces(tets, tet_body) {
        mask[t as usize] |= 1 << k;
    }
    mask
}

/// Whether a point with weights `w` in a tet with boundary `mask` lies on one of the tet's
/// boundary faces (its weight there within `eps` of 0).
#[inline]
pub(crate) fn on_boundary(w: &[f64; 4], mask: u8, eps: f64) -> bool {
    (0..4).any(|k| mask & (1 << k) != 0 && w[k] <= eps)
}

/// Keeps one hit per (vertex, body): the largest smallest weight, then the lowest tet; sorts
/// the result by `(vertex, tet)`. A vertex on the body's surface is not inside it: when any of
/// the body's tets that contain the vertex has it on a boundary face (`mask`), the vertex is
/// dropped for that body. (The surface through a point lies on a face of a tet that contains
/// the point, so this catches every point on the surface, on faces, edges and corners alike;
/// a point on a face shared by two tets of the body is inside.)
pub(crate) fn finish(hits: Vec<PointHit>, tet_body: &[u32], mask: &[u8], eps: f64) -> Vec<PointHit> {
    // the hits of each vertex, in their order (a counting sort by vertex: linear, where a
    // comparison sort of all hits took a quarter of a frame)
    let nv = hits.iter().map(|h| h.vertex as usize + 1).max().unwrap_or(0);
    let mut start = vec![0u32; nv + 1];
    for h in &hits {
        start[h.vertex as usize + 1] += 1;
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut by_vertex = vec![0u32; hits.len()];
    for (k, h) in hits.iter().enumerate() {
        let f = &mut fill[h.vertex as usize];
        by_vertex[*f as usize] = k as u32;
        *f += 1;
    }
    let mut out = Vec::with_capacity(hits.len());
    for v in 0..nv {
        let list = &mut by_vertex[start[v] as usize..start[v + 1] as usize];
        if list.is_empty() {
            continue;
        }
        list.sort_unstable_by_key(|&k| (tet_body[hits[k as usize].tet as usize], k));
        let first = out.len();
        for group in list.chunk_by(|&a, &b| {
            tet_body[hits[a as usize].tet as usize] == tet_body[hits[b as usize].tet as usize]
        }) {
            let group = || group.iter().map(|&k| &hits[k as usize]);
            if group().any(|h| on_boundary(&h.weights, mask[h.tet as usize], eps)) {
                continue;
            }
            // the largest smallest weight, then the lowest tet, then the first found
            let best = group()
                .min_by(|a, b| min4(&b.weights).total_cmp(&min4(&a.weights)).then(a.tet.cmp(&b.tet)))
                .expect("groups are not empty");
            out.push(*best);
        }
        out[first..].sort_unstable_by_key(|h| h.tet);
    }
    out
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::Config;
    use crate::hash::{colliding_points, colliding_points_brute_force};
    use crate::scenes::{Lcg, SceneBuilder};

    /// `finish`'s selection, by one comparison sort of all hits (what it did before the
    /// counting sort by vertex).
    fn finish_by_sorting(mut hits: Vec<PointHit>, tet_body: &[u32], mask: &[u8], eps: f64) -> Vec<PointHit> {
        hits.sort_by(|a, b| {
            (a.vertex, tet_body[a.tet as usize])
                .cmp(&(b.vertex, tet_body[b.tet as usize]))
                .then(min4(&b.weights).total_cmp(&min4(&a.weights)))
                .then(a.tet.cmp(&b.tet))
        });
        let key = |h: &PointHit| (h.vertex, tet_body[h.tet as usize]);
        let mut out = Vec::new();
        for group in hits.chunk_by(|a, b| key(a) == key(b)) {
            if !group.iter().any(|h| on_boundary(&h.weights, mask[h.tet as usize], eps)) {
                out.push(group[0]);
            }
        }
        out.sort_by_key(|h| (h.vertex, h.tet));
        out
    }

    #[test]
    fn finish_keeps_the_deepest_hit_per_vertex_and_body() {
        let mut rng = Lcg::new(9);
        let tet_body: Vec<u32> = (0..60).map(|t| (t % 7 / 2) as u32).collect();
        let mask: Vec<u8> = (0..60).map(|t| if t % 5 == 0 { 0b0100 } else { 0 }).collect();
        for round in 0..50 {
            let n = 1 + round * 7;
            let hits: Vec<PointHit> = (0..n)
                .map(|_| {
                    // few vertices, tets and weight levels: many groups, ties and boundary hits
                    let w = [0, 1, 2, 3].map(|_| (rng.uniform() * 4.0).floor() * 0.25 - 0.25);
                    PointHit {
                        vertex: (rng.uniform() * 12.0) as u32,
                        tet: (rng.uniform() * 60.0) as u32,
                        weights: w,
                    }
                })
                .collect();
            let want = finish_by_sorting(hits.clone(), &tet_body, &mask, 1e-9);
            assert_eq!(finish(hits, &tet_body, &mask, 1e-9), want, "round {round}");
        }
    }

    #[test]
    fn points_on_shared_internal_faces_count_once_per_body() {
        // Q = 2x2x2 grid on [0,1]^3; P's vertices placed exactly on Q's internal faces and
        // edges (x = 0.5 planes, face diagonals)
        let mut s = SceneBuilder::new();
        s.add_cube_grid([2, 2, 2], Vector3::zeros(), 0.5);
        let (_, base) = s.add_cube_grid([1, 1, 1], Vector3::new(0.5, 0.25, 0.25), 0.75);
        let cfg = Config::default();
        let got = colliding_points(&s.bodies(), &cfg).unwrap();
        let want = colliding_points_brute_force(&s.bodies(), &cfg).unwrap();
        assert_eq!(got, want);
        // a P vertex with every coordinate below 1 is inside Q (at x = 0.5 it lies on internal
        // faces); one with a coordinate equal to 1 lies on Q's surface, which is not inside
        let inside: Vec<u32> =
            (base..base + 8).filter(|&v| s.positions[v as usize].iter().all(|&c| c < 1.0)).collect();
        assert_eq!(inside.len(), 1);
        let found: Vec<u32> = got.iter().filter(|h| h.vertex >= base).map(|h| h.vertex).collect();
        assert_eq!(found, inside);
        for h in &got {
            assert!(min4(&h.weights) >= -cfg.eps);
        }
    }
}
