//! [`Draw`]: what the `/hooke/scene` updates draw besides the obstacles (which are always
//! drawn), chosen by name:
//! - `"surfaces"`: each body with a surface as a triangle list (`body{k}`, coloured by body;
//!   a soft body through its embedded surface if it has one);
//! - `"loose_springs"`: the springs a body's surface does not draw (an end outside every body
//!   with a surface: ropes, springs between loose particles) as the line list `springs`;
//! - `"springs"`: every spring as the line list `springs` (cloth and soft-body springs
//!   included), which replaces `"loose_springs"`;
//! - `"particles"`: a sphere per particle (entity `particles`, coloured by body).
//!
//! The default, [`Draw::DEFAULT`] = `("surfaces", "loose_springs")`, is what every recording
//! drew before the option existed, byte for byte.

use crate::error::{Error, Result};

/// The scene's parts by name (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Draw {
    /// Body surfaces as triangle lists.
    pub surfaces: bool,
    /// The springs no body surface draws, as a line list.
    pub loose_springs: bool,
    /// Every spring as a line list (includes the loose ones).
    pub springs: bool,
    /// A sphere per particle.
    pub particles: bool,
}

impl Draw {
    /// The names [`Draw::from_names`] accepts, in the order the scene draws them.
    pub const NAMES: [&'static str; 4] = ["surfaces", "springs", "loose_springs", "particles"];

    /// Surfaces and the loose springs: the scene of every recording before `draw` existed.
    pub const DEFAULT: Self = Self { surfaces: true, loose_springs: true, springs: false, particles: false };

    /// Nothing but the obstacles.
    pub const NONE: Self = Self { surfaces: false, loose_springs: false, springs: false, particles: false };

    /// The parts named in `names` (any order, repeats allowed; empty: only the obstacles).
    /// An unknown name is an [`Error::Argument`] naming it and the allowed ones.
    pub fn from_names<S: AsRef<str>>(names: &[S]) -> Result<Self> {
        let mut draw = Self::NONE;
        for name in names {
            match name.as_ref() {
                "surfaces" => draw.surfaces = true,
                "springs" => draw.springs = true,
                "loose_springs" => draw.loose_springs = true,
                "particles" => draw.particles = true,
                other => {
                    return Err(Error::Argument(format!(
                        "unknown draw entry {other:?}; expected some of: {}",
                        Self::NAMES.map(|n| format!("{n:?}")).join(", ")
                    )));
                }
            }
        }
        Ok(draw)
    }

    /// The names of the parts drawn, in [`Draw::NAMES`] order.
    pub fn names(&self) -> Vec<&'static str> {
        let on = [self.surfaces, self.springs, self.loose_springs, self.particles];
        Self::NAMES.into_iter().zip(on).filter(|&(_, on)| on).map(|(n, _)| n).collect()
    }
}

impl Default for Draw {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_ones_are_refused() {
        assert_eq!(Draw::from_names(&["loose_springs", "surfaces"]).unwrap(), Draw::DEFAULT);
        assert_eq!(Draw::DEFAULT.names(), ["surfaces", "loose_springs"]);
        let every = Draw::from_names(&Draw::NAMES).unwrap();
        assert_eq!(Draw::from_names(&every.names()).unwrap(), every);
        assert_eq!(Draw::from_names::<&str>(&[]).unwrap(), Draw::NONE);
        let e = Draw::from_names(&["surfaces", "edges"]).unwrap_err().to_string();
        assert!(e.contains("\"edges\"") && Draw::NAMES.iter().all(|n| e.contains(n)), "{e}");
    }
}
