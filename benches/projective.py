"""Projective dynamics (Liu et al. 2013) on the paper's curtain, side by side with scipy.

    python benches/projective.py [--n 81] [--frames 15] [--warmup 5]

The scene: an N x N cloth of 1 kg over 1 m^2 (structural, shear and bend springs, stiffness
1e3, damping 0.1), two corners pinned, gravity, h = 1/30 s, 10 iterations a frame: the
curtain of the paper (81 x 81: 6 561 particles). The cloth first falls for ``--warmup`` frames
(hooke, 200 plain iterations each) so that the benchmark frame starts from a moving state.

It prints, in one run:

- ms a frame of hooke's ``ProjectiveDynamics(iterations=10)`` (Chebyshev and plain) and of a
  scipy implementation of the same method (``scipy.sparse.linalg.factorized`` of
  ``M + h D + h^2 L`` once, a numpy local step, 10 iterations), their ratio, and the time to
  prefactor in each (hooke: its first step less a median step, which is the numeric
  factorisation; the symbolic analysis is done at construction);
- the relative error ``(g(x_k) - g(x*)) / (g(x_0) - g(x*))`` after 1, 10 and 100 iterations with
  and without Chebyshev, next to the paper's (0.361, 0.196, 0.0402 for its plain iterations),
  with ``x*`` from 2 000 plain iterations; ``g`` is evaluated here in numpy, independently of
  hooke;
- in the same run, hooke's implicit Euler (conjugate gradients with multigrid, its default
  tolerance) on the same frame: ms and the same relative error of its solution in ``g``.

The scipy iterate after 100 plain iterations is compared with hooke's (the same method: they
must agree to rounding), which checks the numpy ``g`` and the reference alike.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any, Dict, List, Tuple

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

import hooke

__all__ = ["build", "Objective", "ScipyProjective", "main"]

H = 1.0 / 30.0
PAPER = {1: 0.361, 10: 0.196, 100: 0.0402}


def build(n: int) -> hooke.Model:
    """The curtain.

    >>> build(81).particle_count
    6561
    """
    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=n, cols=n, size=(1.0, 1.0), origin=(0.0, 1.0, 0.0), mass=1.0,
                        stiffness=1e3, damping=0.1)
    b.fix(int(cloth.particles[0]))
    b.fix(int(cloth.particles[n - 1]))
    return b.build()


def _laplacian(n: int, ends: np.ndarray, w: np.ndarray) -> Any:
    i, j = ends[:, 0], ends[:, 1]
    rows = np.concatenate([i, j, i, j])
    cols = np.concatenate([i, j, j, i])
    vals = np.concatenate([w, w, -w, -w])
    return scipy.sparse.csr_array((vals, (rows, cols)), shape=(n, n))


class Objective:
    """``g(x) = 1/2 (x - y)^T M (x - y) + h^2 E(x) + h/2 (x - x_n)^T D (x - x_n)`` of one frame
    (the damper term is how hooke's projective dynamics takes the springs' dampers)."""

    def __init__(self, model: hooke.Model, x: np.ndarray, v: np.ndarray, h: float) -> None:
        assert model.spring_law == "linear" and model.anchor_count == 0
        self.m = model.masses
        self.fixed = model.fixed
        self.ends = model.springs
        self.r = model.rest_lengths
        self.k = model.stiffness
        self.c = model.damping
        self.h = h
        self.xn = x.copy()
        g = model.gravity
        self.y = np.where(self.fixed[:, None], x, x + h * v + h * h * g[None, :])

    def __call__(self, x: np.ndarray) -> float:
        h = self.h
        dx = x - self.y
        inertia = 0.5 * float(np.sum(self.m[:, None] * dx * dx))
        p = x[self.ends[:, 0]] - x[self.ends[:, 1]]
        e = np.linalg.norm(p, axis=1) - self.r
        pn = self.xn[self.ends[:, 0]] - self.xn[self.ends[:, 1]]
        damper = 0.5 * h * float(np.sum(self.c * np.sum((p - pn) ** 2, axis=1)))
        return inertia + 0.5 * h * h * float(np.sum(self.k * e * e)) + damper


class ScipyProjective:
    """The local/global method with scipy: ``M + h D + h^2 L`` factorised once, numpy local step."""

    def __init__(self, model: hooke.Model, h: float) -> None:
        n = model.particle_count
        self.ends, self.r, self.k = model.springs, model.rest_lengths, model.stiffness
        self.h = h
        self.free = np.flatnonzero(~model.fixed)
        self.pinned = np.flatnonzero(model.fixed)
        self.g = model.gravity
        self.m = model.masses
        self.lap_c = _laplacian(n, self.ends, model.damping)
        a = scipy.sparse.diags(self.m) + h * self.lap_c + h * h * _laplacian(n, self.ends, self.k)
        a = a.tocsc()
        self.a_fp = a[self.free][:, self.pinned]
        t = time.perf_counter()
        self.solve = scipy.sparse.linalg.factorized(a[self.free][:, self.free].tocsc())
        self.prefactor_s = time.perf_counter() - t
        n_s = len(self.k)
        self.j = scipy.sparse.csr_array(
            (np.concatenate([self.k, -self.k]), (np.concatenate([self.ends[:, 0], self.ends[:, 1]]),
                                                 np.concatenate([np.arange(n_s), np.arange(n_s)]))),
            shape=(n, n_s))

    def frame(self, x: np.ndarray, v: np.ndarray, iterations: int) -> np.ndarray:
        h = self.h
        y = np.where(np.isin(np.arange(len(x)), self.pinned)[:, None], x, x + h * v + h * h * self.g[None, :])
        rhs0 = self.m[:, None] * y + h * (self.lap_c @ x)
        xk = y.copy()
        xk[self.pinned] = x[self.pinned]
        fix = self.a_fp @ x[self.pinned]
        for _ in range(iterations):
            p = xk[self.ends[:, 0]] - xk[self.ends[:, 1]]
            d = p * (self.r / np.linalg.norm(p, axis=1))[:, None]
            b = rhs0 + h * h * (self.j @ d)
            rhs = b[self.free] - fix
            sol = np.column_stack([self.solve(rhs[:, c]) for c in range(3)])
            xk[self.free] = sol
        return xk


def _pd(iterations: int, chebyshev: bool) -> hooke.ProjectiveDynamics:
    return hooke.ProjectiveDynamics(iterations=iterations, acceleration="chebyshev" if chebyshev else None)


def _one_frame(model: hooke.Model, x: np.ndarray, v: np.ndarray, integrator: Any) -> Tuple[np.ndarray, float]:
    sim = hooke.Simulation(model, integrator=integrator, dt=H)
    sim.set_positions(x)
    sim.set_velocities(v)
    sim.step(1)  # the first step also factorises: untimed
    sim.set_positions(x)
    sim.set_velocities(v)
    t = time.perf_counter()
    sim.step(1)
    return sim.positions, time.perf_counter() - t


def _median_ms(model: hooke.Model, x: np.ndarray, v: np.ndarray, integrator: Any, frames: int) -> Tuple[float, float]:
    t0 = time.perf_counter()
    sim = hooke.Simulation(model, integrator=integrator, dt=H)
    sim.set_positions(x)
    sim.set_velocities(v)
    t1 = time.perf_counter()
    sim.step(1)
    first = time.perf_counter() - t1
    times = []
    for _ in range(frames):
        t = time.perf_counter()
        sim.step(1)
        times.append(time.perf_counter() - t)
    med = statistics.median(times)
    del t0
    return 1e3 * med, 1e3 * max(first - med, 0.0)


def main(argv: List[str] | None = None) -> Dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=81)
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--warmup", type=int, default=5)
    args = ap.parse_args(argv)
    model = build(args.n)
    warm = hooke.Simulation(model, integrator=_pd(200, False), dt=H)
    warm.step(args.warmup)
    x, v = warm.positions, warm.velocities
    g = Objective(model, x, v, H)
    x_star, _ = _one_frame(model, x, v, _pd(2000, False))
    g_star, g0 = g(x_star), g(g.y)
    rel = lambda xk: (g(xk) - g_star) / (g0 - g_star)  # noqa: E731
    print(f"projective dynamics, cloth-{args.n} ({model.particle_count} particles, {model.spring_count} springs), "
          f"h = 1/30 s, from frame {args.warmup} of a falling curtain")
    print("\nrelative error (g(x_k) - g(x*)) / (g(x_0) - g(x*)):")
    print(f"{'iterations':>10} {'plain':>10} {'chebyshev':>10} {'paper':>8}")
    table = {}
    for k in (1, 10, 100):
        plain = rel(_one_frame(model, x, v, _pd(k, False))[0])
        cheb = rel(_one_frame(model, x, v, _pd(k, True))[0]) if k > 1 else float("nan")
        table[k] = (plain, cheb)
        print(f"{k:>10} {plain:>10.4f} {cheb:>10.4f} {PAPER[k]:>8}")
    ref = ScipyProjective(model, H)
    x_ref = ref.frame(x, v, 100)
    x_hooke = _one_frame(model, x, v, _pd(100, False))[0]
    agree = float(np.max(np.abs(x_ref - x_hooke)))
    print(f"\nscipy's iterate after 100 plain iterations vs hooke's: max |dx| = {agree:.2e} m")
    times = []
    for _ in range(max(3, args.frames // 3)):
        t = time.perf_counter()
        ref.frame(x, v, 10)
        times.append(time.perf_counter() - t)
    scipy_ms = 1e3 * statistics.median(times)
    cheb_ms, cheb_factor = _median_ms(model, x, v, _pd(10, True), args.frames)
    plain_ms, _ = _median_ms(model, x, v, _pd(10, False), args.frames)
    ie_ms, _ = _median_ms(model, x, v, hooke.ImplicitEuler(), args.frames)
    x_ie, _ = _one_frame(model, x, v, hooke.ImplicitEuler())
    ie_rel = rel(x_ie)
    print("\nms a frame (10 iterations), medians of one run:")
    print(f"  hooke projective, chebyshev   {cheb_ms:8.2f}")
    print(f"  hooke projective, plain       {plain_ms:8.2f}")
    print(f"  scipy projective, plain       {scipy_ms:8.2f}   hooke is {scipy_ms / plain_ms:.1f}x faster (plain vs plain)")
    print(f"  hooke implicit Euler (CG+MG)  {ie_ms:8.2f}   its relative error in g: {ie_rel:.4f}")
    print(f"prefactor: hooke {cheb_factor:.1f} ms (numeric), scipy {1e3 * ref.prefactor_s:.1f} ms (factorized)")
    return {"table": table, "agree": agree, "scipy_ms": scipy_ms, "cheb_ms": cheb_ms, "plain_ms": plain_ms,
            "ie_ms": ie_ms, "ie_rel": ie_rel}


if __name__ == "__main__":
    main()
