"""A cloth pinned at two corners drapes over a sphere (the `hooke demo` scene, smaller).
Writes hanging_cloth.mcap and hanging_cloth.png (the last frame).

    python examples/hanging_cloth.py [--seconds 2] [--out DIR]
"""

import argparse

import numpy as np

import hooke


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--out", default=".")
    args = ap.parse_args(argv)
    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=24, cols=24, size=(1, 1), origin=(-0.5, 1.0, -0.5), mass=0.5,
                        stiffness=2e3, damping=0.05)
    b.fix(cloth.particles[[0, 23]])
    b.add_sphere(center=(0, 0.45, -0.35), radius=0.3, stiffness=2e3, damping=2.0, friction=0.3)
    sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-4)
    import os

    from hooke.render import render

    path = os.path.join(args.out, "hanging_cloth.mcap")
    with hooke.Recorder(path, sim, every=333) as rec:
        sim.run(seconds=args.seconds, progress=False, recorder=rec)
    print(f"wrote {render(hooke.read_recording(path), os.path.join(args.out, 'hanging_cloth.png'))}")
    x = sim.positions
    print(f"t = {sim.time:.2f} s: lowest point y = {x[:, 1].min():.3f} m, "
          f"{sim.last_step.contacts} particles on the sphere, energy {sim.energy().total:.4f} J")
    print(f"the cloth's centre of mass: {np.round(x.mean(axis=0), 3)}")


if __name__ == "__main__":
    main()
