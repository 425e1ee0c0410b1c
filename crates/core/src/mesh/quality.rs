//! Tet quality: dihedral angles and aspect ratios, and counts of poor elements.

use nalgebra::Vector3;

use crate::mesh::TetMesh;

/// Quality statistics of a tet mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quality {
    /// Number of tets.
    pub tets: usize,
    /// Smallest dihedral angle over all tets [degrees] (70.53 for a regular tet).
    pub min_dihedral: f64,
    /// Largest dihedral angle over all tets [degrees].
    pub max_dihedral: f64,
    /// Smallest aspect ratio: inradius x 3 / circumradius, 1 for a regular tet, 0 for a flat one.
    pub min_aspect: f64,
    /// Mean of that aspect ratio.
    pub mean_aspect: f64,
    /// Tets with a dihedral angle below 10 or above 170 degrees.
    pub poor: usize,
    /// Tets with zero or negative volume.
    pub inverted: usize,
}

/// The six dihedral angles of a tet [radians], at edges (01, 02, 03, 12, 13, 23).
pub fn dihedral_angles(p: &[Vector3<f64>; 4]) -> [f64; 6] {
    // Face k is opposite vertex k; its inward normal points towards vertex k.
    const OTHERS: [[usize; 3]; 4] = [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]];
    let normal = |k: usize| {
        let [a, b, c] = OTHERS[k];
        let n = (p[b] - p[a]).cross(&(p[c] - p[a]));
        let n = if n.dot(&(p[k] - p[a])) < 0.0 { -n } else { n };
        n.normalize()
    };
    let n: [Vector3<f64>; 4] = std::array::from_fn(normal);
    // The edge (i, j) is shared by the faces opposite the other two vertices (k, l); the interior
    // dihedral angle there is pi minus the angle between the inward normals.
    const OPPOSITE: [(usize, usize); 6] = [(2, 3), (1, 3), (1, 2), (0, 3), (0, 2), (0, 1)];
    OPPOSITE.map(|(k, l)| std::f64::consts::PI - n[k].dot(&n[l]).clamp(-1.0, 1.0).acos())
}

/// `3 r_in / r_circ`: 1 for a regular tet, 0 for a degenerate one.
pub fn aspect_ratio(p: &[Vector3<f64>; 4]) -> f64 {
    let (a, b, c) = (p[1] - p[0], p[2] - p[0], p[3] - p[0]);
    let v6 = a.dot(&b.cross(&c));
    if v6 <= 0.0 {
        return 0.0;
    }
    let area = |u: Vector3<f64>, v: Vector3<f64>| 0.5 * u.cross(&v).norm();
    let faces = area(a, b) + area(a, c) + area(b, c) + area(p[2] - p[1], p[3] - p[1]);
    let r_in = 3.0 * (v6 / 6.0) / faces;
    // Circumcentre relative to p0: solves 2 [a b c]^T o = (|a|^2, |b|^2, |c|^2).
    let o =
        (a.norm_squared() * b.cross(&c) + b.norm_squared() * c.cross(&a) + c.norm_squared() * a.cross(&b))
            / (2.0 * v6);
    3.0 * r_in / o.norm()
}

pub(crate) fn quality(mesh: &TetMesh) -> Quality {
    let mut q = Quality {
        tets: mesh.tets.len(),
        min_dihedral: f64::INFINITY,
        max_dihedral: f64::NEG_INFINITY,
        min_aspect: f64::INFINITY,
        mean_aspect: 0.0,
        poor: 0,
        inverted: 0,
    };
    if mesh.tets.is_empty() {
        return Quality {
            min_dihedral: f64::NAN,
            max_dihedral: f64::NAN,
            min_aspect: f64::NAN,
            mean_aspect: f64::NAN,
            ..q
        };
    }
    let mut sum = 0.0;
    for t in &mesh.tets {
        let p = t.map(|k| mesh.vertices[k as usize]);
        if crate::mesh::tet_volume6(&p[0], &p[1], &p[2], &p[3]) <= 0.0 {
            q.inverted += 1;
            q.min_aspect = 0.0;
            continue;
        }
        let angles = dihedral_angles(&p).map(f64::to_degrees);
        let (lo, hi) =
            angles.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &a| (l.min(a), h.max(a)));
        q.min_dihedral = q.min_dihedral.min(lo);
        q.max_dihedral = q.max_dihedral.max(hi);
        if lo < 10.0 || hi > 170.0 {
            q.poor += 1;
        }
        let r = aspect_ratio(&p);
        q.min_aspect = q.min_aspect.min(r);
        sum += r;
    }
    q.mean_aspect = sum / mesh.tets.len() as f64;
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_tet_has_the_textbook_angles_and_aspect_one() {
        let s = 1.0 / 2f64.sqrt();
        let p = [
            Vector3::new(1.0, 0.0, -s),
            Vector3::new(-1.0, 0.0, -s),
            Vector3::new(0.0, 1.0, s),
            Vector3::new(0.0, -1.0, s),
        ];
        let p = if crate::mesh::tet_volume6(&p[0], &p[1], &p[2], &p[3]) < 0.0 {
            [p[0], p[1], p[3], p[2]]
        } else {
            p
        };
        for a in dihedral_angles(&p) {
            assert!((a.to_degrees() - (1.0f64 / 3.0).acos().to_degrees()).abs() < 1e-9, "{}", a.to_degrees());
        }
        assert!((aspect_ratio(&p) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn corner_tet_has_right_angles_at_the_corner() {
        let p = [Vector3::zeros(), Vector3::x(), Vector3::y(), Vector3::z()];
        let a = dihedral_angles(&p).map(f64::to_degrees);
        // Edges 01, 02, 03 meet at the right-angled corner: 90 degrees each.
        for k in 0..3 {
            assert!((a[k] - 90.0).abs() < 1e-9, "{a:?}");
        }
        // Edges 12, 13, 23: acos(1/sqrt(3)) = 54.7356 degrees.
        for k in 3..6 {
            assert!((a[k] - (1.0 / 3f64.sqrt()).acos().to_degrees()).abs() < 1e-9, "{a:?}");
        }
        let r = aspect_ratio(&p);
        assert!(r > 0.0 && r < 1.0);
    }
}
