//! Unit tests of the model builder: every validation path names the element and its problem,
//! and the batch insertions leave the builder unchanged when one element is bad.

use nalgebra::Vector3;

use super::*;
use crate::error::{Error, Result};

fn two() -> ModelBuilder {
    let mut b = ModelBuilder::new();
    b.add_particle([0.0; 3], 1.0, [0.0; 3]).unwrap();
    b.add_particle([1.0, 0.0, 0.0], 1.0, [0.0; 3]).unwrap();
    b
}

#[test]
fn rejects_bad_mass_naming_the_particle() {
    let mut b = two();
    let e = b.add_particle([0.0; 3], -1.0, [0.0; 3]).unwrap_err();
    assert_eq!(e.to_string(), "particle 2: mass must be finite and > 0, got -1");
    let e = b.add_particle([0.0; 3], f64::NAN, [0.0; 3]).unwrap_err();
    assert!(e.to_string().contains("mass must be finite"), "{e}");
    let e = b.add_particle([0.0, f64::INFINITY, 0.0], 1.0, [0.0; 3]).unwrap_err();
    assert!(e.to_string().starts_with("particle 2: position must be finite"), "{e}");
    let e = b.add_particle([0.0; 3], 1.0, [f64::NAN, 0.0, 0.0]).unwrap_err();
    assert!(e.to_string().starts_with("particle 2: velocity must be finite"), "{e}");
}

#[test]
fn rejects_bad_springs_naming_the_spring() {
    let mut b = two();
    let e = b.add_spring(0, 5, 1.0, 0.0, None).unwrap_err();
    assert_eq!(e, Error::IndexOutOfRange { what: "particle", index: 5, len: 2 });
    assert_eq!(e.to_string(), "particle index 5 is out of range (there are 2)");
    let e = b.add_spring(1, 1, 1.0, 0.0, None).unwrap_err();
    assert!(e.to_string().starts_with("spring 0: both ends are particle 1"), "{e}");
    let e = b.add_spring(0, 1, -1.0, 0.0, None).unwrap_err();
    assert_eq!(e.to_string(), "spring 0: stiffness must be >= 0, got -1");
    let e = b.add_spring(0, 1, 1.0, -2.0, None).unwrap_err();
    assert_eq!(e.to_string(), "spring 0: damping must be >= 0, got -2");
    let e = b.add_spring(0, 1, 1.0, 0.0, Some(f64::NAN)).unwrap_err();
    assert_eq!(e.to_string(), "spring 0: rest length must be finite, got NaN");
    let e = b.add_spring(0, 1, 1.0, 0.0, Some(-0.5)).unwrap_err();
    assert_eq!(e.to_string(), "spring 0: rest length must be >= 0, got -0.5");
    b.set_spring_law(SpringLaw::Strain);
    let e = b.add_spring(0, 1, 1.0, 0.0, Some(0.0)).unwrap_err();
    assert!(e.to_string().contains("strain law"), "{e}");
    assert_eq!(b.add_spring(0, 1, 1.0, 0.0, None).unwrap(), 0);
    assert_eq!(b.build().unwrap().springs().rest_length, vec![1.0]);
}

#[test]
fn rejects_bad_obstacles_constraints_and_names() {
    let mut b = two();
    let e = b.add_plane([0.0; 3], [0.0; 3], 1.0, 0.0, 0.0).unwrap_err();
    assert_eq!(e.to_string(), "obstacle 0: normal must be non-zero");
    let e = b.add_sphere([0.0; 3], 0.0, 1.0, 0.0, 0.0).unwrap_err();
    assert_eq!(e.to_string(), "obstacle 0: radius must be finite and > 0, got 0");
    let e = b.add_sphere([0.0; 3], 1.0, 1.0, 0.0, -0.1).unwrap_err();
    assert_eq!(e.to_string(), "obstacle 0: friction must be >= 0, got -0.1");
    let e = b.add_distance_constraint(0, 0, None, DistanceKind::Equal).unwrap_err();
    assert!(e.to_string().starts_with("constraint 0: both ends"), "{e}");
    let e = b.add_distance_constraint(0, 1, Some(-1.0), DistanceKind::Max).unwrap_err();
    assert_eq!(e.to_string(), "constraint 0: length must be >= 0, got -1");
    let e = b.fix(9).unwrap_err();
    assert_eq!(e.to_string(), "particle index 9 is out of range (there are 2)");
    let e = b.set_gravity([0.0, f64::NAN, 0.0]).unwrap_err();
    assert!(e.to_string().starts_with("invalid gravity: gravity must be finite"), "{e}");
    let e = SpringLaw::from_name("cubic").unwrap_err();
    assert_eq!(e.to_string(), "unknown spring law \"cubic\"; expected one of: linear, strain");
    let e = b.add_anchor(0, None, -1.0, 0.0).unwrap_err();
    assert_eq!(e.to_string(), "anchor 0: stiffness must be >= 0, got -1");
}

#[test]
fn fixed_particles_get_zero_inverse_mass_and_velocity() {
    let mut b = ModelBuilder::new();
    b.add_particle([0.0; 3], 2.0, [1.0, 2.0, 3.0]).unwrap();
    b.add_particle([1.0, 0.0, 0.0], 4.0, [1.0, 0.0, 0.0]).unwrap();
    b.fix(0).unwrap();
    let m = b.build().unwrap();
    assert_eq!(m.inv_masses(), &[0.0, 0.25]);
    assert_eq!(m.initial_state().v[0], Vector3::zeros());
    assert_eq!(m.initial_state().v[1], Vector3::new(1.0, 0.0, 0.0));
}

#[test]
fn a_failing_particle_batch_leaves_the_builder_unchanged() {
    let mut b = two();
    let x = [Vector3::new(0.0, 1.0, 0.0), Vector3::new(0.0, 2.0, 0.0), Vector3::new(0.0, 3.0, 0.0)];
    let v = [Vector3::zeros(); 3];
    let e = b.add_particles(&x, &[1.0, -1.0, 1.0], &v).unwrap_err();
    assert_eq!(e.to_string(), "particle 3: mass must be finite and > 0, got -1");
    assert_eq!(b.particle_count(), 2);
    assert_eq!(b, two());
    let e = b.add_particles(&x, &[1.0; 2], &v).unwrap_err();
    assert!(matches!(e, Error::ShapeMismatch { expected: 3, got: 2, .. }), "{e}");
    assert_eq!(b.particle_count(), 2);
    assert_eq!(b.add_particles(&x, &[1.0; 3], &v).unwrap(), 2..5);
    assert_eq!(b.particle_count(), 5);
    assert_eq!(b.position(4), Some(x[2]));
}

#[test]
fn a_failing_spring_batch_or_pin_list_leaves_the_builder_unchanged() {
    let mut b = two();
    b.add_particle([0.0, 1.0, 0.0], 1.0, [0.0; 3]).unwrap();
    let before = b.clone();
    let e = b.add_springs(&[[0, 1], [1, 2], [2, 2]], &[1.0; 3], &[0.0; 3], &[None; 3]).unwrap_err();
    assert!(e.to_string().starts_with("spring 2: both ends are particle 2"), "{e}");
    assert_eq!(b, before);
    assert_eq!(b.add_springs(&[[0, 1], [1, 2]], &[1.0; 2], &[0.0; 2], &[None, Some(2.0)]).unwrap(), 0..2);
    assert_eq!(b.spring_count(), 2);
    let before = b.clone();
    let e = b.fix_all(&[0, 7]).unwrap_err();
    assert_eq!(e.to_string(), "particle index 7 is out of range (there are 3)");
    assert_eq!(b, before);
    b.fix_all(&[0, 2]).unwrap();
    assert_eq!(b.build().unwrap().fixed(), &[true, false, true]);
}

#[test]
fn all_or_nothing_undoes_a_failing_composite_call() {
    let mut b = two();
    b.add_spring(0, 1, 1.0, 0.0, None).unwrap();
    let before = b.clone();
    let r: Result<()> = b.all_or_nothing(|b| {
        b.add_particle([0.0, 5.0, 0.0], 1.0, [0.0; 3])?;
        b.add_spring(0, 2, 1.0, 0.0, None)?;
        b.set_gravity([0.0; 3])?;
        b.add_spring(2, 2, 1.0, 0.0, None)?;
        Ok(())
    });
    assert!(r.is_err());
    assert_eq!(b, before);
}
