//! Projective dynamics' options ([`ProjectiveOptions`], [`Acceleration`]). No formula here.

use crate::error::{Error, Result};

/// How the local/global iterations are accelerated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Acceleration {
    /// Plain block coordinate descent: every iteration lowers `g` (or leaves it).
    None,
    /// Chebyshev semi-iterative acceleration (Wang 2015), with a guard that falls back to
    /// plain iterations for the rest of the step when an accelerated iterate raises `g`.
    #[default]
    Chebyshev,
}

impl Acceleration {
    /// Parses "chebyshev" or "none".
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "chebyshev" => Ok(Self::Chebyshev),
            "none" => Ok(Self::None),
            _ => Err(Error::UnknownName {
                what: "acceleration",
                name: name.into(),
                expected: "chebyshev, none",
            }),
        }
    }

    /// The name accepted by [`Acceleration::from_name`].
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Chebyshev => "chebyshev",
        }
    }
}

/// Options of projective dynamics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectiveOptions {
    /// Local/global iterations per step (each: one local step, one solve of 3 right-hand sides).
    pub iterations: u32,
    /// Acceleration of the iterations.
    pub acceleration: Acceleration,
    /// Spectral radius of the plain iteration for Chebyshev's weights, in (0, 1); `None`
    /// estimates it each step from the contraction of the first plain iterates.
    pub rho: Option<f64>,
}

impl Default for ProjectiveOptions {
    fn default() -> Self {
        Self { iterations: 10, acceleration: Acceleration::Chebyshev, rho: None }
    }
}

impl ProjectiveOptions {
    /// Checks the options, naming the bad one.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(Error::InvalidParameter { name, reason });
        if self.iterations == 0 {
            return bad("iterations", "must be >= 1, got 0".into());
        }
        if let Some(rho) = self.rho
            && !(rho.is_finite() && rho > 0.0 && rho < 1.0)
        {
            return bad("rho", format!("must be in (0, 1), got {rho}"));
        }
        Ok(())
    }
}
