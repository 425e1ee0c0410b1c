"""hooke.collide and collisions in simulations, through the Python API."""

from __future__ import annotations

import numpy as np
import pytest

import hooke


def _two_boxes(shift: tuple[float, float, float], jitter: float = 0.0, seed: int = 0):
    box = hooke.mesh.tet_box((1.0, 1.0, 1.0), (3, 3, 3))
    v = np.vstack([box.vertices, box.vertices + shift])
    if jitter:
        v = v + np.random.default_rng(seed).uniform(-jitter, jitter, v.shape)
    t = np.vstack([box.tets, box.tets + len(box.vertices)])
    ids = np.repeat([0, 1], len(box.vertices))
    return v, t, ids


def _inside(v: np.ndarray, tet: np.ndarray, p: np.ndarray, eps: float = 1e-10) -> bool:
    a, b, c, d = v[tet]
    w = np.linalg.solve(np.column_stack([b - a, c - a, d - a]), p - a)
    return bool(min(1 - w.sum(), *w) >= -eps)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_colliding_points_equal_brute_force(seed: int) -> None:
    v, t, ids = _two_boxes((0.55, 0.2, -0.1), jitter=0.03, seed=seed)
    hits = hooke.collide.colliding_points(v, t, ids)
    tet_body = ids[t[:, 0]]
    ref = set()
    for p in range(len(v)):
        for k in np.nonzero(tet_body != ids[p])[0]:
            if _inside(v, t[k], v[p]):
                ref.add(p)
                break
    assert set(hits[:, 0].tolist()) == ref
    for p, k in hits:
        assert ids[p] != tet_body[k] and _inside(v, t[k], v[p])


def test_tet_pairs_contain_every_pair_a_colliding_point_implies() -> None:
    v, t, ids = _two_boxes((0.6, 0.1, 0.05), jitter=0.02)
    pairs = {tuple(p) for p in hooke.collide.tet_pairs(v, t, ids).tolist()}
    assert all(a < b for a, b in pairs)
    hits = hooke.collide.colliding_points(v, t, ids)
    # a vertex strictly inside tet k: every tet that has this vertex intersects k
    for p, k in hits:
        if not _inside(v, t[k], v[p], eps=-1e-6):
            continue
        for owner in np.nonzero((t == p).any(axis=1))[0]:
            assert (min(owner, k), max(owner, k)) in pairs


def test_penetration_of_a_small_box_pushed_into_a_big_one_is_the_distance_to_the_face() -> None:
    big = hooke.mesh.tet_box((2.0, 2.0, 2.0), (4, 4, 4))
    small = hooke.mesh.tet_box((0.6, 0.6, 0.6), (3, 3, 3))
    delta = 0.15
    sv = small.vertices + (0.1, 1.0 + 0.3 - delta, -0.05)  # its bottom face delta below y = 1
    v = np.vstack([big.vertices, sv])
    t = np.vstack([big.tets, small.tets + len(big.vertices)])
    ids = np.repeat([0, 1], [len(big.vertices), len(sv)])
    c = hooke.collide.penetration(v, t, ids)
    into_big = c.bodies == 0
    assert into_big.sum() == 16  # the 4 x 4 vertices of the small box's bottom layer
    np.testing.assert_allclose(c.depths[into_big], 1.0 - v[c.particles[into_big], 1], atol=1e-9)
    np.testing.assert_allclose(c.directions[into_big], np.tile([0.0, 1.0, 0.0], (16, 1)), atol=1e-9)
    assert len(c.unresolved) == 0


def test_bad_arrays_are_named() -> None:
    v, t, ids = _two_boxes((0.5, 0, 0))
    with pytest.raises(ValueError, match="body_ids must have one entry per tet"):
        hooke.collide.colliding_points(v, t, ids[:-1])
    with pytest.raises(IndexError, match="tets: row 0"):
        hooke.collide.penetration(v[:3], t, ids[:3])
    with pytest.raises(ValueError, match="cell"):
        hooke.collide.colliding_points(v, t, ids, cell_size=-1.0)


def _stack(integrator, dt: float):
    b = hooke.ModelBuilder()
    b.add_plane((0, 0, 0), (0, 1, 0), stiffness=1e5, damping=20.0)
    bottom = b.add_soft_body(
        hooke.TetMesh(hooke.mesh.tet_box((0.2,) * 3, (4, 4, 4)).vertices + (0, 0.1, 0), hooke.mesh.tet_box((0.2,) * 3, (4, 4, 4)).tets),
        density=300.0, stiffness=5e3, damping=2.0)
    small = hooke.mesh.tet_box((0.12,) * 3, (4, 4, 4))
    top = b.add_soft_body(hooke.TetMesh(small.vertices + (0.01, 0.3, 0.005), small.tets), density=300.0,
                          stiffness=5e3, damping=2.0)
    b.enable_collisions(stiffness=2e4, damping=20.0, self_collisions=False)
    return hooke.Simulation(b.build(), integrator=integrator, dt=dt), bottom, top


def test_a_small_soft_cube_stacks_on_a_big_one_with_implicit_euler() -> None:
    sim, bottom, top = _stack("implicit_euler", 1 / 240)
    seen = 0
    for _ in range(48):
        sim.step(10)
        seen = max(seen, sim.last_step.contacts)
        x = sim.positions
        assert x[top.particles, 1].min() > x[bottom.particles, 1].mean()  # no tunnelling
    assert seen > 0 and sim.last_step.collision_seconds > 0
    x = sim.positions
    # resting on each other, not in each other: contacts well under a millimetre deep
    depths = sim.contacts().depths
    assert 0 < len(depths) and depths.max() < 1e-3
    # the lowest vertex of the top against the highest of the bottom: a few of the faces'
    # vertices stay where conforming them would spoil a tet, so the faces have bumps of up to
    # a spacing (4 and 5 cm) in which the other body's vertices rest
    gap = x[top.particles, 1].min() - x[bottom.particles, 1].max()
    assert -0.02 < gap < 0.002
    assert np.linalg.norm(sim.velocities, axis=1).max() < 0.05
    c = sim.contacts()
    assert len(c) > 0 and set(c.bodies.tolist()) <= {0, 1}
    assert (c.depths >= 0).all()


def test_a_free_collision_conserves_momentum() -> None:
    box = hooke.mesh.tet_box((0.2,) * 3, (3, 3, 3))
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    left = b.add_soft_body(hooke.TetMesh(box.vertices - (0.2, 0, 0), box.tets), density=300.0, stiffness=5e3)
    right = b.add_soft_body(hooke.TetMesh(box.vertices + (0.2, 0.05, 0), box.tets), density=500.0, stiffness=5e3)
    b.enable_collisions(stiffness=2e4, damping=5.0)
    # explicit: exact to rounding; implicit: to its linear solver's tolerance (1e-8 relative)
    for integrator, dt, tol in (("velocity_verlet", 2e-4, 1e-12), (hooke.ImplicitEuler(tolerance=1e-8), 1 / 480, 1e-7)):
        sim = hooke.Simulation(b.build(), integrator=integrator, dt=dt)
        v = np.zeros((sim.model.particle_count, 3))
        v[left.particles] = (1.0, 0, 0)
        v[right.particles] = (-0.6, 0, 0.1)
        sim.set_velocities(v)
        p0 = sim.momentum()
        touched = 0
        for _ in range(50):
            sim.step(int(round(0.01 / dt)))
            touched = max(touched, sim.last_step.contacts)
        assert touched > 0
        scale = float(np.abs(sim.model.masses[:, None] * v).sum())
        np.testing.assert_allclose(sim.momentum(), p0, rtol=0, atol=tol * scale)


def test_a_soft_cube_rests_on_a_mesh_obstacle_and_open_meshes_are_refused() -> None:
    table = hooke.mesh.box((1.0, 0.2, 1.0))
    b = hooke.ModelBuilder()
    b.add_obstacle_mesh(table.vertices, table.triangles, stiffness=1e5, damping=20.0)  # top at y = 0.1
    cube = hooke.mesh.tet_box((0.2,) * 3, (3, 3, 3))
    body = b.add_soft_body(hooke.TetMesh(cube.vertices + (0, 0.35, 0), cube.tets), density=300.0, stiffness=5e3)
    sim = hooke.Simulation(b.build(), integrator="implicit_euler", dt=1 / 240)
    sim.step(480)
    low = sim.positions[body.particles, 1].min()
    assert 0.09 < low < 0.102
    open_mesh = table.triangles[:-1]
    with pytest.raises(ValueError, match="closed"):
        hooke.ModelBuilder().add_obstacle_mesh(table.vertices, open_mesh)


def test_a_fast_particle_landing_on_a_stiff_mesh_obstacle_gains_no_energy() -> None:
    # 5 mm above a mesh table at 3 m/s, under implicit Euler at 240 Hz: a step would end 7.5 mm
    # deep, storing k d^2 / 2 = 2.8 J from a fall worth 0.45 mJ, had the penalty waited for the
    # contact to begin (the energy rose to 1.3 J); it acts in the step's system from its start
    table = hooke.mesh.box((1.0, 0.2, 1.0))  # top at y = 0.1
    b = hooke.ModelBuilder(gravity=(0.0, -9.81, 0.0))
    b.add_obstacle_mesh(table.vertices, table.triangles, stiffness=1e5, damping=0.0)
    b.add_particle((0.01, 0.105, 0.02), mass=1e-4, velocity=(0.0, -3.0, 0.0))
    sim = hooke.Simulation(b.build(), integrator=hooke.ImplicitEuler(solver="cholesky"), dt=1 / 240)
    e0 = sim.energy().total
    for _ in range(20):
        sim.step()
        assert sim.energy().total <= e0 + 1e-9
    assert sim.positions[0, 1] > 0.098


def test_self_collision_of_a_folded_strip_is_detected() -> None:
    strip = hooke.mesh.tet_box((2.0, 0.1, 0.1), (20, 1, 1))
    v = strip.vertices.copy()
    # fold the far half back over the near half, overlapping it
    far = v[:, 0] > 0.0
    v[far, 0] = -v[far, 0] + 0.05
    v[far, 1] = v[far, 1] + 0.05
    v[far, 2] = v[far, 2] + 0.03  # off the near half's surfaces: some vertices strictly inside it
    ids = np.zeros(len(v), dtype=np.int64)
    assert len(hooke.collide.colliding_points(v, strip.tets, ids)) == 0
    hits = hooke.collide.colliding_points(v, strip.tets, ids, self_collisions=True)
    assert len(hits) > 0
    assert not any(p in strip.tets[k] for p, k in hits)  # never a tet's own vertex


def test_scene_files_build_soft_bodies_obstacle_meshes_and_collisions() -> None:
    from hooke.scene_file import load_scene

    scene = {
        "simulation": {"integrator": "implicit_euler", "dt": 1 / 240, "seconds": 0.5},
        "soft_body": [
            {"box": {"size": [0.2, 0.2, 0.2], "divisions": [2, 2, 2]}, "offset": [0, 0.1, 0], "density": 300.0},
            {"surface": {"shape": "sphere", "radius": 0.1, "subdivisions": 1}, "spacing": 0.08,
             "offset": [0, 0.35, 0], "density": 300.0},
        ],
        "obstacle_mesh": [{"surface": {"shape": "box", "size": [1.0, 0.1, 1.0]}, "offset": [0, -0.05, 0]}],
        "collisions": {"stiffness": 2e4, "damping": 10.0},
    }
    model, opts = load_scene(scene)
    assert len(model.bodies) == 2 and len(model.bodies[0].tets) == 48
    assert len(model.bodies[1].surface_triangles) == 80  # the icosphere's, embedded
    sim = hooke.Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    contacts = 0
    for _ in range(12):
        sim.step(10)
        contacts = max(contacts, len(sim.contacts()))
    assert contacts > 0
    assert sim.positions[model.bodies[0].particles, 1].min() > -0.02  # held by the mesh obstacle
    bad = dict(scene, collisions={"stiffnes": 1.0})
    with pytest.raises(ValueError, match=r"\[collisions\].*stiffnes"):
        load_scene(bad)
    bad = dict(scene, soft_body=[{"density": 1.0}])
    with pytest.raises(ValueError, match="exactly one of box, surface, mesh, tets"):
        load_scene(bad)


def test_touching_surfaces_are_not_inside_but_internal_faces_are() -> None:
    box = hooke.mesh.tet_box((1.0, 1.0, 1.0), (2, 2, 2))
    n, nt = len(box.vertices), len(box.tets)
    per_tet = np.repeat([0, 1], nt)
    # face to face: the second box's face x = 0.5 lies on the first's boundary
    v = np.vstack([box.vertices, box.vertices + (1.0, 0.0, 0.0)])
    t = np.vstack([box.tets, box.tets + n])
    assert len(hooke.collide.colliding_points(v, t, per_tet)) == 0
    assert len(hooke.collide.penetration(v, t, per_tet)) == 0
    # moved in by half a cell: the vertices at x = 0.5 (the first box's internal plane x = 0
    # is at the second's x = -0.5 + 0.5) ... vertices exactly on the first box's internal plane
    # x = 0 that are not on its surface count as inside
    v = np.vstack([box.vertices, box.vertices + (0.5, 0.0, 0.0)])
    hits = hooke.collide.colliding_points(v, t, per_tet)
    second = hits[hits[:, 0] >= n, 0] - n
    on_plane = box.vertices[second]
    np.testing.assert_allclose(on_plane[:, 0], -0.5)  # at x = 0 of the first box
    assert (np.abs(on_plane[:, 1:]) < 0.5 - 1e-12).all()  # and not on its surface
    assert len(second) == 1  # the centre of the second box's face x = -0.5
    # per-vertex ids give the same; a stray vertex in no tet is ignored
    per_vertex = np.repeat([0, 1], n)
    np.testing.assert_array_equal(hooke.collide.colliding_points(v, t, per_vertex), hits)
    stray = np.vstack([v, [[0.1, 0.1, 0.1]]])
    np.testing.assert_array_equal(hooke.collide.colliding_points(stray, t, np.append(per_vertex, 1)), hits)


def test_boxes_from_tetrahedralize_stack_and_rest_with_the_default_friction() -> None:
    # BCC meshes of two boxes (their layers evened out, so their faces are nearly flat), dropped 4 cm
    # onto each other with the default contact friction: they come to rest, stacked
    big = hooke.mesh.tetrahedralize(hooke.mesh.box((0.2, 0.2, 0.2)), spacing=0.05, method="bcc")
    small = hooke.mesh.tetrahedralize(hooke.mesh.box((0.12, 0.12, 0.12)), spacing=0.04, method="bcc")
    b = hooke.ModelBuilder()
    b.add_plane((0, 0, 0), (0, 1, 0), stiffness=1e5, damping=10.0)
    lo = big.vertices[:, 1].min()
    bottom = b.add_soft_body(hooke.TetMesh(big.vertices - (0, lo, 0), big.tets), density=300.0, stiffness=5e3,
                             damping=2.0)
    lift = big.vertices[:, 1].max() - lo - small.vertices[:, 1].min() + 0.04
    top = b.add_soft_body(hooke.TetMesh(small.vertices + (0, lift, 0), small.tets), density=300.0, stiffness=5e3,
                          damping=2.0)
    b.enable_collisions(stiffness=2e4, damping=10.0, self_collisions=False)
    sim = hooke.Simulation(b.build(), integrator="implicit_euler", dt=1 / 240)
    for _ in range(48):
        sim.step(10)
        x = sim.positions
        assert x[top.particles, 1].min() > x[bottom.particles, 1].mean()  # no tunnelling
    x = sim.positions
    # resting on each other, not in each other: contacts well under a millimetre deep
    depths = sim.contacts().depths
    assert 0 < len(depths) and depths.max() < 1e-3
    # the lowest vertex of the top against the highest of the bottom: a few of the faces'
    # vertices stay where conforming them would spoil a tet, so the faces have bumps of up to
    # a spacing (4 and 5 cm) in which the other body's vertices rest
    gap = x[top.particles, 1].min() - x[bottom.particles, 1].max()
    assert -0.02 < gap < 0.002
    off = x[top.particles].mean(axis=0) - x[bottom.particles].mean(axis=0)
    assert abs(off[0]) < 0.03 and abs(off[2]) < 0.03
    assert np.linalg.norm(sim.velocities, axis=1).max() < 0.05


def test_contact_friction_is_validated_and_read_from_scene_files() -> None:
    from hooke.scene_file import load_scene

    b = hooke.ModelBuilder()
    with pytest.raises(ValueError, match="collision friction.*-0.1"):
        b.enable_collisions(friction=-0.1)
    with pytest.raises(ValueError, match="collision friction"):
        b.enable_collisions(friction=float("nan"))
    # a frictionless and a rough pair of cubes sliding across each other: friction slows the
    # relative sliding (and conserves momentum, with no gravity)
    def slide(friction: float) -> float:
        scene = {
            "model": {"gravity": [0, 0, 0]},
            "simulation": {"integrator": "implicit_euler", "dt": 1 / 480, "seconds": 0.2},
            "soft_body": [
                {"box": {"size": [0.2, 0.2, 0.2], "divisions": [3, 3, 3]}, "density": 300.0, "stiffness": 5e3},
                {"box": {"size": [0.2, 0.2, 0.2], "divisions": [3, 3, 3]}, "offset": [0, 0.195, 0],
                 "density": 300.0, "stiffness": 5e3},
            ],
            "collisions": {"stiffness": 2e4, "damping": 10.0, "self_collisions": False, "friction": friction},
        }
        model, opts = load_scene(scene)
        # momentum holds to the linear solver's tolerance
        sim = hooke.Simulation(model, integrator=hooke.ImplicitEuler(tolerance=1e-8), dt=opts["dt"])
        v = np.zeros((model.particle_count, 3))
        top = model.bodies[1].particles
        v[top] = (0.5, 0, 0)
        sim.set_velocities(v)
        p0 = sim.momentum()
        sim.step(96)
        scale = float(np.abs(model.masses[:, None] * v).sum())
        np.testing.assert_allclose(sim.momentum(), p0, rtol=0, atol=1e-7 * scale)
        x_v = sim.velocities
        return float(x_v[top, 0].mean() - x_v[model.bodies[0].particles, 0].mean())

    smooth, rough = slide(0.0), slide(0.8)
    assert smooth > 0.3 and rough < smooth - 0.1, (smooth, rough)


def test_contacts_energy_and_forces_are_those_of_the_current_state() -> None:
    """``contacts()``, ``energy().contact`` and ``forces()`` follow the current positions:
    before any step, after a step and after ``set_positions``, against ``penetration()`` at
    the same positions and against the same bodies without collisions once apart."""
    box = hooke.mesh.tetrahedralize(hooke.mesh.box((0.4, 0.4, 0.4)), spacing=0.2)

    def model(collide: bool):
        b = hooke.ModelBuilder(gravity=(0, 0, 0))
        b.add_soft_body(box, density=100.0)
        other = b.add_soft_body(hooke.TetMesh(box.vertices + [0.3, 0.05, 0.02], box.tets), density=100.0)
        if collide:
            b.enable_collisions(stiffness=1e4, damping=0.0)
        return b.build(), other

    (m, other), (free, _) = model(True), model(False)
    sim = hooke.Simulation(m, integrator="implicit_euler", dt=1e-3)
    tets = np.vstack([box.tets, box.tets + len(box.vertices)])
    body = np.repeat([0, 1], len(box.tets))

    def check_against_penetration() -> int:
        want = hooke.collide.penetration(sim.positions, tets, body)
        got = sim.contacts()
        order_w, order_g = np.lexsort((want.bodies, want.particles)), np.lexsort((got.bodies, got.particles))
        np.testing.assert_array_equal(got.particles[order_g], want.particles[order_w])
        np.testing.assert_allclose(got.depths[order_g], want.depths[order_w], rtol=1e-12, atol=1e-15)
        return len(got.particles)

    assert check_against_penetration() > 0  # overlapping before any step
    assert sim.energy().contact > 0
    sim.step(3)
    assert check_against_penetration() > 0  # after the steps, at the new positions
    x = sim.positions
    x[other.particles] += 5.0
    sim.set_positions(x)
    assert check_against_penetration() == 0
    assert sim.energy().contact == 0.0
    apart = hooke.Simulation(free, integrator="implicit_euler", dt=1e-3)
    apart.set_positions(x)
    apart.set_velocities(sim.velocities)
    np.testing.assert_allclose(sim.forces(), apart.forces(), rtol=0, atol=1e-9)
