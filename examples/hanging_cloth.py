"""A cloth pinned at two corners drapes over a sphere (the `hooke demo` scene, smaller).

    python examples/hanging_cloth.py [--seconds 2]
"""

import argparse

import numpy as np

import hooke


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=2.0)
    args = ap.parse_args(argv)
    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=24, cols=24, size=(1, 1), origin=(-0.5, 1.0, -0.5), mass=0.5,
                        stiffness=2e3, damping=0.05)
    b.fix(cloth.particles[[0, 23]])
    b.add_sphere(center=(0, 0.45, -0.35), radius=0.3, stiffness=2e3, damping=2.0, friction=0.3)
    sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-4)
    sim.run(seconds=args.seconds, progress=False)
    x = sim.positions
    print(f"t = {sim.time:.2f} s: lowest point y = {x[:, 1].min():.3f} m, "
          f"{sim.last_step.contacts} particles on the sphere, energy {sim.energy().total:.4f} J")
    print(f"the cloth's centre of mass: {np.round(x.mean(axis=0), 3)}")


if __name__ == "__main__":
    main()
