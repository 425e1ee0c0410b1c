"""One undamped spring, every integrator: the energy after 5 s, against the exact constant.

Explicit Euler gains energy at every step (by 1 + (w h)^2), midpoint slowly, the symplectic
schemes oscillate without drift, RK4 loses a little, implicit Euler damps it away.

    python examples/integrators_on_a_spring.py [--dt 0.01]
"""

import argparse

import hooke


def spring(k=100.0, m=1.0, stretch=0.1):
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    a = b.add_particle((0, 0, 0), mass=m)
    c = b.add_particle((1.0 + stretch, 0, 0), mass=m)
    b.fix(a)
    b.add_spring(a, c, stiffness=k, damping=0.0, rest_length=1.0)
    return b.build()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args(argv)
    model = spring()
    e0 = 0.5 * 100.0 * 0.1**2
    print(f"w dt = {10 * args.dt:.3f}; exact energy {e0:.6f} J")
    for name in ("euler", "symplectic_euler", "midpoint", "rk4", "verlet", "velocity_verlet", "implicit_euler"):
        sim = hooke.Simulation(model, integrator=name, dt=args.dt)
        try:
            sim.run(seconds=args.seconds, progress=False)
            print(f"{name:>17}: energy {sim.energy().total:.6f} J ({sim.energy().total / e0:8.4f} x exact)")
        except hooke.DivergenceError as e:
            print(f"{name:>17}: diverged ({e})")


if __name__ == "__main__":
    main()
