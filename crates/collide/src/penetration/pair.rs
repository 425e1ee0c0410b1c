//! Stages 3 and 4 of the consistent penetration depth (seed part 13, collision response;
//! Heidelberger et al. 2004) for one ordered pair of bodies (P penetrating Q), from P's
//! points inside Q:
//! - stage 3, border points: a penetrating point with edges to points outside Q takes the
//!   [`WeightedMean`] of the crossings `x_i` of those edges with Q's surface
//!   ([`Surface::crossing`], stage 2), depth samples `(x_i - p) . n_i`, directions `n_i`;
//!   a crossing that coincides with `p` gives depth 0 and direction `n_i`;
//! - stage 4, breadth-first propagation through P's tet-mesh edges, level by level: each
//!   point of level `k + 1` takes the [`WeightedMean`] of its neighbours `p_i` in levels
//!   `<= k`, depth samples `(p_i - p) . r_i + d(p_i)`, directions `r_i` (never of its own
//!   level, so the order within a level does not matter).

use nalgebra::Vector3;

use crate::penetration::surface::{Marks, Surface};
use crate::penetration::topology::Topology;
use crate::penetration::weights::{TINY_R2, WeightedMean};

/// Per-vertex scratch of one (P, Q) pair.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    /// The pair this slot was last written for.
    stamp: u32,
    /// Index of the point in the pair's lists.
    local: u32,
}

/// Per-task scratch of the parallel loop over pairs.
#[derive(Debug, Clone, Default)]
pub(super) struct Scratch {
    slots: Vec<Slot>,
    stamp: u32,
    marks: Marks,
}

impl Scratch {
    /// Scratch for bodies of `vertex_count` vertices in all.
    pub(super) fn new(vertex_count: usize) -> Self {
        Self { slots: vec![Slot::default(); vertex_count], ..Default::default() }
    }
}

/// Level of a point not yet reached by the breadth-first propagation.
const UNVISITED: u32 = u32::MAX;

/// A point's `(depth, direction)`, `None` where unresolved.
pub(super) type Resolved = Option<(f64, Vector3<f64>)>;

/// Stages 2-4 for one pair: `pts` (ascending) are P's points inside Q. Returns
/// `(depth, direction)` per point, `None` where unresolved.
pub(super) fn pair_depths(
    topo: &Topology,
    scratch: &mut Scratch,
    surface: &Surface,
    normals: &[Vector3<f64>],
    x: &[Vector3<f64>],
    pts: &[u32],
) -> Vec<Resolved> {
    let Scratch { slots, stamp, marks } = scratch;
    *stamp = stamp.wrapping_add(1);
    if *stamp == 0 {
        slots.fill(Slot::default());
        *stamp = 1;
    }
    let s = *stamp;
    for (k, &v) in pts.iter().enumerate() {
        slots[v as usize] = Slot { stamp: s, local: k as u32 };
    }
    let slots = &*slots;
    let local = |v: u32| {
        let sl = slots[v as usize];
        (sl.stamp == s).then_some(sl.local as usize)
    };
    let mut depth = vec![0.0; pts.len()];
    let mut dir = vec![Vector3::zeros(); pts.len()];
    let mut level = vec![UNVISITED; pts.len()];
    let mut frontier = Vec::new();
    // stages 2 and 3: border points
    for (k, &p) in pts.iter().enumerate() {
        let xp = x[p as usize];
        let mut mean = WeightedMean::new();
        let mut coincident: Option<Vector3<f64>> = None;
        for &u in topo.neighbours(p) {
            if local(u).is_some() {
                continue;
            }
            let Some((_, xi, ni)) = surface.crossing(x, normals, marks, (p, u)) else { continue };
            let r2 = (xi - xp).norm_squared();
            if r2 <= TINY_R2 {
                coincident.get_or_insert(ni);
                continue;
            }
            mean.add(r2, (xi - xp).dot(&ni), ni);
        }
        if let Some(n) = coincident {
            (depth[k], dir[k], level[k]) = (0.0, n, 0);
        } else if let Some((d, r)) = mean.mean() {
            (depth[k], dir[k], level[k]) = (d, r, 0);
        }
        if level[k] == 0 {
            frontier.push(k);
        }
    }
    // stage 4: breadth-first propagation, level by level
    let mut lvl = 0;
    while !frontier.is_empty() {
        let mut next: Vec<usize> = Vec::new();
        for &k in &frontier {
            for &u in topo.neighbours(pts[k]) {
                if let Some(m) = local(u)
                    && level[m] == UNVISITED
                {
                    next.push(m);
                }
            }
        }
        next.sort_unstable();
        next.dedup();
        lvl += 1;
        for &m in &next {
            let xp = x[pts[m] as usize];
            let mut mean = WeightedMean::new();
            for &u in topo.neighbours(pts[m]) {
                let Some(i) = local(u) else { continue };
                if level[i] >= lvl {
                    continue; // unvisited or in this level
                }
                let xi = x[u as usize];
                let r2 = (xi - xp).norm_squared().max(TINY_R2);
                mean.add(r2, (xi - xp).dot(&dir[i]) + depth[i], dir[i]);
            }
            (depth[m], dir[m]) = mean.mean().expect("a point of level k+1 has a neighbour in level k");
        }
        for &m in &next {
            level[m] = lvl;
        }
        frontier = next;
    }
    (0..pts.len()).map(|k| (level[k] != UNVISITED).then(|| (depth[k], dir[k]))).collect()
}
