"""Seed part 9: explicit versus implicit on a stiff cloth. At 60 Hz symplectic Euler blows up
(its critical dt is far smaller); implicit Euler is stable, with numerical damping; symplectic
Euler at its critical dt needs hundreds of steps per frame.
Writes explicit_vs_implicit.png (total energy against time).
"""

import os
import warnings

import numpy as np

import hooke
from _plot import args, figure, save


def cloth(n, k):
    b = hooke.ModelBuilder()
    c = b.add_cloth(rows=n, cols=n, mass=1.0, stiffness=k, damping=0.5)
    b.fix(c.particles[[0, n - 1]])
    return b.build()


def energies(model, integrator, dt, seconds):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sim = hooke.Simulation(model, integrator=integrator, dt=dt)
    ts, es = [0.0], [sim.energy().total]
    every = max(1, int(round((1 / 60) / dt)))
    try:
        while sim.time < seconds - 1e-9:
            sim.step(every)
            ts.append(sim.time); es.append(sim.energy().total)
    except hooke.DivergenceError as e:
        print(f"{sim.integrator} at dt = {dt:.2e}: {e}")
    return np.array(ts), np.array(es), sim


def main():
    a = args(__doc__, n=(int, 16, "cloth resolution"), seconds=(float, 2.0, "simulated time"))
    model = cloth(a.n, 1e4)
    crit = hooke.Simulation(model, integrator="implicit_euler", dt=1 / 60).critical_dt()
    plt, fig, ax = figure()
    for label, integ, dt in (("symplectic Euler, 60 Hz", "symplectic_euler", 1 / 60),
                             (f"symplectic Euler, dt = {0.9 * crit:.1e} s", "symplectic_euler", 0.9 * crit),
                             ("implicit Euler, 60 Hz", hooke.ImplicitEuler(solver="cholesky"), 1 / 60)):
        ts, es, sim = energies(model, integ, dt, a.seconds)
        print(f"{label}: {sim.steps} steps, final energy {es[-1]:+.4f} J")
        ax.plot(ts, np.clip(es, -10, 10), "o-" if len(ts) < 5 else "-", label=label)
    ax.set_xlabel("t [s]"); ax.set_ylabel("total energy [J] (clipped)")
    ax.set_title(f"stiff cloth {a.n} x {a.n}, k = 1e4 N/m")
    ax.legend(fontsize=8)
    save(plt, fig, os.path.join(a.out, "explicit_vs_implicit.png"))


if __name__ == "__main__":
    main()
