"""hooke.mesh through the Python API: shapes, tetrahedralisation, embedding, soft bodies."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import hooke


def _tet_volumes(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    a, b, c, d = (v[t[:, k]] for k in range(4))
    return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0


@pytest.mark.parametrize("method", ["bcc", "delaunay"])
@pytest.mark.parametrize(
    "surface",
    [hooke.mesh.box((1.0, 0.6, 0.8)), hooke.mesh.sphere(0.5, 3), hooke.mesh.torus(0.5, 0.2, 40, 20)],
    ids=["box", "sphere", "torus"],
)
def test_tetrahedralize_fills_the_solid_and_embeds_its_surface(surface: hooke.TriMesh, method: str) -> None:
    h = 0.1
    tets = hooke.mesh.tetrahedralize(surface, spacing=h, method=method, seed=3)
    v, t = tets.vertices, tets.tets
    vols = _tet_volumes(v, t)
    assert (vols > 0).all()
    np.testing.assert_allclose(tets.volumes(), vols, rtol=1e-12)
    solid = surface.volume()
    # the tets cover the solid, and reach about the conformed layer (0.3 spacings thick,
    # hooke_core's LAYER) past it, more at edges: within 1.5 spacings x area
    assert solid <= vols.sum() <= solid + surface.area() * 1.5 * h
    q = tets.quality()
    assert q["inverted"] == 0 and q["tets"] == len(t)
    emb = hooke.mesh.embed(surface.vertices, tets)
    assert len(emb.outside) == 0
    assert emb.weights.min() >= -1e-10 and emb.weights.max() <= 1 + 1e-10
    np.testing.assert_allclose(emb.weights.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(emb.apply(v), surface.vertices, atol=1e-10)
    # numpy reference of apply
    ref = np.einsum("pk,pkd->pd", emb.weights, v[t[emb.tet_indices]])
    np.testing.assert_allclose(emb.apply(v), ref, atol=1e-12)


@pytest.mark.parametrize("method", ["bcc", "delaunay"])
def test_a_tetrahedralised_soft_body_weighs_its_density_times_the_solid_volume(method: str) -> None:
    # a sphere of radius 0.3 at spacing 0.05 (12 tets across): the tets cover the solid, so
    # its mass is at least density * 4/3 pi r^3, and at most that of the solid and a layer of
    # 1.5 spacings (the conformed layer is 0.3 spacings, 15% of this sphere's volume: 15% over
    # with bcc, 26% with delaunay, whose layer conforms less)
    sphere = hooke.mesh.sphere(0.3, 4)
    tets = hooke.mesh.tetrahedralize(sphere, spacing=0.05, method=method)
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    b.add_soft_body(tets, density=1000.0, stiffness=1e3)
    mass = b.build().masses.sum()
    assert mass == pytest.approx(1000.0 * tets.volumes().sum(), rel=1e-12)
    solid = 1000.0 * sphere.volume()
    assert solid <= mass <= solid + 1000.0 * 1.5 * 0.05 * sphere.area()
    assert solid == pytest.approx(1000.0 * 4.0 / 3.0 * np.pi * 0.3**3, rel=5e-3)


def test_edges_are_unique_and_sorted() -> None:
    tets = hooke.mesh.tetrahedralize(hooke.mesh.sphere(0.4, 2), spacing=0.15)
    t = tets.tets
    ref = {tuple(sorted((int(r[i]), int(r[j])))) for r in t for i in range(4) for j in range(i + 1, 4)}
    e = tets.edges()
    assert [tuple(x) for x in e.tolist()] == sorted(ref)


def test_soft_body_has_edge_springs_and_lumped_masses_and_a_following_surface() -> None:
    surf = hooke.mesh.sphere(0.3, 2)
    tets = hooke.mesh.tetrahedralize(surf, spacing=0.1)
    b = hooke.ModelBuilder()
    body = b.add_soft_body(tets, density=500.0, stiffness=2e3, damping=0.5, surface=surf)
    model = b.build()
    assert model.spring_count == len(tets.edges())
    ref = np.zeros(len(tets.vertices))
    for tet, vol in zip(tets.tets, _tet_volumes(tets.vertices, tets.tets)):
        ref[tet] += 500.0 * vol / 4
    np.testing.assert_allclose(model.masses, ref, rtol=1e-12)
    np.testing.assert_allclose(model.masses.sum(), 500.0 * tets.volume(), rtol=1e-12)
    np.testing.assert_array_equal(body.surface_triangles, surf.triangles)
    np.testing.assert_array_equal(body.tets, tets.tets)
    np.testing.assert_allclose(body.surface_vertices(model.positions), surf.vertices, atol=1e-10)
    # CG to 1e-12: at the default tolerance (1e-5) the fall is uniform only to about 1e-8 m
    sim = hooke.Simulation(model, integrator=hooke.ImplicitEuler(tolerance=1e-12), dt=1 / 60)
    sim.step(5)
    moved = body.surface_vertices(sim.positions)
    # free fall: every surface vertex moved down by the same amount as the particles' centre
    drop = sim.positions.mean(axis=0) - model.positions.mean(axis=0)
    np.testing.assert_allclose(moved - surf.vertices, np.broadcast_to(drop, moved.shape), atol=1e-9)


def test_soft_body_records_its_embedded_surface(tmp_path) -> None:
    surf = hooke.mesh.sphere(0.3, 2)
    tets = hooke.mesh.tetrahedralize(surf, spacing=0.12)
    b = hooke.ModelBuilder()
    b.add_plane((0, -0.5, 0), (0, 1, 0), stiffness=1e4)
    body = b.add_soft_body(tets, density=300.0, stiffness=5e3, damping=1.0, surface=surf)
    sim = hooke.Simulation(b.build(), integrator="implicit_euler", dt=1 / 120)
    path = tmp_path / "soft.mcap"
    with hooke.Recorder(path, sim, every=5) as rec:
        sim.run(0.2, recorder=rec)
    r = hooke.read_recording(path)
    pts, tris = r.surface(0, -1)
    np.testing.assert_array_equal(tris, surf.triangles)
    np.testing.assert_allclose(pts, body.surface_vertices(sim.positions), atol=1e-12)


def test_constructors_validate_and_name_the_element() -> None:
    v = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
    with pytest.raises(ValueError, match="tet 0.*out of range"):
        hooke.TetMesh(v, [[0, 1, 2, 4]])
    with pytest.raises(ValueError, match="degenerate"):
        hooke.TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2, 3]])
    with pytest.raises(ValueError, match="finite"):
        hooke.TriMesh([[0, 0, 0], [1, np.nan, 0], [0, 1, 0]], [[0, 1, 2]])
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        hooke.TriMesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]])
    with pytest.raises(ValueError, match="negative"):
        hooke.TriMesh(v, [[0, 1, -2]])
    t = hooke.TetMesh(v, [[0, 2, 1, 3]])  # negative: reoriented
    assert t.volumes()[0] == pytest.approx(1 / 6)


def test_open_surfaces_bad_spacing_and_methods_are_refused() -> None:
    s = hooke.mesh.sphere(0.5, 3)
    keep = (s.vertices[s.triangles][:, :, 1] > -1e-9).all(axis=1)
    half = hooke.TriMesh(s.vertices, s.triangles[keep])
    with pytest.raises(ValueError, match="enclose"):
        hooke.mesh.tetrahedralize(half, spacing=0.05)
    with pytest.raises(ValueError, match="spacing"):
        hooke.mesh.tetrahedralize(s, spacing=0.0)
    with pytest.raises(ValueError, match="bcc, delaunay"):
        hooke.mesh.tetrahedralize(s, spacing=0.1, method="octree")
    with pytest.raises(ValueError, match="density"):
        hooke.ModelBuilder().add_soft_body(hooke.mesh.tetrahedralize(s, spacing=0.2), density=-1.0)


def test_shapes_are_closed_and_have_their_volumes() -> None:
    assert hooke.mesh.box((1, 2, 3)).volume() == pytest.approx(6.0)
    for s, vol in [
        (hooke.mesh.sphere(0.5, 4), 4 / 3 * np.pi * 0.125),
        (hooke.mesh.torus(0.5, 0.1, 96, 48), 2 * np.pi**2 * 0.5 * 0.01),
        (hooke.mesh.capsule(0.2, 0.6, 96, 24), np.pi * 0.04 * 0.6 + 4 / 3 * np.pi * 0.008),
    ]:
        assert s.is_closed()
        assert s.volume() == pytest.approx(vol, rel=5e-3)
        np.testing.assert_allclose((s.vertices.min(0) + s.vertices.max(0)) / 2, 0, atol=1e-12)


def test_tetrahedralize_spacing_defaults_to_a_tenth_of_a_metre() -> None:
    box = hooke.mesh.box((0.5, 0.5, 0.5))
    a, b = hooke.mesh.tetrahedralize(box), hooke.mesh.tetrahedralize(box, spacing=0.1)
    np.testing.assert_array_equal(a.tets, b.tets)
    np.testing.assert_array_equal(a.vertices, b.vertices)


def test_points_far_outside_the_tets_are_extrapolated_with_a_warning() -> None:
    cube = hooke.mesh.tet_box((1.0, 1.0, 1.0), (2, 2, 2))  # [-0.5, 0.5]^3
    inside = np.array([[0.1, 0.2, 0.0], [-0.4, 0.4, 0.45], [0.5, 0.5, 0.5]])  # the last on a corner
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        e = hooke.mesh.embed(inside, cube)
    assert len(e.outside) == 0
    # a hair outside is listed but not warned about; 1.5 m out is both
    near_far = np.array([[0.1, 0.2, 0.5 + 1e-6], [0.0, 0.0, 2.0]])
    with pytest.warns(UserWarning, match=r"embed: 1 of 2 points lie outside every tet") as caught:
        e = hooke.mesh.embed(near_far, cube)
    assert sorted(e.outside.tolist()) == [0, 1]
    assert caught[0].filename == __file__  # attributed to the caller
    # a soft body's surface that the tets do not enclose
    b = hooke.ModelBuilder()
    with pytest.warns(UserWarning, match="add_soft_body's surface: 8 of 8 points"):
        b.add_soft_body(cube, surface=hooke.mesh.box((2.0, 2.0, 2.0)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b.add_soft_body(cube, surface=hooke.mesh.box((0.9, 0.9, 0.9)))
