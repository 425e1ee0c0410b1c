//! Detection as a whole: hash against brute force on jittered scenes, bit-identical results
//! on 1, 2 and 3 threads, and self-collision of a strip bent until its ends overlap.

use hooke_collide::hash::colliding_points_brute_force;
use hooke_collide::scenes::{SceneBuilder, cube_grid, overlapping_grids};
use hooke_collide::tet_tet::tet_pairs_brute_force;
use hooke_collide::{Config, SpatialHash, colliding_points, penetration, tet_pairs};
use nalgebra::Vector3;

#[test]
fn hash_equals_brute_force_on_jittered_scenes() {
    for (seed, jitter) in [(1, 0.0), (2, 0.2), (3, 0.35)] {
        let mut s = overlapping_grids(6, 3, 0.25, seed);
        s.jitter(jitter * 0.25, seed + 100);
        for self_collisions in [false, true] {
            let cfg = Config { self_collisions, ..Default::default() };
            let want = colliding_points_brute_force(&s.bodies(), &cfg).unwrap();
            assert!(want.len() > 20);
            assert_eq!(colliding_points(&s.bodies(), &cfg).unwrap(), want);
            // the reused table of a SpatialHash gives the same over several frames
            let mut hash = SpatialHash::new();
            for _ in 0..3 {
                assert_eq!(hash.detect(&s.bodies(), &cfg).unwrap(), want);
            }
        }
    }
}

#[test]
fn points_on_the_shared_faces_of_another_body_are_inside() {
    // Q's internal faces lie on the planes x, y, z in {0, 0.5, 1} and on the Kuhn diagonals;
    // P's vertices are put exactly on them (P = Q's grid, shifted by half a cell in y)
    let mut s = SceneBuilder::new();
    s.add_cube_grid([2, 2, 2], Vector3::zeros(), 0.5);
    let (_, base) = s.add_cube_grid([2, 1, 2], Vector3::new(0.0, 0.25, 0.0), 0.5);
    let cfg = Config::default();
    let got = colliding_points(&s.bodies(), &cfg).unwrap();
    assert_eq!(got, colliding_points_brute_force(&s.bodies(), &cfg).unwrap());
    // P's 18 vertices lie at y = 0.25 and 0.75 on Q's faces x, z in {0, 0.5, 1}: those on the
    // internal planes x = z = 0.5 are inside Q; those on Q's boundary (x or z in {0, 1}) are not
    let p_hits: Vec<u32> = got.iter().map(|h| h.vertex).filter(|&v| v >= base).collect();
    assert_eq!(p_hits, vec![base + 7, base + 10]);
}

#[test]
fn results_are_identical_on_any_thread_count() {
    let s = overlapping_grids(8, 5, 0.1, 9);
    let cfg = Config { self_collisions: true, ..Default::default() };
    let run = |k: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(k).build().unwrap().install(|| {
            (
                colliding_points(&s.bodies(), &cfg).unwrap(),
                tet_pairs(&s.bodies(), &cfg).unwrap(),
                penetration(&s.bodies(), &cfg).unwrap(),
            )
        })
    };
    let (h1, p1, c1) = run(1);
    assert!(h1.len() > 100 && p1.len() > 100 && c1.len() > 100);
    for k in [2, 3] {
        let (h, p, c) = run(k);
        let bits = |h: &[hooke_collide::PointHit]| {
            h.iter().map(|h| (h.vertex, h.tet, h.weights.map(f64::to_bits))).collect::<Vec<_>>()
        };
        assert_eq!(bits(&h), bits(&h1));
        assert_eq!(p, p1);
        assert_eq!(
            c.depths.iter().map(|d| d.to_bits()).collect::<Vec<_>>(),
            c1.depths.iter().map(|d| d.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(c, c1);
    }
}

/// A bar of `n x 1 x 1` cubes of edge 0.1 wrapped around the z axis at radius 1 through an
/// angle of `2 pi + 0.3`, drifting by 0.02 outward and along z per turn: its last 0.3 rad
/// overlap its first, with some vertices strictly inside it (not on its surface).
fn wrapped_strip() -> SceneBuilder {
    let n = 66;
    let (mut x, t) = cube_grid([n, 1, 1], Vector3::zeros(), 0.1);
    let angle = std::f64::consts::TAU + 0.3;
    let len = n as f64 * 0.1;
    for p in &mut x {
        let th = p.x / len * angle;
        let drift = 0.02 * th / std::f64::consts::TAU;
        let r = 1.0 + p.y + drift;
        *p = Vector3::new(r * th.cos(), r * th.sin(), p.z + drift);
    }
    let mut s = SceneBuilder::new();
    s.add_body(&x, &t);
    s
}

#[test]
fn a_wrapped_strip_collides_with_itself_only_with_self_collisions() {
    let s = wrapped_strip();
    let off = Config::default();
    let on = Config { self_collisions: true, ..Default::default() };
    assert!(colliding_points(&s.bodies(), &off).unwrap().is_empty());
    assert!(tet_pairs(&s.bodies(), &off).unwrap().is_empty());
    let hits = colliding_points(&s.bodies(), &on).unwrap();
    assert_eq!(hits, colliding_points_brute_force(&s.bodies(), &on).unwrap());
    assert!(!hits.is_empty());
    // every hit is a vertex of one end inside a tet of the other end
    let cubes = |v: u32| (v % 67) as f64; // vertex index -> position along the bar, in cubes
    for h in &hits {
        let tet_pos = cubes(s.tets[h.tet as usize][0]);
        let (a, b) = (cubes(h.vertex).min(tet_pos), cubes(h.vertex).max(tet_pos));
        assert!(a <= 4.0 && b >= 61.0, "vertex {} in tet {}", h.vertex, h.tet);
    }
    let pairs = tet_pairs(&s.bodies(), &on).unwrap();
    assert_eq!(pairs, tet_pairs_brute_force(&s.bodies(), &on).unwrap());
    assert!(!pairs.is_empty());
    let c = penetration(&s.bodies(), &on).unwrap();
    assert!(!c.is_empty() && c.depths.iter().all(|d| d.is_finite() && *d >= 0.0 && *d < 0.5));
}
