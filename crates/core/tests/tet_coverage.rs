//! The covering contract of `tetrahedralize` (hooke issue 15), both methods, checked with
//! references written here: points of the solid sampled by a brute-force solid-angle sum, each
//! looked up in the tets by its own barycentric test, over random rotations, offsets and
//! scales (1e-3 to 1e3) of the procedural shapes and of the closed meshes of
//! the folder named by `$HOOKE_MESHES` (skipped, saying so, where it is not set).
//!
//! For every mesh: every sampled point of the solid lies in a tet; every surface vertex embeds
//! with weights in [0, 1]; no tet vertex lies more than 2 spacings outside the solid; the
//! tets' volume lies between the solid's and the solid's plus 1.5 spacings times its area;
//! every tet is positive.

use std::path::PathBuf;

use hooke_core::Error;
use hooke_core::mesh::winding::WindingNumber;
use hooke_core::mesh::{Method, TetMesh, TetrahedralizeOptions, TriMesh, embed, io, shapes, tetrahedralize};
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// splitmix64, for reproducible random rotations, offsets and samples.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn rotation(&mut self) -> Matrix3<f64> {
        let axis = loop {
            let v = Vector3::new(self.uniform(), self.uniform(), self.uniform()).map(|x| 2.0 * x - 1.0);
            if v.norm() > 0.1 && v.norm() < 1.0 {
                break v;
            }
        };
        let angle = std::f64::consts::TAU * self.uniform();
        *Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).matrix()
    }
}

/// `surface` rotated by `r`, scaled by `scale` and moved by `offset`.
fn transformed(surface: &TriMesh, r: &Matrix3<f64>, scale: f64, offset: Vector3<f64>) -> TriMesh {
    let vertices = surface.vertices.iter().map(|p| scale * (r * p) + offset).collect();
    TriMesh::try_new(vertices, surface.triangles.clone()).unwrap()
}

/// The winding number at `p` summed over every triangle (van Oosterom and Strackee's solid
/// angle, written out here rather than taken from the crate).
fn brute_winding(tris: &[[Vector3<f64>; 3]], p: &Vector3<f64>) -> f64 {
    let mut sum = 0.0;
    for t in tris {
        let (a, b, c) = (t[0] - p, t[1] - p, t[2] - p);
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let num = a.dot(&b.cross(&c));
        let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
        sum += 2.0 * num.atan2(den);
    }
    sum / (4.0 * std::f64::consts::PI)
}

/// Points of the solid (brute-force winding number >= 1/2), uniform in its bounding box, up to
/// `wanted` of them from at most `20 wanted` tries.
fn solid_samples(surface: &TriMesh, wanted: usize, rng: &mut Rng) -> Vec<Vector3<f64>> {
    let tris: Vec<[Vector3<f64>; 3]> =
        surface.triangles.iter().map(|t| t.map(|k| surface.vertices[k as usize])).collect();
    let (lo, hi) = surface.bounds().unwrap();
    let mut out = Vec::new();
    for _ in 0..20 * wanted {
        let p = lo + (hi - lo).component_mul(&Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()));
        if brute_winding(&tris, &p) >= 0.5 {
            out.push(p);
            if out.len() == wanted {
                break;
            }
        }
    }
    out
}

/// The tets binned by bounding box in a grid, for point lookups by an independent
/// barycentric test (Cramer's rule on the four sub-volumes).
struct TetLookup<'a> {
    mesh: &'a TetMesh,
    lo: Vector3<f64>,
    cell: f64,
    dims: [usize; 3],
    bins: Vec<Vec<u32>>,
}

impl<'a> TetLookup<'a> {
    fn new(mesh: &'a TetMesh, cell: f64) -> Self {
        let (lo, hi) = mesh.bounds().unwrap();
        let dims = [0, 1, 2].map(|a| ((hi[a] - lo[a]) / cell).floor() as usize + 1);
        let mut bins = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
        let mut lookup = Self { mesh, lo, cell, dims, bins: Vec::new() };
        for (t, tet) in mesh.tets.iter().enumerate() {
            let p = tet.map(|v| mesh.vertices[v as usize]);
            let (a, b) = p.iter().fold((p[0], p[0]), |(l, h), q| (l.inf(q), h.sup(q)));
            let (c0, c1) = (lookup.cell_of(&a), lookup.cell_of(&b));
            for k in c0[2]..=c1[2] {
                for j in c0[1]..=c1[1] {
                    for i in c0[0]..=c1[0] {
                        bins[i + dims[0] * (j + dims[1] * k)].push(t as u32);
                    }
                }
            }
        }
        lookup.bins = bins;
        lookup
    }

    fn cell_of(&self, p: &Vector3<f64>) -> [usize; 3] {
        [0, 1, 2].map(|a| (((p[a] - self.lo[a]) / self.cell).floor().max(0.0) as usize).min(self.dims[a] - 1))
    }

    /// The largest smallest barycentric weight of `p` over the tets of its cell (below 0:
    /// in none of them; -infinity outside the bounds).
    fn depth(&self, p: &Vector3<f64>) -> f64 {
        let c = self.cell_of(p);
        let mut best = f64::NEG_INFINITY;
        for &t in &self.bins[c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])] {
            let q = self.mesh.tets[t as usize].map(|v| self.mesh.vertices[v as usize]);
            let vol = |a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>, d: &Vector3<f64>| {
                (b - a).dot(&(c - a).cross(&(d - a)))
            };
            let total = vol(&q[0], &q[1], &q[2], &q[3]);
            let w = [
                vol(p, &q[1], &q[2], &q[3]),
                vol(&q[0], p, &q[2], &q[3]),
                vol(&q[0], &q[1], p, &q[3]),
                vol(&q[0], &q[1], &q[2], p),
            ]
            .map(|x| x / total);
            best = best.max(w.iter().copied().fold(f64::INFINITY, f64::min));
        }
        best
    }
}

/// What one tetrahedralisation measured.
#[derive(Debug)]
struct Figures {
    samples: usize,
    uncovered: usize,
    lowest_weight: f64,
    volume_ratio: f64,
    farthest: f64,
    min_dihedral: f64,
}

/// Checks the contract on `tets` of the closed `surface` at spacing `h`, with `samples`
/// sampled points of the solid.
fn check_closed(
    name: &str,
    surface: &TriMesh,
    tets: &TetMesh,
    h: f64,
    samples: usize,
    rng: &mut Rng,
) -> Figures {
    let f = measure(surface, tets, h, samples, rng);
    eprintln!("{name}: {f:?}");
    assert_eq!(f.uncovered, 0, "{name}: {} of {} points of the solid in no tet", f.uncovered, f.samples);
    assert!(f.samples >= samples / 2, "{name}: only {} samples", f.samples);
    assert!(f.lowest_weight >= -1e-9, "{name}: a surface vertex embeds with weight {}", f.lowest_weight);
    assert!(f.farthest <= 2.0, "{name}: a tet vertex {} spacings outside", f.farthest);
    let solid = surface.signed_volume();
    let most = 1.0 + 1.5 * h * surface.area() / solid;
    assert!(
        f.volume_ratio >= 1.0 - 1e-9 && f.volume_ratio <= most,
        "{name}: tets / solid {} outside [1, {most}]",
        f.volume_ratio
    );
    // bounded quality, both methods (the cubic lattice jittered by h/4 that Delaunay used
    // before left slivers of 0.1 to 1.8 degrees)
    assert!(f.min_dihedral >= MIN_DIHEDRAL, "{name}: worst dihedral {} degrees", f.min_dihedral);
    f
}

/// The worst dihedral angle [degrees] either method may leave.
const MIN_DIHEDRAL: f64 = 5.0;

fn measure(surface: &TriMesh, tets: &TetMesh, h: f64, samples: usize, rng: &mut Rng) -> Figures {
    assert!(tets.volumes().iter().all(|&v| v > 0.0), "a tet is not positive");
    assert_eq!(tets.quality().inverted, 0);
    let lookup = TetLookup::new(tets, h);
    let points = solid_samples(surface, samples, rng);
    let uncovered = points.iter().filter(|p| lookup.depth(p) < -1e-9).count();
    // every surface vertex that a triangle uses: embedded, and in a tet by the test here too
    let used: std::collections::BTreeSet<u32> = surface.triangles.iter().flatten().copied().collect();
    let vertices: Vec<Vector3<f64>> = used.iter().map(|&v| surface.vertices[v as usize]).collect();
    let e = embed(&vertices, tets).unwrap();
    let lowest_weight = e.weights.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    assert!(e.weights.iter().flatten().all(|&w| w <= 1.0 + 1e-9));
    let own = vertices.iter().map(|p| lookup.depth(p)).fold(f64::INFINITY, f64::min);
    assert!(own >= -1e-9, "a surface vertex in no tet by the lookup here ({own})");
    // tet vertices outside the solid: their distance to the surface, in spacings
    let winding = WindingNumber::new(surface);
    let farthest = tets
        .vertices
        .iter()
        .filter(|p| winding.at(p) < 0.5)
        .map(|p| winding.closest(p).1 / h)
        .fold(0.0, f64::max);
    Figures {
        samples: points.len(),
        uncovered,
        lowest_weight,
        volume_ratio: tets.volume() / surface.signed_volume(),
        farthest,
        min_dihedral: tets.quality().min_dihedral,
    }
}

fn diagonal(surface: &TriMesh) -> f64 {
    let (lo, hi) = surface.bounds().unwrap();
    (hi - lo).norm()
}

fn options(spacing: f64, method: Method) -> TetrahedralizeOptions {
    TetrahedralizeOptions { spacing, method, seed: 5 }
}

const METHODS: [Method; 2] = [Method::Bcc, Method::Delaunay];

#[test]
fn the_reported_cases_are_covered() {
    // the cases of the issue: a box, a sphere, each method, at spacing 0.1, 400 samples
    let mut rng = Rng(1);
    for method in METHODS {
        for (name, s) in
            [("box", shapes::cuboid([1.0, 0.6, 0.8]).unwrap()), ("sphere", shapes::sphere(0.5, 3).unwrap())]
        {
            let t = tetrahedralize(&s, &options(0.1, method)).unwrap();
            check_closed(&format!("{name} {method:?}"), &s, &t, 0.1, 400, &mut rng);
        }
    }
}

#[test]
fn procedural_shapes_are_covered_under_random_rotations_offsets_and_scales() {
    let mut rng = Rng(2);
    let solids = [
        ("box", shapes::cuboid([1.0, 0.6, 0.8]).unwrap()),
        ("sphere", shapes::sphere(0.5, 3).unwrap()),
        ("torus", shapes::torus(0.5, 0.2, 40, 20).unwrap()),
        ("capsule", shapes::capsule(0.2, 0.6, 24, 8).unwrap()),
    ];
    for scale in [1e-3, 1.0, 250.0, 1e3] {
        for (name, s) in &solids {
            let r = rng.rotation();
            let offset =
                scale * Vector3::new(rng.uniform(), rng.uniform(), rng.uniform()).map(|x| 6.0 * x - 3.0);
            let moved = transformed(s, &r, scale, offset);
            let h = diagonal(&moved) / 25.0;
            for method in METHODS {
                let t = tetrahedralize(&moved, &options(h, method)).unwrap();
                check_closed(&format!("{name} x{scale} {method:?}"), &moved, &t, h, 200, &mut rng);
            }
        }
    }
}

#[test]
fn coarse_and_fine_spacings_are_covered() {
    // diagonal / 5 (a handful of tets across) on a rotated sphere and torus, / 100 on the torus
    let mut rng = Rng(3);
    for (name, s, fine) in [
        ("sphere", shapes::sphere(0.5, 3).unwrap(), false),
        ("torus", shapes::torus(0.5, 0.2, 40, 20).unwrap(), true),
    ] {
        let moved = transformed(&s, &rng.rotation(), 1.0, Vector3::new(0.3, -0.2, 0.1));
        for (divisions, samples) in [(5.0, 400), (100.0, 150)] {
            if divisions > 50.0 && !fine {
                continue;
            }
            let h = diagonal(&moved) / divisions;
            for method in METHODS {
                let t = tetrahedralize(&moved, &options(h, method)).unwrap();
                check_closed(&format!("{name} /{divisions} {method:?}"), &moved, &t, h, samples, &mut rng);
            }
        }
    }
}

#[test]
fn the_four_vertex_tetrahedron_meshes_with_either_method() {
    let s = TriMesh::try_new(
        vec![Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()],
        vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    )
    .unwrap();
    assert!(s.signed_volume() > 0.0);
    let mut rng = Rng(4);
    for method in METHODS {
        for h in [0.1, 0.25, diagonal(&s) / 5.0] {
            let t = tetrahedralize(&s, &options(h, method)).unwrap();
            check_closed(&format!("tetrahedron {h} {method:?}"), &s, &t, h, 300, &mut rng);
        }
    }
}

#[test]
fn surfaces_smaller_than_the_spacing_are_meshed_or_refused_naming_the_spacing() {
    let mut rng = Rng(5);
    let small = [
        ("sphere", shapes::sphere(0.01, 2).unwrap()),
        ("thin box", shapes::cuboid([1.0, 1.0, 0.01]).unwrap()),
        ("needle", shapes::cuboid([0.02, 0.02, 1.0]).unwrap()),
    ];
    for method in METHODS {
        for (name, s) in &small {
            match tetrahedralize(s, &options(0.1, method)) {
                Err(Error::InvalidParameter { name: "spacing", reason }) => {
                    assert!(reason.contains("0.1"), "{name}: {reason}");
                }
                Err(e) => panic!("{name} {method:?}: {e}"),
                Ok(t) => {
                    // meshed: covered, though the volume bound is for spacings below the solid
                    let f = measure(s, &t, 0.1, 200, &mut rng);
                    eprintln!("{name} {method:?}: meshed, {f:?}");
                    assert_eq!(f.uncovered, 0, "{name} {method:?}: {f:?}");
                    assert!(f.lowest_weight >= -1e-9 && f.farthest <= 2.0, "{name} {method:?}: {f:?}");
                }
            }
        }
    }
}

fn shared_meshes() -> Option<PathBuf> {
    let Some(dir) = std::env::var_os("HOOKE_MESHES").map(PathBuf::from) else {
        eprintln!("skipping: HOOKE_MESHES (a folder of real .obj surfaces) is not set");
        return None;
    };
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!("skipping: HOOKE_MESHES={} is not a folder", dir.display());
        None
    }
}

#[test]
fn closed_real_meshes_are_covered_rotated_and_scaled() {
    let Some(dir) = shared_meshes() else { return };
    let mut rng = Rng(6);
    for (name, scale) in [("spot.obj", 1e-3), ("fandisk.obj", 250.0), ("rocker-arm.obj", 1.0)] {
        let s = io::load_surface(&dir.join(name)).unwrap();
        assert_eq!(s.boundary_edge_count(), 0, "{name} is closed");
        let moved = transformed(&s, &rng.rotation(), scale, Vector3::new(1.0, -2.0, 0.5) * scale);
        let h = diagonal(&moved) / 25.0;
        for method in METHODS {
            let t = tetrahedralize(&moved, &options(h, method)).unwrap();
            check_closed(&format!("{name} {method:?}"), &moved, &t, h, 200, &mut rng);
        }
    }
}

#[test]
fn the_open_bunny_embeds_every_surface_vertex() {
    let Some(dir) = shared_meshes() else { return };
    let s = io::load_surface(&dir.join("stanford-bunny.obj")).unwrap();
    assert!(s.boundary_edge_count() > 0);
    let h = diagonal(&s) / 25.0;
    let used: std::collections::BTreeSet<u32> = s.triangles.iter().flatten().copied().collect();
    let vertices: Vec<Vector3<f64>> = used.iter().map(|&v| s.vertices[v as usize]).collect();
    for method in METHODS {
        let t = tetrahedralize(&s, &options(h, method)).unwrap();
        assert_eq!(t.quality().inverted, 0);
        assert!(t.quality().min_dihedral >= MIN_DIHEDRAL, "{method:?}: {:?}", t.quality());
        let e = embed(&vertices, &t).unwrap();
        let lowest = e.weights.iter().flatten().copied().fold(f64::INFINITY, f64::min);
        eprintln!("bunny {method:?}: {} tets, lowest weight {lowest:e}", t.tets.len());
        assert!(e.outside.is_empty() && lowest >= -1e-9, "{method:?}: {} outside, {lowest}", e.outside.len());
        let own = TetLookup::new(&t, h);
        assert!(vertices.iter().all(|p| own.depth(p) >= -1e-9), "{method:?}");
    }
}
