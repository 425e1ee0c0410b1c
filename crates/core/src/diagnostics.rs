//! Diagnostics of a state: momenta and the critical time step of the explicit integrators.
//! (Energies live with the forces: [`crate::forces::energy`].)

use nalgebra::Vector3;

use crate::model::Model;
use crate::state::State;

/// Total linear momentum `sum m v` of the free particles [kg m/s].
pub fn momentum(model: &Model, state: &State) -> Vector3<f64> {
    let mut p = Vector3::zeros();
    for (i, v) in state.v.iter().enumerate() {
        if !model.fixed()[i] {
            p += v * model.masses()[i];
        }
    }
    p
}

/// Total angular momentum `sum x x m v` of the free particles about the origin [kg m^2/s].
pub fn angular_momentum(model: &Model, state: &State) -> Vector3<f64> {
    let mut l = Vector3::zeros();
    for (i, (x, v)) in state.x.iter().zip(&state.v).enumerate() {
        if !model.fixed()[i] {
            l += x.cross(&(v * model.masses()[i]));
        }
    }
    l
}

/// Estimated largest stable time step [s] of symplectic Euler, Verlet and velocity Verlet
/// (RK4 tolerates `sqrt(2)` times more; explicit Euler and midpoint are never strictly
/// stable without damping, and explode beyond it).
///
/// Each spring of effective stiffness `k` between particles of masses `m_i`, `m_j` adds
/// `k / m_i` to particle `i`'s diagonal of `M^-1/2 K M^-1/2` and `k / sqrt(m_i m_j)` off it
/// (nothing for a pinned neighbour); anchors and obstacle penalties add `k / m_i`. The largest
/// Gershgorin row sum bounds `w_max^2`; dampers bound the damping rate `c` the same way.
/// A 1-D oscillator under symplectic Euler is stable while `(w h)^2 + 2 c h < 4`, which gives
/// `h = (sqrt(c^2 + 4 w^2) - c) / w^2` (`2 / w` without damping). Exact for a single spring
/// with a pinned end (`2 sqrt(m/k)`) and a free pair (`2 sqrt(m / 2k)`); conservative for
/// networks. Returns infinity when nothing limits the step.
pub fn critical_dt(model: &Model) -> f64 {
    let n = model.particle_count();
    let (m, fixed) = (model.masses(), model.fixed());
    let mut stiff = vec![0.0f64; n];
    let mut damp = vec![0.0f64; n];
    let sp = model.springs();
    for (s, &[i, j]) in sp.ends.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let k = model.spring_law().effective_stiffness(sp.stiffness[s], sp.rest_length[s]);
        let c = sp.damping[s];
        for (a, b) in [(i, j), (j, i)] {
            if fixed[a] {
                continue;
            }
            let cross = if fixed[b] { 0.0 } else { 1.0 / (m[a] * m[b]).sqrt() };
            stiff[a] += k / m[a] + k * cross;
            damp[a] += c / m[a] + c * cross;
        }
    }
    for anchor in model.anchors() {
        let a = anchor.particle as usize;
        if !fixed[a] {
            stiff[a] += anchor.stiffness / m[a];
            damp[a] += anchor.damping / m[a];
        }
    }
    let (k_obs, c_obs) =
        model.obstacles().iter().fold((0.0f64, 0.0f64), |(k, c), o| (k.max(o.stiffness), c.max(o.damping)));
    let mut best = f64::INFINITY;
    for a in 0..n {
        if fixed[a] {
            continue;
        }
        let w2 = stiff[a] + k_obs / m[a];
        let c = damp[a] + c_obs / m[a];
        let h = if w2 > 0.0 {
            ((c * c + 4.0 * w2).sqrt() - c) / w2
        } else if c > 0.0 {
            2.0 / c
        } else {
            f64::INFINITY
        };
        best = best.min(h);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ModelBuilder;

    #[test]
    fn critical_dt_of_one_spring_is_exact() {
        // pinned end: w = sqrt(k/m), limit 2/w
        let mut b = ModelBuilder::new();
        b.add_particle([0.0; 3], 1.0, [0.0; 3]).unwrap();
        b.add_particle([1.0, 0.0, 0.0], 0.5, [0.0; 3]).unwrap();
        b.add_spring(0, 1, 200.0, 0.0, None).unwrap();
        b.fix(0).unwrap();
        let dt = critical_dt(&b.build().unwrap());
        assert!((dt - 2.0 * (0.5f64 / 200.0).sqrt()).abs() < 1e-15, "{dt}");
        // free pair of equal masses: w^2 = 2k/m
        b.unfix(0).unwrap();
        let mut b2 = ModelBuilder::new();
        b2.add_particle([0.0; 3], 0.5, [0.0; 3]).unwrap();
        b2.add_particle([1.0, 0.0, 0.0], 0.5, [0.0; 3]).unwrap();
        b2.add_spring(0, 1, 200.0, 0.0, None).unwrap();
        let dt = critical_dt(&b2.build().unwrap());
        assert!((dt - 2.0 * (0.5f64 / 400.0).sqrt()).abs() < 1e-15, "{dt}");
    }
}
