//! Tet-mesh scenes for tests, examples and benchmarks: grids of cubes split into six tets
//! each ([`cube_grid`], the Kuhn/Freudenthal split of [`hooke_core::mesh::shapes::tet_box`],
//! which is the same in every cube, so neighbouring cubes share their faces' triangulations
//! and the mesh is conforming), gathered into one [`Bodies`] array by [`SceneBuilder`]
//! ([`overlapping_grids`]: the benchmark scene), and the seeded generator [`Lcg`].

use hooke_core::mesh::shapes::tet_box;
use nalgebra::Vector3;

use crate::{Bodies, NO_BODY};

/// A grid of `n[0] x n[1] x n[2]` cubes of edge `h` \[m\] with its minimum corner at `origin`:
/// `(n0+1)(n1+1)(n2+1)` vertices, numbered x fastest, and `6 n0 n1 n2` positively oriented tets.
///
/// The tets are those of [`tet_box`] with the same divisions (same order, same vertex
/// numbering); the vertices are `origin + (i, j, k) h`.
///
/// # Panics
/// When the grid has more than `1e7` cubes ([`tet_box`]'s limit).
///
/// ```
/// let (x, tets) = hooke_collide::scenes::cube_grid([2, 1, 1], nalgebra::Vector3::zeros(), 1.0);
/// assert_eq!((x.len(), tets.len()), (12, 12));
/// ```
pub fn cube_grid(n: [usize; 3], origin: Vector3<f64>, h: f64) -> (Vec<Vector3<f64>>, Vec<[u32; 4]>) {
    let [nx, ny, nz] = n;
    let mut x = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                x.push(origin + Vector3::new(i as f64, j as f64, k as f64) * h);
            }
        }
    }
    if n.contains(&0) {
        return (x, Vec::new());
    }
    // the split of a box of unit cubes: its orientation test sees exact coordinates, and every
    // cube of a grid with h > 0 has the same orientations
    let size = n.map(|c| c as f64);
    let mesh = tet_box(size, n).expect("a grid of at most 1e7 cubes");
    debug_assert_eq!(mesh.vertices.len(), x.len());
    (x, mesh.tets)
}

/// A small deterministic random number generator (64-bit LCG) for reproducible scenes.
#[derive(Debug, Clone)]
pub struct Lcg(u64);

impl Lcg {
    /// A generator with the given seed.
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407))
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `[-a, a]^3`.
    pub fn vec3(&mut self, a: f64) -> Vector3<f64> {
        Vector3::new(self.uniform(), self.uniform(), self.uniform()).map(|u| (2.0 * u - 1.0) * a)
    }
}

/// Bodies gathered into the single vertex and tet arrays of [`Bodies`].
#[derive(Debug, Clone, Default)]
pub struct SceneBuilder {
    /// All vertices \[m\].
    pub positions: Vec<Vector3<f64>>,
    /// All tets (global vertex indices).
    pub tets: Vec<[u32; 4]>,
    /// Body of each tet.
    pub tet_body: Vec<u32>,
    /// Body of each vertex ([`NO_BODY`] for loose vertices).
    pub vertex_body: Vec<u32>,
}

impl SceneBuilder {
    /// An empty scene.
    pub fn new() -> Self {
        Self::default()
    }
    /// Number of bodies so far.
    pub fn body_count(&self) -> u32 {
        self.tet_body.iter().copied().max().map_or(0, |b| b + 1)
    }
    /// Adds a body from its vertices and tets (local indices); returns the body's index and
    /// the global index of its first vertex.
    pub fn add_body(&mut self, x: &[Vector3<f64>], tets: &[[u32; 4]]) -> (u32, u32) {
        let body = self.body_count();
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(x);
        self.vertex_body.extend(std::iter::repeat_n(body, x.len()));
        self.tets.extend(tets.iter().map(|t| t.map(|v| v + base)));
        self.tet_body.extend(std::iter::repeat_n(body, tets.len()));
        (body, base)
    }
    /// Adds a [`cube_grid`] body; returns its index and first vertex.
    pub fn add_cube_grid(&mut self, n: [usize; 3], origin: Vector3<f64>, h: f64) -> (u32, u32) {
        let (x, t) = cube_grid(n, origin, h);
        self.add_body(&x, &t)
    }
    /// Adds a vertex that belongs to no body.
    pub fn add_loose_vertex(&mut self, x: Vector3<f64>) -> u32 {
        self.positions.push(x);
        self.vertex_body.push(NO_BODY);
        (self.positions.len() - 1) as u32
    }
    /// Moves every vertex by a uniform random offset in `[-a, a]^3`.
    pub fn jitter(&mut self, a: f64, seed: u64) {
        let mut rng = Lcg::new(seed);
        for p in &mut self.positions {
            *p += rng.vec3(a);
        }
    }
    /// The scene as [`Bodies`].
    pub fn bodies(&self) -> Bodies<'_> {
        Bodies {
            positions: &self.positions,
            tets: &self.tets,
            tet_body: &self.tet_body,
            vertex_body: &self.vertex_body,
        }
    }
}

/// `bodies` cube-grid bodies of `n^3` cubes each (`6 n^3` tets), edge `h`, placed with their
/// origins on a jittered lattice of spacing `0.7 n h` so neighbours overlap, and jittered by
/// `0.1 h`: the benchmark scene of Teschner's table.
pub fn overlapping_grids(bodies: usize, n: usize, h: f64, seed: u64) -> SceneBuilder {
    let mut s = SceneBuilder::new();
    let side = (bodies as f64).cbrt().ceil() as usize;
    let mut rng = Lcg::new(seed);
    for b in 0..bodies {
        let c = Vector3::new((b % side) as f64, ((b / side) % side) as f64, (b / (side * side)) as f64);
        let origin = c * 0.7 * n as f64 * h + rng.vec3(0.05 * n as f64 * h);
        s.add_cube_grid([n, n, n], origin, h);
    }
    s.jitter(0.1 * h, seed + 1);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The split `cube_grid` did itself before it took [`tet_box`]'s: the reference that the
    /// two give the same tets, in the same order.
    fn former_cube_grid(n: [usize; 3], origin: Vector3<f64>, h: f64) -> (Vec<Vector3<f64>>, Vec<[u32; 4]>) {
        let [nx, ny, nz] = n;
        let id = |i: usize, j: usize, k: usize| (i + (nx + 1) * (j + (ny + 1) * k)) as u32;
        let mut x = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
        for k in 0..=nz {
            for j in 0..=ny {
                for i in 0..=nx {
                    x.push(origin + Vector3::new(i as f64, j as f64, k as f64) * h);
                }
            }
        }
        const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
        let mut tets = Vec::with_capacity(6 * nx * ny * nz);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    for perm in PERMS {
                        let mut c = [i, j, k];
                        let mut t = [id(c[0], c[1], c[2]); 4];
                        for (s, &axis) in perm.iter().enumerate() {
                            c[axis] += 1;
                            t[s + 1] = id(c[0], c[1], c[2]);
                        }
                        let [a, b, cc, d] = t.map(|v| x[v as usize]);
                        if (b - a).cross(&(cc - a)).dot(&(d - a)) < 0.0 {
                            t.swap(2, 3);
                        }
                        tets.push(t);
                    }
                }
            }
        }
        (x, tets)
    }

    #[test]
    fn cube_grid_is_bit_identical_to_its_former_split() {
        let mut rng = Lcg::new(5);
        let mut cases = vec![
            ([1, 1, 1], Vector3::zeros(), 1.0),
            ([4, 4, 4], Vector3::new(-1.0, -1.0, -1.0), 0.5),
            ([2, 3, 2], Vector3::new(-0.37, 0.9, -0.41), 0.3),
            ([5, 5, 5], Vector3::new(0.1, 0.1, 0.1), 0.1),
            ([0, 2, 3], Vector3::new(1.0, 2.0, 3.0), 0.25),
            ([7, 1, 3], Vector3::new(1e3, -2e3, 5.0), 1e-3),
        ];
        for _ in 0..20 {
            let n = [0, 1, 2].map(|_| 1 + (rng.uniform() * 6.0) as usize);
            cases.push((n, rng.vec3(10.0), 0.01 + rng.uniform()));
        }
        for (n, origin, h) in cases {
            let (x, t) = cube_grid(n, origin, h);
            let (wx, wt) = former_cube_grid(n, origin, h);
            assert_eq!(t, wt, "{n:?} {origin} {h}");
            let bits =
                |x: &[Vector3<f64>]| x.iter().flat_map(|p| p.map(f64::to_bits).data.0[0]).collect::<Vec<_>>();
            assert_eq!(bits(&x), bits(&wx), "{n:?} {origin} {h}");
        }
    }

    #[test]
    fn kuhn_split_fills_the_cube_with_positive_tets() {
        let (x, t) = cube_grid([3, 2, 2], Vector3::new(1.0, -1.0, 0.5), 0.25);
        let vol: f64 = t
            .iter()
            .map(|t| {
                let [a, b, c, d] = t.map(|v| x[v as usize]);
                let v = (b - a).cross(&(c - a)).dot(&(d - a)) / 6.0;
                assert!(v > 0.0);
                v
            })
            .sum();
        assert!((vol - 12.0 * 0.25f64.powi(3)).abs() < 1e-14);
        // conforming: every interior face is shared by exactly two tets, and the boundary has
        // 2 triangles per boundary square
        let mut faces: Vec<[u32; 3]> = Vec::new();
        for t in &t {
            for k in 0..4 {
                let mut f = [t[(k + 1) % 4], t[(k + 2) % 4], t[(k + 3) % 4]];
                f.sort();
                faces.push(f);
            }
        }
        faces.sort();
        let mut boundary = 0;
        let mut i = 0;
        while i < faces.len() {
            let mut j = i;
            while j < faces.len() && faces[j] == faces[i] {
                j += 1;
            }
            assert!(j - i <= 2);
            boundary += usize::from(j - i == 1);
            i = j;
        }
        assert_eq!(boundary, 2 * 2 * (3 * 2 + 3 * 2 + 2 * 2));
    }
}
