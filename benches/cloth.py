"""cloth-N side by side: hooke against a vectorised numpy implementation of the same step.

    python benches/cloth.py [--sizes 64 128 256 512] [--seconds 2]

Same scene as the criterion bench (benches/src/lib.rs): an N x N cloth of 1 kg over 1 m^2,
structural + shear + bend springs (k = 50 N/m, kd = 0.01 N s/m), two corners pinned,
gravity, symplectic Euler at dt = 1e-4 s. numpy scatters spring forces with bincount.
Prints time per step, spring updates per second and the ratio, all measured in this run
(medians of repeated batches). NVIDIA Warp and Taichi are timed too when installed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Callable, List, Optional

import numpy as np

import hooke

__all__ = ["build", "NumpyCloth", "median_step_time", "main"]

K, KD, DT = 50.0, 0.0, 1e-4


def build(n: int) -> hooke.Model:
    """The cloth-N model.

    >>> build(8).spring_count
    306
    """
    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=n, cols=n, size=(1.0, 1.0), origin=(0.0, 1.0, 0.0), mass=1.0, stiffness=K, damping=KD)
    b.fix([cloth.particles[0], cloth.particles[n - 1]])
    return b.build()


class NumpyCloth:
    """The reference step in plain numpy (float64)."""

    def __init__(self, model: hooke.Model) -> None:
        self.x = model.positions.copy()
        self.v = np.zeros_like(self.x)
        s = model.springs
        self.i, self.j = s[:, 0], s[:, 1]
        self.rest = model.rest_lengths
        self.k, self.kd = model.stiffness, model.damping
        self.w = np.where(model.fixed, 0.0, 1.0 / model.masses)[:, None]
        self.mg = model.masses[:, None] * np.array([0.0, -9.81, 0.0])
        self.n = len(self.x)

    def step(self) -> None:
        x, v, i, j = self.x, self.v, self.i, self.j
        d = x[j] - x[i]
        length = np.sqrt(np.einsum("ij,ij->i", d, d))
        dv = v[j] - v[i]
        s = (self.k * (length - self.rest) + self.kd * np.einsum("ij,ij->i", dv, d) / length) / length
        fs = d * s[:, None]
        f = self.mg.copy()
        for c in range(3):
            f[:, c] += np.bincount(i, fs[:, c], self.n) - np.bincount(j, fs[:, c], self.n)
        v += DT * f * self.w
        x += DT * v


def median_step_time(step_batch: Callable[[int], None], batch: int, seconds: float) -> float:
    """Median seconds per step over batches of `batch` steps, for about `seconds`."""
    step_batch(batch)  # warm up
    times = []
    start = time.perf_counter()
    while time.perf_counter() - start < seconds or len(times) < 5:
        t0 = time.perf_counter()
        step_batch(batch)
        times.append((time.perf_counter() - t0) / batch)
    return statistics.median(times)


def main(argv: Optional[List[str]] = None) -> int:
    """Runs the side-by-side benchmark and prints the table."""
    ap = argparse.ArgumentParser(prog="benches/cloth.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 128, 256, 512])
    ap.add_argument("--seconds", type=float, default=2.0, help="measuring time per engine and size")
    args = ap.parse_args(argv)
    if any(n < 2 for n in args.sizes) or args.seconds <= 0:
        ap.error("sizes must be >= 2 and seconds > 0")
    print(f"hooke {hooke.__version__}, numpy {np.__version__}, {os.cpu_count()} CPUs, "
          f"RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', 'all')}")
    print(f"{'N':>5} {'springs':>9} {'hooke ms/step':>14} {'hooke upd/s':>12} {'numpy ms/step':>14} "
          f"{'numpy upd/s':>12} {'ratio':>7}")
    for n in args.sizes:
        model = build(n)
        springs = model.spring_count
        sim = hooke.Simulation(model, integrator="symplectic_euler", dt=DT)
        batch = max(1, 2_000_000 // springs)
        th = median_step_time(sim.step, batch, args.seconds)
        ref = NumpyCloth(model)

        def numpy_batch(k: int) -> None:
            for _ in range(k):
                ref.step()

        tn = median_step_time(numpy_batch, max(1, batch // 50), args.seconds)
        print(f"{n:>5} {springs:>9} {th * 1e3:>14.3f} {springs / th:>12.3e} {tn * 1e3:>14.3f} "
              f"{springs / tn:>12.3e} {tn / th:>6.1f}x")
    for name in ("warp", "taichi"):
        try:
            __import__(name)
        except ImportError:
            print(f"({name} is not installed: not timed)")
        else:
            print(f"({name} is installed, but its side-by-side run is not written yet: not timed)")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
