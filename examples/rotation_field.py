"""Seed part 4: the rotation field x' = (-x2, x1). Euler spirals outward at every step size;
RK4 and the symplectic schemes stay on the circle.

Realised with hooke: a particle on a zero-length spring to the origin (k = m = 1), started on
the unit circle with the circular orbit's velocity, moves on x = (cos t, sin t).
Writes rotation_field.png.
"""

import os

import numpy as np

import hooke
from _plot import args, figure, save


def orbit(name, h, turns=3):
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    p = b.add_particle((1.0, 0, 0), mass=1.0, velocity=(0, 1.0, 0))
    b.add_anchor(p, target=(0, 0, 0), stiffness=1.0, damping=0.0)
    sim = hooke.Simulation(b.build(), integrator=name, dt=h)
    xs = [sim.positions[0, :2]]
    for _ in range(int(round(turns * 2 * np.pi / h))):
        sim.step()
        xs.append(sim.positions[0, :2])
    return np.array(xs)


def main():
    a = args(__doc__)
    plt, fig, axes = figure(1, 3, size=(12, 4.2))
    theta = np.linspace(0, 2 * np.pi, 200)
    for ax, h in zip(axes, (0.3, 0.1, 0.03)):
        ax.plot(np.cos(theta), np.sin(theta), "k", lw=3, alpha=0.3)
        for name in ("euler", "rk4", "symplectic_euler", "verlet"):
            xs = orbit(name, h)
            r = np.linalg.norm(xs[-1])
            print(f"h = {h}: {name:>16} final radius {r:.4f}")
            ax.plot(xs[:, 0], xs[:, 1], lw=1, label=f"{name}: r = {r:.3f}")
        ax.set_aspect("equal"); ax.set_title(f"h = {h}")
        ax.legend(fontsize=7, loc="lower left")
    save(plt, fig, os.path.join(a.out, "rotation_field.png"))


if __name__ == "__main__":
    main()
