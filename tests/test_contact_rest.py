"""Soft bodies that rest, stack and hold by friction (hooke issue 15, item 3).

The scenes of scripts/contact_repro.py, with the issue's parameters: density 300, stiffness
5e3, damping 5; plane k = 2e5, c = 50; collisions k = 5e4, c = 20; implicit Euler at 240 Hz.
The boxes are the issue's own, ``tetrahedralize(box((0.4,) * 3), spacing=0.1, method="bcc")``,
on its frictionless floor, and structured grids of cubes (``tet_box``) where a scene runs
under symplectic Euler too; docs/contacts.md gives the figures and the gaps.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import hooke

BODY = dict(density=300.0, stiffness=5e3, damping=5.0)
G = 9.81


def _grid_box(size: float = 0.4, n: int = 4, bottom: float = 0.0, x: float = 0.0) -> hooke.TetMesh:
    m = hooke.mesh.tet_box((size,) * 3, (n, n, n))
    v = m.vertices - (0.0, m.vertices[:, 1].min(), 0.0) + (x, bottom, 0.0)
    return hooke.TetMesh(v, m.tets)


def _bcc_box(bottom: float = 0.0, x: float = 0.0, size: float = 0.4) -> hooke.TetMesh:
    """The issue's box: its tets' lowest point at `bottom`, centred on (x, 0) horizontally."""
    m = hooke.mesh.tetrahedralize(hooke.mesh.box((size,) * 3), spacing=0.1, method="bcc")
    v = m.vertices - (0.5 * (m.vertices[:, 0].max() + m.vertices[:, 0].min()), m.vertices[:, 1].min(), 0.0)
    return hooke.TetMesh(v + (x, bottom, 0.0), m.tets)


def _floor(b: hooke.ModelBuilder, friction: float = 0.0, normal=(0.0, 1.0, 0.0)) -> None:
    b.add_plane((0, 0, 0), normal, stiffness=2e5, damping=50.0, friction=friction)


def _sim(b: hooke.ModelBuilder, integrator: str) -> hooke.Simulation:
    model = b.build()
    if integrator == "implicit_euler":
        return hooke.Simulation(model, integrator="implicit_euler", dt=1 / 240)
    probe = hooke.Simulation(model, integrator="implicit_euler", dt=1 / 240)
    return hooke.Simulation(model, integrator=integrator, dt=probe.critical_dt())


@pytest.mark.parametrize("integrator", ["implicit_euler", "symplectic_euler"])
@pytest.mark.parametrize("mesh", ["bcc", "grid"])
def test_a_box_dropped_on_the_floor_is_at_rest_within_3_s_of_landing(mesh: str, integrator: str) -> None:
    b = hooke.ModelBuilder()
    _floor(b)
    body = b.add_soft_body(_bcc_box(bottom=0.05) if mesh == "bcc" else _grid_box(bottom=0.05), **BODY)
    sim = _sim(b, integrator)
    p = body.particles
    while sim.positions[p, 1].min() > 0.0:
        sim.step()
    landed = sim.time
    sim.step(round(3.0 / sim.dt))
    speeds = []
    for _ in range(10):  # and it stays at rest
        sim.step(round(0.05 / sim.dt))
        speeds.append(np.linalg.norm(sim.velocities[p], axis=1).max())
    assert sim.time - landed > 3.0
    assert max(speeds) < 0.01, speeds
    # resting on the floor, not in it: the penalty's depth is m g / k per vertex, micrometres
    assert -1e-3 < sim.positions[p, 1].min() < 1e-3


def _incline(degrees: float, integrator: str = "implicit_euler", seconds: float = 3.0, mesh: str = "grid"):
    """A box resting on a plane tilted by `degrees` (friction 0.5): its downhill travel from
    t = 1 s on, and the acceleration fitted to it."""
    a = math.radians(degrees)
    rot = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    n = rot @ (0.0, 1.0, 0.0)
    downhill = -(rot @ (1.0, 0.0, 0.0))  # gravity's component along the plane points along -rot x
    b = hooke.ModelBuilder()
    _floor(b, friction=0.5, normal=n)
    box = _bcc_box() if mesh == "bcc" else _grid_box(bottom=0.0)
    body = b.add_soft_body(hooke.TetMesh(box.vertices @ rot.T, box.tets), **BODY)
    sim = _sim(b, integrator)
    t, s = [], []
    while sim.time < seconds:
        sim.step(round(0.05 / sim.dt))
        t.append(sim.time)
        s.append(sim.positions[body.particles].mean(axis=0) @ downhill)
    t, s = np.array(t), np.array(s)
    late = t >= 1.0
    return s[late][-1] - s[late][0], 2.0 * np.polyfit(t[late], s[late], 2)[0]


@pytest.mark.parametrize("mesh", ["bcc", "grid"])
@pytest.mark.parametrize("integrator", ["implicit_euler", "symplectic_euler"])
def test_friction_holds_a_box_on_a_10_degree_incline_and_lets_it_slide_at_30(integrator: str, mesh: str) -> None:
    # tan 10 = 0.18 < mu = 0.5: it stays (the regularised friction lets it creep at about
    # eps tan(a) / mu = 0.35 mm/s); tan 30 = 0.58 > 0.5: it slides with g (sin a - mu cos a)
    # eps tan(a) / mu = 0.35 mm/s); under symplectic Euler at its critical step the friction's
    # viscous slope mu f_n / eps is far past what the step resolves, and the creep is 3 mm/s
    # (docs/contacts.md): a named gap, bounded here so that it cannot grow unseen
    held, _ = _incline(10.0, integrator, mesh=mesh)
    assert abs(held) < (3e-3 if integrator == "implicit_euler" else 1e-2), held
    slid, acc = _incline(30.0, integrator, mesh=mesh)
    expected = G * (math.sin(math.radians(30)) - 0.5 * math.cos(math.radians(30)))
    assert slid > 0.5
    assert acc == pytest.approx(expected, rel=0.1)


def test_a_soft_ball_dropped_on_a_soft_box_stays_on_it() -> None:
    # the BCC box of the issue (tetrahedralize), the ball dropped 5 cm, 3 cm off centre. It
    # rolled off while the BCC lattice was shifted off the bodies' centres by fractions of a
    # spacing: the lopsided meshes coupled the landing's compression into a diagonal shear,
    # which friction turned into a 0.22 m/s roll (docs/contacts.md)
    b = hooke.ModelBuilder()
    _floor(b)
    m = hooke.mesh.tetrahedralize(hooke.mesh.box((0.4,) * 3), spacing=0.1, method="bcc")
    v = m.vertices - (0.0, m.vertices[:, 1].min(), 0.0)
    box = b.add_soft_body(hooke.TetMesh(v, m.tets), **BODY)
    ball = hooke.mesh.tetrahedralize(hooke.mesh.sphere(radius=0.15, subdivisions=3), spacing=0.06, method="bcc")
    lift = v[:, 1].max() + 0.05 - ball.vertices[:, 1].min()
    top = b.add_soft_body(hooke.TetMesh(ball.vertices + (0.03, lift, 0.0), ball.tets), **BODY)
    b.enable_collisions(stiffness=5e4, damping=20.0)
    sim = _sim(b, "implicit_euler")
    sim.step(round(4.0 / sim.dt))
    x = sim.positions
    off = x[top.particles].mean(axis=0) - x[box.particles].mean(axis=0)
    assert np.hypot(off[0], off[2]) < 0.06, off
    # on the box's top face (the centres 0.23 m (half the box) + 0.15 m (the radius) apart, less
    # the flattening), not sunk into it, bounced off or down beside it
    assert 0.3 < off[1] < 0.42, off
    assert np.linalg.norm(sim.velocities, axis=1).max() < 0.05


def test_a_box_dropped_onto_another_with_an_offset_stays_on_it_for_10_s() -> None:
    # the scene: the second box dropped 0.2 m onto the first, 5 cm off centre, on a
    # frictionless floor (friction 0.5 between the boxes)
    b = hooke.ModelBuilder()
    _floor(b)
    lo = b.add_soft_body(_bcc_box(), **BODY)
    hi = b.add_soft_body(_bcc_box(bottom=_bcc_box().vertices[:, 1].max() + 0.2, x=0.05), **BODY)
    b.enable_collisions(stiffness=5e4, damping=20.0)
    sim = _sim(b, "implicit_euler")
    for _ in range(20):
        sim.step(round(0.5 / sim.dt))
        x = sim.positions
        bottom = x[hi.particles, 1].min()
        assert bottom > x[lo.particles, 1].max() - 0.05, bottom  # on the lower box, never beside it
    off = x[hi.particles].mean(axis=0) - x[lo.particles].mean(axis=0)
    assert abs(off[0] - 0.05) < 0.06 and abs(off[2]) < 0.06, off
    assert np.linalg.norm(sim.velocities, axis=1).max() < 0.01


def test_a_tower_of_four_boxes_with_alternating_offsets_stands_for_10_s() -> None:
    # the tower (its boxes, 3 cm alternating offsets, dropped through 4 cm gaps, a
    # frictionless floor) at body stiffness 2e4. At the 5e3 the 1.84 m tower is an
    # unstable column: the box's Young's modulus is 1.24e5 Pa (measured from its sag at g and
    # 2 g), and a bonded column of it buckles under its own weight above
    # (7.84 E I / (rho g A))^(1/3) = 1.81 m; four loose boxes do so lower. Leaning by 1 mm per
    # metre it tips over, the lean doubling every half second; at 2e4 it stands
    # (docs/contacts.md)
    b = hooke.ModelBuilder()
    _floor(b)
    h = _bcc_box().vertices[:, 1].max()
    boxes = [b.add_soft_body(_bcc_box(bottom=(h + 0.04) * i, x=0.03 * (i % 2)), density=300.0, stiffness=2e4,
                             damping=5.0) for i in range(4)]
    b.enable_collisions(stiffness=5e4, damping=20.0)
    sim = _sim(b, "implicit_euler")
    for _ in range(20):
        sim.step(round(0.5 / sim.dt))
        x = sim.positions
        ys = [x[bd.particles, 1].mean() for bd in boxes]
        assert all(hi - lo > 0.3 for lo, hi in zip(ys, ys[1:])), ys  # each box still on the one below
    xs = [x[bd.particles, 0].mean() for bd in boxes]
    for i, xi in enumerate(xs):
        assert abs(xi - 0.03 * (i % 2)) < 0.03, xs
