//! The fixed chunk size of hooke-core's deterministic parallel loops (no seed part: how the
//! loops are cut, not what they compute). A leaf module, so that [`crate::state`], the force
//! loop and the integrators' update loops share it without depending on each other.

/// Particles per chunk of the deterministic parallel loops (fixed: never derived from the
/// thread count, so results do not depend on it).
pub const CHUNK: usize = 2048;
