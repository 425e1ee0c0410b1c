//! All-or-nothing insertions into a [`ModelBuilder`]: many particles, many springs, many pins
//! at once, each batch checked whole before anything is added, and [`ModelBuilder::all_or_nothing`]
//! for composite calls (a cloth, a rope, a soft body), which undoes what a failing call
//! appended by truncating back to a [`Mark`] (no copy of the builder).

use std::ops::Range;

use nalgebra::Vector3;

use super::builder::check_new_particle;
use super::{CollisionSettings, ModelBuilder, SpringLaw};
use crate::error::{Error, Result};

/// How far a [`ModelBuilder`]'s arrays reached, and its settings, at one moment:
/// [`ModelBuilder::rollback`] returns to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mark {
    particles: usize,
    springs: usize,
    anchors: usize,
    obstacles: usize,
    constraints: usize,
    bodies: usize,
    obstacle_meshes: usize,
    gravity: Vector3<f64>,
    law: SpringLaw,
    collisions: Option<CollisionSettings>,
}

impl ModelBuilder {
    /// The builder's current extent, to [`Self::rollback`] to.
    pub fn mark(&self) -> Mark {
        Mark {
            particles: self.masses.len(),
            springs: self.springs.len(),
            anchors: self.anchors.len(),
            obstacles: self.obstacles.len(),
            constraints: self.constraints.len(),
            bodies: self.bodies.len(),
            obstacle_meshes: self.obstacle_meshes.len(),
            gravity: self.gravity,
            law: self.law,
            collisions: self.collisions,
        }
    }

    /// Removes everything appended since `mark` and restores its settings (gravity, spring
    /// law, collisions). Pins ([`Self::fix`], [`Self::unfix`]) of particles that existed at
    /// the mark are not undone. A mark taken after a rollback past it is out of date: the
    /// arrays are only ever cut, never extended, by this call.
    pub fn rollback(&mut self, mark: Mark) {
        let n = mark.particles;
        self.positions.truncate(n);
        self.velocities.truncate(n);
        self.masses.truncate(n);
        self.fixed.truncate(n);
        let s = mark.springs;
        self.springs.ends.truncate(s);
        self.springs.rest_length.truncate(s);
        self.springs.stiffness.truncate(s);
        self.springs.damping.truncate(s);
        self.anchors.truncate(mark.anchors);
        self.obstacles.truncate(mark.obstacles);
        self.constraints.truncate(mark.constraints);
        self.bodies.truncate(mark.bodies);
        self.obstacle_meshes.truncate(mark.obstacle_meshes);
        self.gravity = mark.gravity;
        self.law = mark.law;
        self.collisions = mark.collisions;
    }

    /// Runs `f` on the builder; when it fails, everything it appended is removed again
    /// ([`Self::rollback`]), so that the builder is as before the call. For calls that add
    /// many elements one by one, e.g. [`Self::add_cloth`]:
    ///
    /// ```
    /// use hooke_core::{ClothSpec, ModelBuilder};
    /// let mut b = ModelBuilder::new();
    /// let bad = ClothSpec { rows: 3, cols: 3, stiffness: -1.0, ..Default::default() };
    /// assert!(b.all_or_nothing(|b| b.add_cloth(&bad)).is_err());
    /// assert_eq!(b.particle_count(), 0);
    /// ```
    pub fn all_or_nothing<T, E>(&mut self, f: impl FnOnce(&mut Self) -> Result<T, E>) -> Result<T, E> {
        let mark = self.mark();
        let out = f(self);
        if out.is_err() {
            self.rollback(mark);
        }
        out
    }

    /// Adds particles at `positions` with `masses` and `velocities` (one each per position);
    /// returns their indices. Every row is checked before any is added: a bad row is an error
    /// naming the particle index it would have had, and leaves the builder unchanged.
    pub fn add_particles(
        &mut self,
        positions: &[Vector3<f64>],
        masses: &[f64],
        velocities: &[Vector3<f64>],
    ) -> Result<Range<usize>> {
        let n = positions.len();
        for (what, got) in
            [("masses (one per position)", masses.len()), ("velocities (one per position)", velocities.len())]
        {
            if got != n {
                return Err(Error::ShapeMismatch { what, expected: n, got });
            }
        }
        let first = self.masses.len();
        for (k, ((x, &m), v)) in positions.iter().zip(masses).zip(velocities).enumerate() {
            check_new_particle(first + k, x, m, v)?;
        }
        for ((x, &m), v) in positions.iter().zip(masses).zip(velocities) {
            self.push_particle(*x, m, *v);
        }
        Ok(first..first + n)
    }

    /// Adds springs between the particle pairs `ends` with `stiffness`, `damping` and
    /// `rest_lengths` (one each per pair; `None`: the current distance); returns their
    /// indices. Every spring is checked before any is added, as by [`Self::add_spring`], so a
    /// bad one is an error naming the spring index it would have had and leaves the builder
    /// unchanged.
    pub fn add_springs(
        &mut self,
        ends: &[[usize; 2]],
        stiffness: &[f64],
        damping: &[f64],
        rest_lengths: &[Option<f64>],
    ) -> Result<Range<usize>> {
        let n = ends.len();
        for (what, got) in [
            ("stiffness (one per spring)", stiffness.len()),
            ("damping (one per spring)", damping.len()),
            ("rest_lengths (one per spring)", rest_lengths.len()),
        ] {
            if got != n {
                return Err(Error::ShapeMismatch { what, expected: n, got });
            }
        }
        let first = self.springs.len();
        let checked = ends
            .iter()
            .enumerate()
            .map(|(q, &[i, j])| self.check_spring(first + q, i, j, stiffness[q], damping[q], rest_lengths[q]))
            .collect::<Result<Vec<_>>>()?;
        for s in checked {
            self.push_spring(s);
        }
        Ok(first..first + n)
    }

    /// Pins every particle of `indices` ([`Self::fix`]); all are checked first, so an index out
    /// of range pins none.
    pub fn fix_all(&mut self, indices: &[usize]) -> Result<()> {
        self.check_particles(indices)?;
        for &i in indices {
            self.fixed[i] = true;
        }
        Ok(())
    }

    /// Checks that every particle of `indices` exists, in order: the first that does not is
    /// [`Error::IndexOutOfRange`]. Changes nothing.
    pub fn check_particles(&self, indices: &[usize]) -> Result<()> {
        for &i in indices {
            self.check_particle(i)?;
        }
        Ok(())
    }
}
