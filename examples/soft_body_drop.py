"""A soft ball (an icosphere tetrahedralised on a BCC lattice, its surface embedded) dropped on
a soft box resting on the floor: collisions by spatial hashing and consistent penetration
depth, implicit Euler at 240 Hz. Writes soft_body_drop.mcap, soft_body_drop.png (the last
frame) and prints the contacts and the bodies' heights.

    python examples/soft_body_drop.py [--seconds 1.5] [--out DIR]
"""

import argparse
import os

import hooke
from hooke.render import render


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=1.5)
    ap.add_argument("--out", default=".")
    args = ap.parse_args(argv)
    b = hooke.ModelBuilder()
    b.add_plane((0, 0, 0), (0, 1, 0), stiffness=1e5, damping=20.0)
    box = hooke.mesh.tet_box((0.3, 0.3, 0.3), (4, 4, 4))
    soft_box = b.add_soft_body(hooke.mesh.translated(box, (0, 0.15, 0)), density=300.0, stiffness=4e3,
                               damping=2.0)
    surface = hooke.mesh.sphere(0.1, 2)
    tets = hooke.mesh.tetrahedralize(surface, spacing=0.05)
    lift = (0.0, 0.5, 0.0)
    ball = b.add_soft_body(hooke.mesh.translated(tets, lift), density=300.0, stiffness=3e3, damping=2.0,
                           surface=hooke.mesh.translated(surface, lift))
    b.enable_collisions(stiffness=2e4, damping=20.0, self_collisions=False)
    sim = hooke.Simulation(b.build(), integrator=hooke.ImplicitEuler(solver="cholesky"), dt=1 / 240)
    path = os.path.join(args.out, "soft_body_drop.mcap")
    most = 0
    with hooke.Recorder(path, sim, every=8) as rec:
        for _ in range(int(round(args.seconds / sim.dt)) // 8):
            sim.step(8)
            rec.log()
            most = max(most, sim.last_step.contacts)
    print(f"wrote {render(hooke.read_recording(path), os.path.join(args.out, 'soft_body_drop.png'))}")
    x = sim.positions
    top_of_box = x[soft_box.particles, 1].max()
    bottom_of_ball = ball.surface_vertices(x)[:, 1].min()
    print(f"t = {sim.time:.2f} s: most contacts in a step {most}, box top y = {top_of_box:.3f} m, "
          f"ball bottom y = {bottom_of_ball:.3f} m, energy {sim.energy().total:.3f} J")


if __name__ == "__main__":
    main()
