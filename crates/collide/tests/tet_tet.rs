//! The separating-axis test against parry's GJK intersection test on random pairs away from
//! touching contact.

use hooke_collide::scenes::Lcg;
use hooke_collide::{sat_overlap, tets_intersect};
use nalgebra::Vector3;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::details::intersection_test_support_map_support_map;
use parry3d_f64::shape::SupportMap;

/// parry 0.31's `Tetrahedron` has no `SupportMap`: the support point of a tet is its vertex
/// farthest along the direction.
struct SupportTet([Vector; 4]);

impl SupportMap for SupportTet {
    fn local_support_point(&self, dir: Vector) -> Vector {
        let mut best = self.0[0];
        for p in &self.0[1..] {
            if p.dot(dir) > best.dot(dir) {
                best = *p;
            }
        }
        best
    }
}

fn glam(t: &[Vector3<f64>; 4]) -> SupportTet {
    SupportTet(t.map(|p| Vector::new(p.x, p.y, p.z)))
}

#[test]
fn sat_agrees_with_gjk_away_from_contact() {
    let mut rng = Lcg::new(2024);
    let (mut hits, mut misses, mut skipped) = (0, 0, 0);
    for i in 0..20_000 {
        let a = [rng.vec3(1.0), rng.vec3(1.0), rng.vec3(1.0), rng.vec3(1.0)];
        // offsets from overlapping to well apart; every 4th pair is small and thin
        let off = rng.vec3(1.0);
        let s = if i % 4 == 0 { 0.2 } else { 1.0 };
        let b = [rng.vec3(s) + off, rng.vec3(s) + off, rng.vec3(1.0) + off, rng.vec3(s) + off];
        let ov = sat_overlap(&a, &b);
        if ov.abs() < 1e-9 {
            skipped += 1;
            continue;
        }
        let gjk = intersection_test_support_map_support_map(&Pose::identity(), &glam(&a), &glam(&b));
        let sat = tets_intersect(&a, &b);
        assert_eq!(sat, ov > 0.0);
        assert_eq!(sat, gjk, "pair {i}: SAT overlap {ov}");
        if sat { hits += 1 } else { misses += 1 }
    }
    eprintln!("{hits} intersecting, {misses} disjoint, {skipped} near contact skipped");
    assert!(hits > 2000 && misses > 2000);
}
