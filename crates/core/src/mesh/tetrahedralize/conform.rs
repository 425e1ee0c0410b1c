//! The layer of seed part 11 ("likewise in a layer just outside the surface"), made even: every
//! vertex outside the solid moves to [`LAYER`] spacings outside its closest surface point, so the
//! tet mesh's boundary follows the surface instead of the lattice's steps. Moves that would spoil
//! a tet's quality, let a boundary face cross the surface or leave a surface vertex outside every
//! tet are undone, round by round (`conform`), so the covering of the solid survives.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::Prepared;
use crate::error::Result;
use crate::mesh::embed::{INSIDE_TOLERANCE, barycentric, embed};
use crate::mesh::quality::{aspect_ratio, dihedral_angles};
use crate::mesh::{TetMesh, tet_volume6};

/// How far outside the surface [`conform`] puts the layer's outer vertices, in spacings: the
/// tets' volume exceeds the solid's by about this layer's (`LAYER x spacing x area`), more
/// where the tets at sharp edges and corners keep their vertices. The thinner the layer, the
/// lighter its vertices (mass is lumped by volume) and the smaller explicit integrators'
/// critical step: a 0.2 m box at spacing 0.05 (k = 5e3, 300 kg/m^3) has a critical step of
/// 1.6e-4 s at 0.3 on the centred lattice (49% over its volume; 9.1e-5 s and 46% over on
/// the lattice shifted off centre, 5.5e-5 s and 1% over under the rule before the covering
/// one, which left solid out). Since the tets cover the solid (see the module's doc), every
/// boundary vertex is outside it, and the whole layer adds to the volume: a box of
/// 1 x 0.6 x 0.8 at spacing 0.1 comes out 24% over, a sphere of radius 0.5 17%
/// (0.3 x spacing x area / volume: 23% and 18%).
pub const LAYER: f64 = 0.3;
/// The dihedral angles [degrees] a tet moved by [`conform`] must keep within
/// `[MIN_DIHEDRAL, 180 - MIN_DIHEDRAL]`.
const MIN_DIHEDRAL: f64 = 10.0;
/// The aspect ratio ([`aspect_ratio`]) a tet moved by [`conform`] must keep.
const MIN_ASPECT: f64 = 0.2;

/// Evens the layer out: every vertex of the mesh that lies outside the solid (the boundary's
/// among them) moves to `LAYER` spacings outside its closest surface point, so that the tet
/// mesh's boundary follows the surface (flat on a box's faces) instead of the lattice's steps
/// a whole spacing out. A move is undone where it would leave a tet inverted or with a
/// dihedral angle outside `[MIN_DIHEDRAL, 180 - MIN_DIHEDRAL]` degrees or an aspect ratio below
/// `MIN_ASPECT` (or worse than it was, for a tet that was worse already), where a boundary face
/// with a moved vertex would meet a surface triangle, and near any surface vertex that would
/// no longer lie in a tet; what is left covers the solid as the lattice did (the module's
/// doc says why).
pub(super) fn conform(mesh: &mut TetMesh, inside: &[bool], s: &Prepared, h: f64) -> Result<()> {
    let surface_points = &s.points[..];
    let original = mesh.vertices.clone();
    // every vertex outside the solid: the boundary's (the tets beyond a boundary face have no
    // inside vertex) and any inner one, which the quality floor guards alike
    let layer = LAYER * h;
    let moved_to: Vec<Option<Vector3<f64>>> = original
        .par_iter()
        .enumerate()
        .with_min_len(1024)
        .map(|(v, p)| {
            if inside[v] {
                return None;
            }
            let (c, d) = s.winding.closest(p);
            // (a vertex on the surface stays: its outward direction is not defined)
            (d > 1e-9 * h && d.is_finite() && (d - layer).abs() > 1e-9 * layer)
                .then(|| c + (p - c) * (layer / d))
        })
        .collect();
    let mut moved: Vec<bool> = moved_to.iter().map(Option::is_some).collect();
    for (p, to) in mesh.vertices.iter_mut().zip(&moved_to) {
        if let Some(to) = to {
            *p = *to;
        }
    }
    // the tets that a move touches, and a band around them (those sharing a vertex with one):
    // only there can a surface vertex lose its tet
    let touched: Vec<usize> =
        (0..mesh.tets.len()).filter(|&t| mesh.tets[t].iter().any(|&v| moved[v as usize])).collect();
    let mut near = vec![false; original.len()];
    for &t in &touched {
        for v in mesh.tets[t] {
            near[v as usize] = true;
        }
    }
    let band: Vec<usize> =
        (0..mesh.tets.len()).filter(|&t| mesh.tets[t].iter().any(|&v| near[v as usize])).collect();
    // surface vertices in a tet outside the band stay where they are; the others are checked
    if band.is_empty() {
        return Ok(());
    }
    let band_tets: Vec<[u32; 4]> = band.iter().map(|&t| mesh.tets[t]).collect();
    let before = embed(surface_points, &TetMesh::from_parts_unchecked(original.clone(), band_tets.clone()))?;
    let watched: Vec<usize> = (0..surface_points.len())
        .filter(|&i| before.weights[i].iter().all(|&w| w >= -INSIDE_TOLERANCE))
        .collect();
    let watched_points: Vec<Vector3<f64>> = watched.iter().map(|&i| surface_points[i]).collect();
    // a tet's worst angle: its smallest dihedral angle or 180 degrees less its largest
    let worst = |q: &[Vector3<f64>; 4]| {
        if tet_volume6(&q[0], &q[1], &q[2], &q[3]) <= 0.0 {
            return f64::NEG_INFINITY;
        }
        let angle =
            dihedral_angles(q).iter().map(|&a| a.min(std::f64::consts::PI - a)).fold(f64::INFINITY, f64::min);
        // an aspect ratio below MIN_ASPECT counts as an angle below MIN_DIHEDRAL
        let aspect = aspect_ratio(q);
        if aspect < MIN_ASPECT { angle.min(MIN_DIHEDRAL.to_radians() * aspect / MIN_ASPECT) } else { angle }
    };
    // a move may not make a tet worse than MIN_DIHEDRAL, or than it was where it was worse already
    let floor: Vec<f64> = touched
        .par_iter()
        .with_min_len(256)
        .map(|&t| worst(&mesh.tets[t].map(|v| original[v as usize])).min(MIN_DIHEDRAL.to_radians()))
        .collect();
    // the touched tets of each vertex (positions in `touched`), to re-check only the tets
    // around the moves undone in a round (undoing restores a vertex, so the others keep their
    // verdict)
    let mut starts = vec![0u32; original.len() + 1];
    for &t in &touched {
        for v in mesh.tets[t] {
            starts[v as usize + 1] += 1;
        }
    }
    for v in 0..original.len() {
        starts[v + 1] += starts[v];
    }
    let mut fill = starts.clone();
    let mut around = vec![0u32; starts[original.len()] as usize];
    for (k, &t) in touched.iter().enumerate() {
        for v in mesh.tets[t] {
            around[fill[v as usize] as usize] = k as u32;
            fill[v as usize] += 1;
        }
    }
    // each watched vertex's tet of the band, where it is looked for first
    let band_tets_ref = &band_tets;
    let mut tet_of: Vec<u32> = watched.iter().map(|&i| before.tet_indices[i]).collect();
    // the boundary faces with a moved vertex: faces of touched tets (every tet around a moved
    // vertex is touched) that no other tet shares
    let mut keyed: Vec<[u32; 3]> = touched
        .iter()
        .flat_map(|&t| {
            let q = mesh.tets[t];
            [[q[1], q[2], q[3]], [q[0], q[2], q[3]], [q[0], q[1], q[3]], [q[0], q[1], q[2]]]
        })
        .map(|mut f| {
            f.sort_unstable();
            f
        })
        .collect();
    keyed.sort_unstable();
    let mut faces: Vec<[u32; 3]> = Vec::new();
    let mut i = 0;
    while i < keyed.len() {
        let mut j = i + 1;
        while j < keyed.len() && keyed[j] == keyed[i] {
            j += 1;
        }
        if j - i == 1 && keyed[i].iter().any(|&v| moved[v as usize]) {
            faces.push(keyed[i]);
        }
        i = j;
    }
    drop(keyed);
    let mut pending: Vec<usize> = (0..touched.len()).collect();
    let mut undone_now: Vec<u32> = Vec::new();
    let undo = |v: usize, moved: &mut [bool], mesh: &mut TetMesh, undone_now: &mut Vec<u32>| {
        if moved[v] {
            moved[v] = false;
            mesh.vertices[v] = original[v];
            undone_now.push(v as u32);
            true
        } else {
            false
        }
    };
    for _round in 0..10_000 {
        // every pending tet below its floor gives up all its moves (decided on one state)
        let vertices = &mesh.vertices;
        let tets = &mesh.tets;
        let bad: Vec<usize> = pending
            .par_iter()
            .with_min_len(256)
            .filter(|&&k| worst(&tets[touched[k]].map(|v| vertices[v as usize])) < floor[k])
            .map(|&k| touched[k])
            .collect();
        undone_now.clear();
        for t in bad {
            for v in mesh.tets[t] {
                undo(v as usize, &mut moved, mesh, &mut undone_now);
            }
        }
        if !undone_now.is_empty() {
            pending = neighbours(&undone_now, &starts, &around);
            continue;
        }
        // no boundary face with a moved vertex may meet the surface: then the boundary of the
        // mesh still misses the solid, and the mesh still covers it (see the module's doc)
        let x = &mesh.vertices;
        let moved_ref = &moved;
        let crossing: Vec<usize> = faces
            .par_iter()
            .enumerate()
            .with_min_len(256)
            .filter(|(_, f)| {
                f.iter().any(|&v| moved_ref[v as usize]) && s.grid.meets_triangle(&f.map(|v| x[v as usize]))
            })
            .map(|(k, _)| k)
            .collect();
        for k in crossing {
            for v in faces[k] {
                undo(v as usize, &mut moved, mesh, &mut undone_now);
            }
        }
        if !undone_now.is_empty() {
            pending = neighbours(&undone_now, &starts, &around);
            continue;
        }
        // every watched surface vertex still in a tet of the band: in its last one, or found anew
        let x = &mesh.vertices;
        let inside_tet = |k: usize, t: u32| {
            let q = band_tets_ref[t as usize].map(|v| x[v as usize]);
            barycentric(&q, &watched_points[k]).is_some_and(|w| w.iter().all(|&w| w >= -INSIDE_TOLERANCE))
        };
        let missing: Vec<usize> = (0..watched.len()).filter(|&k| !inside_tet(k, tet_of[k])).collect();
        if missing.is_empty() {
            return Ok(());
        }
        let sub = TetMesh::from_parts_unchecked(mesh.vertices.clone(), band_tets.clone());
        let points: Vec<Vector3<f64>> = missing.iter().map(|&k| watched_points[k]).collect();
        let located = embed(&points, &sub)?;
        let mut lost = Vec::new();
        for (j, &k) in missing.iter().enumerate() {
            if located.weights[j].iter().all(|&w| w >= -INSIDE_TOLERANCE) {
                tet_of[k] = located.tet_indices[j];
            } else {
                lost.push((k, located.tet_indices[j]));
            }
        }
        if lost.is_empty() {
            return Ok(());
        }
        // first the moves of the tet each lost vertex is nearest to being in, then those near it
        for &(k, t) in &lost {
            let mut any = false;
            for v in band_tets[t as usize] {
                any |= undo(v as usize, &mut moved, mesh, &mut undone_now);
            }
            if !any {
                let p = watched_points[k];
                for v in 0..moved.len() {
                    if moved[v] && (original[v] - p).norm() < 2.0 * h {
                        undo(v, &mut moved, mesh, &mut undone_now);
                    }
                }
            }
        }
        if undone_now.is_empty() {
            return Ok(()); // no move is near them: they were no better in the lattice
        }
        pending = neighbours(&undone_now, &starts, &around);
    }
    // not settled (never seen): the lattice as it was
    mesh.vertices = original;
    Ok(())
}

/// The positions in `touched` of the tets around `vertices` (`around[starts[v]..starts[v + 1]]`),
/// ascending and once each.
fn neighbours(vertices: &[u32], starts: &[u32], around: &[u32]) -> Vec<usize> {
    let mut out: Vec<usize> = vertices
        .iter()
        .flat_map(|&v| around[starts[v as usize] as usize..starts[v as usize + 1] as usize].iter())
        .map(|&k| k as usize)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}
