//! Separating-axis overlap tests of closed convex sets: a triangle against a tet
//! (`triangle_meets_tet`) and a triangle against a triangle (`triangles_meet`), conservative by a
//! tolerance so that a pair called apart is apart. Seed part 11's tets must cover the solid; these
//! decide which lattice tets a surface triangle passes through.

use nalgebra::Vector3;

/// Whether two convex point sets overlap on every axis of `axes` (the separating axis test):
/// `false` as soon as their projections on one axis are apart by more than `tol` (a length).
/// Axes of (near) zero length are skipped, so the test errs only towards overlap: a pair it
/// calls apart is apart.
fn overlap_on_axes(a: &[Vector3<f64>], b: &[Vector3<f64>], axes: &[Vector3<f64>], tol: f64) -> bool {
    let range = |p: &[Vector3<f64>], n: &Vector3<f64>| {
        p.iter().map(|q| q.dot(n)).fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| (l.min(x), h.max(x)))
    };
    axes.iter().all(|n| {
        let len = n.norm();
        if len == 0.0 || !len.is_finite() {
            return true;
        }
        let ((a0, a1), (b0, b1)) = (range(a, n), range(b, n));
        let slack = tol * len;
        a1 >= b0 - slack && b1 >= a0 - slack
    })
}

/// Pushes `u x v`, or nothing where `u` and `v` are (nearly) parallel.
fn push_cross(axes: &mut Vec<Vector3<f64>>, u: &Vector3<f64>, v: &Vector3<f64>) {
    let c = u.cross(v);
    if c.norm_squared() > 1e-24 * u.norm_squared() * v.norm_squared() {
        axes.push(c);
    }
}

/// Whether the triangle `tri` and the tet `tet` (closed sets) meet, up to `tol`: the separating
/// axis test over the triangle's normal, the tet's four face normals and the 18 crossings of
/// their edges. Conservative: a pair it calls apart is apart by at least about `tol`.
pub(super) fn triangle_meets_tet(tri: &[Vector3<f64>; 3], tet: &[Vector3<f64>; 4], tol: f64) -> bool {
    let mut axes = Vec::with_capacity(23);
    let te = [tri[1] - tri[0], tri[2] - tri[1], tri[0] - tri[2]];
    push_cross(&mut axes, &te[0], &te[2]);
    let ke = [
        tet[1] - tet[0],
        tet[2] - tet[0],
        tet[3] - tet[0],
        tet[2] - tet[1],
        tet[3] - tet[1],
        tet[3] - tet[2],
    ];
    for (u, v) in [(0, 1), (0, 2), (1, 2), (3, 4)] {
        push_cross(&mut axes, &ke[u], &ke[v]);
    }
    for u in &te {
        for v in &ke {
            push_cross(&mut axes, u, v);
        }
    }
    overlap_on_axes(tri, tet, &axes, tol)
}

/// Whether two triangles meet, up to `tol` (the separating axis test over both normals and
/// the 9 crossings of their edges; conservative as [`triangle_meets_tet`], and coplanar
/// triangles count as meeting where their planes' slabs do).
pub(super) fn triangles_meet(a: &[Vector3<f64>; 3], b: &[Vector3<f64>; 3], tol: f64) -> bool {
    let mut axes = Vec::with_capacity(11);
    let ae = [a[1] - a[0], a[2] - a[1], a[0] - a[2]];
    let be = [b[1] - b[0], b[2] - b[1], b[0] - b[2]];
    push_cross(&mut axes, &ae[0], &ae[2]);
    push_cross(&mut axes, &be[0], &be[2]);
    for u in &ae {
        for v in &be {
            push_cross(&mut axes, u, v);
        }
    }
    overlap_on_axes(a, b, &axes, tol)
}
