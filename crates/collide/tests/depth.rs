//! Heidelberger penetration depth against analytic distances: a box pushed into a larger box
//! (exact), a box pushed into a tet-meshed ball (within the mesh's approximation of the
//! sphere), and a body wholly inside another (unresolved).

use hooke_collide::scenes::{SceneBuilder, cube_grid};
use hooke_collide::{Config, penetration};
use nalgebra::Vector3;

/// Q = [-1, 1]^3 (4 x 4 x 4 cubes, body 0); P = 3 x 2 x 3 cubes of edge 0.3 whose bottom layer
/// lies `delta` below Q's top face y = 1, well inside that face's footprint.
fn box_into_box(delta: f64) -> SceneBuilder {
    let mut s = SceneBuilder::new();
    s.add_cube_grid([4, 4, 4], Vector3::new(-1.0, -1.0, -1.0), 0.5);
    s.add_cube_grid([2, 3, 2], Vector3::new(-0.37, 1.0 - delta, -0.41), 0.3);
    s
}

#[test]
fn box_pushed_into_a_box_gets_the_distance_to_the_face_plane() {
    // 0.1: one layer inside (border points only); 0.45 and 0.7: two and three layers inside,
    // the deeper ones reached by propagation
    for (delta, layers) in [(0.1, 1), (0.45, 2), (0.7, 3)] {
        let s = box_into_box(delta);
        let c = penetration(&s.bodies(), &Config::default()).unwrap();
        let rows: Vec<usize> = (0..c.len()).filter(|&i| c.bodies[i] == 0).collect();
        assert_eq!(rows.len(), 9 * layers, "delta {delta}");
        for i in rows {
            let p = s.positions[c.particles[i] as usize];
            assert_eq!(s.vertex_body[c.particles[i] as usize], 1);
            let want = 1.0 - p.y;
            assert!(
                (c.depths[i] - want).abs() < 1e-9,
                "delta {delta}: depth {} want {want} at {p}",
                c.depths[i]
            );
            assert!((c.directions[i] - Vector3::y()).norm() < 1e-9, "{}", c.directions[i]);
            // the recorded tet of Q contains the point with the recorded weights
            let t = s.tets[c.tets[i] as usize];
            let q: Vector3<f64> = (0..4).map(|k| s.positions[t[k] as usize] * c.weights[i][k]).sum();
            assert!((q - p).norm() < 1e-12);
            assert_eq!(s.tet_body[c.tets[i] as usize], 0);
        }
        assert!(c.unresolved.is_empty());
        // rows sorted by (particle, body)
        let keys: Vec<(u32, u32)> = c.particles.iter().copied().zip(c.bodies.iter().copied()).collect();
        assert!(keys.windows(2).all(|w| w[0] < w[1]));
    }
}

/// A ball of radius `r` at the origin: the cube grid of [-1, 1]^3 with `n` cubes per side,
/// mapped radially so that every cube shell `|x|_inf = s` lands on the sphere `|x| = r s`.
fn ball(n: usize, r: f64) -> (Vec<Vector3<f64>>, Vec<[u32; 4]>) {
    let (mut x, t) = cube_grid([n, n, n], Vector3::new(-1.0, -1.0, -1.0), 2.0 / n as f64);
    for p in &mut x {
        let (inf, two) = (p.amax(), p.norm());
        if two > 0.0 {
            *p *= r * inf / two;
        }
    }
    (x, t)
}

#[test]
fn box_pushed_into_a_ball_gets_the_distance_to_the_sphere() {
    // 12 cubes per side: the faces' sag under the sphere is below 0.004 at the top
    const TOL: f64 = 0.01;
    let (xq, tq) = ball(12, 1.0);
    for dir in [Vector3::y(), Vector3::new(1.0, 1.0, 0.3).normalize()] {
        let mut s = SceneBuilder::new();
        s.add_body(&xq, &tq);
        // P: 2 x 2 x 2 cubes of edge 0.1 centred on the axis `dir`, reaching 0.15 deep
        let (mut xp, tp) = cube_grid([2, 2, 2], Vector3::new(-0.1, -0.15, -0.1), 0.1);
        let rot = nalgebra::Rotation3::rotation_between(&Vector3::y(), &dir).unwrap();
        for p in &mut xp {
            *p = rot * (*p + Vector3::y());
        }
        s.add_body(&xp, &tp);
        let c = penetration(&s.bodies(), &Config::default()).unwrap();
        let rows: Vec<usize> = (0..c.len()).filter(|&i| c.bodies[i] == 0).collect();
        assert!(rows.len() >= 9, "{}", rows.len());
        let mut worst: f64 = 0.0;
        for i in rows {
            let p = s.positions[c.particles[i] as usize];
            let want = 1.0 - p.norm();
            worst = worst.max((c.depths[i] - want).abs());
            assert!((c.depths[i] - want).abs() < TOL, "depth {} want {want} at {p}", c.depths[i]);
            assert!((c.directions[i] - p.normalize()).norm() < 0.1, "{} at {p}", c.directions[i]);
        }
        eprintln!("ball, axis {dir}: worst depth error {worst:.2e}");
        assert!(worst > 0.0);
    }
}

#[test]
fn a_body_wholly_inside_another_is_unresolved() {
    let mut s = SceneBuilder::new();
    s.add_cube_grid([4, 4, 4], Vector3::new(-1.0, -1.0, -1.0), 0.5);
    let (_, base) = s.add_cube_grid([1, 1, 1], Vector3::new(0.1, 0.1, 0.1), 0.2);
    let c = penetration(&s.bodies(), &Config::default()).unwrap();
    let want: Vec<(u32, u32)> = (base..base + 8).map(|v| (v, 0)).collect();
    assert_eq!(c.unresolved, want);
    assert!(c.bodies.iter().all(|&b| b != 0));
}

#[test]
fn sparse_body_indices_work() {
    // bodies numbered 7 and 4_000_000_000: no table sized by the largest index
    let mut s = box_into_box(0.45);
    for b in s.tet_body.iter_mut().chain(s.vertex_body.iter_mut()) {
        *b = if *b == 0 { 4_000_000_000 } else { 7 };
    }
    let c = penetration(&s.bodies(), &Config::default()).unwrap();
    assert_eq!(c.bodies.iter().filter(|&&b| b == 4_000_000_000).count(), 18);
}
