//! ContactForces: momentum conservation, Jacobian blocks against finite differences, energy
//! gradient, and the model check of begin_step.

use hooke_collide::scenes::{Lcg, SceneBuilder, overlapping_grids};
use hooke_collide::{ContactForces, ContactParams};
use hooke_core::{ExternalForce, ModelBuilder};
use nalgebra::{Matrix3, Vector3};

fn forces_for(s: &SceneBuilder, k: f64, c: f64) -> ContactForces {
    let params = ContactParams { stiffness: k, damping: c, ..Default::default() };
    ContactForces::try_new(s.tets.clone(), s.tet_body.clone(), s.vertex_body.clone(), params).unwrap()
}

fn total_force(f: &ContactForces, x: &[Vector3<f64>], v: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let mut out = vec![Vector3::zeros(); x.len()];
    f.add_forces(x, v, &mut out);
    out
}

#[test]
fn contact_forces_conserve_momentum() {
    for seed in 0..3 {
        let s = overlapping_grids(4, 3, 0.2, seed);
        let mut f = forces_for(&s, 1e3, 5.0);
        f.detect(&s.positions).unwrap();
        assert!(f.stats().contacts > 10, "{}", f.stats().contacts);
        let mut rng = Lcg::new(seed + 10);
        let x: Vec<_> = s.positions.iter().map(|p| p + rng.vec3(0.01)).collect();
        let v: Vec<_> = s.positions.iter().map(|_| rng.vec3(1.0)).collect();
        let out = total_force(&f, &x, &v);
        let sum: Vector3<f64> = out.iter().sum();
        let scale: f64 = out.iter().map(|g| g.norm()).sum();
        assert!(scale > 0.0);
        assert!(sum.norm() <= 1e-12 * scale, "{sum} vs {scale}");
    }
}

#[test]
fn jacobian_diagonal_blocks_match_finite_differences() {
    let s = overlapping_grids(3, 3, 0.2, 7);
    let (kc, cc) = (2e3, 7.0);
    let mut f = forces_for(&s, kc, cc);
    f.detect(&s.positions).unwrap();
    let c = f.contacts();
    // vertices touched only by contacts well inside (d > 1e-4), so a 1e-7 step keeps every d > 0
    let n = s.positions.len();
    let mut shallow = vec![false; n];
    let mut touched = vec![false; n];
    for i in 0..c.len() {
        let mut vs = s.tets[c.tets[i] as usize].to_vec();
        vs.push(c.particles[i]);
        for v in vs {
            touched[v as usize] = true;
            shallow[v as usize] |= c.depths[i] < 1e-4;
        }
    }
    let x = s.positions.clone();
    let mut rng = Lcg::new(1);
    let v: Vec<_> = x.iter().map(|_| rng.vec3(0.5)).collect();
    let mut kd = vec![Matrix3::zeros(); n];
    let mut dd = vec![Matrix3::zeros(); n];
    f.add_jacobian_diagonals(&x, &v, &mut kd, &mut dd);
    let h = 1e-7;
    let mut checked = 0;
    for p in (0..n).filter(|&p| touched[p] && !shallow[p]) {
        for a in 0..3 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[p][a] += h;
            xm[p][a] -= h;
            let col = (total_force(&f, &xp, &v)[p] - total_force(&f, &xm, &v)[p]) / (2.0 * h);
            let (mut vp, mut vm) = (v.clone(), v.clone());
            vp[p][a] += h;
            vm[p][a] -= h;
            let dcol = (total_force(&f, &x, &vp)[p] - total_force(&f, &x, &vm)[p]) / (2.0 * h);
            for b in 0..3 {
                assert!(
                    (kd[p][(b, a)] - col[b]).abs() < 1e-6 * kc,
                    "K {p} ({b},{a}): {} vs {}",
                    kd[p][(b, a)],
                    col[b]
                );
                assert!(
                    (dd[p][(b, a)] - dcol[b]).abs() < 1e-4,
                    "D {p} ({b},{a}): {} vs {}",
                    dd[p][(b, a)],
                    dcol[b]
                );
            }
        }
        // -K and -D are positive semidefinite
        assert!(kd[p].symmetric_eigenvalues().iter().all(|&e| e <= 1e-9));
        checked += 1;
    }
    assert!(checked > 10, "{checked}");
}

#[test]
fn diagonal_blocks_plus_coupling_product_are_the_directional_derivative() {
    let s = overlapping_grids(3, 3, 0.2, 11);
    let (kc, cc) = (2e3, 7.0);
    let mut f = forces_for(&s, kc, cc);
    f.detect(&s.positions).unwrap();
    assert!(f.couples());
    let c = f.contacts();
    // move only vertices that no shallow contact (d < 1e-4) touches, so that no depth changes sign
    let n = s.positions.len();
    let mut shallow = vec![false; n];
    for i in 0..c.len() {
        if c.depths[i] < 1e-4 {
            shallow[c.particles[i] as usize] = true;
            for &v in &s.tets[c.tets[i] as usize] {
                shallow[v as usize] = true;
            }
        }
    }
    let x = s.positions.clone();
    let mut rng = Lcg::new(5);
    let v: Vec<_> = x.iter().map(|_| rng.vec3(0.5)).collect();
    let y: Vec<_> = (0..n).map(|p| if shallow[p] { Vector3::zeros() } else { rng.vec3(1.0) }).collect();
    let (mut kd, mut dd) = (vec![Matrix3::zeros(); n], vec![Matrix3::zeros(); n]);
    f.add_jacobian_diagonals(&x, &v, &mut kd, &mut dd);
    let (mut ky, mut dy) = (vec![Vector3::zeros(); n], vec![Vector3::zeros(); n]);
    f.add_coupling_product(&x, &v, &y, &mut ky, &mut dy);
    let h = 1e-7;
    let shift = |a: &[Vector3<f64>], t: f64| a.iter().zip(&y).map(|(a, y)| a + y * t).collect::<Vec<_>>();
    let (fxp, fxm) = (total_force(&f, &shift(&x, h), &v), total_force(&f, &shift(&x, -h), &v));
    let (fvp, fvm) = (total_force(&f, &x, &shift(&v, h)), total_force(&f, &x, &shift(&v, -h)));
    let mut coupled = 0;
    for p in 0..n {
        let k_y = kd[p] * y[p] + ky[p];
        let d_y = dd[p] * y[p] + dy[p];
        let fd_k = (fxp[p] - fxm[p]) / (2.0 * h);
        let fd_d = (fvp[p] - fvm[p]) / (2.0 * h);
        assert!((k_y - fd_k).norm() < 1e-6 * kc, "K y at {p}: {k_y:?} vs {fd_k:?}");
        assert!((d_y - fd_d).norm() < 1e-4, "D y at {p}: {d_y:?} vs {fd_d:?}");
        coupled += (ky[p].norm() > 1e-6) as usize;
    }
    assert!(coupled > 10, "{coupled}");
}

#[test]
fn elastic_force_is_minus_the_energy_gradient() {
    let s = overlapping_grids(3, 3, 0.2, 3);
    let mut f = forces_for(&s, 1e3, 0.0);
    f.detect(&s.positions).unwrap();
    let x = s.positions.clone();
    let v = vec![Vector3::zeros(); x.len()];
    let out = total_force(&f, &x, &v);
    assert!(f.energy(&x) > 0.0);
    let h = 1e-7;
    let mut checked = 0;
    for p in (0..x.len()).filter(|&p| out[p].norm() > 1e-3).take(20) {
        for a in 0..3 {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[p][a] += h;
            xm[p][a] -= h;
            let g = (f.energy(&xp) - f.energy(&xm)) / (2.0 * h);
            assert!((out[p][a] + g).abs() < 1e-5 * (1.0 + out[p].norm()), "{p} {a}: {} vs {}", out[p][a], -g);
        }
        checked += 1;
    }
    assert!(checked > 5);
}

#[test]
fn begin_step_checks_the_model_and_reports_stats() {
    let mut s = SceneBuilder::new();
    s.add_cube_grid([2, 2, 2], Vector3::zeros(), 0.5);
    s.add_cube_grid([1, 1, 1], Vector3::new(0.3, 0.8, 0.3), 0.4);
    let mut f = forces_for(&s, 1e3, 1.0);
    let mut b = ModelBuilder::new();
    for p in &s.positions {
        b.add_particle([p.x, p.y, p.z], 1.0, [0.0; 3]).unwrap();
    }
    let model = b.build().unwrap();
    let v = vec![Vector3::zeros(); s.positions.len()];
    f.begin_step(&model, &s.positions, &v).unwrap();
    assert_eq!(f.stats().contacts as usize, f.contacts().len());
    assert!(f.stats().contacts > 0 && f.stats().seconds > 0.0);
    // a model with another particle count is refused with the counts in the message
    b.add_particle([9.0, 9.0, 9.0], 1.0, [0.0; 3]).unwrap();
    let bigger = b.build().unwrap();
    let e = f.begin_step(&bigger, &s.positions, &v).unwrap_err();
    assert!(e.to_string().contains("expected 36 rows, got 35"), "{e}");
    let bad = ContactParams { stiffness: -1.0, ..Default::default() };
    let e =
        ContactForces::try_new(s.tets.clone(), s.tet_body.clone(), s.vertex_body.clone(), bad).unwrap_err();
    assert_eq!(e.to_string(), "invalid contact stiffness: must be finite and >= 0, got -1");
}

#[test]
fn a_free_two_body_push_out_separates_and_conserves_momentum() {
    // P's bottom layer 0.1 inside Q's top; unit masses, contact forces only, symplectic
    // Euler with detection every step
    let mut s = SceneBuilder::new();
    s.add_cube_grid([4, 4, 4], Vector3::new(-1.0, -1.0, -1.0), 0.5);
    s.add_cube_grid([2, 2, 2], Vector3::new(-0.37, 0.9, -0.41), 0.3);
    let mut f = forces_for(&s, 1e3, 5.0);
    let mut x = s.positions.clone();
    let mut v = vec![Vector3::zeros(); x.len()];
    // deepest point of P in Q (body 0)
    let deepest = |f: &ContactForces| {
        let c = f.contacts();
        (0..c.len()).filter(|&i| c.bodies[i] == 0).map(|i| c.depths[i]).fold(0.0, f64::max)
    };
    f.detect(&x).unwrap();
    let d0 = deepest(&f);
    assert!((d0 - 0.1).abs() < 1e-9, "{d0}");
    let dt = 1e-3;
    for _ in 0..300 {
        f.detect(&x).unwrap();
        let force = total_force(&f, &x, &v);
        for i in 0..x.len() {
            v[i] += force[i] * dt;
            x[i] += v[i] * dt;
        }
    }
    f.detect(&x).unwrap();
    assert!(deepest(&f) < 0.2 * d0, "still {} deep", deepest(&f));
    let p: Vector3<f64> = v.iter().sum();
    let scale: f64 = v.iter().map(|v| v.norm()).sum();
    assert!(scale > 1.0 && p.norm() < 1e-10 * scale, "{p} vs {scale}");
}

fn with_friction(s: &SceneBuilder, k: f64, c: f64, mu: f64) -> ContactForces {
    let params = ContactParams { stiffness: k, damping: c, friction: mu, ..Default::default() };
    ContactForces::try_new(s.tets.clone(), s.tet_body.clone(), s.vertex_body.clone(), params).unwrap()
}

#[test]
fn friction_conserves_momentum_and_only_dissipates() {
    for seed in 0..3 {
        let s = overlapping_grids(4, 3, 0.2, seed);
        let (mut rough, mut smooth) = (with_friction(&s, 1e3, 5.0, 0.6), with_friction(&s, 1e3, 5.0, 0.0));
        rough.detect(&s.positions).unwrap();
        smooth.detect(&s.positions).unwrap();
        let mut rng = Lcg::new(seed + 20);
        let x: Vec<_> = s.positions.iter().map(|p| p + rng.vec3(0.01)).collect();
        let v: Vec<_> = s.positions.iter().map(|_| rng.vec3(1.0)).collect();
        let (fr, fs) = (total_force(&rough, &x, &v), total_force(&smooth, &x, &v));
        let sum: Vector3<f64> = fr.iter().sum();
        let scale: f64 = fr.iter().map(|g| g.norm()).sum();
        assert!(sum.norm() <= 1e-12 * scale, "{sum} vs {scale}");
        // the friction forces' power is negative: they take energy out, never put it in
        let power: f64 = fr.iter().zip(&fs).zip(&v).map(|((a, b), v)| (a - b).dot(v)).sum();
        let size: f64 = fr.iter().zip(&fs).map(|(a, b)| (a - b).norm()).sum();
        assert!(size > 1.0, "friction forces {size}");
        assert!(power < -0.1 * size, "friction power {power} with forces {size}");
    }
}

#[test]
fn friction_velocity_jacobian_is_the_secant_of_the_law() {
    // without contact damping, the velocity Jacobian applied to the velocities gives back the
    // friction forces exactly (D v = F: a viscous force frozen at v), for slow and fast sliding
    let s = overlapping_grids(3, 3, 0.2, 13);
    let mut f = with_friction(&s, 2e3, 0.0, 0.4);
    f.detect(&s.positions).unwrap();
    let x = s.positions.clone();
    let n = x.len();
    let mut rng = Lcg::new(8);
    for speed in [2e-3, 0.5] {
        let v: Vec<_> = x.iter().map(|_| rng.vec3(speed)).collect();
        let (mut kd, mut dd) = (vec![Matrix3::zeros(); n], vec![Matrix3::zeros(); n]);
        f.add_jacobian_diagonals(&x, &v, &mut kd, &mut dd);
        let (mut ky, mut dy) = (vec![Vector3::zeros(); n], vec![Vector3::zeros(); n]);
        f.add_coupling_product(&x, &v, &v, &mut ky, &mut dy);
        let (fv, f0) = (total_force(&f, &x, &v), total_force(&f, &x, &vec![Vector3::zeros(); n]));
        let mut friction = 0;
        for p in 0..n {
            let d_v = dd[p] * v[p] + dy[p];
            let want = fv[p] - f0[p];
            assert!((d_v - want).norm() < 1e-9 * (1.0 + want.norm()), "D v at {p}: {d_v:?} vs {want:?}");
            friction += (want.norm() > 1e-3) as usize;
            // -D's diagonal blocks are positive semidefinite
            assert!(dd[p].symmetric_eigenvalues().iter().all(|&e| e <= 1e-9));
        }
        assert!(friction > 10, "{friction}");
    }
}

#[test]
fn listed_coupling_blocks_give_the_coupling_product() {
    // the blocks that the Cholesky solver assembles are those the matrix-free product applies
    let s = overlapping_grids(3, 3, 0.2, 11);
    let mut f = with_friction(&s, 2e3, 7.0, 0.4);
    f.detect(&s.positions).unwrap();
    let n = s.positions.len();
    let mut rng = Lcg::new(21);
    let x: Vec<_> = s.positions.iter().map(|p| p + rng.vec3(1e-3)).collect();
    let v: Vec<_> = x.iter().map(|_| rng.vec3(0.3)).collect();
    let y: Vec<_> = x.iter().map(|_| rng.vec3(1.0)).collect();
    let (mut ky, mut dy) = (vec![Vector3::zeros(); n], vec![Vector3::zeros(); n]);
    f.add_coupling_product(&x, &v, &y, &mut ky, &mut dy);
    let (mut by_k, mut by_d) = (vec![Vector3::zeros(); n], vec![Vector3::zeros(); n]);
    let mut blocks = 0;
    let listed = f.coupling_blocks(&x, &v, &mut |i, j, k, d| {
        assert_ne!(i, j);
        by_k[i as usize] += k * y[j as usize];
        by_d[i as usize] += d * y[j as usize];
        blocks += 1;
    });
    assert!(listed && blocks > 100, "{blocks}");
    for p in 0..n {
        assert!((ky[p] - by_k[p]).norm() <= 1e-9 * (1.0 + ky[p].norm()), "K at {p}");
        assert!((dy[p] - by_d[p]).norm() <= 1e-9 * (1.0 + dy[p].norm()), "D at {p}");
    }
}

#[test]
fn contacts_found_ahead_act_in_the_jacobians_only_until_they_touch() {
    // P's bottom face 2 cm above Q's top (no vertex of Q under it), closing at 3 m/s: with
    // h = 0.01 the step heads 1 cm into Q (no forces but contacts). Implicit Euler's refresh
    // (begin_step_ahead, told where each particle heads) gives
    // P's vertices that end inside the contacts found there, in the Jacobians from the start
    // (the blocks detection at the step's end gives), and no force or energy until they are in.
    let mut s = SceneBuilder::new();
    s.add_cube_grid([2, 2, 2], Vector3::zeros(), 0.5);
    let (_, first) = s.add_cube_grid([1, 1, 1], Vector3::new(0.55, 1.02, 0.55), 0.4);
    let (k, c, h) = (2e5, 3.0, 0.01);
    let mut f = forces_for(&s, k, c);
    let mut b = ModelBuilder::new();
    for p in &s.positions {
        b.add_particle([p.x, p.y, p.z], 1.0, [0.0; 3]).unwrap();
    }
    let model = b.build().unwrap();
    let x = s.positions.clone();
    let n = x.len();
    let v: Vec<_> = (0..n)
        .map(|i| if i >= first as usize { Vector3::new(0.0, -3.0, 0.0) } else { Vector3::zeros() })
        .collect();
    let moved = |t: f64| -> Vec<Vector3<f64>> { x.iter().zip(&v).map(|(x, v)| x + v * t).collect() };
    let (half, end) = (moved(h / 2.0), moved(h));
    let diagonals = |f: &ContactForces, x: &[Vector3<f64>], v: &[Vector3<f64>]| {
        let (mut kd, mut dd) = (vec![Matrix3::zeros(); n], vec![Matrix3::zeros(); n]);
        f.add_jacobian_diagonals(x, v, &mut kd, &mut dd);
        (kd, dd)
    };
    // the reference: detection at the step's end
    let mut at_end = forces_for(&s, k, c);
    at_end.detect(&end).unwrap();
    assert!(at_end.contacts().len() >= 4, "P's bottom face ends inside Q");
    let still = vec![Vector3::zeros(); n];
    let (k_end, d_end) = diagonals(&at_end, &end, &still);
    for ahead in [false, true] {
        if ahead {
            f.begin_step_ahead(&model, &x, &v, &end).unwrap();
        } else {
            f.begin_step(&model, &x, &v).unwrap();
        }
        // nothing penetrates at the start: no contacts reported, no force, no energy
        assert_eq!((f.contacts().len(), f.stats().contacts), (0, 0));
        assert!(total_force(&f, &x, &v).iter().all(|g| *g == Vector3::zeros()));
        assert_eq!(f.energy(&x), 0.0);
        assert_eq!(f.couples(), ahead);
        let (kd, dd) = diagonals(&f, &x, &v);
        let zero = vec![Matrix3::zeros(); n];
        assert_eq!((kd, dd), if ahead { (k_end.clone(), d_end.clone()) } else { (zero.clone(), zero) });
    }
    // halfway, still outside: no force; at the step's end the same force and energy as the
    // contacts found there
    assert!(total_force(&f, &half, &v).iter().all(|g| *g == Vector3::zeros()));
    assert_eq!(total_force(&f, &end, &still), total_force(&at_end, &end, &still));
    assert_eq!(f.energy(&end), at_end.energy(&end));
    assert!(f.energy(&end) > 0.0);
}
