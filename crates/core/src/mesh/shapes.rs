//! Procedural closed surfaces centred at the origin, outward by the right-hand rule.
//!
//! ```
//! use hooke_core::mesh::shapes;
//! let s = shapes::sphere(0.5, 3).unwrap();
//! assert_eq!(s.boundary_edge_count(), 0);
//! let v = 4.0 / 3.0 * std::f64::consts::PI * 0.125;
//! assert!((s.signed_volume() - v).abs() < 0.02 * v);
//! ```

use std::collections::HashMap;
use std::f64::consts::PI;

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::mesh::{TetMesh, TriMesh, tet_volume6};

fn positive(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter { name, reason: format!("must be finite and > 0, got {value}") })
    }
}

/// An axis-aligned box of extents `size` [m] (8 vertices, 12 triangles).
pub fn cuboid(size: [f64; 3]) -> Result<TriMesh> {
    for s in size {
        positive("box size", s)?;
    }
    let h = Vector3::from(size) / 2.0;
    let vertices = (0..8)
        .map(|k| {
            Vector3::new(
                if k & 1 == 0 { -h.x } else { h.x },
                if k & 2 == 0 { -h.y } else { h.y },
                if k & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    // Two triangles per face, counter-clockwise seen from outside.
    let triangles = vec![
        [0, 4, 6],
        [0, 6, 2], // -x
        [1, 3, 7],
        [1, 7, 5], // +x
        [0, 1, 5],
        [0, 5, 4], // -y
        [2, 6, 7],
        [2, 7, 3], // +y
        [0, 2, 3],
        [0, 3, 1], // -z
        [4, 5, 7],
        [4, 7, 6], // +z
    ];
    TriMesh::try_new(vertices, triangles)
}

/// An icosphere of `radius` [m]: an icosahedron whose triangles are split in four
/// `subdivisions` times, vertices pushed onto the sphere (`10 * 4^s + 2` vertices).
pub fn sphere(radius: f64, subdivisions: u32) -> Result<TriMesh> {
    positive("sphere radius", radius)?;
    if subdivisions > 8 {
        return Err(Error::InvalidParameter {
            name: "subdivisions",
            reason: format!("must be <= 8 (655362 vertices), got {subdivisions}"),
        });
    }
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut vertices: Vec<Vector3<f64>> = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ]
    .iter()
    .map(|p| Vector3::from(*p).normalize())
    .collect();
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid = HashMap::<(u32, u32), u32>::new();
        let mut midpoint = |a: u32, b: u32, vertices: &mut Vec<Vector3<f64>>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                vertices.push(((vertices[a as usize] + vertices[b as usize]) / 2.0).normalize());
                (vertices.len() - 1) as u32
            })
        };
        let mut next = Vec::with_capacity(triangles.len() * 4);
        for [a, b, c] in triangles {
            let (ab, bc, ca) =
                (midpoint(a, b, &mut vertices), midpoint(b, c, &mut vertices), midpoint(c, a, &mut vertices));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    for v in &mut vertices {
        *v *= radius;
    }
    TriMesh::try_new(vertices, triangles)
}

/// A torus around the y axis: tube centre at distance `major` [m], tube radius `minor` [m],
/// `segments` around y and `sides` around the tube.
pub fn torus(major: f64, minor: f64, segments: u32, sides: u32) -> Result<TriMesh> {
    positive("torus major radius", major)?;
    positive("torus minor radius", minor)?;
    if minor >= major {
        return Err(Error::InvalidParameter {
            name: "torus minor radius",
            reason: format!("must be < the major radius {major}, got {minor}"),
        });
    }
    if segments < 3 || sides < 3 {
        return Err(Error::InvalidParameter {
            name: "torus segments",
            reason: format!("segments and sides must be >= 3, got {segments} and {sides}"),
        });
    }
    let (n, m) = (segments as usize, sides as usize);
    let what = || format!("a torus of {segments} x {sides} vertices");
    // the vertices and twice as many triangles, and the copy TriMesh::try_new checks
    crate::memory::check(2 * (n * m) as u128 * (24 + 2 * 12), what)?;
    let mut vertices = crate::memory::vec_with_capacity(n * m, what)?;
    for i in 0..n {
        let u = 2.0 * PI * i as f64 / n as f64;
        for j in 0..m {
            let w = 2.0 * PI * j as f64 / m as f64;
            let r = major + minor * w.cos();
            vertices.push(Vector3::new(r * u.cos(), minor * w.sin(), -r * u.sin()));
        }
    }
    let id = |i: usize, j: usize| ((i % n) * m + (j % m)) as u32;
    let mut triangles = crate::memory::vec_with_capacity(2 * n * m, what)?;
    for i in 0..n {
        for j in 0..m {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    let mesh = TriMesh::try_new(vertices, triangles)?;
    Ok(outward(mesh))
}

/// A capsule along the y axis: a cylinder of `radius` [m] and `length` [m] between two
/// hemispherical caps (total height `length + 2 radius`), `segments` around y and `rings` per cap.
pub fn capsule(radius: f64, length: f64, segments: u32, rings: u32) -> Result<TriMesh> {
    positive("capsule radius", radius)?;
    if !(length.is_finite() && length >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "capsule length",
            reason: format!("must be finite and >= 0, got {length}"),
        });
    }
    if segments < 3 || rings < 1 {
        return Err(Error::InvalidParameter {
            name: "capsule segments",
            reason: format!("segments must be >= 3 and rings >= 1, got {segments} and {rings}"),
        });
    }
    let (n, r) = (segments as usize, rings as usize);
    crate::memory::check(2 * (n * (2 * r + 1)) as u128 * (24 + 2 * 12), || {
        format!("a capsule of {segments} segments and {rings} rings")
    })?;
    // Latitude rows from the top pole to the bottom pole: r rows in the top cap (after the pole),
    // r rows in the bottom cap; with length > 0 the equators of both caps are distinct rows.
    let mut rows: Vec<(f64, f64)> = Vec::new(); // (ring radius, y)
    for k in 1..=r {
        let phi = PI / 2.0 * k as f64 / r as f64; // from the pole
        rows.push((radius * phi.sin(), length / 2.0 + radius * phi.cos()));
    }
    let first_bottom = if length > 0.0 { 0 } else { 1 };
    for k in first_bottom..r {
        let phi = PI / 2.0 * k as f64 / r as f64; // from the equator down
        rows.push((radius * phi.cos(), -length / 2.0 - radius * phi.sin()));
    }
    let mut vertices = vec![Vector3::new(0.0, length / 2.0 + radius, 0.0)];
    for &(rr, y) in &rows {
        for j in 0..n {
            let u = 2.0 * PI * j as f64 / n as f64;
            vertices.push(Vector3::new(rr * u.cos(), y, -rr * u.sin()));
        }
    }
    vertices.push(Vector3::new(0.0, -length / 2.0 - radius, 0.0));
    let bottom = (vertices.len() - 1) as u32;
    let id = |row: usize, j: usize| (1 + row * n + j % n) as u32;
    let mut triangles = Vec::new();
    for j in 0..n {
        triangles.push([0, id(0, j), id(0, j + 1)]);
    }
    for row in 0..rows.len() - 1 {
        for j in 0..n {
            let (a, b, c, d) = (id(row, j), id(row + 1, j), id(row + 1, j + 1), id(row, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    let last = rows.len() - 1;
    for j in 0..n {
        triangles.push([bottom, id(last, j + 1), id(last, j)]);
    }
    let mesh = TriMesh::try_new(vertices, triangles)?;
    Ok(outward(mesh))
}

/// A box of extents `size` [m] centred at the origin, filled with a conforming grid of
/// `divisions` cubes per axis, each split into six tets along its main diagonal (the
/// Freudenthal split: neighbouring cubes share their faces' triangulations). Unlike a
/// tetrahedralised surface, its boundary is exactly the box's faces, so contact normals on it
/// are exact.
///
/// ```
/// let t = hooke_core::mesh::shapes::tet_box([1.0, 2.0, 3.0], [2, 2, 3]).unwrap();
/// assert_eq!((t.vertices.len(), t.tets.len()), (3 * 3 * 4, 6 * 12));
/// assert!((t.volume() - 6.0).abs() < 1e-12);
/// ```
pub fn tet_box(size: [f64; 3], divisions: [usize; 3]) -> Result<TetMesh> {
    for s in size {
        positive("box size", s)?;
    }
    if divisions.contains(&0) || divisions.iter().product::<usize>() > 10_000_000 {
        return Err(Error::InvalidParameter {
            name: "divisions",
            reason: format!("each must be >= 1 and their product <= 1e7, got {divisions:?}"),
        });
    }
    let [nx, ny, nz] = divisions;
    let cell = Vector3::new(size[0] / nx as f64, size[1] / ny as f64, size[2] / nz as f64);
    let lo = -Vector3::from(size) / 2.0;
    let id = |c: [usize; 3]| (c[0] + (nx + 1) * (c[1] + (ny + 1) * c[2])) as u32;
    let mut vertices = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                vertices.push(lo + cell.component_mul(&Vector3::new(i as f64, j as f64, k as f64)));
            }
        }
    }
    // one tet per monotone path from corner (0,0,0) to (1,1,1) of the cube: 3! = 6 of them
    const ORDERS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    let mut tets = Vec::with_capacity(6 * nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                for order in ORDERS {
                    let mut c = [i, j, k];
                    let mut t = [id(c); 4];
                    for (step, &axis) in order.iter().enumerate() {
                        c[axis] += 1;
                        t[step + 1] = id(c);
                    }
                    let q = t.map(|v| vertices[v as usize]);
                    if tet_volume6(&q[0], &q[1], &q[2], &q[3]) < 0.0 {
                        t.swap(2, 3);
                    }
                    tets.push(t);
                }
            }
        }
    }
    Ok(TetMesh::from_parts_unchecked(vertices, tets))
}

/// Flips every triangle if the surface encloses a negative volume.
fn outward(mut mesh: TriMesh) -> TriMesh {
    if mesh.signed_volume() < 0.0 {
        for t in &mut mesh.triangles {
            t.swap(1, 2);
        }
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_closed_outward(m: &TriMesh, volume: f64, rel: f64) {
        assert_eq!(m.boundary_edge_count(), 0);
        // every edge used once in each direction: closed and consistently oriented
        let mut directed = std::collections::HashSet::new();
        for t in &m.triangles {
            for k in 0..3 {
                assert!(directed.insert((t[k], t[(k + 1) % 3])), "edge used twice in one direction");
            }
        }
        let v = m.signed_volume();
        assert!((v - volume).abs() <= rel * volume, "volume {v} vs {volume}");
        let (lo, hi) = m.bounds().unwrap();
        assert!(((lo + hi) / 2.0).norm() < 1e-12, "centred at the origin");
    }

    #[test]
    fn shapes_are_closed_outward_and_have_their_volumes() {
        check_closed_outward(&cuboid([1.0, 2.0, 3.0]).unwrap(), 6.0, 1e-14);
        check_closed_outward(&sphere(0.5, 4).unwrap(), 4.0 / 3.0 * PI * 0.125, 5e-3);
        check_closed_outward(&torus(1.0, 0.25, 96, 48).unwrap(), 2.0 * PI * PI * 1.0 * 0.0625, 5e-3);
        let (r, l) = (0.3, 1.0);
        check_closed_outward(
            &capsule(r, l, 96, 24).unwrap(),
            PI * r * r * l + 4.0 / 3.0 * PI * r * r * r,
            5e-3,
        );
        check_closed_outward(&capsule(r, 0.0, 64, 16).unwrap(), 4.0 / 3.0 * PI * r * r * r, 5e-3);
        assert_eq!(sphere(1.0, 2).unwrap().vertices.len(), 162);
    }

    #[test]
    fn tet_box_is_conforming_and_its_boundary_is_the_box() {
        let t = tet_box([0.4, 0.2, 0.6], [2, 1, 3]).unwrap();
        assert!(t.volumes().iter().all(|&v| v > 0.0));
        assert!((t.volume() - 0.048).abs() < 1e-15);
        // a closed boundary of 2 triangles per outer cube face, every one on a face of the box
        let faces = t.boundary_faces();
        assert_eq!(faces.len(), 2 * 2 * (2 + 3 + 2 * 3));
        for (f, _) in &faces {
            let p = f.map(|k| t.vertices[k as usize]);
            let on_face = (0..3).any(|a| {
                let h = [0.2, 0.1, 0.3][a];
                p.iter().all(|q| (q[a] - h).abs() < 1e-12) || p.iter().all(|q| (q[a] + h).abs() < 1e-12)
            });
            assert!(on_face, "{p:?}");
        }
        assert!(tet_box([1.0, 1.0, 1.0], [0, 1, 1]).is_err());
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = sphere(-1.0, 2).unwrap_err().to_string();
        assert!(e.contains("sphere radius") && e.contains("-1"), "{e}");
        let e = torus(1.0, 2.0, 8, 8).unwrap_err().to_string();
        assert!(e.contains("minor"), "{e}");
        assert!(cuboid([1.0, 0.0, 1.0]).is_err());
        assert!(capsule(0.1, 1.0, 2, 3).is_err());
    }
}
