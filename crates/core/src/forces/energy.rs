//! The energies of a state (seed part 3's potentials, plus the kinetic energy): [`Energy`]
//! and [`energy`], summed in fixed-size blocks so that the result has the same bits on any
//! thread count.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::{gravity, obstacle, spring};
use crate::model::Model;
use crate::state::State;

/// The energies of a state [J].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energy {
    /// `sum m |v|^2 / 2` over free particles.
    pub kinetic: f64,
    /// Springs and anchors: `sum k (L - l0)^2 / 2`.
    pub spring: f64,
    /// `-sum m g . x` over free particles.
    pub gravity: f64,
    /// Obstacle penalties: `sum k d^2 / 2` (and, with collisions, contact energy).
    pub contact: f64,
}

impl Energy {
    /// The sum of all four.
    pub fn total(&self) -> f64 {
        self.kinetic + self.spring + self.gravity + self.contact
    }
}

/// Kinetic, spring, gravity and obstacle energy of a state (fixed particles, which never
/// move, contribute neither kinetic nor gravitational energy).
pub fn energy(model: &Model, state: &State) -> Energy {
    let (x, v) = (&state.x, &state.v);
    let g = model.gravity();
    // Fixed-size blocks summed in parallel, then the block sums in order: the same bits on
    // any thread count.
    const BLOCK: usize = 4096;
    let particles = |start: usize| {
        let mut e = Energy::default();
        for i in start..(start + BLOCK).min(model.particle_count()) {
            if model.fixed()[i] {
                continue;
            }
            let m = model.masses()[i];
            e.kinetic += 0.5 * m * v[i].norm_squared();
            e.gravity += gravity::gravity_energy(m, g, x[i]);
            for o in model.obstacles() {
                e.contact += obstacle::obstacle_energy(o, x[i]);
            }
        }
        e
    };
    let sp = model.springs();
    // One loop per spring law (the law's test hoisted out of it) over the block's slices (no
    // bounds checks but the positions'); the same operations in the same order as summing
    // `spring_energy` spring by spring, so the same bits.
    // The square roots are taken LANES at a time (packed instructions: a scalar square root
    // per spring made this pass latency-bound), each exactly the one `norm` takes.
    fn block_sum<const STRAIN: bool>(x: &[Vector3<f64>], ends: &[[u32; 2]], k: &[f64], rest: &[f64]) -> f64 {
        const LANES: usize = 8;
        let mut e = 0.0;
        let whole = ends.len() / LANES * LANES;
        for ((ends, k), rest) in
            ends[..whole].chunks_exact(LANES).zip(k.chunks_exact(LANES)).zip(rest.chunks_exact(LANES))
        {
            let mut len = [0.0; LANES];
            for (l, &[i, j]) in len.iter_mut().zip(ends) {
                *l = (x[j as usize] - x[i as usize]).norm_squared();
            }
            for l in &mut len {
                *l = l.sqrt();
            }
            for ((&l, &k), &rest) in len.iter().zip(k).zip(rest) {
                let k = if STRAIN { k / rest } else { k };
                let d = l - rest;
                e += 0.5 * k * d * d;
            }
        }
        for ((&[i, j], &k), &rest) in ends[whole..].iter().zip(&k[whole..]).zip(&rest[whole..]) {
            let k = if STRAIN { k / rest } else { k };
            e += spring::spring_energy(x[i as usize], x[j as usize], rest, k);
        }
        e
    }
    let strain = model.spring_law() == crate::model::SpringLaw::Strain;
    let springs = |start: usize| {
        let r = start..(start + BLOCK).min(sp.len());
        let (ends, k, rest) = (&sp.ends[r.clone()], &sp.stiffness[r.clone()], &sp.rest_length[r]);
        if strain { block_sum::<true>(x, ends, k, rest) } else { block_sum::<false>(x, ends, k, rest) }
    };
    // both kinds of blocks in one parallel pass (one fork-join): particle blocks first
    let (np, ns) = (model.particle_count().div_ceil(BLOCK), sp.len().div_ceil(BLOCK));
    let sums: Vec<Energy> = (0..np + ns)
        .into_par_iter()
        .map(|b| match b < np {
            true => particles(b * BLOCK),
            false => Energy { spring: springs((b - np) * BLOCK), ..Default::default() },
        })
        .collect();
    let mut e = Energy::default();
    for p in &sums[..np] {
        e.kinetic += p.kinetic;
        e.gravity += p.gravity;
        e.contact += p.contact;
    }
    e.spring = sums[np..].iter().map(|s| s.spring).sum();
    for a in model.anchors() {
        e.spring += spring::spring_energy(x[a.particle as usize], a.target, 0.0, a.stiffness);
    }
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::random_network;

    #[test]
    fn spring_energy_is_the_per_block_sum_of_spring_energy_bit_for_bit() {
        // the energy pass's loop per spring law must add exactly what `spring_energy` with
        // `effective_stiffness` gives, spring by spring, block by block (4096 springs)
        for law in [crate::model::SpringLaw::Linear, crate::model::SpringLaw::Strain] {
            let (mut model, state) = random_network(3000, 3 * 4096 + 5, 7, false);
            model.law = law;
            let sp = model.springs();
            let mut expected = 0.0;
            for block in (0..sp.len()).collect::<Vec<_>>().chunks(4096) {
                let mut e = 0.0;
                for &s in block {
                    let [i, j] = sp.ends[s];
                    let k = law.effective_stiffness(sp.stiffness[s], sp.rest_length[s]);
                    e +=
                        spring::spring_energy(state.x[i as usize], state.x[j as usize], sp.rest_length[s], k);
                }
                expected += e;
            }
            let got = energy(&model, &state).spring;
            assert_eq!(got.to_bits(), expected.to_bits(), "{law:?}: {got} vs {expected}");
        }
    }
}
