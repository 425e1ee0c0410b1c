//! Jittered lattice points joined by a Delaunay triangulation
//! ([`Method::Delaunay`](super::Method::Delaunay)), seed part 11's "scatter points evenly (maybe
//! randomly)": a body-centred cubic lattice of one point per `h^3`, each point moved by up to
//! [`JITTER`] of a cube's edge per axis (deterministic for a seed, by `mix`), the points near
//! the solid kept and joined by [`delaunay`], and the tets that meet the solid kept.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::lattice::BccLattice;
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
    // a body-centred cubic lattice of one point per h^3 (cubes of hb = 2^(1/3) h, corners and
    // centres), each point moved by up to JITTER hb per axis
    let hb = h * 2f64.cbrt();
    // centred on the bounding box as the BCC method's (the jitter then breaks the symmetry)
    let m = ((hi - lo) * (0.5 / hb)).map(|e| e.ceil() + 2.0);
    let bcc = BccLattice::centred((lo + hi) * 0.5, m, hb, |index| {
        let r = mix(seed ^ mix(index));
        let u = |s: u32| ((r >> s) & 0xFFFF) as f64 / 65535.0 * 2.0 - 1.0; // in [-1, 1]
        Vector3::new(u(0), u(16), u(32)) * (JITTER * hb)
    });
    let inside = bcc.classify(s, JITTER * hb, h)?;
    let (corners, corner_dims, centre_dims) = (bcc.corners, bcc.corner_dims(), bcc.centre_dims());
    let lattice = bcc.points;
    // the points that the tets meeting the solid need: the inside ones and those in a cell of
    // `grid` that a triangle reaches (within about a spacing of the surface), and every point
    // up to RINGS lattice steps from those (on each sublattice, and each centre next to such a
    // corner), so that no tet meeting the solid spans a gap left in the points (a thin part
    // or sharp corner without inside points, a concavity)
    let mut used = inside.clone();
    for (p, u) in lattice.iter().zip(used.iter_mut()) {
        *u |= s.grid.near(p);
    }
    let (corner_used, centre_used) = used.split_at_mut(corners);
    dilate(corner_used, corner_dims, RINGS);
    dilate(centre_used, centre_dims, RINGS);
    let corner = |i: usize, j: usize, k: usize| i + corner_dims[0] * (j + corner_dims[1] * k);
    for k in 0..centre_dims[2] {
        for j in 0..centre_dims[1] {
            for i in 0..centre_dims[0] {
                let c = i + centre_dims[0] * (j + centre_dims[1] * k);
                if !centre_used[c] {
                    centre_used[c] =
                        (0..8).any(|m| corner_used[corner(i + (m & 1), j + (m >> 1 & 1), k + (m >> 2))]);
                }
            }
        }
    }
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

/// How far each lattice point is moved, at most, along each axis [cube edges `hb`]. The BCC
/// lattice's Delaunay triangulation is unique (the circumsphere of each of its tets holds
/// its four points and no other; the next point lies 0.34 `hb` outside it), so points moved
/// by a small fraction of an edge keep its well-shaped tets. Measured on a 12^3 block: worst
/// dihedral angle 49 degrees at 0.05, 39 at 0.1, 3.4 at 0.15; the cubic lattice moved by a
/// quarter spacing that this method used before left 0.5% of its tets under 5 degrees (0.1
/// to 1.8 degrees at worst on meshed solids). At 0.1, 4 of 30 randomly rotated boxes still
/// had one sliver (1.8 to 3.5 degrees) where the jitter flipped the lattice's tets; at 0.05
/// none did (worst 12 degrees, where the layer's tets are).
const JITTER: f64 = 0.05;
