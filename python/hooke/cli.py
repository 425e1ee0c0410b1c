"""The ``hooke`` command line."""

from __future__ import annotations

import argparse
import sys
import time
from typing import List, Optional

__all__ = ["main"]


def _demo(args: argparse.Namespace) -> int:
    from .scenes import demo_scene
    from .simulation import Simulation

    model, opts = demo_scene()
    seconds = args.seconds if args.seconds is not None else opts["seconds"]
    sim = Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    e0 = sim.energy()
    print(f"hooke demo: cloth of {model.particle_count} particles and {model.spring_count} springs "
          f"pinned at two corners, falling onto a sphere; {opts['integrator']}, dt = {opts['dt']:g} s")
    start = time.perf_counter()
    sim.run(seconds=seconds, progress=not args.quiet)
    wall = time.perf_counter() - start
    e1 = sim.energy()
    print(f"steps:          {sim.steps}")
    print(f"simulated time: {sim.time:.3f} s")
    print(f"wall time:      {wall:.3f} s ({sim.steps * model.spring_count / max(wall, 1e-9):.3g} spring updates/s)")
    print(f"energy start:   {e0.total:+.6f} J (kinetic {e0.kinetic:.4f}, spring {e0.spring:.4f}, "
          f"gravity {e0.gravity:+.4f}, contact {e0.contact:.4f})")
    print(f"energy end:     {e1.total:+.6f} J (kinetic {e1.kinetic:.4f}, spring {e1.spring:.4f}, "
          f"gravity {e1.gravity:+.4f}, contact {e1.contact:.4f})")
    print(f"contacts:       {sim.last_step.contacts} particles touching the sphere")
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of the ``hooke`` command."""
    parser = argparse.ArgumentParser(prog="hooke", description="hooke: mass-spring and soft-body simulation")
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    sub = parser.add_subparsers(dest="command")
    demo = sub.add_parser("demo", help="run the built-in demo scene (a cloth falling onto a sphere)")
    demo.add_argument("--seconds", type=float, default=None, help="simulated time (default 3 s)")
    demo.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    bench = sub.add_parser("bench", help="benchmarks side by side: 'cloth' (hooke vs numpy, default) or "
                           "'implicit' (implicit Euler vs scipy.sparse)")
    bench.add_argument("which", nargs="?", choices=["cloth", "implicit"], default="cloth")
    bench.add_argument("--sizes", type=int, nargs="+", default=None)
    bench.add_argument("--seconds", type=float, default=2.0, help="cloth: measuring time per engine and size")
    bench.add_argument("--steps", type=int, default=20, help="implicit: timed steps per solver")
    args = parser.parse_args(argv)
    if args.version:
        from . import __version__

        print(f"hooke {__version__}")
        return 0
    if args.command == "demo":
        try:
            return _demo(args)
        except (ValueError, ArithmeticError) as e:
            print(f"hooke demo: error: {e}", file=sys.stderr)
            return 1
    if args.command == "bench":
        if args.which == "implicit":
            from .bench_implicit import main as implicit_main

            sizes = args.sizes or [81]
            return implicit_main(["--sizes", *map(str, sizes), "--steps", str(args.steps)])
        from .bench import main as bench_main

        sizes = args.sizes or [64, 128, 256, 512]
        return bench_main(["--sizes", *map(str, sizes), "--seconds", str(args.seconds)])
    parser.print_help()
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
