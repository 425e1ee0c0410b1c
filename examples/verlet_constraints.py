"""Seed part 6: position constraints projected in Verlet, on a rigid pendulum and a chain.

A point mass on a massless rod (L = 1 m, pinned at the origin) released from 30 degrees, and
a chain of 10 such rods released horizontal: no springs at all, only distance constraints
(`add_distance_constraint`) that `hooke.Verlet` projects after every step. The single
pendulum's period is compared with the exact one, 4 sqrt(L/g) K(sin(theta0/2)), for both
projection rules: the seed's (Jakobsen's, along the predicted difference, which damps the
swing) and SHAKE (along the difference at the step's start, which keeps Verlet's second
order). Writes verlet_constraints.png.
"""

import math
import os

import numpy as np

import hooke
from _plot import args, figure, save

G = 9.81


def exact_period(length, theta0):
    """4 sqrt(L/g) K(k), k = sin(theta0 / 2), by the arithmetic-geometric mean."""
    a, b = 1.0, math.cos(theta0 / 2)
    while abs(a - b) > 1e-15:
        a, b = (a + b) / 2, math.sqrt(a * b)
    return 4 * math.sqrt(length / G) * math.pi / (2 * a)


def pendulum(projection, theta0, dt, seconds):
    """Angle history of the rigid pendulum, and the largest rod-length error of the run."""
    b = hooke.ModelBuilder(gravity=(0, -G, 0))
    pivot = b.add_particle((0, 0, 0))
    bob = b.add_particle((math.sin(theta0), -math.cos(theta0), 0), mass=1.0)
    b.fix(pivot)
    b.add_distance_constraint(pivot, bob, kind="equal")
    sim = hooke.Simulation(b.build(), integrator=hooke.Verlet(constraint_iterations=1, projection=projection), dt=dt)
    ts, th, err = [0.0], [theta0], 0.0
    while sim.time < seconds - 1e-12:
        sim.step()
        x = sim.positions[bob]
        ts.append(sim.time)
        th.append(math.atan2(x[0], -x[1]))
        err = max(err, abs(np.linalg.norm(x) - 1.0))
    return np.array(ts), np.array(th), err


def periods(ts, th):
    """Mean period from the upward zero crossings (linearly interpolated), and the last swing's amplitude."""
    up = [i for i in range(1, len(th)) if th[i - 1] < 0 <= th[i]]
    cross = [ts[i - 1] + (ts[i] - ts[i - 1]) * -th[i - 1] / (th[i] - th[i - 1]) for i in up]
    last = th[up[-2]:] if len(up) >= 2 else th
    return (cross[-1] - cross[0]) / (len(cross) - 1), float(np.max(np.abs(last)))


def chain(links, dt, seconds, every=0.2):
    """A chain of `links` rods of 0.1 m released horizontal: its positions every `every` seconds
    (the start included) and the largest rod-length error over the run."""
    b = hooke.ModelBuilder(gravity=(0, -G, 0))
    ids = [b.add_particle((0.1 * k, 0, 0), mass=0.1) for k in range(links + 1)]
    b.fix(ids[0])
    for i, j in zip(ids, ids[1:]):
        b.add_distance_constraint(i, j, kind="equal")
    sim = hooke.Simulation(b.build(), integrator=hooke.Verlet(constraint_iterations=20), dt=dt)
    err, shots, per = 0.0, [sim.positions], max(1, round(every / dt))
    while sim.time < seconds - 1e-12:
        sim.step()
        x = sim.positions
        err = max(err, float(np.max(np.abs(np.linalg.norm(np.diff(x, axis=0), axis=1) - 0.1))))
        if sim.steps % per == 0:
            shots.append(x)
    return shots, err


def main():
    a = args(__doc__, periods=(int, 10, "swings of the single pendulum"), dt=(float, 1e-3, "time step [s]"))
    theta0 = math.radians(30)
    t_exact = exact_period(1.0, theta0)
    plt, fig, (ax, ax2) = figure(1, 2, size=(11, 4.5))
    for projection in ("seed", "shake"):
        ts, th, err = pendulum(projection, theta0, a.dt, a.periods * t_exact)
        period, amp = periods(ts, th)
        loss = 1 - amp / theta0
        print(f"{projection:>5}: period {period:.5f} s (exact {t_exact:.5f} s, {period / t_exact - 1:+.2e}), "
              f"amplitude lost over {a.periods} swings {100 * loss:.2f}%, rod length error {err:.1e} m")
        ax.plot(ts, np.degrees(th), label=f"{projection}: amplitude -{100 * loss:.1f}%")
    ax.set_xlabel("t [s]"); ax.set_ylabel("angle [deg]")
    ax.set_title(f"rigid pendulum, L = 1 m, dt = {a.dt:g} s")
    ax.legend(fontsize=8, loc="lower left")
    shots, err = chain(10, a.dt, 1.0)
    x = shots[-1]
    print(f"chain of 10 rods after 1 s: tip at ({x[-1, 0]:.3f}, {x[-1, 1]:.3f}) m, rod length error {err:.1e} m")
    for k, x in enumerate(shots):
        ax2.plot(x[:, 0], x[:, 1], "o-", ms=3, alpha=0.25 + 0.75 * k / (len(shots) - 1), label=f"t = {0.2 * k:.1f} s")
    ax2.set_aspect("equal"); ax2.set_xlim(-1.05, 1.05); ax2.set_ylim(-1.05, 0.1)
    ax2.legend(fontsize=7, loc="lower right")
    ax2.set_title("chain of 10 rods released horizontal")
    save(plt, fig, os.path.join(a.out, "verlet_constraints.png"))


if __name__ == "__main__":
    main()
