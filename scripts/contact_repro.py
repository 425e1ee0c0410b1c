"""Reproduces hooke issue 15 item 3 (soft bodies that rest, stack and hold by friction) and
prints the figures: time to rest, bounce height, stack offsets, incline displacements.

    .venv/bin/python scripts/contact_repro.py [scene ...] [--integrator implicit|symplectic]

scenes: rest, stack2, tower4, ball, incline10, incline30, bounce (all by default).
The setup is the issue's: 0.4 m BCC boxes (spacing 0.1), density 300, stiffness 5e3,
damping 5; plane k = 2e5, c = 50; collisions k = 5e4, c = 20; implicit Euler at 240 Hz or
symplectic Euler at sim.critical_dt().
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings

import numpy as np

import hooke

BOX = 0.4


def box_mesh(size: float = BOX, spacing: float = 0.1):
    if MESH[0] == "grid":  # a structured grid of cubes, 5 tets each: no sliver layer
        n = max(1, round(size / spacing))
        return hooke.mesh.tet_box((size,) * 3, (n, n, n))
    return hooke.mesh.tetrahedralize(hooke.mesh.box((size,) * 3), spacing=spacing, method="bcc")


def place(mesh, bottom_y: float, x: float = 0.0, z: float = 0.0):
    v = mesh.vertices.copy()
    v -= (0.5 * (v[:, 0].max() + v[:, 0].min()), v[:, 1].min(), 0.5 * (v[:, 2].max() + v[:, 2].min()))
    return hooke.TetMesh(v + (x, bottom_y, z), mesh.tets)


FLOOR_FRICTION = [0.0]
BODY_STIFFNESS = [5e3]
BODY_DAMPING = [5.0]
MESH = ["bcc"]


def builder(normal=(0.0, 1.0, 0.0), friction=None, gravity=(0.0, -9.81, 0.0)):
    friction = FLOOR_FRICTION[0] if friction is None else friction
    b = hooke.ModelBuilder(gravity=gravity)
    b.add_plane((0, 0, 0), normal, stiffness=2e5, damping=50.0, friction=friction)
    return b


def soft(b, mesh):
    return b.add_soft_body(mesh, density=300.0, stiffness=BODY_STIFFNESS[0], damping=BODY_DAMPING[0])


def simulation(b, integrator: str):
    model = b.build()
    if integrator == "implicit":
        return hooke.Simulation(model, integrator="implicit_euler", dt=1 / 240)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        probe = hooke.Simulation(model, integrator="symplectic_euler", dt=1e-4)
    dt = probe.critical_dt()
    return hooke.Simulation(model, integrator="symplectic_euler", dt=dt)


def steps_for(sim, seconds: float) -> int:
    return max(1, int(round(seconds / sim.dt)))


def scene_rest(integrator: str):
    b = builder()
    body = soft(b, place(box_mesh(), 0.05))
    sim = simulation(b, integrator)
    p = body.particles
    landed = None
    t_rest = None
    top = p[sim.positions[p, 1] > sim.positions[p, 1].max() - 1e-6]
    rows = []
    while sim.time < 6.0:
        sim.step(steps_for(sim, 0.05))
        x, v = sim.positions, sim.velocities
        speed = np.linalg.norm(v[p], axis=1)
        if landed is None and x[p, 1].min() < 0.0:
            landed = sim.time
        if landed is not None and speed.max() >= 0.01:
            t_rest = None
        elif landed is not None and t_rest is None:
            t_rest = sim.time
        rows.append((sim.time, speed.max(), speed.mean(), np.linalg.norm(v[top], axis=1).max()))
    for t, mx, mean, tmx in rows[:: max(1, len(rows) // 12)]:
        print(f"  t={t:5.2f}  max|v|={mx:.2e}  mean|v|={mean:.2e}  top max|v|={tmx:.2e}")
    at = {round(r[0], 2): r for r in rows}
    t35 = min(rows, key=lambda r: abs(r[0] - (landed + 3.5)))
    print(f"  landed t={landed:.3f}; 3.5 s later: max|v|={t35[1]:.3e} mean={t35[2]:.3e}")
    print(f"  at rest (every vertex < 1 cm/s from then on) after landing: "
          f"{'never' if t_rest is None else f'{t_rest - landed:.2f} s'}")
    return sim


def scene_bounce(integrator: str, drop: float = 0.2):
    # the second box dropped onto the first: peak rise of its lowest point after first contact
    b = builder()
    m = box_mesh()
    lo = soft(b, place(m, 0.0))
    sim0 = simulation(b, integrator)
        # settle the lower box first
    sim0.step(steps_for(sim0, 1.5))
    xs = sim0.positions
    top_y = xs[lo.particles, 1].max()
    b = builder()
    lo = soft(b, hooke.TetMesh(xs[lo.particles], m.tets))
    hi = soft(b, place(m, top_y + drop, x=0.05))
    b.enable_collisions(stiffness=5e4, damping=20.0)
    sim = simulation(b, integrator)
    return sim, lo, hi


def scene_stack2(integrator: str, seconds: float = 10.0):
    sim, lo, hi = scene_bounce(integrator)
    p = hi.particles
    y0 = sim.positions[p, 1].min()
    touched = None
    peak = 0.0
    lowest = None
    rows = []
    while sim.time < seconds:
        sim.step(steps_for(sim, 0.02))
        x = sim.positions
        ymin = x[p, 1].min()
        c = sim.contacts()  # self-contacts left out: a top-box vertex in the lower box (body 0)
        if touched is None and np.isin(c.particles[c.bodies == 0], p).any():
            touched = sim.time
            lowest = ymin
        if touched is not None:
            lowest = min(lowest, ymin)
            peak = max(peak, ymin - lowest)
        off = x[p].mean(axis=0) - x[lo.particles].mean(axis=0)
        rows.append((sim.time, off[0], off[2], ymin, x[lo.particles, 1].max()))
    for t, ox, oz, ymin, ytop in rows[:: max(1, len(rows) // 10)] + rows[-1:]:
        print(f"  t={t:5.2f}  offset x={ox:+.4f} z={oz:+.4f}  top box min y={ymin:.4f}  lower max y={ytop:.4f}")
    v = sim.velocities
    print(f"  first contact t={touched}; peak rebound of the top box's lowest point {peak * 100:.2f} cm; "
          f"final offset x={rows[-1][1]:+.4f} m; top box on the floor: {rows[-1][3] < 0.05}; "
          f"final max|v|={np.linalg.norm(v, axis=1).max():.2e}")
    return sim


def scene_tower4(integrator: str, seconds: float = 10.0):
    b = builder()
    m = box_mesh()
    bodies = []
    y = 0.0
    h = m.vertices[:, 1].max() - m.vertices[:, 1].min()
    for i in range(4):
        bodies.append(soft(b, place(m, y, x=0.03 * (i % 2))))
        y += h + 0.04
    b.enable_collisions(stiffness=5e4, damping=20.0)
    sim = simulation(b, integrator)
    rows = []
    while sim.time < seconds:
        sim.step(steps_for(sim, 0.05))
        x = sim.positions
        c = [x[bd.particles].mean(axis=0) for bd in bodies]
        rows.append((sim.time, [cc[0] for cc in c], [cc[1] for cc in c]))
    for t, cx, cy in rows[:: max(1, len(rows) // 10)] + rows[-1:]:
        print(f"  t={t:5.2f}  x=" + " ".join(f"{a:+.3f}" for a in cx) + "  y=" + " ".join(f"{a:.3f}" for a in cy))
    v = sim.velocities
    print(f"  final max|v|={np.linalg.norm(v, axis=1).max():.2e}")
    return sim


def scene_ball(integrator: str, seconds: float = 6.0):
    b = builder()
    m = box_mesh()
    lo = soft(b, place(m, 0.0))
    ball_m = hooke.mesh.tetrahedralize(hooke.mesh.sphere(radius=0.15, subdivisions=3), spacing=0.06, method="bcc")
    h = m.vertices[:, 1].max() - m.vertices[:, 1].min()
    ball = soft(b, place(ball_m, h + 0.05, x=0.03))
    b.enable_collisions(stiffness=5e4, damping=20.0)
    sim = simulation(b, integrator)
    rows = []
    while sim.time < seconds:
        sim.step(steps_for(sim, 0.05))
        x = sim.positions
        c = x[ball.particles].mean(axis=0) - x[lo.particles].mean(axis=0)
        rows.append((sim.time, c, x[ball.particles, 1].min()))
    for t, c, ymin in rows[:: max(1, len(rows) // 8)] + rows[-1:]:
        print(f"  t={t:5.2f}  ball-box offset=({c[0]:+.3f}, {c[1]:+.3f}, {c[2]:+.3f})  ball min y={ymin:.3f}")
    return sim


def scene_incline(integrator: str, degrees: float, seconds: float = 3.0, mu: float = 0.5):
    # the plane stays y = 0; gravity tilts by `degrees` about z (the same physics as a tilted plane)
    a = math.radians(degrees)
    g = 9.81
    b = builder(friction=mu, gravity=(g * math.sin(a), -g * math.cos(a), 0.0))
    body = soft(b, place(box_mesh(), 0.0))
    sim = simulation(b, integrator)
    p = body.particles
    # settle with the tangential gravity (it slides only if friction cannot hold it)
    rows = []
    while sim.time < seconds:
        sim.step(steps_for(sim, 0.05))
        rows.append((sim.time, sim.positions[p, 0].mean()))
    t = np.array([r[0] for r in rows])
    xs = np.array([r[1] for r in rows])
    late = t >= 1.0
    acc = np.polyfit(t[late], xs[late], 2)[0] * 2
    print(f"  {degrees} deg mu={mu}: x(1 s)-x0={xs[np.argmin(abs(t - 1))] - xs[0]:+.5f}  "
          f"x({seconds:.0f} s)-x(1 s)={xs[-1] - xs[np.argmin(abs(t - 1))]:+.5f} m  fitted a={acc:+.3f} "
          f"(g (sin - mu cos) = {g * (math.sin(a) - mu * math.cos(a)):+.3f})")
    return sim


def scene_restitution(integrator: str):
    """Drop height against rebound height of a box's lowest point, onto the floor and onto a
    resting box (its drop measured from the lower box's top)."""
    for target in ("floor", "box"):
        for drop in (0.05, 0.1, 0.2):
            b = builder()
            m = box_mesh()
            h = m.vertices[:, 1].max() - m.vertices[:, 1].min()
            base = 0.0
            if target == "box":
                soft(b, place(m, 0.0))
                base = h
                b.enable_collisions(stiffness=5e4, damping=20.0)
            body = soft(b, place(m, base + drop + (0.002 if target == "box" else 0.0)))
            sim = simulation(b, integrator)
            p = body.particles
            lowest, peak, t_land = None, 0.0, None
            while sim.time < 1.2:
                sim.step()
                y = sim.positions[p, 1].min()
                vy = sim.velocities[p, 1].mean()
                if t_land is None and vy > 0:
                    t_land, lowest = sim.time, y
                if t_land is not None:
                    lowest = min(lowest, y) if vy <= 0 and peak == 0.0 else lowest
                    peak = max(peak, y - lowest)
            print(f"  onto the {target}: drop {drop:.2f} m -> rebound of the lowest point {peak * 100:.2f} cm "
                  f"(e = sqrt(rebound/drop) = {math.sqrt(max(peak, 0) / drop):.2f})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs="*", default=["rest", "stack2", "tower4", "ball", "incline10", "incline30"])
    ap.add_argument("--integrator", default="implicit", choices=["implicit", "symplectic"])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--floor-friction", type=float, default=0.0)
    ap.add_argument("--body-stiffness", type=float, default=5e3)
    ap.add_argument("--body-damping", type=float, default=5.0)
    ap.add_argument("--mesh", default="bcc", choices=["bcc", "grid"])
    a = ap.parse_args(argv)
    FLOOR_FRICTION[0] = a.floor_friction
    MESH[0] = a.mesh
    BODY_STIFFNESS[0] = a.body_stiffness
    BODY_DAMPING[0] = a.body_damping
    for s in a.scenes:
        t0 = time.perf_counter()
        print(f"== {s} ({a.integrator})")
        if s == "rest":
            scene_rest(a.integrator)
        elif s == "stack2":
            scene_stack2(a.integrator, a.seconds)
        elif s == "tower4":
            scene_tower4(a.integrator, a.seconds)
        elif s == "restitution":
            scene_restitution(a.integrator)
        elif s == "ball":
            scene_ball(a.integrator)
        elif s.startswith("incline"):
            scene_incline(a.integrator, float(s[len("incline"):]))
        print(f"  ({time.perf_counter() - t0:.1f} s wall)")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
