//! The force loop (seed part 3's sum of all forces on each particle): [`ForceField`] lays a
//! model's springs out for a parallel loop that is bit-for-bit deterministic, evaluates the
//! total force on every particle (optionally fused with an integrator's per-particle update)
//! and holds the external forces (contacts of hooke-collide) added after the internal ones.
//!
//! # Determinism
//! Particles are cut into chunks of [`CHUNK`] consecutive indices, a size fixed in the code and
//! independent of the thread count. A spring with both ends in one chunk belongs to that chunk
//! and is added to its two particles there, in a fixed order, by whichever thread owns the
//! chunk (no two threads ever write the same particle). A spring whose ends lie in different
//! chunks is evaluated once into a buffer, in parallel, and each particle then gathers its
//! crossing springs in increasing spring order over a precomputed adjacency. Every particle's
//! force is thus the same sum in the same order on 1 or 64 threads: the same bits.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::external::{BlockSink, ExternalForce};
use super::spring::{SpringEnds, SpringParams, spring_force};
use super::{gravity, obstacle};
use crate::model::Model;
use crate::parallel::CHUNK;

/// One spring, packed for the hot loop: ends, rest length, effective stiffness, damping.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Packed {
    i: u32,
    j: u32,
    params: SpringParams,
}

impl Packed {
    #[inline(always)]
    fn force(&self, x: &[Vector3<f64>], v: &[Vector3<f64>]) -> Vector3<f64> {
        spring_force(&SpringEnds::of(x, v, self.i as usize, self.j as usize), &self.params)
    }
}

#[derive(Debug, Clone, Default)]
struct Chunk {
    /// First particle of the chunk.
    start: usize,
    /// Springs with both ends in the chunk, by their lower end `i` (relative to `start`):
    /// row `i` is `offsets[i]..offsets[i + 1]` of `upper` (the other end, relative to
    /// `start`, ascending), `rest` and `material`. A row's force on `i` is summed in a
    /// register. 14 bytes a spring: the chunk's springs stream through the cache.
    offsets: Vec<u32>,
    upper: Vec<u16>,
    rest: Vec<f64>,
    /// Index into `ForceField::materials`.
    material: Vec<u32>,
    /// Anchors of the chunk's particles, as indices into the model's anchors.
    anchors: Vec<u32>,
    /// Range of `ForceField::rows` with this chunk's particles that have crossing springs.
    rows: std::ops::Range<usize>,
}

/// A particle with crossing springs: its index and its range in `ForceField::codes`.
#[derive(Debug, Clone, Copy)]
struct Row {
    particle: u32,
    start: u32,
    end: u32,
}

/// The `(x, v)` output buffers of a fused update.
type Outputs<'a> = (&'a mut [Vector3<f64>], &'a mut [Vector3<f64>]);

/// Evaluates the total force on every particle of a model; owns its scratch, so a step
/// allocates nothing.
#[derive(Debug)]
pub struct ForceField {
    chunks: Vec<Chunk>,
    /// Distinct `[stiffness, damping]` pairs of the chunks' springs (the strain law divides
    /// the stiffness by the rest length in the loop, exactly as `effective_stiffness` does).
    materials: Vec<[f64; 2]>,
    strain: bool,
    cross: Vec<Packed>,
    cross_force: Vec<Vector3<f64>>,
    rows: Vec<Row>,
    /// `2 * s + side` for crossing spring `s`; side 0 is end `i` (adds), 1 is end `j` (subtracts).
    codes: Vec<u32>,
    parallel: bool,
    /// Forces from outside core (contacts), added after the internal ones in this order.
    external: Vec<Box<dyn ExternalForce>>,
    /// Where each particle heads in an implicit step ([`ForceField::begin_step`]'s scratch).
    heading: Vec<Vector3<f64>>,
}

impl ForceField {
    /// Lays out the model's springs for the deterministic parallel loop.
    pub fn new(model: &Model) -> Self {
        let n = model.particle_count();
        let nchunks = n.div_ceil(CHUNK).max(1);
        let mut chunks: Vec<Chunk> =
            (0..nchunks).map(|c| Chunk { start: c * CHUNK, ..Default::default() }).collect();
        let sp = model.springs();
        const _: () = assert!(CHUNK <= u16::MAX as usize + 1, "local indices are u16");
        let strain = model.spring_law() == crate::model::SpringLaw::Strain;
        let mut materials: Vec<[f64; 2]> = Vec::new();
        let mut material_of: std::collections::HashMap<[u64; 2], u32> = std::collections::HashMap::new();
        let mut cross = Vec::new();
        // (spring, lower end, upper end) per chunk
        let mut inner: Vec<Vec<(usize, u32, u32)>> = vec![Vec::new(); nchunks];
        for (s, &[i, j]) in sp.ends.iter().enumerate() {
            let p = Packed { i, j, params: SpringParams::of(model, s) };
            let (ci, cj) = (i as usize / CHUNK, j as usize / CHUNK);
            if ci == cj {
                // Swapping the ends negates the force exactly (d, dv -> -d, -dv), so every
                // spring can be stored from its lower end.
                let base = (ci * CHUNK) as u32;
                inner[ci].push((s, i.min(j) - base, i.max(j) - base));
            } else {
                cross.push(p);
            }
        }
        for (c, springs) in chunks.iter_mut().zip(&mut inner) {
            // rows by lower end, upper ends ascending (stable: model order breaks ties)
            springs.sort_by_key(|&(_, i, j)| (i, j));
            let len = CHUNK.min(n.saturating_sub(c.start));
            c.offsets = vec![0; len + 1];
            for &(_, i, _) in springs.iter() {
                c.offsets[i as usize + 1] += 1;
            }
            for r in 0..len {
                c.offsets[r + 1] += c.offsets[r];
            }
            c.upper = springs.iter().map(|&(_, _, j)| j as u16).collect();
            c.rest = springs.iter().map(|&(s, _, _)| sp.rest_length[s]).collect();
            c.material = springs
                .iter()
                .map(|&(s, _, _)| {
                    let m = [sp.stiffness[s], sp.damping[s]];
                    *material_of.entry(m.map(f64::to_bits)).or_insert_with(|| {
                        materials.push(m);
                        (materials.len() - 1) as u32
                    })
                })
                .collect();
        }
        for (a, anchor) in model.anchors().iter().enumerate() {
            chunks[anchor.particle as usize / CHUNK].anchors.push(a as u32);
        }
        // Adjacency of the crossing springs, rows in particle order, codes in spring order.
        let mut incident: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (s, p) in cross.iter().enumerate() {
            incident[p.i as usize].push(2 * s as u32);
            incident[p.j as usize].push(2 * s as u32 + 1);
        }
        let (mut rows, mut codes) = (Vec::new(), Vec::new());
        for c in &mut chunks {
            let first = rows.len();
            for (p, inc) in incident.iter().enumerate().take((c.start + CHUNK).min(n)).skip(c.start) {
                if !inc.is_empty() {
                    let start = codes.len() as u32;
                    codes.extend_from_slice(inc);
                    rows.push(Row { particle: p as u32, start, end: codes.len() as u32 });
                }
            }
            c.rows = first..rows.len();
        }
        let cross_force = vec![Vector3::zeros(); cross.len()];
        Self {
            chunks,
            materials,
            strain,
            cross,
            cross_force,
            rows,
            codes,
            parallel: nchunks > 1,
            external: Vec::new(),
            heading: Vec::new(),
        }
    }

    /// Whether the loop runs on several threads (models of more than one chunk).
    pub fn is_parallel(&self) -> bool {
        self.parallel
    }

    /// Forces the loop to run on one thread or lets it use rayon (for benchmarks; the
    /// result is the same bits either way).
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel && self.chunks.len() > 1;
    }

    /// Adds a force from outside core (contacts of hooke-collide); it is refreshed by
    /// [`ForceField::begin_step`] and added at every evaluation.
    pub fn add_external(&mut self, force: Box<dyn ExternalForce>) {
        self.external.push(force);
    }

    /// The external forces, in the order they were added.
    pub fn externals(&self) -> &[Box<dyn ExternalForce>] {
        &self.external
    }

    /// The external forces, to change their parameters.
    pub fn externals_mut(&mut self) -> &mut [Box<dyn ExternalForce>] {
        &mut self.external
    }

    /// Removes the external forces for which `remove` is true, keeping the others' order.
    pub fn remove_externals(&mut self, remove: impl Fn(&dyn ExternalForce) -> bool) {
        self.external.retain(|e| !remove(e.as_ref()));
    }

    /// Lays the model's springs out afresh (after their stiffnesses or dampings changed),
    /// keeping the external forces and the choice of [`ForceField::set_parallel`].
    pub fn relayout(&mut self, model: &Model) {
        let (external, parallel) = (std::mem::take(&mut self.external), self.parallel);
        *self = Self::new(model);
        self.external = external;
        self.parallel = parallel && self.parallel;
    }

    /// Lets every external force see the state at the start of a step (collision detection);
    /// `lookahead`: the step `h` of an integrator that linearises the forces at its start, for
    /// which each gets where the step heads ([`ExternalForce::begin_step_ahead`]).
    pub fn begin_step(
        &mut self,
        model: &Model,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        lookahead: Option<f64>,
    ) -> crate::Result<()> {
        if self.external.is_empty() {
            return Ok(());
        }
        let Some(h) = lookahead else {
            for e in &mut self.external {
                e.begin_step(model, x, v)?;
            }
            return Ok(());
        };
        // where gravity alone would take each free particle: explicit Euler's prediction with
        // the springs' forces in it too made fast bodies turn back on a cushion up to a step's
        // travel thick (5 mm at 3 m/s and 240 Hz) and the demo a third slower (see
        // docs/benchmarks.md), as the springs kept pulling front vertices into contacts found
        // ahead
        let (g, w) = (model.gravity(), model.inv_masses());
        self.heading.resize(x.len(), Vector3::zeros());
        self.heading.par_iter_mut().enumerate().with_min_len(CHUNK).for_each(|(i, p)| {
            *p = if w[i] == 0.0 { x[i] } else { x[i] + (v[i] + g * h) * h };
        });
        for e in &mut self.external {
            e.begin_step_ahead(model, x, v, &self.heading)?;
        }
        Ok(())
    }

    /// Sums the external forces' diagonal Jacobian blocks into `k` (df/dx) and `d` (df/dv),
    /// which are zeroed first; returns false (leaving them untouched) when there are none.
    pub fn external_jacobian_diagonals(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        k: &mut [nalgebra::Matrix3<f64>],
        d: &mut [nalgebra::Matrix3<f64>],
    ) -> bool {
        if self.external.is_empty() {
            return false;
        }
        k.fill(nalgebra::Matrix3::zeros());
        d.fill(nalgebra::Matrix3::zeros());
        for e in &self.external {
            e.add_jacobian_diagonals(x, v, k, d);
        }
        true
    }

    /// Whether an external force couples particles in its Jacobians.
    pub fn externals_couple(&self) -> bool {
        self.external.iter().any(|e| e.couples())
    }

    /// Calls `f` with the external forces' coupling blocks ([`ExternalForce::coupling_blocks`]);
    /// returns whether every coupling force listed its blocks.
    pub fn external_coupling_blocks(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        f: &mut BlockSink<'_>,
    ) -> bool {
        self.external.iter().filter(|e| e.couples()).all(|e| e.coupling_blocks(x, v, &mut *f))
    }

    /// Sets `ky` and `dy` to the external forces' coupling (off-diagonal) blocks of `K` and
    /// `D` times `y`.
    pub fn external_coupling_product(
        &self,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        y: &[Vector3<f64>],
        ky: &mut [Vector3<f64>],
        dy: &mut [Vector3<f64>],
    ) {
        ky.fill(Vector3::zeros());
        dy.fill(Vector3::zeros());
        for e in self.external.iter().filter(|e| e.couples()) {
            e.add_coupling_product(x, v, y, ky, dy);
        }
    }

    /// Potential energy of the external forces at `x` [J].
    pub fn external_energy(&self, x: &[Vector3<f64>]) -> f64 {
        self.external.iter().map(|e| e.energy(x)).sum()
    }

    /// Writes the total force [N] on every particle at positions `x` and velocities `v` into `f`.
    pub fn eval(&mut self, model: &Model, x: &[Vector3<f64>], v: &[Vector3<f64>], f: &mut [Vector3<f64>]) {
        self.run(model, x, v, f, None, |_, _, _, _| ());
        for e in &self.external {
            e.add_forces(x, v, f);
        }
    }

    /// [`ForceField::eval`], then `update(i, f_i, &mut out_x[i], &mut out_v[i])` for every
    /// particle while its chunk is still in cache (for integrators whose update of a particle
    /// needs only its own force). Returns whether every `out_x` and `out_v` is finite.
    pub fn eval_and_update<U>(
        &mut self,
        model: &Model,
        (x, v): (&[Vector3<f64>], &[Vector3<f64>]),
        f: &mut [Vector3<f64>],
        (out_x, out_v): Outputs<'_>,
        update: U,
    ) -> bool
    where
        U: Fn(usize, Vector3<f64>, &mut Vector3<f64>, &mut Vector3<f64>) + Sync,
    {
        assert!(
            out_x.len() == f.len() && out_v.len() == f.len(),
            "output buffers must have one row per particle"
        );
        if self.external.is_empty() {
            return self.run(model, x, v, f, Some((out_x, out_v)), update);
        }
        // External forces need every internal force first: evaluate, then update per particle.
        self.eval(model, x, v, f);
        out_x
            .par_iter_mut()
            .zip(out_v.par_iter_mut())
            .enumerate()
            .with_min_len(CHUNK)
            .map(|(i, (xo, vo))| {
                update(i, f[i], xo, vo);
                crate::state::finite6(xo, vo)
            })
            .reduce(|| true, |a, b| a & b)
    }

    fn run<U>(
        &mut self,
        model: &Model,
        x: &[Vector3<f64>],
        v: &[Vector3<f64>],
        f: &mut [Vector3<f64>],
        out: Option<Outputs<'_>>,
        update: U,
    ) -> bool
    where
        U: Fn(usize, Vector3<f64>, &mut Vector3<f64>, &mut Vector3<f64>) + Sync,
    {
        let n = model.particle_count();
        assert!(x.len() == n && v.len() == n && f.len() == n, "force buffers must have one row per particle");
        let cross = &self.cross;
        let cross_kernel = |(p, out): (&Packed, &mut Vector3<f64>)| *out = p.force(x, v);
        if self.parallel {
            cross.par_iter().zip(self.cross_force.par_iter_mut()).with_min_len(1024).for_each(cross_kernel);
        } else {
            cross.iter().zip(self.cross_force.iter_mut()).for_each(cross_kernel);
        }
        let (rows, codes, cross_force) = (&self.rows, &self.codes, &self.cross_force);
        let (materials, strain) = (&self.materials, self.strain);
        let work = |c: &Chunk, fc: &mut [Vector3<f64>], out: Option<Outputs<'_>>| {
            chunk_forces(model, c, x, v, fc);
            if strain {
                chunk_springs::<true>(c, materials, x, v, fc);
            } else {
                chunk_springs::<false>(c, materials, x, v, fc);
            }
            for r in &rows[c.rows.clone()] {
                let mut acc = fc[r.particle as usize - c.start];
                for &code in &codes[r.start as usize..r.end as usize] {
                    let fs = cross_force[(code >> 1) as usize];
                    if code & 1 == 0 { acc += fs } else { acc -= fs }
                }
                fc[r.particle as usize - c.start] = acc;
            }
            let Some((xo, vo)) = out else { return true };
            let mut ok = true;
            for (k, ((fk, xk), vk)) in fc.iter().zip(xo.iter_mut()).zip(vo.iter_mut()).enumerate() {
                update(c.start + k, *fk, xk, vk);
                ok &= crate::state::finite6(xk, vk);
            }
            ok
        };
        let chunks = &self.chunks;
        match (out, self.parallel) {
            (None, true) => chunks
                .par_iter()
                .zip(f.par_chunks_mut(CHUNK))
                .map(|(c, fc)| work(c, fc, None))
                .reduce(|| true, |a, b| a & b),
            (None, false) => chunks
                .iter()
                .zip(f.chunks_mut(CHUNK))
                .map(|(c, fc)| work(c, fc, None))
                .fold(true, |a, b| a & b),
            (Some((ox, ov)), true) => chunks
                .par_iter()
                .zip(f.par_chunks_mut(CHUNK))
                .zip(ox.par_chunks_mut(CHUNK).zip(ov.par_chunks_mut(CHUNK)))
                .map(|((c, fc), (xo, vo))| work(c, fc, Some((xo, vo))))
                .reduce(|| true, |a, b| a & b),
            (Some((ox, ov)), false) => chunks
                .iter()
                .zip(f.chunks_mut(CHUNK))
                .zip(ox.chunks_mut(CHUNK).zip(ov.chunks_mut(CHUNK)))
                .map(|((c, fc), (xo, vo))| work(c, fc, Some((xo, vo))))
                .fold(true, |a, b| a & b),
        }
    }
}

/// Gravity, obstacles, anchors and the chunk's own springs, for one chunk's particles.
#[inline]
fn chunk_forces(model: &Model, c: &Chunk, x: &[Vector3<f64>], v: &[Vector3<f64>], fc: &mut [Vector3<f64>]) {
    let range = c.start..c.start + fc.len();
    let (xc, vc) = (&x[range.clone()], &v[range.clone()]);
    let g = model.gravity();
    for ((f, &m), (xi, vi)) in fc.iter_mut().zip(&model.masses()[range]).zip(xc.iter().zip(vc)) {
        let mut acc = gravity::gravity_force(m, g);
        for o in model.obstacles() {
            acc += obstacle::obstacle_force(o, *xi, *vi);
        }
        *f = acc;
    }
    for &a in &c.anchors {
        let a = &model.anchors()[a as usize];
        let p = a.particle as usize;
        fc[p - c.start] +=
            spring_force(&SpringEnds::to_point(x[p], v[p], a.target), &SpringParams::anchor(a));
    }
}

/// The chunk's own springs, row by row: each row's force on its lower end is summed in a
/// register, the upper ends are scattered (in a fixed order).
#[inline]
fn chunk_springs<const STRAIN: bool>(
    c: &Chunk,
    materials: &[[f64; 2]],
    x: &[Vector3<f64>],
    v: &[Vector3<f64>],
    fc: &mut [Vector3<f64>],
) {
    let range = c.start..c.start + fc.len();
    let (xc, vc) = (&x[range.clone()], &v[range]);
    for i in 0..fc.len() {
        let (lo, hi) = (c.offsets[i] as usize, c.offsets[i + 1] as usize);
        if lo == hi {
            continue;
        }
        let (xi, vi) = (xc[i], vc[i]);
        let mut acc = Vector3::zeros();
        for ((&j, &rest), &m) in c.upper[lo..hi].iter().zip(&c.rest[lo..hi]).zip(&c.material[lo..hi]) {
            let j = j as usize;
            let [k, kd] = materials[m as usize];
            let k = if STRAIN { k / rest } else { k };
            let fs =
                spring_force(&SpringEnds { xi, xj: xc[j], vi, vj: vc[j] }, &SpringParams { rest, k, kd });
            acc += fs;
            fc[j] -= fs;
        }
        fc[i] += acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forces::obstacle::obstacle_force;
    use crate::state::State;
    use crate::testing::{Lcg, random_network};

    /// The straightforward serial scatter that the chunked loop must reproduce.
    fn reference(model: &Model, s: &State) -> Vec<Vector3<f64>> {
        let mut f: Vec<_> = (0..model.particle_count())
            .map(|i| {
                let mut acc = model.gravity() * model.masses()[i];
                for o in model.obstacles() {
                    acc += obstacle_force(o, s.x[i], s.v[i]);
                }
                acc
            })
            .collect();
        for a in model.anchors() {
            let p = a.particle as usize;
            f[p] += spring_force(&SpringEnds::to_point(s.x[p], s.v[p], a.target), &SpringParams::anchor(a));
        }
        let sp = model.springs();
        for (k, &[i, j]) in sp.ends.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let ke = model.spring_law().effective_stiffness(sp.stiffness[k], sp.rest_length[k]);
            let params = SpringParams { rest: sp.rest_length[k], k: ke, kd: sp.damping[k] };
            let fs = spring_force(&SpringEnds::of(&s.x, &s.v, i, j), &params);
            f[i] += fs;
            f[j] -= fs;
        }
        f
    }

    #[test]
    fn chunked_loop_matches_serial_scatter() {
        for n in [5, CHUNK + 17, 3 * CHUNK + 5] {
            let (model, state) = random_network(n, 4 * n, 11, true);
            let mut ff = ForceField::new(&model);
            let mut f = vec![Vector3::zeros(); n];
            ff.eval(&model, &state.x, &state.v, &mut f);
            let r = reference(&model, &state);
            for i in 0..n {
                assert!(
                    (f[i] - r[i]).norm() <= 1e-9 * (1.0 + r[i].norm()),
                    "particle {i}: {} vs {}",
                    f[i],
                    r[i]
                );
            }
        }
    }

    #[test]
    fn serial_and_parallel_paths_give_the_same_bits() {
        let n = 5 * CHUNK + 3;
        let (model, state) = random_network(n, 6 * n, 5, true);
        let mut ff = ForceField::new(&model);
        assert!(ff.is_parallel());
        let mut a = vec![Vector3::zeros(); n];
        let mut b = vec![Vector3::zeros(); n];
        ff.eval(&model, &state.x, &state.v, &mut a);
        ff.set_parallel(false);
        ff.eval(&model, &state.x, &state.v, &mut b);
        assert!(
            a.iter()
                .zip(&b)
                .all(|(p, q)| { p.iter().zip(q.iter()).all(|(u, w)| u.to_bits() == w.to_bits()) })
        );
    }

    #[test]
    fn internal_forces_sum_to_zero() {
        let mut rng = Lcg::new(1);
        let (model, mut state) = random_network(300, 1200, 2, false);
        for v in &mut state.v {
            *v = rng.vec3(1.0);
        }
        let mut ff = ForceField::new(&model);
        let mut f = vec![Vector3::zeros(); 300];
        ff.eval(&model, &state.x, &state.v, &mut f);
        let total: Vector3<f64> = f.iter().sum();
        let scale: f64 = f.iter().map(|v| v.norm()).sum();
        assert!(total.norm() < 1e-12 * scale, "{total}");
    }
}
