//! Unit tests of implicit Euler's internals: the spring operator against the assembled
//! matrix, the multigrid's strong graph and prolongation, the parallel assembly.

use super::*;
use crate::testing::random_network;

/// The spring operator's product equals the assembled matrix's to rounding, on a
/// network with pinned particles, anchors, obstacles, duplicate and crossing springs.
#[test]
fn spring_operator_equals_the_assembled_matrix() {
    let (model, state) = random_network(400, 1600, 23, true);
    let (x, v, h) = (&state.x, &state.v, 1.0 / 60.0);
    let options = ImplicitOptions { solver: LinearSolver::Cholesky, ..Default::default() };
    let mut ie = ImplicitEuler::new(&model, options).unwrap();
    let mut forces = ForceField::new(&model);
    forces.eval(&model, x, v, &mut ie.f);
    ie.assemble(&model, &forces, x, v, h);
    let nf = ie.pattern.particle.len();
    let y: Vec<Vector3<f64>> = (0..nf)
        .map(|a| Vector3::new((a as f64).sin(), (0.7 * a as f64).cos(), 1.0 - (a % 5) as f64))
        .collect();
    let mut got = vec![Vector3::zeros(); nf];
    ie.op.apply(&y, &mut got);
    let flat: Vec<f64> = y.iter().flat_map(|p| p.iter().copied()).collect();
    let mut want = vec![0.0; 3 * nf];
    let (sym, val) = (ie.pattern.symbolic.as_ref(), &ie.values);
    for (c, &yc) in flat.iter().enumerate() {
        for k in sym.col_ptr()[c]..sym.col_ptr()[c + 1] {
            want[sym.row_idx()[k]] += val[k] * yc;
        }
    }
    let scale = want.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    for (a, g) in got.iter().enumerate() {
        for d in 0..3 {
            let w = want[3 * a + d];
            assert!((g[d] - w).abs() <= 1e-13 * scale, "row {}: {} vs {w}", 3 * a + d, g[d]);
        }
    }
    // and the same bits on one and three threads
    let three = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
    let mut again = vec![Vector3::zeros(); nf];
    three.install(|| ie.op.apply(&y, &mut again));
    assert_eq!(got, again);
}

/// The multigrid's fine aggregates follow a cloth's structural and shear springs, not its
/// bend springs (twice the structural length); a zero-length spring is strong, and a
/// particle keeps its shortest spring however long.
#[test]
fn strong_graph_drops_a_cloths_bend_springs_only() {
    use crate::{ClothSpec, ModelBuilder};
    let mut b = ModelBuilder::new();
    let spec = ClothSpec { rows: 7, cols: 7, ..Default::default() }; // square cells
    b.add_cloth(&spec).unwrap();
    let p = b.add_particle([5.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
    let q = b.add_particle([5.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
    let far = b.add_particle([9.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
    b.add_spring(p, q, 1.0, 0.0, None).unwrap(); // zero length
    b.add_spring(q, far, 1.0, 0.0, None).unwrap(); // 4 m: the far particle's only spring
    let model = b.build().unwrap();
    let ie = ImplicitEuler::new(&model, ImplicitOptions::default()).unwrap();
    let sp = model.springs();
    let g = strong_graph(&ie.op, &sp.rest_length);
    // the cloth's spacing: its shortest spring
    let h = sp.rest_length.iter().copied().filter(|&l| l > 0.0).fold(f64::INFINITY, f64::min);
    let mut bend = 0;
    for (s, &[i, j]) in sp.ends.iter().enumerate() {
        let (i, j, l) = (i as usize, j as usize, sp.rest_length[s]);
        let want = if i >= p {
            // p-q (zero length) and q-far (far's only spring) are strong
            true
        } else {
            bend += usize::from(l > 1.9 * h);
            l < 1.9 * h // structural (h) and shear (1.41 h), not bend (2 h)
        };
        assert_eq!(g[i].contains(&(j as u32)), want, "spring {s} ({i}-{j}, {l} m)");
        assert_eq!(g[j].contains(&(i as u32)), want, "spring {s} ({j}-{i}, {l} m)");
    }
    assert!(bend > 0);
}

/// The fine prolongation is `(I - 2/3 D_f^-1 A_f) P0`, `A_f` the system with only the
/// strong springs (the others' blocks moved onto the diagonal), and the first coarse
/// matrix is `P^T A P`: against dense products on a stretched, sheared cloth.
#[test]
fn fine_prolongation_follows_the_strong_springs_matrix() {
    use crate::{ClothSpec, ModelBuilder};
    use nalgebra::DMatrix;
    let mut b = ModelBuilder::new();
    let body = b.add_cloth(&ClothSpec { rows: 12, cols: 12, stiffness: 1e3, ..Default::default() }).unwrap();
    b.fix(body.particles[0] as usize).unwrap();
    let model = b.build().unwrap();
    let mut rng = crate::testing::Lcg::new(3);
    let x: Vec<Vector3<f64>> = model.initial().x.iter().map(|p| p * 1.1 + rng.vec3(0.01)).collect();
    let v: Vec<Vector3<f64>> = x.iter().map(|_| rng.vec3(1.0)).collect();
    let mut ie = ImplicitEuler::new(&model, ImplicitOptions::default()).unwrap();
    let mut forces = ForceField::new(&model);
    forces.eval(&model, &x, &v, &mut ie.f);
    ie.assemble(&model, &forces, &x, &v, 1.0 / 60.0);
    let mg = ie.multigrid.as_mut().unwrap();
    mg.refresh(&ie.op).unwrap();
    let (agg, p, coarse) = mg.fine_level_dense();
    let n = ie.op.size();
    let strong = strong_graph(&ie.op, &model.springs().rest_length);
    let (mut a, mut af) = (DMatrix::zeros(3 * n, 3 * n), DMatrix::zeros(3 * n, 3 * n));
    for (i, strong_i) in strong.iter().enumerate() {
        ie.op.row_blocks(i, &mut |j, blk| {
            let mut view = a.fixed_view_mut::<3, 3>(3 * i, 3 * j);
            view += blk;
            let col = if j == i || strong_i.contains(&(j as u32)) { j } else { i };
            let mut view = af.fixed_view_mut::<3, 3>(3 * i, 3 * col);
            view += blk;
        });
    }
    let m = coarse.nrows() / 3;
    let mut p0 = DMatrix::zeros(3 * n, 3 * m);
    let mut dinv = DMatrix::zeros(3 * n, 3 * n);
    for (i, &c) in agg.iter().enumerate() {
        p0.fixed_view_mut::<3, 3>(3 * i, 3 * c as usize).copy_from(&Matrix3::identity());
        let d = af.fixed_view::<3, 3>(3 * i, 3 * i).into_owned().try_inverse().unwrap();
        dinv.fixed_view_mut::<3, 3>(3 * i, 3 * i).copy_from(&d);
    }
    let want = (DMatrix::identity(3 * n, 3 * n) - dinv * &af * (2.0 / 3.0)) * &p0;
    assert!((&p - &want).amax() <= 1e-12 * want.amax(), "P off by {:e}", (&p - &want).amax());
    // a bend spring moved onto the diagonal: A_f differs from A
    assert!((&af - &a).amax() > 1e-3 * a.amax());
    let galerkin = p.transpose() * &a * &p;
    assert!((&coarse - &galerkin).amax() <= 1e-12 * galerkin.amax());
}

/// Particles without springs: coarsening stalls, the coarsest level is too large for a
/// dense factor and is inverted block by block (exact here: one iteration).
#[test]
fn multigrid_without_springs_falls_back_to_block_jacobi() {
    use crate::{IntegratorConfig, ModelBuilder, Simulation};
    let mut b = ModelBuilder::new();
    for p in 0..1000 {
        b.add_particle([p as f64, 0.0, 0.0], 1.0, [0.0, 1.0, 0.0]).unwrap();
    }
    let model = b.build().unwrap();
    let options = ImplicitOptions { preconditioner: Preconditioner::Multigrid, ..Default::default() };
    let ie = ImplicitEuler::new(&model, options).unwrap();
    assert_eq!(ie.multigrid.as_ref().unwrap().sizes(), vec![1000]);
    let mut sim = Simulation::new(model, IntegratorConfig::ImplicitEuler(options), 0.01).unwrap();
    let s = sim.step().unwrap();
    assert!(s.iterations <= 1 && s.residual <= 1e-8, "{s:?}");
}

#[test]
fn parallel_assembly_matches_a_dense_reference() {
    // pinned particles, anchors, obstacles with friction, duplicate and crossing springs
    let (model, state) = random_network(400, 1600, 17, true);
    let (x, v, h) = (&state.x, &state.v, 1.0 / 60.0);
    let options = ImplicitOptions { solver: LinearSolver::Cholesky, ..Default::default() };
    let mut ie = ImplicitEuler::new(&model, options).unwrap();
    let mut forces = ForceField::new(&model);
    forces.eval(&model, x, v, &mut ie.f);
    ie.assemble(&model, &forces, x, v, h);
    let p = &ie.pattern;
    let nf = p.particle.len();
    let mut free = vec![usize::MAX; model.particle_count()];
    for (a, &i) in p.particle.iter().enumerate() {
        free[i as usize] = a;
    }
    // the reference, straight from the definition A = M - h D - h^2 K
    let mode = Jacobian::System { clamp: true };
    let mut dense = vec![0.0; 9 * nf * nf];
    let mut add = |a: usize, b: usize, m: Matrix3<f64>| {
        for r in 0..3 {
            for c in 0..3 {
                dense[(3 * a + r) * 3 * nf + 3 * b + c] += m[(r, c)];
            }
        }
    };
    for (a, &i) in p.particle.iter().enumerate() {
        let i = i as usize;
        add(a, a, Matrix3::identity() * model.masses()[i]);
        for o in model.obstacles() {
            let (mut k, mut d) = obstacle_blocks(o, x[i], v[i], mode);
            // a contact that starts within the step acts from its start
            if k == Matrix3::zeros() && d == Matrix3::zeros() {
                let end = x[i] + (v[i] + ie.f[i] * (h * model.inv_masses()[i])) * h;
                if let Some((_, n)) = crate::forces::obstacle::penetration(&o.shape, end) {
                    (k, d) = (-n * n.transpose() * o.stiffness, -n * n.transpose() * o.damping);
                }
            }
            add(a, a, -(d * h + k * h * h));
        }
    }
    for an in model.anchors() {
        let i = an.particle as usize;
        if free[i] != usize::MAX {
            let ends = SpringEnds::to_point(x[i], v[i], an.target);
            let (b, c) = spring_blocks(&ends, &SpringParams::anchor(an), mode);
            add(free[i], free[i], c * h + b * h * h);
        }
    }
    let sp = model.springs();
    for (s, &[i, j]) in sp.ends.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let k = model.spring_law().effective_stiffness(sp.stiffness[s], sp.rest_length[s]);
        let (b, c) = spring_blocks(
            &SpringEnds::of(x, v, i, j),
            &SpringParams { rest: sp.rest_length[s], k, kd: sp.damping[s] },
            mode,
        );
        let on = c * h + b * h * h;
        for (e, o) in [(i, j), (j, i)] {
            if free[e] != usize::MAX {
                add(free[e], free[e], on);
                if free[o] != usize::MAX {
                    add(free[e], free[o], -on);
                }
            }
        }
    }
    let mut got = vec![0.0; 9 * nf * nf];
    let (col_ptr, row_idx) = (p.symbolic.col_ptr(), p.symbolic.row_idx());
    for c in 0..3 * nf {
        for k in col_ptr[c]..col_ptr[c + 1] {
            got[row_idx[k] * 3 * nf + c] += ie.values[k];
        }
    }
    let scale = dense.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (k, (a, b)) in got.iter().zip(&dense).enumerate() {
        assert!((a - b).abs() <= 1e-12 * scale, "entry {k}: {a} vs {b}");
    }
}
