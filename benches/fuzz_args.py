"""Hostile arguments for hooke's Python API: every combination of bad values in each slot.

    python benches/fuzz_args.py                 # every target, prints cases and outcomes
    python benches/fuzz_args.py --target tet_box set_drag

Each target is a call with one or two argument slots; every slot takes each value of a hostile
set (negative, zero, huge, NaN, inf, 2**63, 2**70, wrong types, empty and mis-shaped arrays) in
turn, the others at a valid value. An outcome is one of:

- ``ok``: the call returned (a hostile value that happens to be valid, like 0 springs);
- ``refused``: it raised ``ValueError``, ``TypeError``, ``MemoryError`` or ``OSError`` (what a
  user should get);
- ``bare``: it raised ``OverflowError`` (a conversion error that does not name the argument);
- ``error``: it raised one of hooke's own documented errors (``hooke.SolverError``,
  ``hooke.DivergenceError``), listed with its message so that each can be read;
- ``panic``: a Rust panic reached Python (``hooke.InternalError``) or an unexpected exception;
- ``long``: the call was still running after 10 s, and a SIGALRM then interrupted it (work as
  long as asked for, such as ``step(2**31)``; what matters is that Ctrl-C stops it); a call
  that cannot be interrupted shows up as a crash, its child killed after 600 s;
- ``crash``: the process died (each target runs in its own child process, so the run goes on).

Exit status 1 when any case panics, raises a bare ``OverflowError`` or crashes.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import subprocess
import sys
from typing import Any, Callable, Dict, List, Sequence, Tuple

import numpy as np

HOSTILE: List[Any] = [-1, 0, 2**31, 2**63, 2**70, -(2**70), 1e300, -1e300, math.nan, math.inf, -math.inf, 1e-320,
                      "3", None, True, [], [[1, 2]], np.zeros((0, 3)), np.full((2, 3), np.nan)]


def _targets() -> Dict[str, Tuple[Callable[..., Any], Sequence[Any]]]:
    import hooke

    def sim(integrator: str = "symplectic_euler") -> Any:
        b = hooke.ModelBuilder()
        b.add_cloth(rows=4, cols=4)
        b.fix(0)
        return hooke.Simulation(b.build(), integrator=integrator, dt=1e-4)

    def drag(p: Any, w: Any, t: Any) -> Any:
        s = sim()
        s.set_drag([p], [w], t)
        s.step(10)

    def body(s: Any, k: Any) -> Any:
        sm = sim("implicit_euler")
        sm.set_spring_params(stiffness=k, body=s)
        sm.step(2)

    return {
        "add_particle": (lambda m, y: hooke.ModelBuilder().add_particle((0, y, 0), mass=m), [1.0, 0.0]),
        "add_cloth": (lambda r, k: hooke.ModelBuilder().add_cloth(rows=r, cols=3, stiffness=k), [3, 100.0]),
        "add_rope": (lambda s, m: hooke.ModelBuilder().add_rope((0, 0, 0), (1, 0, 0), segments=s, mass=m), [4, 1.0]),
        "tet_box": (lambda d, s: hooke.mesh.tet_box((s, 1, 1), divisions=(d, 1, 1)), [2, 1.0]),
        "sphere": (lambda sub, r: hooke.mesh.sphere(r, sub), [1, 0.5]),
        "torus": (lambda a, b: hooke.mesh.torus(0.5, 0.2, a, b), [8, 8]),
        "tetrahedralize": (lambda sp, seed: hooke.mesh.tetrahedralize(hooke.mesh.box(), sp, seed=seed), [0.5, 0]),
        "simulation_dt": (lambda dt, n: hooke.Simulation(hooke.ModelBuilder().build(), dt=dt).step(n), [1e-3, 1]),
        "run": (lambda s, d: sim().run(seconds=s, progress=False) if d else None, [0.001, 1]),
        "set_positions": (lambda v, _: sim().set_positions(np.full((16, 3), v) if np.isscalar(v) else v), [0.0, 0]),
        "set_drag": (lambda p, w: drag(p, w, (0, 1, 0)), [3, 1.0]),
        "set_drag_target": (lambda t, _: drag(3, 1.0, t), [(0, 1, 0), 0]),
        "set_spring_params": (body, [0, 10.0]),
        "pin": (lambda p, _: sim().pin(p), [1, 0]),
        "gravity": (lambda g, _: setattr(sim(), "gravity", (0, g, 0) if np.isscalar(g) else g), [-9.81, 0]),
        "implicit_options": (lambda t, m: hooke.ImplicitEuler(tolerance=t, max_iterations=m), [1e-8, 10]),
        "projective_options": (lambda i, r: hooke.ProjectiveDynamics(iterations=i, rho=r), [10, None]),
    }


class _Hang(Exception):
    """Raised by the SIGALRM handler in a case that runs longer than ``HANG_S``."""


HANG_S = 10.0


def _alarm(signum: int, frame: Any) -> None:
    raise _Hang()


def _classify(exc: BaseException) -> str:
    import hooke

    if isinstance(exc, _Hang):
        return "long"
    if isinstance(exc, (hooke.SolverError, hooke.DivergenceError)):
        return "error"
    if isinstance(exc, hooke.InternalError):
        return "panic"
    if isinstance(exc, OverflowError):
        return "bare"
    if isinstance(exc, (ValueError, TypeError, MemoryError, OSError)):
        return "refused"
    return "panic"


def run_target(name: str) -> Dict[str, Any]:
    """Every case of one target in this process; returns the outcome counts and the panics."""
    import warnings

    fn, valid = _targets()[name]
    counts = {"ok": 0, "refused": 0, "error": 0, "bare": 0, "panic": 0, "long": 0}
    previous = signal.signal(signal.SIGALRM, _alarm)
    bad: List[str] = []
    for slot in range(len(valid)):
        for value in HOSTILE:
            args = list(valid)
            args[slot] = value
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    signal.setitimer(signal.ITIMER_REAL, HANG_S)
                    try:
                        fn(*args)
                    finally:
                        signal.setitimer(signal.ITIMER_REAL, 0)
                    counts["ok"] += 1
                except BaseException as exc:  # noqa: B902 - classifying everything is the point
                    kind = _classify(exc)
                    counts[kind] += 1
                    if kind in ("error", "panic", "bare", "long"):
                        bad.append(f"{name}{tuple(args)!r}: {type(exc).__name__}: {exc}")
    signal.signal(signal.SIGALRM, previous)
    return {"counts": counts, "bad": bad}


def main(argv: List[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", nargs="*", default=None)
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(run_target(args.child)))
        return 0
    names = args.target or list(_targets())
    total = {"cases": 0, "ok": 0, "refused": 0, "error": 0, "bare": 0, "panic": 0, "long": 0, "crash": 0}
    cols = ("ok", "refused", "error", "bare", "panic", "long")
    print(f"{'target':<20} {'cases':>6} " + " ".join(f"{c:>7}" for c in cols) + f" {'crash':>6}")
    for name in names:
        try:
            p = subprocess.run([sys.executable, __file__, "--child", name], capture_output=True, text=True,
                               timeout=600)
        except subprocess.TimeoutExpired:
            total["crash"] += 1
            print(f"{name:<20} killed after 600 s (a case that SIGALRM could not interrupt)")
            continue
        if p.returncode != 0:
            total["crash"] += 1
            print(f"{name:<20} crashed (exit {p.returncode}): {p.stderr.strip().splitlines()[-1:]}")
            continue
        out = json.loads(p.stdout.strip().splitlines()[-1])
        c = out["counts"]
        cases = sum(c.values())
        total["cases"] += cases
        for k in c:
            total[k] += c[k]
        print(f"{name:<20} {cases:>6} " + " ".join(f"{c[k]:>7}" for k in cols) + f" {0:>6}")
        for line in out["bad"]:
            print(f"    {line}")
    print(f"{'total':<20} {total['cases']:>6} " + " ".join(f"{total[k]:>7}" for k in cols) + f" {total['crash']:>6}")
    return 1 if total["panic"] or total["bare"] or total["crash"] else 0


if __name__ == "__main__":
    sys.exit(main())
