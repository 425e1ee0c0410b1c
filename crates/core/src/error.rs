//! The one error type of hooke-core: every variant names what was wrong and where.

use thiserror::Error as ThisError;

/// Everything that can go wrong in hooke-core. No function panics on user input;
/// it returns one of these instead, with the offending index and value in the message.
#[derive(Debug, Clone, PartialEq, ThisError)]
pub enum Error {
    /// An index (of a particle, spring, ...) outside `0..len`.
    #[error("{what} index {index} is out of range (there are {len})")]
    IndexOutOfRange {
        /// What the index refers to, e.g. "particle".
        what: &'static str,
        /// The offending index.
        index: usize,
        /// How many there are.
        len: usize,
    },
    /// A particle with a bad mass, position or velocity.
    #[error("particle {particle}: {reason}")]
    InvalidParticle {
        /// Index of the particle.
        particle: usize,
        /// What is wrong.
        reason: String,
    },
    /// A spring with bad end points or parameters.
    #[error("spring {spring}: {reason}")]
    InvalidSpring {
        /// Index of the spring.
        spring: usize,
        /// What is wrong.
        reason: String,
    },
    /// An anchor (zero-length spring to a point in space) with bad parameters.
    #[error("anchor {anchor}: {reason}")]
    InvalidAnchor {
        /// Index of the anchor.
        anchor: usize,
        /// What is wrong.
        reason: String,
    },
    /// An obstacle (plane, sphere) with bad parameters.
    #[error("obstacle {obstacle}: {reason}")]
    InvalidObstacle {
        /// Index of the obstacle.
        obstacle: usize,
        /// What is wrong.
        reason: String,
    },
    /// A distance constraint with bad end points or length.
    #[error("constraint {constraint}: {reason}")]
    InvalidConstraint {
        /// Index of the constraint.
        constraint: usize,
        /// What is wrong.
        reason: String,
    },
    /// A request (from user input or a file) larger than the memory the machine can give.
    #[error("not enough memory for {what}: it needs about {bytes} bytes{}", match available {
        Some(a) => format!(", {a} are available"),
        None => String::new(),
    })]
    OutOfMemory {
        /// What was asked for, with its size ("a cloth of 40000 x 40000 particles").
        what: String,
        /// Bytes it needs (an estimate where several arrays are involved).
        bytes: u128,
        /// Bytes the system said were available, where it says.
        available: Option<u128>,
    },
    /// A scalar parameter (dt, gravity, a builder option) out of its domain.
    #[error("invalid {name}: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// What is wrong, with the value.
        reason: String,
    },
    /// An array whose length does not match what it must describe.
    #[error("{what}: expected {expected} rows, got {got}")]
    ShapeMismatch {
        /// What the array is.
        what: &'static str,
        /// Rows expected.
        expected: usize,
        /// Rows given.
        got: usize,
    },
    /// A name (integrator, spring law, constraint kind) that hooke does not know.
    #[error("unknown {what} {name:?}; expected one of: {expected}")]
    UnknownName {
        /// What kind of name, e.g. "integrator".
        what: &'static str,
        /// The name given.
        name: String,
        /// The accepted names, comma-separated.
        expected: &'static str,
    },
    /// A combination the chosen integrator cannot simulate.
    #[error("{0}")]
    Unsupported(String),
    /// The implicit system matrix is not symmetric positive definite.
    #[error(
        "the implicit Euler system matrix is not positive definite ({detail}); compressed springs make it \
         indefinite unless clamp_compression is on"
    )]
    NotPositiveDefinite {
        /// What the solver reported.
        detail: String,
    },
    /// A linear solver failed for another reason (out of memory, ...).
    #[error("linear solver failed: {0}")]
    Solver(String),
    /// The simulation is blowing up: the new state is not finite, or its kinetic energy is far
    /// more than the energy at the start and gravity's work can supply (the criterion of
    /// [`crate::divergence`]). The simulation kept the last state that passed the check.
    #[error(
        "simulation diverged at step {step} (t = {time:.6} s): particle {particle} {detail}; \
         the last state that passed the check was kept (reduce dt, below the critical dt of {critical_dt:.3e} s, or use a stabler integrator)"
    )]
    Divergence {
        /// Number of the step that failed (the first step is 1).
        step: u64,
        /// Simulated time before the failed step [s].
        time: f64,
        /// The first particle with a non-finite value, or the fastest one.
        particle: usize,
        /// What gave it away: "position" or "velocity" (not finite), or "kinetic energy".
        quantity: &'static str,
        /// What was wrong with the particle, e.g. "has a non-finite position".
        detail: String,
        /// The critical time step estimate of the model [s], for the hint.
        critical_dt: f64,
    },
    /// A mesh element (vertex, triangle, tet) that is malformed.
    #[error("{what} {index}: {reason}")]
    InvalidMesh {
        /// What the element is: "vertex", "triangle", "tet".
        what: &'static str,
        /// Index of the element.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// A surface that does not enclose a volume, or a mesh operation that cannot be done.
    #[error("{0}")]
    Mesh(String),
    /// A mesh file that cannot be parsed: names the file, the line or record, and the problem.
    #[error("{path}: {location}: {reason}")]
    MeshFile {
        /// The file.
        path: String,
        /// Where in it: "line 12", "element record 7", "header".
        location: String,
        /// What is wrong.
        reason: String,
    },
    /// A file that cannot be opened, read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        reason: String,
        /// The file does not exist (maps to FileNotFoundError in Python).
        not_found: bool,
    },
}

/// `Result` with hooke-core's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks that a scalar is finite and `>= 0`; names it otherwise.
pub(crate) fn non_negative(value: f64, what: &str) -> Result<(), String> {
    if !value.is_finite() {
        Err(format!("{what} must be finite, got {value}"))
    } else if value < 0.0 {
        Err(format!("{what} must be >= 0, got {value}"))
    } else {
        Ok(())
    }
}

/// Checks that a vector has only finite components.
pub(crate) fn finite3(v: &nalgebra::Vector3<f64>, what: &str) -> Result<(), String> {
    if v.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(format!("{what} must be finite, got [{}, {}, {}]", v.x, v.y, v.z))
    }
}
