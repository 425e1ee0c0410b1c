//! Builders of common bodies on a [`ModelBuilder`]: cloth grids, ropes and soft bodies from
//! tet meshes (seed part 11).

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::mesh::{TetMesh, TriMesh, embed};
use crate::model::{Body, ModelBuilder};

/// A rectangular cloth in the plane `y = origin.y`: `rows x cols` particles, row `r`,
/// column `c` at `origin + (c w / (cols - 1), 0, r h / (rows - 1))`, particle index
/// `first + r cols + c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClothSpec {
    /// Particles along z (at least 2).
    pub rows: usize,
    /// Particles along x (at least 2).
    pub cols: usize,
    /// Extent (along x, along z) [m].
    pub size: [f64; 2],
    /// Corner of row 0, column 0 [m].
    pub origin: [f64; 3],
    /// Total mass [kg], spread evenly over the particles.
    pub mass: f64,
    /// Stiffness of every spring.
    pub stiffness: f64,
    /// Damping of every spring.
    pub damping: f64,
    /// Structural springs: to the right and below neighbour.
    pub structural: bool,
    /// Shear springs: both diagonals of every cell.
    pub shear: bool,
    /// Bend springs: to the second neighbour right and below.
    pub bend: bool,
    /// Stiffness of zero-length anchors to the rest pose (0: none).
    pub anchor_stiffness: f64,
}

impl Default for ClothSpec {
    fn default() -> Self {
        Self {
            rows: 32,
            cols: 32,
            size: [1.0, 1.0],
            origin: [0.0, 1.0, 0.0],
            mass: 1.0,
            stiffness: 1e3,
            damping: 0.1,
            structural: true,
            shear: true,
            bend: true,
            anchor_stiffness: 0.0,
        }
    }
}

impl ModelBuilder {
    /// Adds a cloth grid; returns its body (particles in row-major order, two triangles per
    /// cell, normals along +y).
    pub fn add_cloth(&mut self, spec: &ClothSpec) -> Result<Body> {
        let (rows, cols) = (spec.rows, spec.cols);
        let bad = |reason: String| Error::InvalidParameter { name: "cloth", reason };
        if rows < 2 || cols < 2 {
            return Err(bad(format!("rows and cols must be >= 2, got {rows} x {cols}")));
        }
        if rows.checked_mul(cols).is_none_or(|n| n > u32::MAX as usize / 2) {
            return Err(bad(format!("{rows} x {cols} particles is too many")));
        }
        if !spec.size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(bad(format!("size must be finite and > 0, got {:?}", spec.size)));
        }
        if !(spec.mass.is_finite() && spec.mass > 0.0) {
            return Err(bad(format!("mass must be finite and > 0, got {}", spec.mass)));
        }
        let n = rows * cols;
        let springs = [spec.structural, spec.shear, spec.bend].iter().filter(|&&on| on).count() * 2 * n;
        let anchors = if spec.anchor_stiffness > 0.0 { n } else { 0 };
        let what = || format!("a cloth of {rows} x {cols} particles");
        self.reserve(n, springs, anchors, what)?;
        let m = spec.mass / n as f64;
        let o = Vector3::new(spec.origin[0], spec.origin[1], spec.origin[2]);
        let first = self.particle_count();
        let mut particles = crate::memory::vec_with_capacity(n, what)?;
        for r in 0..rows {
            for c in 0..cols {
                let p = o + Vector3::new(
                    spec.size[0] * c as f64 / (cols - 1) as f64,
                    0.0,
                    spec.size[1] * r as f64 / (rows - 1) as f64,
                );
                particles.push(self.add_particle([p.x, p.y, p.z], m, [0.0; 3])? as u32);
            }
        }
        let id = |r: usize, c: usize| first + r * cols + c;
        let (k, kd) = (spec.stiffness, spec.damping);
        let spring = |b: &mut Self, i: usize, j: usize| b.add_spring(i, j, k, kd, None).map(|_| ());
        for r in 0..rows {
            for c in 0..cols {
                if spec.structural {
                    if c + 1 < cols {
                        spring(self, id(r, c), id(r, c + 1))?;
                    }
                    if r + 1 < rows {
                        spring(self, id(r, c), id(r + 1, c))?;
                    }
                }
                if spec.shear && r + 1 < rows && c + 1 < cols {
                    spring(self, id(r, c), id(r + 1, c + 1))?;
                    spring(self, id(r, c + 1), id(r + 1, c))?;
                }
                if spec.bend {
                    if c + 2 < cols {
                        spring(self, id(r, c), id(r, c + 2))?;
                    }
                    if r + 2 < rows {
                        spring(self, id(r, c), id(r + 2, c))?;
                    }
                }
            }
        }
        if spec.anchor_stiffness > 0.0 || spec.anchor_stiffness.is_nan() {
            for &p in &particles {
                self.add_anchor(p as usize, None, spec.anchor_stiffness, 0.0)?;
            }
        }
        let local = |r: usize, c: usize| (r * cols + c) as u32;
        let mut tris = crate::memory::vec_with_capacity(2 * (rows - 1) * (cols - 1), what)?;
        for r in 0..rows - 1 {
            for c in 0..cols - 1 {
                // x right, z down the rows: (x, z) counter-clockwise seen from +y is (c,r) -> (c,r+1) -> (c+1,r)
                tris.push([local(r, c), local(r + 1, c), local(r, c + 1)]);
                tris.push([local(r, c + 1), local(r + 1, c), local(r + 1, c + 1)]);
            }
        }
        let body = Body { particles, surface_triangles: tris, ..Body::default() };
        self.add_body(body.clone())?;
        Ok(body)
    }

    /// Adds a rope of `segments` springs from `start` to `end` (`segments + 1` particles of
    /// equal mass, `mass` in total); returns its body.
    pub fn add_rope(
        &mut self,
        start: [f64; 3],
        end: [f64; 3],
        segments: usize,
        mass: f64,
        stiffness: f64,
        damping: f64,
    ) -> Result<Body> {
        let bad = |reason: String| Error::InvalidParameter { name: "rope", reason };
        if segments == 0 {
            return Err(bad("segments must be >= 1".into()));
        }
        if !(mass.is_finite() && mass > 0.0) {
            return Err(bad(format!("mass must be finite and > 0, got {mass}")));
        }
        let Some(n) = segments.checked_add(1).filter(|&n| n <= u32::MAX as usize / 2) else {
            return Err(bad(format!("{segments} segments is too many")));
        };
        let what = || format!("a rope of {segments} segments");
        self.reserve(n, segments, 0, what)?;
        let (a, b) = (Vector3::from(start), Vector3::from(end));
        let m = mass / n as f64;
        let mut particles = crate::memory::vec_with_capacity(n, what)?;
        for k in 0..=segments {
            let p = a + (b - a) * (k as f64 / segments as f64);
            particles.push(self.add_particle([p.x, p.y, p.z], m, [0.0; 3])? as u32);
        }
        for w in particles.windows(2) {
            self.add_spring(w[0] as usize, w[1] as usize, stiffness, damping, None)?;
        }
        let body = Body { particles, ..Body::default() };
        self.add_body(body.clone())?;
        Ok(body)
    }

    /// Adds a soft body: every vertex of `tets` a particle, every unique edge a spring of
    /// `stiffness` [N/m] and `damping` [N s/m] at its rest length, each tet's mass
    /// `density x volume` [kg] spread evenly over its four vertices (mass lumping). With a
    /// `surface`, its vertices are embedded in the tets (barycentric anchoring) and the body's
    /// surface is that surface; without, it is the tet mesh's boundary.
    ///
    /// ```
    /// use hooke_core::ModelBuilder;
    /// use hooke_core::mesh::{shapes, tetrahedralize, Method, TetrahedralizeOptions};
    /// let s = shapes::sphere(0.5, 2).unwrap();
    /// let t = tetrahedralize(&s, &TetrahedralizeOptions { spacing: 0.2, method: Method::Bcc, seed: 0 }).unwrap();
    /// let mut b = ModelBuilder::new();
    /// let body = b.add_soft_body(&t, 1000.0, 1e4, 1.0, Some(&s)).unwrap();
    /// let m = b.build().unwrap();
    /// assert_eq!(m.springs().len(), t.edges().len());
    /// assert!((m.masses().iter().sum::<f64>() - 1000.0 * t.volume()).abs() < 1e-9);
    /// assert_eq!(body.surface_vertices(&m.initial_state().x).len(), s.vertices.len());
    /// ```
    pub fn add_soft_body(
        &mut self,
        tets: &TetMesh,
        density: f64,
        stiffness: f64,
        damping: f64,
        surface: Option<&TriMesh>,
    ) -> Result<Body> {
        if !(density.is_finite() && density > 0.0) {
            return Err(Error::InvalidParameter {
                name: "density",
                reason: format!("must be finite and > 0, got {density}"),
            });
        }
        if tets.tets.is_empty() {
            return Err(Error::InvalidParameter {
                name: "soft body",
                reason: "the tet mesh has no tets".into(),
            });
        }
        let masses = tets.lumped_masses(density);
        if let Some(v) = masses.iter().position(|&m| m <= 0.0) {
            return Err(Error::InvalidParameter {
                name: "soft body",
                reason: format!("vertex {v} of the tet mesh belongs to no tet (it would have no mass)"),
            });
        }
        let embedding = surface.map(|s| embed(&s.vertices, tets)).transpose()?;
        let first = self.particle_count();
        let mut particles = Vec::with_capacity(tets.vertices.len());
        for (x, &m) in tets.vertices.iter().zip(&masses) {
            particles.push(self.add_particle([x.x, x.y, x.z], m, [0.0; 3])? as u32);
        }
        for [a, b] in tets.edges() {
            self.add_spring(first + a as usize, first + b as usize, stiffness, damping, None)?;
        }
        let surface_triangles = match surface {
            Some(s) => s.triangles.clone(),
            None => tets.boundary_faces().into_iter().map(|(f, _)| f).collect(),
        };
        let body = Body { particles, surface_triangles, tets: tets.tets.clone(), embedding };
        self.add_body(body.clone())?;
        Ok(body)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cloth_has_the_expected_springs() {
        let (r, c) = (5, 7);
        for (structural, shear, bend) in
            [(true, true, true), (true, false, false), (false, true, false), (false, false, true)]
        {
            let mut b = ModelBuilder::new();
            let spec = ClothSpec { rows: r, cols: c, structural, shear, bend, ..Default::default() };
            let body = b.add_cloth(&spec).unwrap();
            let expect = structural as usize * (r * (c - 1) + (r - 1) * c)
                + shear as usize * 2 * (r - 1) * (c - 1)
                + bend as usize * (r * (c - 2) + (r - 2) * c);
            assert_eq!(b.spring_count(), expect);
            assert_eq!(body.particles.len(), r * c);
            assert_eq!(body.surface_triangles.len(), 2 * (r - 1) * (c - 1));
            let m = b.build().unwrap();
            assert!((m.masses().iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn cloth_triangles_face_up() {
        let mut b = ModelBuilder::new();
        let body = b.add_cloth(&ClothSpec { rows: 3, cols: 4, ..Default::default() }).unwrap();
        for t in &body.surface_triangles {
            let p: Vec<_> =
                t.iter().map(|&k| b.position(body.particles[k as usize] as usize).unwrap()).collect();
            let n = (p[1] - p[0]).cross(&(p[2] - p[0]));
            assert!(n.y > 0.0 && n.x == 0.0 && n.z == 0.0, "{n}");
        }
    }

    #[test]
    fn rope_is_a_chain() {
        let mut b = ModelBuilder::new();
        let body = b.add_rope([0.0; 3], [2.0, 0.0, 0.0], 4, 1.0, 10.0, 0.0).unwrap();
        assert_eq!(body.particles.len(), 5);
        let m = b.build().unwrap();
        assert_eq!(m.spring_count(), 4);
        assert!(m.springs().rest_length.iter().all(|&l| (l - 0.5).abs() < 1e-15));
        assert_eq!(
            b.add_rope([0.0; 3], [1.0; 3], 0, 1.0, 1.0, 0.0).unwrap_err().to_string(),
            "invalid rope: segments must be >= 1"
        );
    }
}
