//! Consistent penetration depth (seed part 13, collision response; Heidelberger, Teschner,
//! Keiser, Müller, Gross 2004, "Consistent Penetration Depth Estimation for Deformable
//! Collision Response").
//!
//! For every ordered pair of bodies (P penetrating Q) found by the spatial hash:
//! 1. the penetrating points of P: P's vertices inside a tet of Q ([`crate::hash`]);
//! 2. the intersecting edges of P: tet-mesh edges of P from a penetrating point to a point
//!    not penetrating Q. Each edge is intersected exactly with Q's boundary surface (the faces
//!    of Q's tets that belong to one tet only, oriented away from their tet), found through a
//!    uniform grid over those faces; where the edge crosses it several times, the crossing
//!    nearest the penetrating end is taken. Faces that contain an end of the edge are
//!    ignored (they matter only with self-collisions). The normal `n_i` at the crossing
//!    `x_i` interpolates Q's area-weighted vertex normals barycentrically, normalised;
//! 3. border points (penetrating points with at least one intersecting edge):
//!    `d(p) = sum_i w_i (x_i - p).n_i / sum_i w_i` and `r(p) = normalise(sum_i w_i n_i)`,
//!    `w_i = 1 / |x_i - p|^2`; a crossing that coincides with `p` gives `d = 0`, `r = n_i`;
//! 4. breadth-first propagation through P's tet-mesh edges, level by level: level 0 is the
//!    border points; level `k + 1` is the unvisited penetrating neighbours of level `k`, in
//!    index order, each computed from its neighbours in levels `<= k` (never from its own
//!    level, so the order within a level does not matter):
//!    `d(p) = sum w ((p_i - p).r_i + d(p_i)) / sum w`, `r(p) = normalise(sum w r_i)`,
//!    `w = 1 / |p_i - p|^2`.
//!
//! Depths are clamped to `>= 0` (a point inside by the tolerance of the inside test, or a
//! propagated estimate, can come out slightly negative). Points that no path reaches from a
//! border point (a body wholly inside another) get no depth and are listed in
//! [`Contacts::unresolved`].
//!
//! Map of the module:
//! - this file: [`Contacts`], [`Penetration`] (stage 1's hits in, the pairs (P, Q) in
//!   parallel, rows out) and the one-shot [`penetration`];
//! - `topology`: the bodies' tet-mesh edges and boundary faces, built once;
//! - `surface`: Q's surface at the current positions and stage 2's segment crossings;
//! - `weights`: the one weight `w = 1 / |x - p|^2` and the weighted mean of stages 3 and 4;
//! - `pair`: stages 3 and 4 for one pair (P, Q).

mod pair;
mod surface;
mod topology;
mod weights;

use std::collections::HashMap;

use nalgebra::Vector3;

use rayon::prelude::*;

use crate::hash::SpatialHash;
use crate::inside::PointHit;
use crate::{Bodies, Config, Error, Result};
use pair::{Resolved, Scratch, pair_depths};
use surface::Surface;
use topology::Topology;

/// Penetrating points with their depth and direction, one row per (vertex, body it
/// penetrates), sorted by `(particle, body)`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Contacts {
    /// The penetrating vertex.
    pub particles: Vec<u32>,
    /// The body it penetrates.
    pub bodies: Vec<u32>,
    /// Penetration depth \[m\], `>= 0`.
    pub depths: Vec<f64>,
    /// Unit direction that pushes the point out of the body.
    pub directions: Vec<Vector3<f64>>,
    /// The tet of the penetrated body that contains the point.
    pub tets: Vec<u32>,
    /// The point's barycentric coordinates in that tet.
    pub weights: Vec<[f64; 4]>,
    /// `(vertex, body)` of penetrating points with no path to a border point (no depth).
    pub unresolved: Vec<(u32, u32)>,
}

impl Contacts {
    /// Number of rows (resolved contacts).
    pub fn len(&self) -> usize {
        self.particles.len()
    }
    /// Whether there are no resolved contacts.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }
}

/// The penetration depth stage, reusable across frames: the bodies' edges and boundary
/// faces (built once) and scratch arrays.
#[derive(Debug, Clone)]
pub struct Penetration {
    topo: Topology,
    normals: Vec<Vector3<f64>>,
}

impl Penetration {
    /// Builds the edges and boundary faces of the bodies' tet meshes (validated as in
    /// [`Bodies::validate`]).
    pub fn try_new(tets: &[[u32; 4]], tet_body: &[u32], vertex_body: &[u32]) -> Result<Self> {
        crate::validate_topology(tets, tet_body, vertex_body)?;
        let n = vertex_body.len();
        Ok(Self { topo: Topology::new(tets, tet_body, n), normals: vec![Vector3::zeros(); n] })
    }

    /// Depths and directions of the penetrating points `hits` (from [`SpatialHash::detect`]
    /// on the same bodies) at `bodies.positions`.
    pub fn compute(&mut self, bodies: &Bodies, hits: &[PointHit]) -> Result<Contacts> {
        let (nv, nt) = (self.topo.vertex_count, self.topo.tet_count);
        if bodies.positions.len() != nv {
            return Err(Error::ShapeMismatch {
                what: "positions",
                expected: nv,
                got: bodies.positions.len(),
            });
        }
        if bodies.tets.len() != nt {
            return Err(Error::ShapeMismatch { what: "tets", expected: nt, got: bodies.tets.len() });
        }
        if let Some(h) = hits.iter().find(|h| h.vertex as usize >= nv || h.tet as usize >= nt) {
            return Err(Error::IndexOutOfRange {
                what: "hit (vertex or tet)".into(),
                index: h.vertex as usize,
                len: nv,
            });
        }
        let x = bodies.positions;
        // (P, Q, vertex, hit)
        let mut rows: Vec<(u32, u32, u32, u32)> = hits
            .iter()
            .enumerate()
            .map(|(i, h)| {
                (bodies.vertex_body[h.vertex as usize], bodies.tet_body[h.tet as usize], h.vertex, i as u32)
            })
            .collect();
        rows.sort_unstable();
        // pairs (P, Q) as ranges of rows
        let mut pairs: Vec<std::ops::Range<usize>> = Vec::new();
        let mut i = 0;
        while i < rows.len() {
            let mut j = i + 1;
            while j < rows.len() && rows[j].0 == rows[i].0 && rows[j].1 == rows[i].1 {
                j += 1;
            }
            pairs.push(i..j);
            i = j;
        }
        // Q's surfaces first (each writes the normals of its own boundary vertices only)
        let mut qs: Vec<u32> = rows.iter().map(|r| r.1).collect();
        qs.sort_unstable();
        qs.dedup();
        let mut surfaces: HashMap<u32, Surface> = HashMap::with_capacity(qs.len());
        for &q in &qs {
            surfaces.insert(q, Surface::build(&self.topo, q, x, &mut self.normals));
        }
        // then the pairs in parallel, each from its own scratch, gathered in pair order
        let (topo, normals) = (&self.topo, &self.normals);
        let per_pair: Vec<Vec<Resolved>> = pairs
            .par_iter()
            .map_init(
                || Scratch::new(nv),
                |scratch, r| {
                    let pts: Vec<u32> = rows[r.clone()].iter().map(|row| row.2).collect();
                    pair_depths(topo, scratch, &surfaces[&rows[r.start].1], normals, x, &pts)
                },
            )
            .collect();
        let mut out: Vec<(u32, u32, f64, Vector3<f64>, u32)> = Vec::with_capacity(rows.len());
        let mut unresolved = Vec::new();
        for (r, res) in pairs.iter().zip(per_pair) {
            for (row, res) in rows[r.clone()].iter().zip(res) {
                match res {
                    Some((d, dir)) => out.push((row.2, row.1, d, dir, row.3)),
                    None => unresolved.push((row.2, row.1)),
                }
            }
        }
        out.sort_unstable_by_key(|r| (r.0, r.1));
        unresolved.sort_unstable();
        let mut c = Contacts { unresolved, ..Default::default() };
        for (p, q, d, dir, h) in out {
            c.particles.push(p);
            c.bodies.push(q);
            c.depths.push(d);
            c.directions.push(dir);
            c.tets.push(hits[h as usize].tet);
            c.weights.push(hits[h as usize].weights);
        }
        Ok(c)
    }
}

/// One-shot penetration depth: hash detection with `config`, then [`Penetration::compute`].
///
/// ```
/// use hooke_collide::{penetration, scenes::SceneBuilder, Config};
/// use nalgebra::Vector3;
/// let mut s = SceneBuilder::new();
/// s.add_cube_grid([4, 4, 4], Vector3::new(-1.0, -1.0, -1.0), 0.5); // Q = [-1, 1]^3
/// s.add_cube_grid([2, 2, 2], Vector3::new(-0.5, 0.9, -0.5), 0.5); // P, 0.1 deep below y = 1
/// let c = penetration(&s.bodies(), &Config::default()).unwrap();
/// // rows of P (body 1) in Q (body 0): P's bottom layer, 0.1 deep, pushed out along +y
/// let rows: Vec<usize> = (0..c.len()).filter(|&i| c.bodies[i] == 0).collect();
/// assert_eq!(rows.len(), 9);
/// for i in rows {
///     assert!((c.depths[i] - 0.1).abs() < 1e-9);
///     assert!((c.directions[i] - Vector3::y()).norm() < 1e-9);
/// }
/// ```
pub fn penetration(bodies: &Bodies, config: &Config) -> Result<Contacts> {
    bodies.validate()?;
    config.validate()?;
    let hits = SpatialHash::new().detect_unchecked(bodies, config);
    Penetration::try_new(bodies.tets, bodies.tet_body, bodies.vertex_body)?.compute(bodies, &hits)
}
