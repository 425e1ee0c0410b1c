//! Static obstacles against analytic distances, mesh validation messages, and the penalty's
//! gradient and Jacobian.

use hooke_collide::scenes::Lcg;
use hooke_collide::{Obstacle, StaticObstacles};
use hooke_core::ExternalForce;
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

/// Analytic signed distance of a box of half extents `h` centred at the origin (local frame).
fn box_sd(p: &Vector3<f64>, h: &Vector3<f64>) -> f64 {
    let q = p.abs() - h;
    q.sup(&Vector3::zeros()).norm() + q.max().min(0.0)
}

/// The 12 outward triangles of the box of half extents `h` (vertex `bx + 2 by + 4 bz`).
fn box_mesh(h: &Vector3<f64>) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    let x: Vec<_> = (0..8)
        .map(|i| {
            Vector3::new(
                if i & 1 == 0 { -h.x } else { h.x },
                if i & 2 == 0 { -h.y } else { h.y },
                if i & 4 == 0 { -h.z } else { h.z },
            )
        })
        .collect();
    let mut tris = Vec::new();
    for k in 0..3 {
        let (u, w) = ((k + 1) % 3, (k + 2) % 3);
        for s in [0u32, 1] {
            let id = |bu: u32, bw: u32| (s << k) | (bu << u) | (bw << w);
            let mut q = [id(0, 0), id(1, 0), id(1, 1), id(0, 1)];
            if s == 0 {
                q.reverse();
            }
            tris.push([q[0], q[1], q[2]]);
            tris.push([q[0], q[2], q[3]]);
        }
    }
    (x, tris)
}

#[test]
fn plane_and_sphere_distances_are_analytic() {
    let mut rng = Lcg::new(1);
    let plane = Obstacle::plane(Vector3::new(0.0, 1.0, 0.0), Vector3::new(0.0, 2.0, 0.0)).unwrap();
    let c = Vector3::new(0.5, -0.2, 0.1);
    let sphere = Obstacle::sphere(c, 0.7).unwrap();
    for _ in 0..1000 {
        let x = rng.vec3(2.0);
        let (sd, n) = plane.signed_distance(&x);
        assert!((sd - (x.y - 1.0)).abs() < 1e-15 && n == Vector3::y());
        let (sd, n) = sphere.signed_distance(&x);
        assert!((sd - ((x - c).norm() - 0.7)).abs() < 1e-14);
        assert!((n - (x - c).normalize()).norm() < 1e-14);
        for o in [&plane, &sphere] {
            let p = o.project(&x);
            let (sdp, _) = o.signed_distance(&p);
            assert!(sdp.abs() < 1e-12 || (sd >= 0.0 && p == x));
        }
    }
}

#[test]
fn box_and_box_mesh_distances_are_analytic() {
    let h = Vector3::new(1.0, 0.5, 0.75);
    let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::new(1.0, -2.0, 0.5)), 0.9);
    let centre = Vector3::new(0.3, 0.2, -0.1);
    let cuboid = Obstacle::cuboid(centre, h, rot).unwrap();
    let (xm, tm) = box_mesh(&h);
    let mesh = Obstacle::mesh(&xm, &tm).unwrap();
    let mut rng = Lcg::new(2);
    let (mut inside, mut outside) = (0, 0);
    for _ in 0..2000 {
        let local = rng.vec3(1.25);
        let want = box_sd(&local, &h);
        if want < 0.0 {
            inside += 1
        } else {
            outside += 1
        }
        let (sd, n) = mesh.signed_distance(&local);
        assert!((sd - want).abs() < 1e-12, "mesh at {local}: {sd} vs {want}");
        assert!((box_sd(&(local - n * sd), &h)).abs() < 1e-12, "mesh normal {n} at {local}");
        let x = rot * local + centre;
        let (sd, n) = cuboid.signed_distance(&x);
        assert!((sd - want).abs() < 1e-12, "box at {local}: {sd} vs {want}");
        assert!((n.norm() - 1.0).abs() < 1e-12);
        assert!(box_sd(&(rot.inverse() * (cuboid.project(&x) - centre)), &h).abs() < 1e-12 || want >= 0.0);
    }
    assert!(inside > 200 && outside > 200);
}

#[test]
fn meshes_that_are_open_or_misoriented_are_refused() {
    let h = Vector3::new(1.0, 1.0, 1.0);
    let (x, t) = box_mesh(&h);
    let e = Obstacle::mesh(&x, &t[1..]).unwrap_err().to_string();
    assert!(e.contains("has no opposite edge") && e.contains("not closed"), "{e}");
    let mut flipped = t.clone();
    flipped[3].swap(1, 2);
    let e = Obstacle::mesh(&x, &flipped).unwrap_err().to_string();
    assert!(e.contains("has the same direction in triangles"), "{e}");
    let inverted: Vec<[u32; 3]> = t.iter().map(|&[a, b, c]| [a, c, b]).collect();
    let e = Obstacle::mesh(&x, &inverted).unwrap_err().to_string();
    assert!(e.contains("signed volume of -8e0"), "{e}");
    let mut bad = t.clone();
    bad[0][0] = 99;
    assert!(Obstacle::mesh(&x, &bad).unwrap_err().to_string().contains("vertex 99 is out of range"));
    assert_eq!(
        Obstacle::sphere(Vector3::zeros(), 0.0).unwrap_err().to_string(),
        "invalid sphere radius: must be finite and > 0, got 0"
    );
}

#[test]
fn penalty_is_minus_the_energy_gradient_and_its_jacobian_matches() {
    let h = Vector3::new(1.0, 0.5, 0.75);
    let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::new(0.2, 1.0, 0.1)), 0.4);
    let obstacles = vec![
        Obstacle::plane(Vector3::new(0.0, -0.4, 0.0), Vector3::new(0.1, 1.0, 0.0)).unwrap(),
        Obstacle::cuboid(Vector3::new(0.0, 0.3, 0.0), h, rot).unwrap(),
    ];
    let (k, c) = (500.0, 3.0);
    let o = StaticObstacles::try_new(obstacles, k, c).unwrap();
    let mut rng = Lcg::new(4);
    let x: Vec<_> = (0..200).map(|_| rng.vec3(1.0)).collect();
    let v: Vec<_> = (0..200).map(|_| rng.vec3(1.0)).collect();
    let force = |x: &[Vector3<f64>], v: &[Vector3<f64>]| {
        let mut f = vec![Vector3::zeros(); x.len()];
        o.add_forces(x, v, &mut f);
        f
    };
    let zero = vec![Vector3::zeros(); x.len()];
    let f0 = force(&x, &zero);
    let mut kd = vec![Matrix3::zeros(); x.len()];
    let mut dd = vec![Matrix3::zeros(); x.len()];
    o.add_jacobian_diagonals(&x, &v, &mut kd, &mut dd);
    let eps = 1e-7;
    let mut checked = 0;
    for i in 0..x.len() {
        // stay away from the box's edges, where the normal turns and the blocks drop curvature
        let local = rot.inverse() * (x[i] - Vector3::new(0.0, 0.3, 0.0));
        let gaps = (local.abs() - h).map(|g| -g);
        let mut sorted = [gaps.x, gaps.y, gaps.z];
        sorted.sort_by(f64::total_cmp);
        if f0[i].norm() == 0.0 || sorted[1] - sorted[0] < 1e-3 {
            continue;
        }
        for a in 0..3 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[i][a] += eps;
            xm[i][a] -= eps;
            let g = (o.energy(&xp) - o.energy(&xm)) / (2.0 * eps);
            assert!((f0[i][a] + g).abs() < 1e-5, "{i} {a}: {} vs {}", f0[i][a], -g);
            let col = (force(&xp, &v)[i] - force(&xm, &v)[i]) / (2.0 * eps);
            let (mut vp, mut vm) = (v.clone(), v.clone());
            vp[i][a] += eps;
            vm[i][a] -= eps;
            let dcol = (force(&x, &vp)[i] - force(&x, &vm)[i]) / (2.0 * eps);
            for b in 0..3 {
                assert!((kd[i][(b, a)] - col[b]).abs() < 1e-4, "K {i}: {} vs {}", kd[i][(b, a)], col[b]);
                assert!((dd[i][(b, a)] - dcol[b]).abs() < 1e-4);
            }
        }
        checked += 1;
    }
    assert!(checked > 20, "{checked}");
}
