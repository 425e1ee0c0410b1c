//! The assembly of implicit Euler's system (seed part 8): the pattern's values of
//! `M - h D - h^2 K`, the spring operator's blocks and `K v`, refilled in place each step.

use super::*;

impl ImplicitEuler {
    /// Refills `M - h D - h^2 K` at `(x, v)`, and `K v` per particle, in three parallel passes
    /// that each write only their own outputs (spring blocks; per-particle terms; block
    /// columns gathering their springs in spring order): the same bits on any thread count.
    /// `self.f` must hold the force at `(x, v)` (for the obstacles' contacts that start within
    /// the step).
    pub(super) fn assemble(
        &mut self,
        model: &Model,
        forces: &ForceField,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        h: f64,
    ) {
        use rayon::prelude::*;
        let external = forces.external_jacobian_diagonals(x, v, &mut self.ext_k, &mut self.ext_d);
        let coupled = external && forces.externals_couple();
        if coupled {
            // the coupling blocks' share of K v, so that the right-hand side's K v stays exact
            let mut dv_unused = zeros(x.len());
            forces.external_coupling_product(x, v, v, &mut self.ext_kv, &mut dv_unused);
        }
        let (ext_k, ext_d, ext_kv) = (&self.ext_k, &self.ext_d, &self.ext_kv);
        let mode = Jacobian::System { clamp: self.options.clamp_compression };
        let h2 = h * h;
        let sp = model.springs();
        // 1. per spring: B and the diagonal contribution h C + h^2 B
        self.spring_b.par_iter_mut().zip(self.op.on.par_iter_mut()).enumerate().with_min_len(1024).for_each(
            |(s, (b_out, on_out))| {
                let [i, j] = sp.ends[s];
                let (i, j) = (i as usize, j as usize);
                let (b, c) = spring_blocks(&SpringEnds::of(x, v, i, j), &SpringParams::of(model, s), mode);
                *b_out = b;
                *on_out = Sym3::from_matrix(&(c * h + b * h2));
            },
        );
        // 2. per free particle: mass, obstacles and anchors on the diagonal, and K v
        let p = &self.pattern;
        let (spring_b, spring_on) = (&self.spring_b, &self.op.on);
        // the force at (x, v), evaluated before the assembly: with it, where a particle would be
        // at the step's end if nothing changed (explicit Euler's prediction)
        let (f, inv_mass) = (&self.f, model.inv_masses());
        self.diag_extra
            .par_iter_mut()
            .zip(self.kv_free.par_iter_mut())
            .zip(self.op.diag.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(a, ((extra, kv), diag))| {
                let i = p.particle[a] as usize;
                let mut block = Matrix3::identity() * model.masses()[i];
                let mut acc = Vector3::zeros();
                if external {
                    block -= ext_d[i] * h + ext_k[i] * h2;
                    acc += ext_k[i] * v[i];
                    if coupled {
                        acc += ext_kv[i];
                    }
                }
                for o in model.obstacles() {
                    let (mut k, mut d) = obstacle_blocks(o, x[i], v[i], mode);
                    if k == Matrix3::zeros()
                        && d == Matrix3::zeros()
                        && let Some((_, n)) =
                            penetration(&o.shape, x[i] + (v[i] + f[i] * (h * inv_mass[i])) * h)
                    {
                        // outside now, inside by the step's end: the penalty's spring and damper
                        // act in this step's system already (see the module's notes on contacts
                        // that start within a step)
                        let nn = n * n.transpose();
                        k = -nn * o.stiffness;
                        d = -nn * o.damping;
                    }
                    block -= d * h + k * h2;
                    acc += k * v[i];
                }
                for &an in &p.anchors[p.anchor_offsets[a] as usize..p.anchor_offsets[a + 1] as usize] {
                    let anchor = &model.anchors()[an as usize];
                    let ends = SpringEnds::to_point(x[i], v[i], anchor.target);
                    let (b, c) = spring_blocks(&ends, &SpringParams::anchor(anchor), mode);
                    block += c * h + b * h2; // the anchor's K = -B, D = -C
                    acc -= b * v[i];
                }
                let diag_entry = p.diag_entry(a);
                let mut full = block;
                for &s in p.block_springs(diag_entry) {
                    let [si, sj] = sp.ends[s as usize];
                    let other = if si as usize == i { sj } else { si } as usize;
                    acc += spring_b[s as usize] * (v[other] - v[i]);
                    full += spring_on[s as usize].to_matrix(); // -h D_ii - h^2 K_ii with K_ii = -B
                }
                *extra = block;
                *kv = acc;
                *diag = full;
            });
        for (a, &i) in p.particle.iter().enumerate() {
            self.kv[i as usize] = self.kv_free[a];
        }
        // conjugate gradients on the spring operator need no assembled matrix
        if self.cholesky.is_none() && !coupled {
            return;
        }
        // 3. per block column: every block gathers its springs
        let diag_full = &self.op.diag;
        let mut columns = Vec::with_capacity(p.rows.len());
        let mut rest: &mut [f64] = &mut self.values;
        for r in &p.rows {
            let (head, tail) = rest.split_at_mut(9 * r.len());
            columns.push(head);
            rest = tail;
        }
        columns.into_par_iter().enumerate().with_min_len(64).for_each(|(a, vals)| {
            let len = p.rows[a].len();
            for (rank, &q) in p.rows[a].iter().enumerate() {
                let e = p.entry(a, rank);
                let m = if q as usize == a {
                    diag_full[a]
                } else {
                    let mut m = Matrix3::zeros();
                    for &s in p.block_springs(e) {
                        m -= spring_on[s as usize].to_matrix(); // -h D_ij - h^2 K_ij with K_ij = B
                    }
                    m
                };
                for c in 0..3 {
                    for r in 0..3 {
                        vals[c * 3 * len + 3 * rank + r] = m[(r, c)];
                    }
                }
            }
        });
    }
}
