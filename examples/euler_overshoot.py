"""Seed part 4: one spring, explicit Euler overshoots and explodes; the stable schemes do not.

A particle on a spring (k = 100 N/m, m = 1 kg, w = 10 rad/s) released 0.1 m from rest, at
dt = 0.02 s (w dt = 0.2). Explicit Euler's amplitude grows by sqrt(1 + (w dt)^2) per step.
Writes euler_overshoot.png.
"""

import os

import numpy as np

import hooke
from _plot import args, figure, save


def main():
    a = args(__doc__, seconds=(float, 4.0, "simulated time"), dt=(float, 0.02, "time step [s]"))
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    p = b.add_particle((0, 0, 0)); q = b.add_particle((1.1, 0, 0))
    b.fix(p)
    b.add_spring(p, q, stiffness=100.0, damping=0.0, rest_length=1.0)
    model = b.build()
    plt, fig, ax = figure()
    t = np.arange(0, a.seconds, a.dt / 10)
    ax.plot(t, 0.1 * np.cos(10 * t), "k", lw=3, alpha=0.3, label="exact")
    for name in ("euler", "symplectic_euler", "rk4", "verlet", "implicit_euler"):
        sim = hooke.Simulation(model, integrator=name, dt=a.dt)
        ts, xs = [0.0], [0.1]
        while sim.time < a.seconds - 1e-12:
            sim.step()
            ts.append(sim.time); xs.append(sim.positions[1, 0] - 1.0)
        ax.plot(ts, xs, label=f"{name} (final amplitude {abs(xs[-1]):.3f})")
        print(f"{name:>17}: max |x - l0| over the run {np.max(np.abs(xs)):.4f} m")
    ax.set_ylim(-0.5, 0.5)
    ax.set_xlabel("t [s]"); ax.set_ylabel("x - l0 [m]")
    ax.set_title(f"one spring, w dt = {10 * a.dt:.2f}")
    ax.legend(fontsize=8, loc="upper left")
    save(plt, fig, os.path.join(a.out, "euler_overshoot.png"))


if __name__ == "__main__":
    main()
