//! Tests of [`super::delaunay`] and its parts: predicate signs, the Hilbert key and insertion
//! order, validity (orientation, no overlap, empty circumspheres, boundary on the brute-force
//! hull) on random, lattice, co-spherical, flat and extreme point sets, link consistency during
//! insertion, and the messages of rejected inputs.

use std::collections::HashMap;
use std::time::Instant;

use super::order::{hilbert_key, insertion_order, spread3};
use super::predicates::{insphere, orient};
use super::triangulation::{DEAD, INF, Triangulation, sorted_face};
use super::*;
use crate::testing::Lcg;

fn pt(p: &Vector3<f64>) -> Point {
    (*p).into()
}

/// `n` points: the 8 corners of the unit cube, then uniform ones inside.
fn cube_points(n: usize, seed: u64) -> Vec<Vector3<f64>> {
    let mut rng = Lcg::new(seed);
    let mut points: Vec<Vector3<f64>> =
        (0..8).map(|k| Vector3::new((k & 1) as f64, ((k >> 1) & 1) as f64, ((k >> 2) & 1) as f64)).collect();
    while points.len() < n {
        points.push(Vector3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()));
    }
    points
}

/// An `nx x ny x nz` grid of integer points: heavily co-spherical and coplanar.
fn grid(nx: usize, ny: usize, nz: usize) -> Vec<Vector3<f64>> {
    let mut points = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                points.push(Vector3::new(i as f64, j as f64, k as f64));
            }
        }
    }
    points
}

fn corners(points: &[Vector3<f64>], t: &[u32; 4]) -> [Point; 4] {
    t.map(|v| pt(&points[v as usize]))
}

/// The O(n log n) checks: indices in range, every tet strictly positive (exact), every point
/// used, every face in one or two tets, the boundary faces a closed surface. Returns the sum of
/// 6 x volume and the boundary faces as (tet, slot of the opposite vertex).
fn check_valid(points: &[Vector3<f64>], tets: &[[u32; 4]]) -> (f64, Vec<(usize, usize)>) {
    let n = points.len();
    let mut used = vec![false; n];
    let mut volume6 = 0.0;
    let mut faces = Vec::with_capacity(4 * tets.len());
    for (t, tet) in tets.iter().enumerate() {
        for &v in tet {
            assert!((v as usize) < n, "tet {t} has vertex {v} of {n}");
            used[v as usize] = true;
        }
        let [a, b, c, d] = corners(points, tet);
        assert!(orient(&a, &b, &c, &d) > 0.0, "tet {t} {tet:?} is not positively oriented");
        volume6 += crate::mesh::tet_volume6(
            &points[tet[0] as usize],
            &points[tet[1] as usize],
            &points[tet[2] as usize],
            &points[tet[3] as usize],
        );
        for s in 0..4 {
            faces.push((sorted_face(tet, s), t, s));
        }
    }
    if let Some(v) = used.iter().position(|&u| !u) {
        panic!("point {v} is a vertex of no tet");
    }
    faces.sort_unstable();
    let mut boundary = Vec::new();
    let mut i = 0;
    while i < faces.len() {
        let mut j = i + 1;
        while j < faces.len() && faces[j].0 == faces[i].0 {
            j += 1;
        }
        match j - i {
            1 => boundary.push((faces[i].1, faces[i].2)),
            2 => {
                // The two tets are on opposite sides of the shared face.
                let (t, s) = (faces[i].1, faces[i].2);
                let (u, r) = (faces[i + 1].1, faces[i + 1].2);
                let mut q = corners(points, &tets[t]);
                q[s] = pt(&points[tets[u][r] as usize]);
                assert!(orient(&q[0], &q[1], &q[2], &q[3]) < 0.0, "tets {t} and {u} overlap");
            }
            k => panic!("face {:?} is in {k} tets", faces[i].0),
        }
        i = j;
    }
    // Closed boundary: every boundary edge in exactly two boundary faces.
    let mut edges: Vec<[u32; 2]> = Vec::new();
    for &(t, s) in &boundary {
        let f: Vec<u32> = (0..4).filter(|&j| j != s).map(|j| tets[t][j]).collect();
        for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[0], f[2])] {
            edges.push([a.min(b), a.max(b)]);
        }
    }
    edges.sort_unstable();
    for pair in edges.chunks(2) {
        assert!(pair.len() == 2 && pair[0] == pair[1], "boundary edge {:?} is not in two faces", pair[0]);
    }
    for w in edges.windows(3) {
        assert!(!(w[0] == w[1] && w[1] == w[2]), "boundary edge {:?} in more than two faces", w[0]);
    }
    (volume6, boundary)
}

/// Brute force: no point strictly inside any tet's circumsphere.
fn check_empty_spheres(points: &[Vector3<f64>], tets: &[[u32; 4]]) {
    for (t, tet) in tets.iter().enumerate() {
        let [a, b, c, d] = corners(points, tet);
        for (i, p) in points.iter().enumerate() {
            assert!(
                insphere(&a, &b, &c, &d, &pt(p)) <= 0.0,
                "point {i} is inside the circumsphere of tet {t} {tet:?}"
            );
        }
    }
}

/// Brute force: every boundary face lies on a supporting plane of the points, so the closed
/// boundary surface is the hull's.
fn check_boundary_on_hull(points: &[Vector3<f64>], tets: &[[u32; 4]], boundary: &[(usize, usize)]) {
    for &(t, s) in boundary {
        let mut q = corners(points, &tets[t]);
        for (i, p) in points.iter().enumerate() {
            q[s] = pt(p);
            assert!(
                orient(&q[0], &q[1], &q[2], &q[3]) >= 0.0,
                "point {i} is outside boundary face {s} of tet {t}"
            );
        }
    }
}

/// Brute-force convex hull of points in general position: the outward triangles with every
/// other point strictly inside, as sorted index triples, and the hull volume.
fn brute_hull(points: &[Vector3<f64>]) -> (Vec<[u32; 3]>, f64) {
    let n = points.len();
    let centre = points.iter().sum::<Vector3<f64>>() / n as f64;
    let mut facets = Vec::new();
    let mut volume = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let (a, b, c) = (pt(&points[i]), pt(&points[j]), pt(&points[k]));
                let sides: Vec<f64> = (0..n)
                    .filter(|&m| m != i && m != j && m != k)
                    .map(|m| orient(&a, &b, &c, &pt(&points[m])))
                    .collect();
                if sides.iter().all(|&o| o > 0.0) || sides.iter().all(|&o| o < 0.0) {
                    facets.push([i as u32, j as u32, k as u32]);
                    volume +=
                        crate::mesh::tet_volume6(&centre, &points[i], &points[j], &points[k]).abs() / 6.0;
                }
            }
        }
    }
    facets.sort_unstable();
    (facets, volume)
}

#[test]
fn predicates_have_this_crates_signs() {
    let (a, b, c, d) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let v6 = crate::mesh::tet_volume6(&a.into(), &b.into(), &c.into(), &d.into());
    assert!(v6 > 0.0);
    assert!(orient(&a, &b, &c, &d) > 0.0);
    assert!(orient(&b, &a, &c, &d) < 0.0);
    assert_eq!(orient(&a, &b, &c, &[0.3, 0.3, 0.0]), 0.0);
    // Circumcentre (0.5, 0.5, 0.5), radius^2 0.75.
    assert!(insphere(&a, &b, &c, &d, &[0.5, 0.5, 0.5]) > 0.0);
    assert!(insphere(&a, &b, &c, &d, &[1.0, 1.0, 1.01]) < 0.0);
    assert_eq!(insphere(&a, &b, &c, &d, &[1.0, 1.0, 1.0]), 0.0);
    assert!(collinear(&a, &[1.0, 1.0, 1.0], &[3.0, 3.0, 3.0]));
    assert!(!collinear(&a, &[1.0, 1.0, 1.0], &[3.0, 3.0, 3.0 + 1e-15]));
}

#[test]
fn hilbert_key_visits_every_cell_through_face_neighbours() {
    let bits = 3;
    let side = 1u32 << bits;
    let mut cells = vec![[0u32; 3]; (side * side * side) as usize];
    let mut seen = vec![false; cells.len()];
    for x in 0..side {
        for y in 0..side {
            for z in 0..side {
                let key = hilbert_key([x, y, z], bits) as usize;
                assert!(!seen[key], "key {key} twice");
                seen[key] = true;
                cells[key] = [x, y, z];
            }
        }
    }
    for w in cells.windows(2) {
        let d: u32 = (0..3).map(|i| w[0][i].abs_diff(w[1][i])).sum();
        assert_eq!(d, 1, "consecutive cells {:?} and {:?} are not face neighbours", w[0], w[1]);
    }
}

#[test]
fn spread3_moves_bit_i_to_bit_3i() {
    for x in [0u32, 1, 0x1f_ffff, 0x15_5555, 0x0a_aaaa, 123_456, 0x10_0001] {
        let naive = (0..21).fold(0u64, |acc, i| acc | (u64::from((x >> i) & 1) << (3 * i)));
        assert_eq!(spread3(x), naive, "{x:#x}");
    }
}

#[test]
fn insertion_order_is_a_permutation() {
    let points = cube_points(20_000, 3);
    let mut order = insertion_order(&points);
    order.sort_unstable();
    assert!(order.iter().enumerate().all(|(i, &v)| v as usize == i));
}

#[test]
fn random_cube_points_are_delaunay_and_fill_the_cube() {
    for seed in 0..4 {
        let points = cube_points(200, seed);
        let tets = delaunay(&points).unwrap();
        let (volume6, boundary) = check_valid(&points, &tets);
        assert!((volume6 / 6.0 - 1.0).abs() < 1e-12, "volume {} != 1", volume6 / 6.0);
        check_empty_spheres(&points, &tets);
        check_boundary_on_hull(&points, &tets, &boundary);
        // The hull is the cube: boundary faces lie on its faces.
        for &(t, s) in &boundary {
            let f: Vec<Vector3<f64>> =
                (0..4).filter(|&j| j != s).map(|j| points[tets[t][j] as usize]).collect();
            assert!(
                (0..3).any(|ax| f.iter().all(|p| p[ax] == 0.0) || f.iter().all(|p| p[ax] == 1.0)),
                "boundary face {f:?} is not on the cube"
            );
        }
    }
}

#[test]
fn random_ball_points_have_the_brute_force_hull() {
    let mut rng = Lcg::new(11);
    let mut points = Vec::new();
    while points.len() < 40 {
        let p = rng.vec3(1.0);
        if p.norm() < 1.0 {
            points.push(p + Vector3::new(3.0, -2.0, 1.0));
        }
    }
    let tets = delaunay(&points).unwrap();
    let (volume6, boundary) = check_valid(&points, &tets);
    check_empty_spheres(&points, &tets);
    let (hull, hull_volume) = brute_hull(&points);
    let mut faces: Vec<[u32; 3]> = boundary.iter().map(|&(t, s)| sorted_face(&tets[t], s)).collect();
    faces.sort_unstable();
    assert_eq!(faces, hull);
    assert!((volume6 / 6.0 - hull_volume).abs() < 1e-12 * hull_volume, "{} != {hull_volume}", volume6 / 6.0);
}

#[test]
fn integer_grid_has_no_flat_tet_and_exact_volume() {
    let points = grid(6, 6, 6);
    let tets = delaunay(&points).unwrap();
    let (volume6, boundary) = check_valid(&points, &tets);
    // Integer coordinates: each 6 x volume is an exact integer, so is the sum.
    assert_eq!(volume6, 6.0 * 125.0);
    check_empty_spheres(&points, &tets);
    check_boundary_on_hull(&points, &tets, &boundary);
}

#[test]
fn flat_and_thin_grids_work() {
    for (nx, ny, nz) in [(2, 2, 2), (8, 8, 2), (2, 2, 9), (12, 3, 3), (5, 4, 3)] {
        let points = grid(nx, ny, nz);
        let tets = delaunay(&points).unwrap();
        let (volume6, boundary) = check_valid(&points, &tets);
        assert_eq!(volume6, 6.0 * ((nx - 1) * (ny - 1) * (nz - 1)) as f64, "{nx}x{ny}x{nz}");
        check_empty_spheres(&points, &tets);
        check_boundary_on_hull(&points, &tets, &boundary);
    }
}

#[test]
fn collinear_and_coplanar_runs_on_the_hull_work() {
    // 50 points on one edge of the hull, then the two that make it 3D.
    let mut points: Vec<Vector3<f64>> = (0..50).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
    points.push(Vector3::new(0.0, 1.0, 0.0));
    points.push(Vector3::new(0.0, 0.0, 1.0));
    let tets = delaunay(&points).unwrap();
    let (volume6, boundary) = check_valid(&points, &tets);
    assert_eq!(volume6, 49.0);
    check_empty_spheres(&points, &tets);
    check_boundary_on_hull(&points, &tets, &boundary);

    // A 5 x 4 grid as the base of a pyramid, its apex last.
    let mut points = grid(5, 4, 1);
    points.push(Vector3::new(1.5, 1.0, 2.0));
    let tets = delaunay(&points).unwrap();
    let (volume6, boundary) = check_valid(&points, &tets);
    assert_eq!(volume6, 2.0 * 12.0 * 2.0);
    check_empty_spheres(&points, &tets);
    check_boundary_on_hull(&points, &tets, &boundary);
}

#[test]
fn co_spherical_points_work() {
    // The 30 integer points with x^2 + y^2 + z^2 = 9: one common circumsphere.
    let mut points = Vec::new();
    for x in -3i32..=3 {
        for y in -3i32..=3 {
            for z in -3i32..=3 {
                if x * x + y * y + z * z == 9 {
                    points.push(Vector3::new(x as f64, y as f64, z as f64));
                }
            }
        }
    }
    assert_eq!(points.len(), 30);
    let tets = delaunay(&points).unwrap();
    let (_, boundary) = check_valid(&points, &tets);
    check_empty_spheres(&points, &tets);
    check_boundary_on_hull(&points, &tets, &boundary);
}

#[test]
fn lattice_with_outer_layer_and_jitter_works() {
    // The tetrahedraliser's kind of input: a jittered lattice plus an exact one around it.
    let mut rng = Lcg::new(5);
    let mut points = Vec::new();
    for p in grid(12, 12, 12) {
        let inner = p.iter().all(|&c| c > 0.0 && c < 11.0);
        let jitter = if inner { rng.vec3(0.1) } else { Vector3::zeros() };
        points.push(p * 0.5 + jitter);
    }
    let tets = delaunay(&points).unwrap();
    let (volume6, boundary) = check_valid(&points, &tets);
    assert!((volume6 / 6.0 - 5.5f64.powi(3)).abs() < 1e-9);
    check_boundary_on_hull(&points, &tets, &boundary);
}

#[test]
fn same_points_give_the_same_tets() {
    for points in [cube_points(3000, 7), grid(7, 5, 6)] {
        let first = delaunay(&points).unwrap();
        let second = delaunay(&points).unwrap();
        assert_eq!(first, second);
    }
}

/// The internal invariants: links are mutual and join equal faces, live tets link only to
/// live tets, a ghost has one vertex at infinity, a real tet is positive, and the two tets on
/// a face are on opposite sides of it.
fn check_links(tri: &Triangulation) {
    let live = |t: usize| tri.tets[t].v[0] != DEAD;
    for t in (0..tri.tets.len()).filter(|&t| live(t)) {
        let v = tri.tets[t].v;
        let infinite = v.iter().filter(|&&x| x == INF).count();
        assert!(infinite <= 1, "tet {t} {v:?}");
        if infinite == 0 {
            let [a, b, c, d] = v.map(|x| *tri.point(x));
            assert!(orient(&a, &b, &c, &d) > 0.0, "tet {t} {v:?} is not positive");
        }
        for s in 0..4 {
            let link = tri.tets[t].n[s];
            let (u, r) = ((link >> 2) as usize, (link & 3) as usize);
            assert!(live(u), "tet {t} links to free slot {u}");
            assert_eq!(tri.tets[u].n[r], (t as u32) << 2 | s as u32, "link {t}.{s} -> {u}.{r} is one-way");
            assert_eq!(sorted_face(&v, s), sorted_face(&tri.tets[u].v, r), "{t}.{s} and {u}.{r}");
            // Opposite sides: the apex of u lies beyond face s of t, if both are real there.
            let apex = tri.tets[u].v[r];
            if !v.contains(&INF) && apex != INF {
                assert!(tri.orient_with(t, s, tri.point(apex)) < 0.0, "{t} and {u} overlap");
            }
        }
    }
}

#[test]
fn links_stay_consistent_during_insertion() {
    for points in [cube_points(400, 6), grid(5, 6, 4)] {
        let order = insertion_order(&points);
        let pts: Vec<Point> = order.iter().map(|&i| pt(&points[i as usize])).collect();
        let simplex = initial_simplex(&pts).unwrap();
        let mut tri = Triangulation::new(&pts, &order, simplex);
        check_links(&tri);
        for v in 0..pts.len() as u32 {
            if !simplex.contains(&v) {
                tri.insert(v).unwrap();
                if v % 7 == 0 {
                    check_links(&tri);
                }
            }
        }
        check_links(&tri);
    }
}

#[test]
fn walk_and_exhaustive_location_agree_on_containment() {
    let points = cube_points(300, 2);
    let order = insertion_order(&points);
    let pts: Vec<Point> = order.iter().map(|&i| pt(&points[i as usize])).collect();
    let simplex = initial_simplex(&pts).unwrap();
    let mut tri = Triangulation::new(&pts, &order, simplex);
    // Insert the first 250 ranks; locate the rest both ways.
    for v in 0..250 {
        if !simplex.contains(&v) {
            tri.insert(v).unwrap();
        }
    }
    for v in 250..300u32 {
        if simplex.contains(&v) {
            continue;
        }
        let p = *tri.point(v);
        for t in [tri.locate(v).unwrap(), tri.locate_exhaustive(v).unwrap()] {
            match tri.ghost_slot(t) {
                None => assert!((0..4).all(|i| tri.orient_with(t, i, &p) >= 0.0)),
                Some(k) => assert!(tri.orient_with(t, k, &p) > 0.0),
            }
            assert!(tri.in_conflict(t, &p));
        }
    }
}

#[test]
fn many_random_points_are_valid() {
    let n = if cfg!(debug_assertions) { 10_000 } else { 100_000 };
    let points = cube_points(n, 1);
    let start = Instant::now();
    let tets = delaunay(&points).unwrap();
    let elapsed = start.elapsed();
    eprintln!("delaunay of {n} points: {} tets in {elapsed:?}", tets.len());
    let (volume6, _) = check_valid(&points, &tets);
    assert!((volume6 / 6.0 - 1.0).abs() < 1e-9, "volume {} != 1", volume6 / 6.0);
    // Empty spheres on a sample of tets against the points near them would need a grid;
    // check the local Delaunay property instead: for each interior face, the opposite vertex
    // of one tet is not inside the other's circumsphere.
    let mut faces: HashMap<[u32; 3], (usize, usize)> = HashMap::with_capacity(2 * tets.len());
    for (t, tet) in tets.iter().enumerate() {
        for s in 0..4 {
            let key = sorted_face(tet, s);
            if let Some(&(u, _)) = faces.get(&key) {
                let [a, b, c, d] = corners(&points, &tets[u]);
                let e = pt(&points[tet[s] as usize]);
                assert!(
                    insphere(&a, &b, &c, &d, &e) <= 0.0,
                    "faces of tets {u} and {t} are not locally Delaunay"
                );
            } else {
                faces.insert(key, (t, s));
            }
        }
    }
}

#[test]
fn extreme_scales_work_inside_the_limits() {
    for scale in [1e-45, 1e45] {
        let points: Vec<Vector3<f64>> = cube_points(200, 9).iter().map(|p| p * scale).collect();
        let tets = delaunay(&points).unwrap();
        let (volume6, boundary) = check_valid(&points, &tets);
        assert!((volume6 / 6.0 / scale.powi(3) - 1.0).abs() < 1e-12, "scale {scale:e}");
        check_boundary_on_hull(&points, &tets, &boundary);
        assert_eq!(tets, delaunay(&cube_points(200, 9)).unwrap(), "the same tets at scale {scale:e}");
    }
}

#[test]
fn bad_points_are_rejected_with_a_reason() {
    let message = |points: &[Vector3<f64>]| delaunay(points).unwrap_err().to_string();
    let three = &cube_points(8, 0)[..3];
    assert_eq!(message(three), "invalid points: a tetrahedralisation needs at least 4 points, got 3");

    let plane: Vec<Vector3<f64>> = grid(5, 4, 1);
    assert_eq!(
        message(&plane),
        "invalid points: all 20 points are coplanar; a tetrahedralisation needs 4 points off one plane"
    );
    let line: Vec<Vector3<f64>> = (0..6).map(|i| Vector3::new(i as f64, 2.0 * i as f64, 0.5)).collect();
    assert_eq!(
        message(&line),
        "invalid points: all 6 points are collinear; a tetrahedralisation needs 4 points off one plane"
    );

    let mut nan = cube_points(50, 0);
    nan[17].y = f64::NAN;
    let expected =
        format!("invalid points: point 17 has a non-finite coordinate: [{}, NaN, {}]", nan[17].x, nan[17].z);
    assert_eq!(message(&nan), expected);
    let mut inf = cube_points(50, 0);
    inf[3].z = f64::INFINITY;
    assert!(message(&inf).starts_with("invalid points: point 3 has a non-finite coordinate"));

    let mut huge = cube_points(50, 0);
    huge[8].x = -2e50;
    assert_eq!(
        message(&huge),
        "invalid points: point 8 has a coordinate beyond +-1e50 (-2e50), where the exact predicates could overflow"
    );
    let tiny: Vec<Vector3<f64>> = cube_points(50, 0).iter().map(|p| p * 1e-60).collect();
    assert_eq!(
        message(&tiny),
        "invalid points: the points span only 1e-60; below 1e-50 the exact predicates could underflow"
    );

    let mut dup = cube_points(200, 4);
    dup.push(dup[57]);
    assert_eq!(message(&dup), "invalid points: point 200 duplicates point 57");
    let mut dup = cube_points(200, 4);
    dup[12] = dup[150];
    assert_eq!(message(&dup), "invalid points: point 150 duplicates point 12");
    // A duplicate of a hull vertex (a cube corner), found on the hull rather than inside.
    let mut dup = cube_points(200, 4);
    dup.insert(30, dup[5]);
    assert_eq!(message(&dup), "invalid points: point 30 duplicates point 5");
    // A duplicate next to its original in the insertion order, around the first tet.
    for k in 0..8 {
        let mut dup = cube_points(8, 0);
        dup.push(dup[k]);
        assert_eq!(message(&dup), format!("invalid points: point 8 duplicates point {k}"));
    }
    let same = vec![Vector3::new(1.0, 2.0, 3.0); 5];
    assert_eq!(message(&same), "invalid points: point 1 duplicates point 0");
}
