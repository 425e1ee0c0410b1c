"""A stiff cloth at 60 Hz: implicit Euler is stable, symplectic Euler explodes.

    python examples/stiff_cloth_implicit.py [--solver cg|cholesky]
"""

import argparse

import hooke


def cloth():
    b = hooke.ModelBuilder()
    c = b.add_cloth(rows=20, cols=20, mass=1.0, stiffness=1e4, damping=0.5)
    b.fix(c.particles[[0, 19]])
    return b.build()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--solver", choices=["cg", "cholesky"], default="cholesky")
    ap.add_argument("--seconds", type=float, default=2.0)
    args = ap.parse_args(argv)
    model = cloth()
    sim = hooke.Simulation(model, integrator=hooke.ImplicitEuler(solver=args.solver), dt=1 / 60)
    sim.run(seconds=args.seconds, progress=False)
    print(f"implicit Euler ({args.solver}): t = {sim.time:.2f} s, energy {sim.energy().total:.4f} J, "
          f"last solve: {sim.last_step.iterations} iterations, residual {sim.last_step.residual:.1e}")
    explicit = hooke.Simulation(model, integrator="symplectic_euler", dt=1 / 60)  # warns: above critical dt
    print(f"symplectic Euler's critical dt is {explicit.critical_dt():.2e} s")
    try:
        explicit.run(seconds=args.seconds, progress=False)
    except hooke.DivergenceError as e:
        print(f"symplectic Euler: {e}")


if __name__ == "__main__":
    main()
