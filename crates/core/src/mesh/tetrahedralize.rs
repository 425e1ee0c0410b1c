//! Tetrahedralisation of a closed surface (seed part 11, made robust): Steiner points fill the
//! solid and a layer just outside it, and tets join them.
//!
//! - [`Method::Bcc`]: the body-centred cubic lattice (Molino et al. 2003): cube corners at
//!   spacing `h` plus cube centres; every pair of neighbouring centres and each edge of the
//!   square face between them make a tet (12 per cube, dihedral angles 60 and 90 degrees).
//! - [`Method::Delaunay`]: a cubic lattice at spacing `h`, each point jittered by up to
//!   `h/4` per axis (deterministic for a seed), joined by the exact-predicate Delaunay
//!   triangulation of [`super::delaunay`].
//!
//! Inside/outside is the generalised winding number ([`super::winding`]), `|w| >= 1/2`, so a
//! scan with small holes still meshes. Kept: every tet inside (three or four of its vertices,
//! or two and its centroid: `by_vertices`, `solid_tets`), and every tet that contains a
//! surface vertex, so that each surface vertex embeds in the result. That layer reaches up to
//! a spacing past the surface in lattice steps; the outer vertices are then moved to [`LAYER`]
//! spacings outside their closest surface points (`conform`), as far as the tets keep their
//! quality (dihedral angles within 10 to 170 degrees) and every surface vertex stays in a
//! tet, so that the mesh's boundary, which collisions use, follows the surface: a box's faces
//! come out nearly flat. Vertices are renumbered in lattice order; the result
//! is the same for the same input on any thread count.

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::mesh::embed::{INSIDE_TOLERANCE, barycentric, embed};
use crate::mesh::quality::{aspect_ratio, dihedral_angles};
use crate::mesh::winding::WindingNumber;
use crate::mesh::{TetMesh, TriMesh, delaunay::delaunay, tet_volume6};

/// How Steiner points are placed and connected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// A body-centred cubic lattice: regular, well-shaped tets.
    Bcc,
    /// Jittered lattice points joined by a Delaunay triangulation.
    Delaunay,
}

impl Method {
    /// `"bcc"` or `"delaunay"`.
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "bcc" => Ok(Self::Bcc),
            "delaunay" => Ok(Self::Delaunay),
            _ => Err(Error::UnknownName {
                what: "tetrahedralisation method",
                name: name.into(),
                expected: "bcc, delaunay",
            }),
        }
    }
}

/// Options of [`tetrahedralize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TetrahedralizeOptions {
    /// Lattice spacing [m]: the edge of the BCC cubes, or the mean distance of Delaunay points.
    pub spacing: f64,
    /// The method.
    pub method: Method,
    /// Seed of the jitter (delaunay).
    pub seed: u64,
}

/// Largest number of lattice cells before the spacing is refused as too fine.
pub const MAX_CELLS: usize = 50_000_000;

/// Above this fraction of inside points with an ambiguous winding number (`1/2 <= |w| < 3/4`),
/// the surface is taken as open.
const AMBIGUOUS: f64 = 0.3;

/// Tetrahedralises a closed surface.
///
/// ```
/// use hooke_core::mesh::{shapes, tetrahedralize, Method, TetrahedralizeOptions};
/// let s = shapes::cuboid([1.0, 1.0, 1.0]).unwrap();
/// let t = tetrahedralize(&s, &TetrahedralizeOptions { spacing: 0.25, method: Method::Bcc, seed: 0 }).unwrap();
/// assert!(t.volume() > 0.95 && t.volume() < 1.1); // the unit box, and a thin layer
/// assert_eq!(t.quality().inverted, 0);
/// ```
pub fn tetrahedralize(surface: &TriMesh, options: &TetrahedralizeOptions) -> Result<TetMesh> {
    let h = options.spacing;
    if !(h.is_finite() && h > 0.0) {
        return Err(Error::InvalidParameter {
            name: "spacing",
            reason: format!("must be finite and > 0, got {h}"),
        });
    }
    // vertices no triangle uses (strays in scans) neither bound the lattice nor need a tet
    let mut used = vec![false; surface.vertices.len()];
    for t in &surface.triangles {
        for &k in t {
            used[k as usize] = true;
        }
    }
    let points: Vec<Vector3<f64>> =
        surface.vertices.iter().zip(&used).filter(|&(_, &u)| u).map(|(p, _)| *p).collect();
    let Some((lo, hi)) = crate::mesh::bounds(&points).filter(|_| !surface.triangles.is_empty()) else {
        return Err(Error::Mesh("cannot tetrahedralise a surface without triangles".into()));
    };
    let size = hi - lo;
    let cells = size.map(|e| (e / h).ceil() + 4.0);
    if cells.product() > MAX_CELLS as f64 {
        return Err(Error::InvalidParameter {
            name: "spacing",
            reason: format!(
                "{h} is too fine for a surface of extent {:.3} x {:.3} x {:.3}: {:.2e} lattice cells (the limit is {MAX_CELLS:.0e})",
                size.x,
                size.y,
                size.z,
                cells.product()
            ),
        });
    }
    let winding = WindingNumber::new(surface);
    let (mut mesh, inside) = match options.method {
        Method::Bcc => bcc(surface, &points, &winding, lo, hi, h)?,
        Method::Delaunay => jittered_delaunay(surface, &points, &winding, lo, hi, h, options.seed)?,
    };
    if mesh.tets.is_empty() {
        return Err(Error::Mesh("tetrahedralisation produced no tets".into()));
    }
    // vertices in order of first use by the lattice (deterministic), unused ones dropped
    let kept = compact(&mut mesh);
    let inside: Vec<bool> = kept.iter().map(|&v| inside[v as usize]).collect();
    conform(&mut mesh, &inside, &points, &winding, h)?;
    Ok(mesh)
}

/// Lattice points per block edge in [`classify_grid`].
const BLOCK: usize = 2;

/// The inside flags of the points of a lattice, with what [`check_encloses`] needs.
struct Classified {
    inside: Vec<bool>,
    /// Inside points whose winding number was evaluated and found ambiguous (`1/2 <= |w| < 3/4`).
    ambiguous: usize,
    /// Largest `|w|` evaluated.
    max: f64,
}

/// Classifies the points of a lattice: `points[i + n0 (j + n1 k)]` lies within `margin` of
/// `origin + h (i, j, k)`. The winding number is harmonic away from the surface, so it is
/// evaluated only at the corners of blocks of `BLOCK^3` lattice cells that no triangle comes
/// near: when all eight corners are clearly inside (`|w| > 0.6`) or clearly outside (`< 0.4`), the
/// block's points take that side (the maximum principle bounds `w` inside the block by its
/// boundary values). Points in blocks near the surface or with mixed corners are evaluated
/// one by one, so every classification near the surface is exact.
fn classify_grid(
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
        inside[p] = w >= 0.5;
        ambiguous += (0.5..0.75).contains(&w) as usize;
        max = max.max(w);
    }
    Classified { inside, ambiguous, max }
}

/// Triangles' bounding boxes.
fn triangle_boxes(surface: &TriMesh) -> Vec<(Vector3<f64>, Vector3<f64>)> {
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
fn check_encloses(inside: &[bool], ambiguous: usize, max: f64, h: f64) -> Result<()> {
    let count = inside.iter().filter(|&&b| b).count();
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

/// BCC lattice: corners `(i, j, k)`, `0 <= i <= n`, then centres `(i, j, k)`, `0 <= i < n`.
fn bcc(
    surface: &TriMesh,
    surface_points: &[Vector3<f64>],
    winding: &WindingNumber,
    lo: Vector3<f64>,
    hi: Vector3<f64>,
    h: f64,
) -> Result<(TetMesh, Vec<bool>)> {
    // shifted off the bounds by fractions of a spacing, so that the lattice's planes (of
    // corners and of centres) miss axis-aligned faces: a point on the surface has a winding
    // number of 1/2, on the edge of either side, and tets by the centroid rule would follow
    // rounding
    let origin = lo - Vector3::new(1.5 - 0.2371, 1.5 - 0.3119, 1.5 - 0.2693) * h;
    let n = ((hi - origin).map(|e| (e / h).ceil() as usize + 2)).into_owned();
    let (nx, ny, nz) = (n.x, n.y, n.z);
    let corner = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
    let corners = (nx + 1) * (ny + 1) * (nz + 1);
    let centre = |i: usize, j: usize, k: usize| (corners + i + nx * (j + ny * k)) as u32;
    let mut points = Vec::with_capacity(corners + nx * ny * nz);
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                points.push(origin + h * Vector3::new(i as f64, j as f64, k as f64));
            }
        }
    }
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                points.push(origin + h * Vector3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5));
            }
        }
    }
    let boxes = triangle_boxes(surface);
    let a = classify_grid(winding, &boxes, &points[..corners], origin, h, [nx + 1, ny + 1, nz + 1], 0.0);
    let centre_origin = origin + Vector3::repeat(0.5 * h);
    let b = classify_grid(winding, &boxes, &points[corners..], centre_origin, h, [nx, ny, nz], 0.0);
    let inside: Vec<bool> = a.inside.iter().chain(&b.inside).copied().collect();
    check_encloses(&inside, a.ambiguous + b.ambiguous, a.max.max(b.max), h)?;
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
    let mut keep = vec![false; 3 * cells * 4];
    let id = |a: usize, i: usize, j: usize, k: usize, m: usize| (a * cells + i + nx * (j + ny * k)) * 4 + m;
    // by their inside vertices, two of four: by their centroids ([`solid_tets`])
    let mut mixed: Vec<(usize, [u32; 4])> = Vec::new();
    for a in 0..3 {
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    for m in 0..4 {
                        if let Some(t) = tet_of(a, i, j, k, m) {
                            match by_vertices(&t, &inside) {
                                Some(solid) => keep[id(a, i, j, k, m)] = solid,
                                None => mixed.push((id(a, i, j, k, m), t)),
                            }
                        }
                    }
                }
            }
        }
    }
    let tets: Vec<[u32; 4]> = mixed.iter().map(|&(_, t)| t).collect();
    for ((slot, _), solid) in mixed.iter().zip(solid_tets(&tets, &points, winding)) {
        keep[*slot] = solid;
    }
    // Every surface vertex in a kept tet: its cube is covered by the 24 tets around its centre
    // (the 6 faces' 4 tets each, on either side).
    for (s, p) in surface_points.iter().enumerate() {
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
            _ => return Err(Error::Mesh(format!("surface vertex {s} lies in no lattice tet (a bug)"))),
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

/// splitmix64: a deterministic hash of the seed and the lattice index.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn jittered_delaunay(
    surface: &TriMesh,
    surface_points: &[Vector3<f64>],
    winding: &WindingNumber,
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
    let c = classify_grid(winding, &triangle_boxes(surface), &lattice, origin, h, [nx, ny, nz], 0.25 * h);
    check_encloses(&c.inside, c.ambiguous, c.max, h)?;
    let inside = c.inside;
    // the layer: outside points with an inside point among their 26 neighbours, so that the
    // kept tets reach past the surface
    let at = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
    let mut used = inside.clone();
    for k in 1..nz - 1 {
        for j in 1..ny - 1 {
            for i in 1..nx - 1 {
                if inside[at(i, j, k)] {
                    for dk in 0..3 {
                        for dj in 0..3 {
                            for di in 0..3 {
                                used[at(i + di - 1, j + dj - 1, k + dk - 1)] = true;
                            }
                        }
                    }
                }
            }
        }
    }
    let index: Vec<usize> = (0..lattice.len()).filter(|&p| used[p]).collect();
    let points: Vec<Vector3<f64>> = index.iter().map(|&p| lattice[p]).collect();
    let point_inside: Vec<bool> = index.iter().map(|&p| inside[p]).collect();
    let all = delaunay(&points)?;
    // drop (near-)flat tets of the hull, keep tets with an inside vertex or a surface vertex
    let flat = 1e-9 * h * h * h;
    let sound: Vec<[u32; 4]> = all
        .into_iter()
        .filter(|t| {
            let q = t.map(|v| points[v as usize]);
            tet_volume6(&q[0], &q[1], &q[2], &q[3]) > flat
        })
        .collect();
    let full = TetMesh::from_parts_unchecked(points, sound);
    let decided: Vec<Option<bool>> = full.tets.iter().map(|t| by_vertices(t, &point_inside)).collect();
    let mut keep: Vec<bool> = decided.iter().map(|d| d.unwrap_or(false)).collect();
    let mixed: Vec<usize> = (0..full.tets.len()).filter(|&t| decided[t].is_none()).collect();
    let tets: Vec<[u32; 4]> = mixed.iter().map(|&t| full.tets[t]).collect();
    for (&t, solid) in mixed.iter().zip(solid_tets(&tets, &full.vertices, winding)) {
        keep[t] = solid;
    }
    let located = embed(surface_points, &full)?;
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

/// Whether a tet belongs to the solid by its vertices alone: three or four inside, yes; at
/// most one, no; two: `None`, for [`solid_tets`] to decide.
fn by_vertices(t: &[u32; 4], inside: &[bool]) -> Option<bool> {
    match t.iter().filter(|&&v| inside[v as usize]).count() {
        0 | 1 => Some(false),
        2 => None,
        _ => Some(true),
    }
}

/// Whether each of `tets`, two of whose four vertices are inside, belongs to the solid: its
/// centroid inside (`|w| >= 1/2`; the winding numbers in parallel). A tet with three or four
/// vertices inside belongs to it, one with at most one does not: deciding those by their
/// centroids too gave the same volumes within 4% (a unit box at spacing 0.25: 1.044 against
/// 1.008) in twice the time (spot at spacing 0.02: 1.54 s against 0.86 s; 0.72 s with every
/// tet with a vertex inside kept). That old rule made a tet mesh a layer of up to a spacing
/// larger than its surface all round: a unit box at spacing 0.05 came out 22% too large (and
/// so, with masses lumped by volume, too heavy), a sphere of radius 0.5 at spacing 0.1 41%;
/// now, with the layer conformed to [`LAYER`], 1% and 6% (bcc; 2% under and 9% over with
/// delaunay).
fn solid_tets(tets: &[[u32; 4]], points: &[Vector3<f64>], winding: &WindingNumber) -> Vec<bool> {
    let centroids: Vec<Vector3<f64>> =
        tets.iter().map(|t| t.iter().map(|&v| points[v as usize]).sum::<Vector3<f64>>() / 4.0).collect();
    winding.at_all(&centroids).into_iter().map(|w| w.abs() >= 0.5).collect()
}

/// Drops unused vertices, numbering the rest in their original order; returns the old index of
/// each kept vertex.
fn compact(mesh: &mut TetMesh) -> Vec<u32> {
    let mut map = vec![u32::MAX; mesh.vertices.len()];
    for t in &mesh.tets {
        for &v in t {
            map[v as usize] = 0;
        }
    }
    let (mut vertices, mut kept) = (Vec::new(), Vec::new());
    for (v, m) in map.iter_mut().enumerate() {
        if *m == 0 {
            *m = vertices.len() as u32;
            vertices.push(mesh.vertices[v]);
            kept.push(v as u32);
        }
    }
    for t in &mut mesh.tets {
        *t = t.map(|v| map[v as usize]);
    }
    mesh.vertices = vertices;
    kept
}

/// How far outside the surface [`conform`] puts the layer's outer vertices, in spacings: the
/// tets' volume exceeds the solid's by up to about this layer's. The thinner the layer, the
/// lighter its vertices (mass is lumped by volume) and the smaller explicit integrators'
/// critical step: a 0.2 m box at spacing 0.05 (k = 5e3, 300 kg/m^3) comes out 1% over its
/// volume with a critical step of 5.5e-5 s at 0.3; 0.5 gave 14% over for a sphere of radius
/// 0.5 at spacing 0.1, where 0.3 gives 6%. (Before tets were kept by their centroids, the layer
/// was 0.7: that box came out 68% over, at 1.3e-4 s.)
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
/// `MIN_ASPECT` (or worse than it was, for a tet that was worse already), and near any surface
/// vertex that would no longer lie in a tet; what is left is as valid as the lattice was.
fn conform(
    mesh: &mut TetMesh,
    inside: &[bool],
    surface_points: &[Vector3<f64>],
    surface: &WindingNumber,
    h: f64,
) -> Result<()> {
    use rayon::prelude::*;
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
            let (c, d) = surface.closest(p);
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
