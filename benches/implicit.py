"""Implicit Euler side by side: hooke's CG (multigrid, block Jacobi) and Cholesky against scipy.sparse.

    python benches/implicit.py [--sizes 81] [--steps 20] [--stiffness 1e4] [--tolerances 1e-3 ... 1e-10]

The scene: an N x N cloth of 1 kg over 1 m^2 (structural, shear and bend springs), two
corners pinned, gravity, dt = 1/60 s (81 x 81 is the curtain of Liu et al. 2013). The
reference assembles the same linearised system `(M - h D - h^2 K) dv = h (f + h K v)` with
numpy (clamped K, free degrees of freedom only) and solves it with
`scipy.sparse.linalg.cg` (Jacobi preconditioner, the same tolerance) and with `spsolve`.
Times are medians over the steps (means too, and the iterations' median and range, since the
cloth's motion makes later steps harder); the ratios are measured in the same run.

The second table is what CG's relative tolerance buys: for each tolerance, the multigrid CG
run steps side by side with a converged one (Cholesky: the same linearised system solved
directly) from the same state for ``--table-steps`` steps (1 s), and prints ms a step, CG's
iterations and the largest position difference [m] after the steps (the error of a step
carries into the next), also relative to the largest distance a particle travelled.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

import hooke

__all__ = ["build", "ScipyImplicit", "main"]

DT = 1.0 / 60.0
TOL = 1e-8


def build(n: int, stiffness: float) -> hooke.Model:
    """The implicit benchmark cloth.

    >>> build(81, 1e4).particle_count, build(81, 1e4).spring_count
    (6561, 38558)
    """
    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=n, cols=n, size=(1.0, 1.0), origin=(0.0, 1.0, 0.0), mass=1.0,
                        stiffness=stiffness, damping=0.1)
    b.fix([cloth.particles[0], cloth.particles[n - 1]])
    return b.build()


class ScipyImplicit:
    """The reference: numpy assembly, scipy.sparse solves."""

    def __init__(self, model: hooke.Model, solver: str) -> None:
        import scipy.sparse
        import scipy.sparse.linalg

        self.sp, self.spla = scipy.sparse, scipy.sparse.linalg
        self.solver = solver
        self.x = model.positions.copy()
        self.v = np.zeros_like(self.x)
        s = model.springs
        self.i, self.j = s[:, 0], s[:, 1]
        self.rest, self.k, self.kd = model.rest_lengths, model.stiffness, model.damping
        self.m = model.masses
        self.mg = self.m[:, None] * model.gravity
        free = ~model.fixed
        self.free_dof = np.repeat(free, 3)
        n = len(self.m)
        self.n = n
        a, b = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
        self.ra, self.cb = a.ravel(), b.ravel()
        self.dv = np.zeros(3 * int(free.sum()))

    def step(self) -> None:
        x, v, i, j = self.x, self.v, self.i, self.j
        d = x[j] - x[i]
        length = np.linalg.norm(d, axis=1)
        r = d / length[:, None]
        dvel = v[j] - v[i]
        s = (self.k * (length - self.rest) + self.kd * np.einsum("ij,ij->i", dvel, d) / length) / length
        fs = d * s[:, None]
        f = self.mg.copy()
        np.add.at(f, i, fs)
        np.add.at(f, j, -fs)
        rr = r[:, :, None] * r[:, None, :]
        trans = np.maximum(0.0, 1.0 - self.rest / length)
        eye = np.eye(3)[None]
        B = self.k[:, None, None] * (rr + trans[:, None, None] * (eye - rr))
        C = self.kd[:, None, None] * rr
        blk = DT * C + DT * DT * B
        kv = np.zeros_like(x)
        bv = np.einsum("sab,sb->sa", B, v[j] - v[i])
        np.add.at(kv, i, bv)
        np.add.at(kv, j, -bv)
        rows = np.concatenate([3 * i[:, None] + self.ra, 3 * j[:, None] + self.ra,
                               3 * i[:, None] + self.ra, 3 * j[:, None] + self.ra]).ravel()
        cols = np.concatenate([3 * i[:, None] + self.cb, 3 * j[:, None] + self.cb,
                               3 * j[:, None] + self.cb, 3 * i[:, None] + self.cb]).ravel()
        vals = np.concatenate([blk.reshape(-1, 9), blk.reshape(-1, 9), -blk.reshape(-1, 9),
                               -blk.reshape(-1, 9)]).ravel()
        diag = np.arange(3 * self.n)
        rows = np.concatenate([rows, diag]); cols = np.concatenate([cols, diag])
        vals = np.concatenate([vals, np.repeat(self.m, 3)])
        A = self.sp.csr_array((vals, (rows, cols)), shape=(3 * self.n, 3 * self.n))
        fd = self.free_dof
        A = A[fd][:, fd]
        rhs = (DT * (f + DT * kv)).ravel()[fd]
        if self.solver == "cg":
            pre = self.sp.diags(1.0 / A.diagonal())
            self.dv, _ = self.spla.cg(A, rhs, x0=self.dv, rtol=TOL, M=pre, maxiter=5000)
        else:
            self.dv = self.spla.spsolve(A.tocsc(), rhs)
        full = np.zeros(3 * self.n)
        full[fd] = self.dv
        v += full.reshape(-1, 3)
        x += DT * v


def step_times(step: Callable[[], Any], steps: int) -> Tuple[List[float], List[Any]]:
    """Seconds of each of `steps` calls after one warm-up call, and what each returned."""
    step()  # warm up
    times, out = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        out.append(step())
        times.append(time.perf_counter() - t0)
    return times, out


def main(argv: Optional[List[str]] = None) -> int:
    """Runs the implicit benchmark and prints the table."""
    ap = argparse.ArgumentParser(prog="benches/implicit.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[81])
    ap.add_argument("--steps", type=int, default=20, help="timed steps per solver")
    ap.add_argument("--stiffness", type=float, default=1e4, help="spring stiffness [N/m]")
    ap.add_argument("--tolerances", type=float, nargs="*", default=[10.0 ** -e for e in range(3, 11)],
                    help="CG tolerances of the accuracy table (none: no table)")
    ap.add_argument("--table-steps", type=int, default=60, help="steps of the accuracy table")
    args = ap.parse_args(argv)
    if any(n < 2 for n in args.sizes) or args.steps < 1 or args.stiffness <= 0:
        ap.error("sizes must be >= 2, steps >= 1 and stiffness > 0")
    try:
        import scipy
    except ImportError:
        ap.error("the reference needs scipy: pip install scipy")
    print(f"hooke {hooke.__version__}, scipy {scipy.__version__}, dt = 1/60 s, k = {args.stiffness:g} N/m")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'N':>4} {'solver':>22} {'setup ms':>9} {'ms/step':>9} {'mean ms':>8} {'iters':>11} "
          f"{'vs scipy cg':>12} {'vs spsolve':>11}")
    for n in args.sizes:
        model = build(n, args.stiffness)
        results: Dict[str, float] = {}
        for name in ("cg", "spsolve"):
            ref = ScipyImplicit(model, name)
            times, _ = step_times(ref.step, max(3, args.steps // 4))
            results[name] = statistics.median(times)
            print(f"{n:>4} {'scipy ' + name:>22} {'':>9} {results[name] * 1e3:>9.2f} "
                  f"{statistics.mean(times) * 1e3:>8.2f}")
        for label, integrator in (
            ("hooke cg multigrid", hooke.ImplicitEuler(solver="cg", tolerance=TOL, preconditioner="multigrid")),
            ("hooke cg block_jacobi", hooke.ImplicitEuler(solver="cg", tolerance=TOL, preconditioner="block_jacobi")),
            ("hooke cholesky", hooke.ImplicitEuler(solver="cholesky")),
        ):
            t0 = time.perf_counter()
            sim = hooke.Simulation(model, integrator=integrator, dt=DT)
            setup = time.perf_counter() - t0
            times, iters = step_times(lambda: (sim.step(), sim.last_step.iterations)[1], args.steps)
            t = statistics.median(times)
            its = f"{int(statistics.median(iters))} ({min(iters)}-{max(iters)})"
            print(f"{n:>4} {label:>22} {setup * 1e3:>9.2f} {t * 1e3:>9.2f} {statistics.mean(times) * 1e3:>8.2f} "
                  f"{its:>11} {results['cg'] / t:>11.1f}x {results['spsolve'] / t:>10.1f}x")
        if args.tolerances:
            tolerance_table(model, n, max(1, args.table_steps), args.tolerances)
    return 0


def tolerance_table(model: hooke.Model, n: int, steps: int, tolerances: List[float]) -> None:
    """Prints ms a step and the position error against Cholesky for each CG tolerance."""
    print(f"{'N':>4} {'CG tolerance':>12} {'ms/step':>9} {'iters':>11} {f'error {steps // 2} steps m':>17} "
          f"{f'error {steps} steps m':>17} {'rel. to travel':>14}")
    ref = hooke.Simulation(model, integrator=hooke.ImplicitEuler(solver="cholesky"), dt=DT)
    ref_x: List[np.ndarray] = []
    for _ in range(steps):
        ref.step()
        ref_x.append(ref.positions)
    travel = float(np.max(np.linalg.norm(ref_x[-1] - model.positions, axis=1)))
    for tol in tolerances:
        sim = hooke.Simulation(model, integrator=hooke.ImplicitEuler(
            solver="cg", tolerance=tol, preconditioner="multigrid"), dt=DT)
        times, iters, errors = [], [], []
        for k in range(steps):
            t0 = time.perf_counter()
            sim.step()
            times.append(time.perf_counter() - t0)
            iters.append(sim.last_step.iterations)
            errors.append(float(np.max(np.linalg.norm(sim.positions - ref_x[k], axis=1))))
        its = f"{int(statistics.median(iters))} ({min(iters)}-{max(iters)})"
        print(f"{n:>4} {tol:>12.0e} {statistics.median(times) * 1e3:>9.2f} {its:>11} {errors[(steps - 1) // 2]:>17.2e} "
              f"{errors[-1]:>17.2e} {errors[-1] / travel:>14.1e}")


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
