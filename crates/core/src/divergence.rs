//! The divergence guard's energy criterion: a blow-up is caught while the state is still
//! finite, by the kinetic energy that nothing in the model could have supplied.
//!
//! # The criterion
//! Without user intervention, nothing in a hooke model adds energy: springs, anchors, obstacle
//! penalties and collision contacts are conservative (with an energy that is `>= 0`), dampers
//! and friction only take energy away, pinned particles do not move, and there are no drivers.
//! So from a baseline state with total energy `E0` (kinetic + spring + gravity + contact), the
//! exact motion keeps `K + U_g <= E0` for ever, where `K` is the kinetic energy and
//! `U_g = -g . sum m x` gravity's potential: the potential that a falling body loses turns into
//! kinetic energy, and the elastic and contact energies (`>= 0`) can only hold some back. A
//! time integrator breaks that bound by its error only, which stays a modest multiple of the
//! energies in play for a stable step (symplectic Euler near its limit oscillates within
//! `E0 / (1 - w h / 2)`, 20 `E0` at `w h = 1.9`; free fall under explicit Euler gains
//! `M g^2 h t / 2`), while an unstable one multiplies it every step.
//!
//! A new state is therefore rejected when its excess over the baseline
//!
//! ```text
//! K + U_g - E0  >  FACTOR * (S0 + M |g| (D + |g| t^2 / 2) + sum_s k_s (STRAIN l0_s)^2 / 2)
//! ```
//!
//! with [`FACTOR`] = 1e4, `S0` the baseline's kinetic, spring and contact energy (the energy
//! it holds whatever gravity's zero, which `E0` is not), `M` the free particles' mass, `D` the
//! diagonal of the baseline's bounding box (all particles) and `t` the time since the
//! baseline: `M |g| D` is the work gravity does across the scene, `M g^2 t^2 / 2` the kinetic
//! energy that a free fall from rest gains in `t` (so that a body falling for a long time is
//! never reported, whatever the integrator's drift), and the last term, the energy of a
//! strain of [`STRAIN`] = 1e-3 in every spring (anchors: of `STRAIN * D`), is a floor for
//! models at rest without gravity, whose rounding errors an unstable scheme would otherwise
//! amplify into a report. Both sides are independent of where gravity's zero lies.
//!
//! The baseline is the state at the first step after the simulation was created, or after its
//! state was set from outside (`set_positions`, `set_velocities`: the work the user did) or an
//! external force was added. The check costs one pass over the particles per step, summed in
//! fixed blocks in a fixed order (the same decision on any thread count). It names the free
//! particle with the largest kinetic energy. Kinetic energy alone suffices: in a growing
//! oscillation the energy passes between kinetic and elastic every quarter period, which
//! delays the report by at most that, and it bounds every speed (`|v_i| <= sqrt(2 K / m_i)`),
//! so the kept state's positions stay within reach of the scene.

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::forces::Energy;
use crate::model::Model;
use crate::parallel::CHUNK;
use crate::state::State;

/// How many times the energy that the baseline and gravity account for the excess kinetic
/// energy may reach before the simulation is reported as diverging.
pub const FACTOR: f64 = 1e4;

/// The strain whose energy, in every spring, is the floor of the energy scale.
pub const STRAIN: f64 = 1e-3;

/// What the guard compares every new state with, taken from a baseline state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Total energy of the baseline `E0` [J] (kinetic + spring + gravity + contact).
    pub energy: f64,
    /// The baseline's kinetic, spring and contact energy plus the strain floor [J].
    pub scale: f64,
    /// Weight of the free particles `M |g|` [N].
    pub weight: f64,
    /// `|g|` [m/s^2].
    pub g: f64,
    /// Diagonal of the baseline's bounding box `D` [m].
    pub extent: f64,
    /// Time of the baseline [s].
    pub t0: f64,
}

impl Budget {
    /// The budget of `state`, whose energies (external forces' included in `contact`) are `e`.
    pub fn new(model: &Model, state: &State, e: &Energy) -> Self {
        let (lo, hi) = state
            .x
            .iter()
            .fold((Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY)), |(lo, hi), x| {
                (lo.inf(x), hi.sup(x))
            });
        let extent = if state.x.is_empty() { 0.0 } else { (hi - lo).norm() };
        let sp = model.springs();
        let mut floor = 0.0;
        for s in 0..sp.len() {
            let l = STRAIN * sp.rest_length[s];
            floor += 0.5 * model.spring_law().effective_stiffness(sp.stiffness[s], sp.rest_length[s]) * l * l;
        }
        for a in model.anchors() {
            let l = STRAIN * extent;
            floor += 0.5 * a.stiffness * l * l;
        }
        let free_mass: f64 =
            model.masses().iter().zip(model.fixed()).filter(|&(_, &f)| !f).map(|(&m, _)| m).sum();
        let g = model.gravity().norm();
        Self {
            energy: e.total(),
            scale: e.kinetic + e.spring + e.contact.abs() + floor,
            weight: free_mass * g,
            g,
            extent,
            t0: state.t,
        }
    }

    /// The largest excess `K + U_g - E0` [J] a state at time `t` may have.
    pub fn allowed(&self, t: f64) -> f64 {
        let dt = (t - self.t0).max(0.0);
        // weightless (no free mass, or no gravity): gravity does no work, even when `dt^2`
        // overflows (0 * inf would make the budget NaN and fail every state)
        let work =
            if self.weight == 0.0 { 0.0 } else { self.weight * (self.extent + 0.5 * self.g * dt * dt) };
        FACTOR * (self.scale + work)
    }
}

/// What the guard measured of a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measure {
    /// Kinetic energy of the free particles [J].
    pub kinetic: f64,
    /// Gravity's potential energy of the free particles [J].
    pub gravity: f64,
}

impl Measure {
    /// The kinetic and gravitational energy of the free particles of `state`: one pass, in
    /// blocks of [`CHUNK`] particles summed in order (parallel for large models, the same
    /// bits on any thread count).
    pub fn of(model: &Model, state: &State) -> Self {
        let (m, fixed) = (model.masses(), model.fixed());
        let block = |start: usize| {
            let end = (start + CHUNK).min(state.x.len());
            let (mut k, mut mx) = (0.0, Vector3::zeros());
            for i in start..end {
                if !fixed[i] {
                    k += 0.5 * m[i] * state.v[i].norm_squared();
                    mx += state.x[i] * m[i];
                }
            }
            (k, mx)
        };
        let n = state.x.len();
        let (k, mx) = if n > CHUNK {
            let parts: Vec<(f64, Vector3<f64>)> =
                (0..n.div_ceil(CHUNK)).into_par_iter().map(|b| block(b * CHUNK)).collect();
            parts.iter().fold((0.0, Vector3::zeros()), |(k, mx), (bk, bmx)| (k + bk, mx + bmx))
        } else {
            block(0)
        };
        Self { kinetic: k, gravity: -model.gravity().dot(&mx) }
    }

    /// `K + U_g - E0` [J]: the energy the state has beyond what its baseline accounts for.
    pub fn excess(&self, budget: &Budget) -> f64 {
        self.kinetic + self.gravity - budget.energy
    }
}

/// The verdict on a state that broke its budget: which particle, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Breach {
    /// The free particle with the largest kinetic energy (the first of equals).
    pub particle: usize,
    /// Its speed [m/s].
    pub speed: f64,
    /// Kinetic energy of the state [J].
    pub kinetic: f64,
    /// `K + U_g - E0` [J].
    pub excess: f64,
    /// What the budget allowed [J].
    pub allowed: f64,
}

impl Breach {
    /// A sentence for the error message.
    pub fn describe(&self) -> String {
        format!(
            "moves at {:.3e} m/s: the kinetic energy ({:.3e} J) exceeds what the energy at the start and \
             gravity's work can supply by {:.3e} J, more than {FACTOR:.0e} times the budget ({:.3e} J)",
            self.speed,
            self.kinetic,
            self.excess,
            self.allowed / FACTOR,
        )
    }
}

/// Checks `state` against `budget`: `None` if it passes, else what broke it. A state whose
/// energies are not finite never passes.
pub fn check(model: &Model, state: &State, budget: &Budget) -> Option<Breach> {
    let measure = Measure::of(model, state);
    let excess = measure.excess(budget);
    let allowed = budget.allowed(state.t);
    if excess <= allowed {
        return None;
    }
    let (m, fixed) = (model.masses(), model.fixed());
    let mut best: Option<(usize, f64)> = None;
    for (i, v) in state.v.iter().enumerate() {
        if fixed[i] {
            continue;
        }
        let k = 0.5 * m[i] * v.norm_squared();
        if best.is_none_or(|(_, b)| k > b || (b.is_nan() && !k.is_nan())) {
            best = Some((i, k));
        }
    }
    let particle = best.map_or(0, |(i, _)| i);
    Some(Breach {
        particle,
        speed: state.v.get(particle).map_or(0.0, |v| v.norm()),
        kinetic: measure.kinetic,
        excess,
        allowed,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ModelBuilder;

    fn pair() -> Model {
        let mut b = ModelBuilder::new();
        b.add_particle([0.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
        b.add_particle([0.0, -2.0, 0.0], 3.0, [0.0; 3]).unwrap();
        b.add_spring(0, 1, 10.0, 0.0, Some(1.0)).unwrap();
        b.fix(0).unwrap();
        b.build().unwrap()
    }

    #[test]
    fn the_budget_is_the_formula_and_independent_of_gravitys_zero() {
        let model = pair();
        let state = model.initial_state();
        let e = crate::forces::energy(&model, &state);
        let b = Budget::new(&model, &state, &e);
        let g = 9.81;
        // spring stretched by 1: 5 J; floor: 10 (1e-3)^2 / 2
        assert!((b.scale - (5.0 + 5e-6)).abs() < 1e-12, "{}", b.scale);
        assert_eq!(b.weight, 3.0 * g);
        assert_eq!(b.extent, 2.0);
        let allowed = b.allowed(2.0);
        assert!((allowed - FACTOR * (5.0 + 5e-6 + 3.0 * g * (2.0 + 0.5 * g * 4.0))).abs() < 1e-6 * allowed);
        // the excess of the baseline itself is minus its elastic energy, and the same for the
        // state moved up by 7 m (and so its baseline)
        let m0 = Measure::of(&model, &state).excess(&b);
        let mut up = state.clone();
        for x in &mut up.x {
            x.y += 7.0;
        }
        let bu = Budget::new(&model, &up, &crate::forces::energy(&model, &up));
        let mu = Measure::of(&model, &up).excess(&bu);
        assert!((m0 + 5.0).abs() < 1e-12 && (mu + 5.0).abs() < 1e-12, "{m0} {mu}");
        assert!((bu.scale - b.scale).abs() < 1e-12 && (bu.allowed(2.0) - allowed).abs() < 1e-9);
    }

    #[test]
    fn a_weightless_or_empty_model_passes_at_any_time() {
        // found by benches/fuzz_args.py: an empty model stepped once at dt = 1e300 diverged
        for model in [ModelBuilder::new().build().unwrap(), {
            let mut b = ModelBuilder::new().with_gravity([0.0; 3]).unwrap();
            b.add_particle([0.0; 3], 1.0, [0.0; 3]).unwrap();
            b.build().unwrap()
        }] {
            let mut state = model.initial_state();
            let b = Budget::new(&model, &state, &crate::forces::energy(&model, &state));
            state.t = 1e300;
            assert_eq!(b.allowed(state.t), b.allowed(0.0));
            assert!(check(&model, &state, &b).is_none());
        }
    }

    #[test]
    fn the_check_blames_the_fastest_free_particle_and_passes_free_fall() {
        let model = pair();
        let mut state = model.initial_state();
        let b = Budget::new(&model, &state, &crate::forces::energy(&model, &state));
        // falling 100 m in 4.5 s: its kinetic energy is gravity's work, no breach
        state.t = 100f64.sqrt() / 9.81f64.sqrt() * 2f64.sqrt();
        state.x[1].y -= 100.0;
        state.v[1].y = -(2.0 * 9.81 * 100.0f64).sqrt();
        assert_eq!(check(&model, &state, &b), None);
        // far faster than anything could make it
        state.v[1].y = -1e6;
        let breach = check(&model, &state, &b).unwrap();
        assert_eq!(breach.particle, 1);
        assert_eq!(breach.speed, 1e6);
        assert!(breach.excess > breach.allowed);
        // a non-finite velocity never passes
        state.v[1].y = f64::NAN;
        assert!(check(&model, &state, &b).is_some());
    }
}
