//! The closest point of a triangle to a point: Ericson's exact regions (Real-Time Collision
//! Detection, 5.1.5). [`crate::mesh::winding::WindingNumber::closest`] searches a whole
//! surface with it.

use nalgebra::Vector3;

/// The point of triangle `t` closest to `p`.
pub fn closest_on_triangle(p: &Vector3<f64>, t: &[Vector3<f64>; 3]) -> Vector3<f64> {
    let [a, b, c] = t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes;

    #[test]
    fn closest_points_equal_brute_force() {
        let s = shapes::torus(1.0, 0.3, 24, 12).unwrap();
        let q = crate::mesh::winding::WindingNumber::new(&s);
        let mut z = 7u64;
        let mut rnd = || {
            z = z.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (z >> 11) as f64 / (1u64 << 53) as f64 * 3.0 - 1.5
        };
        for _ in 0..300 {
            let p = Vector3::new(rnd(), rnd(), rnd());
            let (c, d) = q.closest(&p);
            let brute = s
                .triangles
                .iter()
                .map(|t| (closest_on_triangle(&p, &t.map(|k| s.vertices[k as usize])) - p).norm())
                .fold(f64::INFINITY, f64::min);
            assert!((d - brute).abs() < 1e-12, "{d} vs {brute}");
            assert!(((c - p).norm() - d).abs() < 1e-12);
        }
    }

    #[test]
    fn closest_on_triangle_is_the_minimiser() {
        // every region of the triangle: against a dense sampling of it
        let t = [Vector3::new(0.0, 0.0, 0.0), Vector3::new(1.0, 0.2, 0.0), Vector3::new(0.3, 1.0, 0.4)];
        for p in [
            Vector3::new(-1.0, -1.0, 0.5),
            Vector3::new(2.0, 0.0, 0.1),
            Vector3::new(0.2, 2.0, 1.0),
            Vector3::new(0.5, -1.0, 0.0),
            Vector3::new(0.9, 0.9, 0.0),
            Vector3::new(-0.5, 0.5, 0.3),
            Vector3::new(0.4, 0.4, 1.0),
        ] {
            let c = closest_on_triangle(&p, &t);
            let mut best = f64::INFINITY;
            for i in 0..=200 {
                for j in 0..=(200 - i) {
                    let (u, v) = (i as f64 / 200.0, j as f64 / 200.0);
                    let q = t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v;
                    best = best.min((q - p).norm());
                }
            }
            assert!((c - p).norm() <= best + 1e-12 && (c - p).norm() > best - 1e-2, "{p}");
        }
    }
}
