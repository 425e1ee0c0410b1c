//! hooke-collide: collision detection and response between deformable tet-mesh bodies, and
//! penalty contacts with static obstacles.
//!
//! Map of the crate (one algorithm per file; data flows down the list):
//! - [`Bodies`], [`Config`], [`Error`] (this file): the plain arrays every query works on.
//! - [`inside`]: a point in a tet: [`PointHit`], barycentric weights, the inside test and
//!   the tets' bounding boxes (seed part 12, collision detection).
//! - [`boundary`]: the bodies' boundary faces, and the rule that a point on a body's surface
//!   is not inside it (seed part 12, collision detection).
//! - [`hash`]: Teschner et al. 2003 spatial hashing of vertices against tets (seed part 12):
//!   [`SpatialHash`], [`colliding_points`] -> [`PointHit`]s.
//! - [`tet_tet`]: the exact separating-axis test of two tets ([`tets_intersect`],
//!   [`sat_overlap`]) and the intersecting pairs of a scene ([`tet_pairs`]).
//! - [`penetration`](mod@penetration): Heidelberger et al. 2004 consistent penetration depth
//!   (seed part 13, collision response): [`Penetration`], [`penetration()`] -> [`Contacts`];
//!   its surface crossings, its one weight `w = 1 / |x - p|^2` and its propagation each in a
//!   file of their own.
//! - [`response`]: [`ContactForces`], the penalty response as a [`hooke_core::ExternalForce`].
//! - [`obstacle`]: static obstacles (plane, sphere, box, closed triangle mesh):
//!   [`Obstacle`], [`StaticObstacles`].
//! - [`model`]: a [`hooke_core::Model`]'s contact forces and mesh obstacles, and a
//!   simulation's last contacts.
//! - [`attach`]: the entry points that add collisions to a [`hooke_core::Simulation`]
//!   ([`attach::attach`], [`attach::enable_collisions`]) and the reading of body ids.
//! - [`scenes`]: tet-mesh scenes for tests and benchmarks (Kuhn-split cube grids).
//!
//! parry3d-f64 speaks glam; its types never cross this crate's public API: everything here
//! takes and returns nalgebra `Vector3<f64>`.
//!
//! ```
//! use hooke_collide::{colliding_points, scenes::SceneBuilder, Config};
//! use nalgebra::Vector3;
//! let mut scene = SceneBuilder::new();
//! scene.add_cube_grid([2, 2, 2], Vector3::new(0.0, 0.0, 0.0), 0.5); // [0,1]^3
//! scene.add_cube_grid([1, 1, 1], Vector3::new(0.8, 0.8, 0.8), 0.5); // overlaps a corner
//! let hits = colliding_points(&scene.bodies(), &Config::default()).unwrap();
//! assert!(!hits.is_empty());
//! ```

pub mod attach;
pub mod boundary;
pub mod hash;
pub mod inside;
pub mod model;
pub mod obstacle;
pub mod penetration;
pub mod response;
pub mod scenes;
pub mod tet_tet;

pub use hash::{SpatialHash, colliding_points};
pub use inside::PointHit;
pub use obstacle::{Obstacle, StaticObstacles};
pub use penetration::{Contacts, Penetration, penetration};
pub use response::{ContactForces, ContactParams};
pub use tet_tet::{sat_overlap, tet_pairs, tets_intersect};

use nalgebra::Vector3;
use thiserror::Error as ThisError;

/// Marks a vertex that belongs to no body in [`Bodies::vertex_body`].
pub const NO_BODY: u32 = u32::MAX;

/// Everything that can go wrong in hooke-collide; every variant names the offending element.
#[derive(Debug, Clone, PartialEq, ThisError)]
pub enum Error {
    /// An index (of a vertex, body) outside `0..len`.
    #[error("{what} index {index} is out of range (there are {len})")]
    IndexOutOfRange {
        /// What the index refers to, e.g. "vertex of tet 3".
        what: String,
        /// The offending index.
        index: usize,
        /// How many there are.
        len: usize,
    },
    /// Two arrays that must have the same length do not.
    #[error("{what}: expected {expected} rows, got {got}")]
    ShapeMismatch {
        /// What the array is.
        what: &'static str,
        /// Rows expected.
        expected: usize,
        /// Rows given.
        got: usize,
    },
    /// A tet that is malformed (repeated vertex, vertices of another body).
    #[error("tet {tet}: {reason}")]
    InvalidTet {
        /// Index of the tet.
        tet: usize,
        /// What is wrong.
        reason: String,
    },
    /// A parameter out of its domain (stiffness, cell size, ...).
    #[error("invalid {name}: {reason}")]
    InvalidParameter {
        /// Name of the parameter.
        name: &'static str,
        /// What is wrong, with the value.
        reason: String,
    },
    /// A triangle mesh obstacle that is not a closed, consistently outward-oriented surface.
    #[error("obstacle mesh: {reason}")]
    InvalidMesh {
        /// What is wrong, naming the edge or triangle.
        reason: String,
    },
}

/// `Result` with hooke-collide's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl From<Error> for hooke_core::Error {
    fn from(e: Error) -> Self {
        match e {
            Error::IndexOutOfRange { index, len, .. } => {
                hooke_core::Error::IndexOutOfRange { what: "collision vertex", index, len }
            }
            Error::ShapeMismatch { what, expected, got } => {
                hooke_core::Error::ShapeMismatch { what, expected, got }
            }
            Error::InvalidTet { tet, reason } => {
                hooke_core::Error::InvalidMesh { what: "tet", index: tet, reason }
            }
            Error::InvalidParameter { name, reason } => hooke_core::Error::InvalidParameter { name, reason },
            Error::InvalidMesh { reason } => hooke_core::Error::Mesh(format!("obstacle mesh: {reason}")),
        }
    }
}

/// The deformable bodies seen by collision detection: all bodies' vertices in one array.
#[derive(Debug, Clone, Copy)]
pub struct Bodies<'a> {
    /// Positions of all vertices \[m\].
    pub positions: &'a [Vector3<f64>],
    /// Tets, four vertex indices each.
    pub tets: &'a [[u32; 4]],
    /// The body of each tet.
    pub tet_body: &'a [u32],
    /// The body of each vertex, [`NO_BODY`] for a vertex in no body (such vertices are
    /// ignored by collision detection).
    pub vertex_body: &'a [u32],
}

impl Bodies<'_> {
    /// Checks lengths and indices: one body per tet and per vertex, tet vertices in range,
    /// distinct and of the tet's own body, positions finite.
    pub fn validate(&self) -> Result<()> {
        validate_topology(self.tets, self.tet_body, self.vertex_body)?;
        if self.positions.len() != self.vertex_body.len() {
            return Err(Error::ShapeMismatch {
                what: "positions (one per vertex_body entry)",
                expected: self.vertex_body.len(),
                got: self.positions.len(),
            });
        }
        if let Some(v) = self.positions.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(Error::InvalidParameter {
                name: "positions",
                reason: format!("vertex {v} has a non-finite position {:?}", self.positions[v]),
            });
        }
        Ok(())
    }
}

/// The topology checks of [`Bodies::validate`], without positions.
pub(crate) fn validate_topology(tets: &[[u32; 4]], tet_body: &[u32], vertex_body: &[u32]) -> Result<()> {
    if tets.len() != tet_body.len() {
        return Err(Error::ShapeMismatch {
            what: "tet_body (one per tet)",
            expected: tets.len(),
            got: tet_body.len(),
        });
    }
    let n = vertex_body.len();
    for (t, (tet, &b)) in tets.iter().zip(tet_body).enumerate() {
        if b == NO_BODY {
            return Err(Error::InvalidTet {
                tet: t,
                reason: "belongs to no body (tet_body is u32::MAX)".into(),
            });
        }
        for (k, &v) in tet.iter().enumerate() {
            if v as usize >= n {
                return Err(Error::IndexOutOfRange {
                    what: format!("vertex of tet {t}"),
                    index: v as usize,
                    len: n,
                });
            }
            if tet[..k].contains(&v) {
                return Err(Error::InvalidTet { tet: t, reason: format!("vertex {v} appears twice") });
            }
            if vertex_body[v as usize] != b {
                return Err(Error::InvalidTet {
                    tet: t,
                    reason: format!(
                        "belongs to body {b} but its vertex {v} belongs to body {}",
                        vertex_body[v as usize] as i64
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Options of detection, shared by every query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// Edge length of the hash's cubic cells \[m\]; `None`: the average edge length of all tets
    /// (Teschner's recommendation), measured at a [`SpatialHash`]'s first detection (and
    /// again when the number of tets changes).
    pub cell_size: Option<f64>,
    /// Number of buckets of the hash table; `None`: the smallest prime `>= 2 x` the number of
    /// vertices. A given size is used as is (a prime is best).
    pub table_size: Option<usize>,
    /// Also test a body's vertices against its own tets (those not containing the vertex),
    /// and its own tet pairs that share no vertex.
    pub self_collisions: bool,
    /// Tolerance of the inside test: a point is inside a tet when all four barycentric
    /// weights are `>= -eps` (dimensionless). The default [`DEFAULT_EPS`] makes points on a
    /// face shared by two tets count as inside both, despite rounding.
    pub eps: f64,
}

/// Default barycentric tolerance of [`Config::eps`]: `1e-10`.
pub const DEFAULT_EPS: f64 = 1e-10;

impl Default for Config {
    fn default() -> Self {
        Self { cell_size: None, table_size: None, self_collisions: false, eps: DEFAULT_EPS }
    }
}

impl Config {
    /// Checks the options.
    pub fn validate(&self) -> Result<()> {
        if let Some(h) = self.cell_size
            && !(h.is_finite() && h > 0.0)
        {
            return Err(Error::InvalidParameter {
                name: "cell_size",
                reason: format!("must be finite and > 0, got {h}"),
            });
        }
        if self.table_size == Some(0) {
            return Err(Error::InvalidParameter { name: "table_size", reason: "must be > 0, got 0".into() });
        }
        if !(self.eps.is_finite() && self.eps >= 0.0) {
            return Err(Error::InvalidParameter {
                name: "eps",
                reason: format!("must be finite and >= 0, got {}", self.eps),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_offending_tet() {
        let p = vec![Vector3::zeros(); 5];
        let vb = [0, 0, 0, 0, 1];
        let bodies = Bodies { positions: &p, tets: &[[0, 1, 2, 4]], tet_body: &[0], vertex_body: &vb };
        let e = bodies.validate().unwrap_err();
        assert_eq!(e.to_string(), "tet 0: belongs to body 0 but its vertex 4 belongs to body 1");
        let bodies = Bodies { positions: &p, tets: &[[0, 1, 2, 9]], tet_body: &[0], vertex_body: &vb };
        assert_eq!(
            bodies.validate().unwrap_err().to_string(),
            "vertex of tet 0 index 9 is out of range (there are 5)"
        );
        let bodies = Bodies { positions: &p, tets: &[[0, 1, 1, 2]], tet_body: &[0], vertex_body: &vb };
        assert_eq!(bodies.validate().unwrap_err().to_string(), "tet 0: vertex 1 appears twice");
        let bodies = Bodies { positions: &p[..4], tets: &[[0, 1, 2, 3]], tet_body: &[0], vertex_body: &vb };
        assert!(matches!(bodies.validate().unwrap_err(), Error::ShapeMismatch { expected: 5, got: 4, .. }));
        let c = Config { cell_size: Some(-1.0), ..Default::default() };
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "invalid cell_size: must be finite and > 0, got -1"
        );
    }
}
