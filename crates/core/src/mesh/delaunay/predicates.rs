//! The exact geometric predicates of [`super::delaunay`]: [`robust`]'s adaptive `orient3d`,
//! `insphere` and `orient2d`, signs turned to this crate's convention (`orient` is positive for a
//! positively oriented tet, `insphere` for a point strictly inside the circumsphere), and the
//! collinearity test of the first tet's search.

use robust::Coord3D;

use super::Point;

#[inline]
pub(super) fn coord(p: &Point) -> Coord3D<f64> {
    Coord3D { x: p[0], y: p[1], z: p[2] }
}

/// Exact orientation of `abcd`, with this crate's sign: `> 0` when
/// `(b - a) . ((c - a) x (d - a)) > 0`, `0` when coplanar. Only the sign is meaningful.
#[inline]
pub(super) fn orient(a: &Point, b: &Point, c: &Point, d: &Point) -> f64 {
    // robust's orient3d is positive when d is below the counter-clockwise abc: the opposite sign.
    -robust::orient3d(coord(a), coord(b), coord(c), coord(d))
}

/// Exact in-sphere test for a positively oriented (by [`orient`]) tet `abcd`: `> 0` when `e` is
/// strictly inside its circumsphere, `0` on it. Only the sign is meaningful.
#[inline]
pub(super) fn insphere(a: &Point, b: &Point, c: &Point, d: &Point, e: &Point) -> f64 {
    // robust's insphere wants robust's positive orientation: swap a and b.
    robust::insphere(coord(b), coord(a), coord(c), coord(d), coord(e))
}

/// Exact collinearity of three points: every coordinate-plane projection is collinear.
pub(super) fn collinear(a: &Point, b: &Point, c: &Point) -> bool {
    let proj = |p: &Point, i: usize, j: usize| robust::Coord { x: p[i], y: p[j] };
    [(0, 1), (1, 2), (2, 0)]
        .iter()
        .all(|&(i, j)| robust::orient2d(proj(a, i, j), proj(b, i, j), proj(c, i, j)) == 0.0)
}
