//! Implicit Euler's options: the linear solver, its preconditioner, tolerances, Newton
//! iterations and what an unconverged solve does ([`ImplicitOptions`]). No formula here.

use crate::error::{Error, Result};

/// The linear solver of each Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// Preconditioned conjugate gradients (faer), warm-started.
    #[default]
    Cg,
    /// Sparse Cholesky `L L^T` (faer), symbolic analysis reused every step.
    Cholesky,
}

/// The preconditioner of conjugate gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Preconditioner {
    /// None.
    None,
    /// The inverse of the diagonal.
    Jacobi,
    /// The inverse of each particle's 3x3 diagonal block.
    BlockJacobi,
    /// Smoothed-aggregation algebraic multigrid on 3x3 blocks, one V-cycle per iteration
    /// (`linear/multigrid/`). With external forces that couple particles (contacts
    /// between bodies), the coupled system is factorised whole instead (its exact inverse as
    /// the preconditioner: one iteration) up to [`DIRECT_COUPLED_MAX_DOF`] unknowns, and
    /// preconditioned by block Jacobi above.
    #[default]
    Multigrid,
}

impl LinearSolver {
    /// Parses "cg" or "cholesky".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "cg" => Ok(Self::Cg),
            "cholesky" => Ok(Self::Cholesky),
            _ => Err(Error::UnknownName { what: "solver", name: name.into(), expected: "cg, cholesky" }),
        }
    }
    /// The name accepted by [`LinearSolver::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Cg => "cg",
            Self::Cholesky => "cholesky",
        }
    }
}

impl Preconditioner {
    /// Parses "none", "jacobi", "block_jacobi" or "multigrid".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "none" => Ok(Self::None),
            "jacobi" => Ok(Self::Jacobi),
            "block_jacobi" => Ok(Self::BlockJacobi),
            "multigrid" => Ok(Self::Multigrid),
            _ => Err(Error::UnknownName {
                what: "preconditioner",
                name: name.into(),
                expected: "none, jacobi, block_jacobi, multigrid",
            }),
        }
    }
    /// The name accepted by [`Preconditioner::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Jacobi => "jacobi",
            Self::BlockJacobi => "block_jacobi",
            Self::Multigrid => "multigrid",
        }
    }
}

/// Options of implicit Euler.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImplicitOptions {
    /// Linear solver.
    pub solver: LinearSolver,
    /// Relative residual at which conjugate gradients stop (default 1e-5: on cloth-81 at
    /// 60 Hz, 0.6 mm from a converged solve after 1 s with 14 iterations a step where 1e-8
    /// takes 24; `benches/implicit.py`, docs/benchmarks.md).
    pub tolerance: f64,
    /// Iteration cap of conjugate gradients (per Newton iteration).
    pub max_iterations: u32,
    /// Newton iterations per step (1: the Baraff-Witkin step).
    pub newton_iterations: u32,
    /// Clamp compressed springs' negative transverse stiffness at zero (keeps the system SPD).
    pub clamp_compression: bool,
    /// Preconditioner of conjugate gradients.
    pub preconditioner: Preconditioner,
    /// What a step whose solve ends above `tolerance` does.
    pub on_unconverged: Unconverged,
}

/// What a step does when its linear solve ends above the tolerance (conjugate gradients that
/// reached `max_iterations`, or a factorisation whose solve is less accurate than asked).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Unconverged {
    /// Keep the step, mark it in [`StepStats::unconverged`] (the Python binding warns with a
    /// `RuntimeWarning` naming the residual). The default.
    #[default]
    Warn,
    /// Refuse the step with [`Error::Solver`]; the state stays the last one.
    Raise,
    /// Keep the step, and only record the residual in [`StepStats`].
    Ignore,
}

impl Unconverged {
    /// Parses "warn", "raise" or "ignore".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "warn" => Ok(Self::Warn),
            "raise" => Ok(Self::Raise),
            "ignore" => Ok(Self::Ignore),
            _ => Err(Error::UnknownName {
                what: "on_unconverged",
                name: name.into(),
                expected: "warn, raise, ignore",
            }),
        }
    }

    /// The name accepted by [`Unconverged::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Warn => "warn",
            Self::Raise => "raise",
            Self::Ignore => "ignore",
        }
    }
}

impl Default for ImplicitOptions {
    fn default() -> Self {
        Self {
            solver: LinearSolver::Cg,
            tolerance: 1e-5,
            max_iterations: 500,
            newton_iterations: 1,
            clamp_compression: true,
            preconditioner: Preconditioner::Multigrid,
            on_unconverged: Unconverged::Warn,
        }
    }
}

impl ImplicitOptions {
    /// Checks the options, naming the bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidParameter { name, reason });
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad("tolerance", format!("must be finite and > 0, got {}", self.tolerance));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", "must be >= 1, got 0".into());
        }
        if self.newton_iterations == 0 {
            return bad("newton_iterations", "must be >= 1, got 0".into());
        }
        Ok(())
    }
}
