//! The body-centred cubic lattice ([`Method::Bcc`](super::Method::Bcc), Molino et al. 2003), seed
//! part 11's Steiner points on a regular lattice: cube corners at spacing `h` plus cube centres;
//! every pair of neighbouring centres and each edge of the square face between them make a tet
//! (12 per cube, dihedral angles 60 and 90 degrees). Kept are the tets that meet the solid (the
//! covering rule of the module's doc), and for each surface vertex the lattice tet it lies in.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::Prepared;
use super::lattice::BccLattice;
use crate::error::{Error, Result};
use crate::mesh::embed::{INSIDE_TOLERANCE, barycentric};
use crate::mesh::{TetMesh, tet_volume6};

/// BCC lattice: corners `(i, j, k)`, `0 <= i <= n`, then centres `(i, j, k)`, `0 <= i < n`.
pub(super) fn bcc(s: &Prepared, lo: Vector3<f64>, hi: Vector3<f64>, h: f64) -> Result<(TetMesh, Vec<bool>)> {
    // centred on the bounding box (`BccLattice::centred`), so that a surface with mirror
    // symmetries gets a mesh with them. The lattice
    // used to be shifted by fractions of a spacing (0.24, 0.31, 0.27) so that its planes
    // missed axis-aligned faces; the meshes it gave a box or a sphere were lopsided, and a
    // ball dropped on a box crept along the lattice's diagonal (0.1 m in a second) and
    // rolled off. Lattice points that now fall on a flat face (a 0.4 m box at spacing 0.1)
    // count as outside, whichever way the winding number rounds (`classify_grid`).
    // (corners from c - (m + 1/2) h to c + (m + 1/2) h: at least 1.25 spacings beyond the
    // bounds, more than a lattice tet reaches past the solid)
    let m = ((hi - lo) * (0.5 / h)).map(|e| (e + 0.75).ceil());
    let lattice = BccLattice::centred((lo + hi) * 0.5, m, h, |_| Vector3::zeros());
    let inside = lattice.classify(s, 0.0, h)?;
    let (origin, n, corners, points) = (lattice.origin, lattice.n, lattice.corners, lattice.points);
    let (nx, ny, nz) = (n.x, n.y, n.z);
    let corner = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
    let centre = |i: usize, j: usize, k: usize| (corners + i + nx * (j + ny * k)) as u32;
    // Tet (axis a, cell c, m): centres c and c + e_a with the m-th edge of the face between them.
    let cells = nx * ny * nz;
    let tet_of = |a: usize, i: usize, j: usize, k: usize, m: usize| -> Option<[u32; 4]> {
        let c = [i, j, k];
        let mut d = c;
        d[a] += 1;
        if d[a] >= [nx, ny, nz][a] {
            return None;
        }
        let (b, e) = ((a + 1) % 3, (a + 2) % 3);
        let square = [(0, 0), (1, 0), (1, 1), (0, 1)];
        let q = |s: (usize, usize)| {
            let mut p = c;
            p[a] += 1;
            p[b] += s.0;
            p[e] += s.1;
            corner(p[0], p[1], p[2])
        };
        Some([centre(c[0], c[1], c[2]), centre(d[0], d[1], d[2]), q(square[m]), q(square[(m + 1) % 4])])
    };
    let id = |a: usize, i: usize, j: usize, k: usize, m: usize| (a * cells + i + nx * (j + ny * k)) * 4 + m;
    // kept: every tet that meets the solid, by an inside vertex or a surface triangle that
    // meets it (in parallel, in lattice order)
    let mut keep: Vec<bool> = (0..3 * cells * 4)
        .into_par_iter()
        .with_min_len(4096)
        .map(|slot| {
            let (m, rest) = (slot % 4, slot / 4);
            let (a, c) = (rest / cells, rest % cells);
            let (i, j, k) = (c % nx, (c / nx) % ny, c / (nx * ny));
            tet_of(a, i, j, k, m).is_some_and(|t| {
                t.iter().any(|&v| inside[v as usize]) || s.grid.meets_tet(&t.map(|v| points[v as usize]))
            })
        })
        .collect();
    // Every surface vertex in a kept tet: its cube is covered by the 24 tets around its centre
    // (the 6 faces' 4 tets each, on either side).
    for (sv, p) in s.points.iter().enumerate() {
        let c = ((p - origin) / h).map(|x| x.floor() as usize);
        let mut best: Option<(f64, usize)> = None;
        for a in 0..3 {
            for side in 0..2 {
                let mut lower = [c.x, c.y, c.z];
                if side == 0 {
                    if lower[a] == 0 {
                        continue;
                    }
                    lower[a] -= 1;
                }
                for m in 0..4 {
                    let Some(t) = tet_of(a, lower[0], lower[1], lower[2], m) else { continue };
                    let q = t.map(|v| points[v as usize]);
                    if let Some(w) = barycentric(&q, p) {
                        let min = w.iter().copied().fold(f64::INFINITY, f64::min);
                        if best.is_none_or(|(b, _)| min > b) {
                            best = Some((min, id(a, lower[0], lower[1], lower[2], m)));
                        }
                    }
                }
            }
        }
        match best {
            Some((min, t)) if min >= -INSIDE_TOLERANCE => keep[t] = true,
            _ => return Err(Error::Mesh(format!("surface vertex {sv} lies in no lattice tet (a bug)"))),
        }
    }
    let mut tets = Vec::new();
    for a in 0..3 {
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    for m in 0..4 {
                        if keep[id(a, i, j, k, m)] {
                            let mut t = tet_of(a, i, j, k, m).expect("kept tets exist");
                            let q = t.map(|v| points[v as usize]);
                            if tet_volume6(&q[0], &q[1], &q[2], &q[3]) < 0.0 {
                                t.swap(2, 3);
                            }
                            tets.push(t);
                        }
                    }
                }
            }
        }
    }
    Ok((TetMesh::from_parts_unchecked(points, tets), inside))
}
