"""Seed part 4: explicit Euler on the test equation x' = -k x for h < 1/k, 1/k < h < 2/k, h > 2/k.

The equation is realised with hooke: a particle of mass 1 kg on a damper (an anchor of zero
stiffness, damping c) moving along the damper, so its velocity obeys v' = -(c/m) v, k = c/m.
Euler's factor per step is 1 - k h: monotone decay, decaying oscillation, growth.
Writes test_equation.png.
"""

import os
import warnings

import numpy as np

import hooke
from _plot import args, figure, save


def run(k, h, steps):
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    p = b.add_particle((1.0, 0, 0), mass=1.0, velocity=(1.0, 0, 0))
    b.add_anchor(p, target=(0, 0, 0), stiffness=0.0, damping=k)
    with warnings.catch_warnings():  # h > 2/k is above Euler's critical dt on purpose
        warnings.simplefilter("ignore", RuntimeWarning)
        sim = hooke.Simulation(b.build(), integrator="euler", dt=h)
    vs = [1.0]
    for _ in range(steps):
        sim.step()
        vs.append(sim.velocities[0, 0])
    return np.arange(steps + 1) * h, np.array(vs)


def main():
    a = args(__doc__, k=(float, 10.0, "decay rate k [1/s]"))
    k = a.k
    plt, fig, ax = figure()
    t = np.linspace(0, 12 / k, 200)
    ax.plot(t, np.exp(-k * t), "k", lw=3, alpha=0.3, label="exact e^{-kt}")
    for h, label in ((0.5 / k, "h = 0.5/k"), (1.5 / k, "h = 1.5/k"), (2.2 / k, "h = 2.2/k")):
        ts, vs = run(k, h, int(round(12 / k / h)))
        factor = vs[1] / vs[0]
        print(f"{label}: factor per step {factor:+.3f} (1 - k h = {1 - k * h:+.3f})")
        ax.plot(ts, vs, "o-", ms=3, label=f"{label}: factor {factor:+.2f}")
    ax.set_ylim(-3, 3)
    ax.set_xlabel("t [s]"); ax.set_ylabel("x")
    ax.set_title("explicit Euler on x' = -k x")
    ax.legend(fontsize=8)
    save(plt, fig, os.path.join(a.out, "test_equation.png"))


if __name__ == "__main__":
    main()
