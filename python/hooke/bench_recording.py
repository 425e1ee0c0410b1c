"""Recording overhead: cloth-N stepped with and without a recorder.

    hooke bench recording [--sizes 128] [--steps 400]

The cloth-N scene of `hooke bench` (symplectic Euler, dt = 1e-4), timed for the same number
of steps without recording, recording every 10th step and recording every step (zstd),
in one run; prints the overhead against no recording.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from typing import List, Optional

import hooke

from .bench import DT, build

__all__ = ["main"]


def _time(sim: hooke.Simulation, steps: int, rec: Optional[hooke.Recorder], every: int) -> float:
    t0 = time.perf_counter()
    done = 0
    while done < steps:
        n = min(every, steps - done)
        sim.step(n)
        done += n
        if rec is not None:
            rec.log()
    return time.perf_counter() - t0


def main(argv: Optional[List[str]] = None) -> int:
    """Runs the recording benchmark and prints the table."""
    ap = argparse.ArgumentParser(prog="hooke bench recording", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[128])
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--compression", nargs="+", default=["zstd", "lz4", "none"], help="codecs to time")
    args = ap.parse_args(argv)
    print(f"{'N':>5} {'mode':>22} {'ms/step':>9} {'overhead':>9} {'MB':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            model = build(n)
            base = _time(hooke.Simulation(model, integrator="symplectic_euler", dt=DT), args.steps, None, 10)
            print(f"{n:>5} {'no recording':>22} {base / args.steps * 1e3:>9.3f} {'':>9} {'':>8}")
            for codec in args.compression:
                for every in (10, 1):
                    sim = hooke.Simulation(model, integrator="symplectic_euler", dt=DT)
                    path = os.path.join(tmp, f"r{n}_{every}_{codec}.mcap")
                    rec = hooke.Recorder(path, sim, every=every, compression=None if codec == "none" else codec)
                    t = _time(sim, args.steps, rec, every)
                    rec.close()
                    size = os.path.getsize(path) / 1e6
                    mode = f"{codec}, every {every} steps"
                    print(f"{n:>5} {mode:>22} {t / args.steps * 1e3:>9.3f} {(t / base - 1) * 100:>8.1f}% {size:>8.2f}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
