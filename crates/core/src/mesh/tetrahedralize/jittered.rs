//! Jittered lattice points joined by a Delaunay triangulation
//! ([`Method::Delaunay`](super::Method::Delaunay)), seed part 11's "scatter points evenly (maybe
//! randomly)": a cubic lattice at spacing `h`, each point moved by up to `h/4` per axis
//! (deterministic for a seed, by `mix`), the points near the solid kept and joined by
//! [`delaunay`], and the tets that meet the solid kept.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::classify::{check_encloses, classify_grid, triangle_boxes};
use super::{Prepared, dilate};
use crate::error::{Error, Result};
use crate::mesh::{TetMesh, delaunay::delaunay, embed, tet_volume6};

/// splitmix64: a deterministic hash of the seed and the lattice index.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The jittered lattice around `lo..hi` at spacing `h`, triangulated and carved to the tets that
/// meet the solid; with each vertex's inside flag.
pub(super) fn jittered_delaunay(
    s: &Prepared,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    h: f64,
    seed: u64,
) -> Result<(TetMesh, Vec<bool>)> {
    let origin = lo - Vector3::repeat(1.5 * h);
    let n = ((hi - origin).map(|e| (e / h).ceil() as usize + 2)).into_owned();
    let (nx, ny, nz) = (n.x + 1, n.y + 1, n.z + 1);
    let mut lattice = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let index = (i + nx * (j + ny * k)) as u64;
                let r = mix(seed ^ mix(index));
                let u = |s: u32| ((r >> s) & 0xFFFF) as f64 / 65535.0 - 0.5; // in [-1/2, 1/2]
                let jitter = Vector3::new(u(0), u(16), u(32)) * (0.5 * h);
                lattice.push(origin + h * Vector3::new(i as f64, j as f64, k as f64) + jitter);
            }
        }
    }
    let c =
        classify_grid(&s.winding, &triangle_boxes(s.surface), &lattice, origin, h, [nx, ny, nz], 0.25 * h);
    check_encloses(&c.inside, c.ambiguous, c.max, h, s.closed)?;
    let inside = c.inside;
    // the points that the tets meeting the solid need: the inside ones and those in a cell of
    // `grid` that a triangle reaches (within about a spacing of the surface), and every point
    // up to RINGS lattice steps from those, so that no tet meeting the solid spans a gap
    // left in the points (a thin part or sharp corner without inside points, a concavity)
    let mut used = inside.clone();
    for (p, u) in lattice.iter().zip(used.iter_mut()) {
        *u |= s.grid.near(p);
    }
    dilate(&mut used, [nx, ny, nz], RINGS);
    let index: Vec<usize> = (0..lattice.len()).filter(|&p| used[p]).collect();
    let points: Vec<Vector3<f64>> = index.iter().map(|&p| lattice[p]).collect();
    let point_inside: Vec<bool> = index.iter().map(|&p| inside[p]).collect();
    let all = delaunay(&points)?;
    // drop (near-)flat tets of the hull; keep every tet that meets the solid, by an inside
    // vertex or a surface triangle that meets it (in parallel, in order)
    let flat = 1e-9 * h * h * h;
    let sound: Vec<[u32; 4]> = all
        .into_iter()
        .filter(|t| {
            let q = t.map(|v| points[v as usize]);
            tet_volume6(&q[0], &q[1], &q[2], &q[3]) > flat
        })
        .collect();
    let full = TetMesh::from_parts_unchecked(points, sound);
    let mut keep: Vec<bool> = full
        .tets
        .par_iter()
        .with_min_len(1024)
        .map(|t| {
            t.iter().any(|&v| point_inside[v as usize])
                || s.grid.meets_tet(&t.map(|v| full.vertices[v as usize]))
        })
        .collect();
    let located = embed(&s.points, &full)?;
    if let Some(&s) = located.outside.first() {
        return Err(Error::Mesh(format!(
            "surface vertex {s} lies outside the Delaunay triangulation of the Steiner points (a bug)"
        )));
    }
    for &t in &located.tet_indices {
        keep[t as usize] = true;
    }
    let tets = full.tets.iter().zip(&keep).filter(|&(_, &k)| k).map(|(t, _)| *t).collect();
    Ok((TetMesh::from_parts_unchecked(full.vertices, tets), point_inside))
}

/// Lattice steps by which the Delaunay points near the solid are widened ([`dilate`]).
const RINGS: usize = 1;
