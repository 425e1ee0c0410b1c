//! Inside or outside, for every point of a lattice (seed part 11 fills "the geometry" and "a
//! layer just outside the surface": this decides which is which). The generalised winding number
//! ([`crate::mesh::winding`]) decides, `|w| >= 1/2` inside, evaluated point by point only near
//! the surface and at block corners elsewhere (`classify_grid`); `check_encloses` refuses a
//! surface that encloses no volume.

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::mesh::TriMesh;
use crate::mesh::winding::WindingNumber;

/// Above this fraction of inside points with an ambiguous winding number (`1/2 <= |w| < 3/4`),
/// the surface is taken as open.
const AMBIGUOUS: f64 = 0.3;

/// Lattice points per block edge in [`classify_grid`].
const BLOCK: usize = 2;

/// The inside flags of the points of a lattice, with what [`check_encloses`] needs.
pub(super) struct Classified {
    /// Per point: whether it lies inside.
    pub(super) inside: Vec<bool>,
    /// Inside points whose winding number was evaluated and found ambiguous (`1/2 <= |w| < 3/4`).
    pub(super) ambiguous: usize,
    /// Largest `|w|` evaluated.
    pub(super) max: f64,
}

/// Classifies the points of a lattice: `points[i + n0 (j + n1 k)]` lies within `margin` of
/// `origin + h (i, j, k)`. The winding number is harmonic away from the surface, so it is
/// evaluated only at the corners of blocks of `BLOCK^3` lattice cells that no triangle comes
/// near: when all eight corners are clearly inside (`|w| > 0.6`) or clearly outside (`< 0.4`), the
/// block's points take that side (the maximum principle bounds `w` inside the block by its
/// boundary values). Points in blocks near the surface or with mixed corners are evaluated
/// one by one, so every classification near the surface is exact.
pub(super) fn classify_grid(
    winding: &WindingNumber,
    boxes: &[(Vector3<f64>, Vector3<f64>)],
    points: &[Vector3<f64>],
    origin: Vector3<f64>,
    h: f64,
    dims: [usize; 3],
    margin: f64,
) -> Classified {
    debug_assert_eq!(points.len(), dims[0] * dims[1] * dims[2]);
    let nb = dims.map(|d| d.div_ceil(BLOCK).max(1));
    let block_id = |b: [usize; 3]| b[0] + nb[0] * (b[1] + nb[1] * b[2]);
    // blocks a triangle comes near: the block's lattice range, widened by `margin`
    let mut near = vec![false; nb[0] * nb[1] * nb[2]];
    let span = BLOCK as f64 * h;
    for (lo, hi) in boxes {
        let b0 = [0, 1, 2]
            .map(|a| (((lo[a] - origin[a] - margin) / span).floor().max(0.0) as usize).min(nb[a] - 1));
        let b1 = [0, 1, 2]
            .map(|a| (((hi[a] - origin[a] + margin) / span).floor().max(0.0) as usize).min(nb[a] - 1));
        for k in b0[2]..=b1[2] {
            for j in b0[1]..=b1[1] {
                for i in b0[0]..=b1[0] {
                    near[block_id([i, j, k])] = true;
                }
            }
        }
    }
    // winding numbers at the corners of the blocks far from the surface
    let cd = nb.map(|n| n + 1);
    let corner_id = |c: [usize; 3]| c[0] + cd[0] * (c[1] + cd[1] * c[2]);
    let mut wanted = vec![false; cd[0] * cd[1] * cd[2]];
    for k in 0..nb[2] {
        for j in 0..nb[1] {
            for i in 0..nb[0] {
                if !near[block_id([i, j, k])] {
                    for c in 0..8 {
                        wanted[corner_id([i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2)])] = true;
                    }
                }
            }
        }
    }
    let corner_ids: Vec<usize> = (0..wanted.len()).filter(|&c| wanted[c]).collect();
    let corner_points: Vec<Vector3<f64>> = corner_ids
        .iter()
        .map(|&c| {
            let (i, j, k) = (c % cd[0], (c / cd[0]) % cd[1], c / (cd[0] * cd[1]));
            origin + span * Vector3::new(i as f64, j as f64, k as f64)
        })
        .collect();
    let mut corner_w = vec![f64::NAN; wanted.len()];
    for (&c, w) in corner_ids.iter().zip(winding.at_all(&corner_points)) {
        corner_w[c] = w.abs();
    }
    // per block: Some(side) when decided by its corners
    let decided: Vec<Option<bool>> = (0..near.len())
        .map(|b| {
            if near[b] {
                return None;
            }
            let (i, j, k) = (b % nb[0], (b / nb[0]) % nb[1], b / (nb[0] * nb[1]));
            let w: Vec<f64> = (0..8)
                .map(|c| corner_w[corner_id([i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2)])])
                .collect();
            if w.iter().all(|&w| w > 0.6) {
                Some(true)
            } else if w.iter().all(|&w| w < 0.4) {
                Some(false)
            } else {
                None
            }
        })
        .collect();
    let mut inside = vec![false; points.len()];
    let mut todo = Vec::new();
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = i + dims[0] * (j + dims[1] * k);
                match decided[block_id([i / BLOCK, j / BLOCK, k / BLOCK])] {
                    Some(side) => inside[p] = side,
                    None => todo.push(p),
                }
            }
        }
    }
    let todo_points: Vec<Vector3<f64>> = todo.iter().map(|&p| points[p]).collect();
    let mut ambiguous = 0;
    let mut max = corner_w.iter().copied().filter(|w| w.is_finite()).fold(0.0f64, f64::max);
    for (&p, w) in todo.iter().zip(winding.at_all(&todo_points)) {
        let w = w.abs();
        // a point on the surface (w = 1/2 to rounding, as where a lattice plane meets a flat
        // face) is outside, whichever way rounding goes; a point off it by a thousandth of a
        // spacing is far from the tie
        inside[p] = w >= 0.5 + ON_SURFACE;
        ambiguous += (0.5..0.75).contains(&w) as usize;
        max = max.max(w);
    }
    Classified { inside, ambiguous, max }
}

/// How far above 1/2 a winding number must be for inside: far above the rounding of the
/// solid-angle sum (about 1e-15 a triangle).
const ON_SURFACE: f64 = 1e-9;

/// Triangles' bounding boxes.
pub(super) fn triangle_boxes(surface: &TriMesh) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    surface
        .triangles
        .iter()
        .map(|t| {
            let p = t.map(|k| surface.vertices[k as usize]);
            (p[0].inf(&p[1]).inf(&p[2]), p[0].sup(&p[1]).sup(&p[2]))
        })
        .collect()
}

/// Checks that the surface encloses a volume: some point inside, and few inside points with
/// an ambiguous winding number (an open surface such as a hemisphere has many).
pub(super) fn check_encloses(
    inside: &[bool],
    ambiguous: usize,
    max: f64,
    h: f64,
    closed: bool,
) -> Result<()> {
    let count = inside.iter().filter(|&&b| b).count();
    if count == 0 && closed {
        return Err(Error::InvalidParameter {
            name: "spacing",
            reason: format!(
                "{h} is too coarse for the surface: no lattice point lies inside it (largest |winding number| {max:.3}); \
                 a spacing below the solid's thickness meshes it"
            ),
        });
    }
    if count == 0 {
        return Err(Error::Mesh(format!(
            "the surface encloses no volume at spacing {h}: no lattice point is inside (largest |winding number| \
             {max:.3}, 1 inside a closed surface); is the surface closed, and larger than the spacing?"
        )));
    }
    if ambiguous as f64 > AMBIGUOUS * count as f64 {
        return Err(Error::Mesh(format!(
            "the surface does not enclose a volume: {ambiguous} of the {count} points classified inside have a \
             winding number between 0.5 and 0.75 (a closed surface gives 1); close its holes"
        )));
    }
    Ok(())
}
