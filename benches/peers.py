"""cloth-N side by side with the CPU peers: hooke against Taichi and NVIDIA Warp, float64.

    python benches/peers.py [--sizes 128 256 512] [--seconds 2] [--check-steps 20]

The scene of benches/cloth.py (its ``build``): an N x N cloth of 1 kg over 1 m^2, structural,
shear and bend springs (k = 50 N/m), two corners pinned, gravity, symplectic Euler at
dt = 1e-4 s. Each peer gets the model's own arrays (ends, rest lengths, stiffness, damping,
masses, pins) and runs the same step in float64 the way its documentation writes a mass-spring
system: one parallel loop over the springs that adds each spring's force to its two ends
(atomic adds), then one over the particles for the update. Taichi runs on the CPU backend with
all cores (``cpu_max_num_threads``), Warp on its CPU device (serial kernels). A peer that is
not installed is skipped (``pip install taichi warp-lang``).

Before timing, each peer steps ``--check-steps`` steps from the same state as hooke and the
largest position difference is printed (the sums run in another order, so they agree to
rounding, not to the bit). Prints ms a step, spring updates per second and hooke's speed-up
over each peer, all measured in this run, with the load average before and after.
"""

import argparse
import os
import sys
import time
from typing import Any, Callable, Dict, List, Optional

import numpy as np

import hooke

from cloth import DT, build, median_step_time  # benches/cloth.py: this script's folder is on sys.path

__all__ = ["main", "peer_names", "TaichiCloth", "WarpCloth"]


def arrays(model: hooke.Model) -> Dict[str, np.ndarray]:
    """The model as the peers take it: float64 and int32 arrays."""
    s = model.springs
    return {
        "x": model.positions.astype(np.float64),
        "i": s[:, 0].astype(np.int32),
        "j": s[:, 1].astype(np.int32),
        "rest": model.rest_lengths.astype(np.float64),
        "k": model.stiffness.astype(np.float64),
        "kd": model.damping.astype(np.float64),
        "w": np.where(model.fixed, 0.0, 1.0 / model.masses),
        "mg": model.masses[:, None] * np.array([0.0, -9.81, 0.0]),
    }


class TaichiCloth:
    """The step in Taichi (CPU backend, float64, every core)."""

    def __init__(self, model: hooke.Model, threads: int) -> None:
        import taichi as ti

        ti.reset()
        ti.init(arch=ti.cpu, default_fp=ti.f64, cpu_max_num_threads=threads, log_level=ti.WARN)
        a = arrays(model)
        n, m = len(a["x"]), len(a["rest"])
        self.x, self.v, self.f, self.mg = (ti.Vector.field(3, ti.f64, n) for _ in range(4))
        self.w = ti.field(ti.f64, n)
        self.si, self.sj = ti.field(ti.i32, m), ti.field(ti.i32, m)
        self.rest, self.k, self.kd = (ti.field(ti.f64, m) for _ in range(3))
        self.x.from_numpy(a["x"])
        self.v.from_numpy(np.zeros_like(a["x"]))
        self.mg.from_numpy(a["mg"])
        for name in ("w", "si", "sj", "rest", "k", "kd"):
            getattr(self, name).from_numpy(a[{"si": "i", "sj": "j"}.get(name, name)])
        x, v, f, mg, w = self.x, self.v, self.f, self.mg, self.w
        si, sj, rest, k, kd = self.si, self.sj, self.rest, self.k, self.kd

        @ti.kernel
        def step(dt: ti.f64):  # type: ignore[no-untyped-def,valid-type]
            for p in f:
                f[p] = mg[p]
            for s in rest:
                i, j = si[s], sj[s]
                d = x[j] - x[i]
                length = d.norm()
                dv = v[j] - v[i]
                fs = d * ((k[s] * (length - rest[s]) + kd[s] * dv.dot(d) / length) / length)
                f[i] += fs  # atomic adds: Taichi makes += in a parallel loop atomic
                f[j] -= fs
            for p in x:
                vn = v[p] + f[p] * (dt * w[p])
                v[p] = vn
                x[p] += vn * dt

        self._step = step
        self._ti = ti

    def step(self, steps: int = 1) -> None:
        for _ in range(steps):
            self._step(DT)
        self._ti.sync()

    def positions(self) -> np.ndarray:
        return self.x.to_numpy()


class WarpCloth:
    """The step in NVIDIA Warp (CPU device, float64)."""

    def __init__(self, model: hooke.Model) -> None:
        import warp as wp

        wp.config.quiet = True
        wp.init()
        a = arrays(model)
        dev = "cpu"
        f64 = wp.float64

        @wp.kernel
        def spring_forces(x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d),  # type: ignore[valid-type]
                          si: wp.array(dtype=wp.int32), sj: wp.array(dtype=wp.int32),  # type: ignore[valid-type]
                          rest: wp.array(dtype=f64), k: wp.array(dtype=f64),  # type: ignore[valid-type]
                          kd: wp.array(dtype=f64), f: wp.array(dtype=wp.vec3d)):  # type: ignore[valid-type]
            s = wp.tid()
            i = si[s]
            j = sj[s]
            d = x[j] - x[i]
            length = wp.length(d)
            dv = v[j] - v[i]
            fs = d * ((k[s] * (length - rest[s]) + kd[s] * wp.dot(dv, d) / length) / length)
            wp.atomic_add(f, i, fs)
            wp.atomic_sub(f, j, fs)

        @wp.kernel
        def integrate(x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d),  # type: ignore[valid-type]
                      f: wp.array(dtype=wp.vec3d), mg: wp.array(dtype=wp.vec3d),  # type: ignore[valid-type]
                      w: wp.array(dtype=f64), dt: f64):  # type: ignore[valid-type]
            p = wp.tid()
            vn = v[p] + f[p] * (dt * w[p])
            v[p] = vn
            x[p] = x[p] + vn * dt
            f[p] = mg[p]  # the next step's forces start from gravity

        def arr(values: np.ndarray, dtype: Any) -> Any:
            return wp.array(values, dtype=dtype, device=dev)

        self.x = arr(a["x"], wp.vec3d)
        self.v = arr(np.zeros_like(a["x"]), wp.vec3d)
        self.mg = arr(a["mg"], wp.vec3d)
        self.f = arr(a["mg"], wp.vec3d)
        self.w = arr(a["w"], f64)
        self.si, self.sj = arr(a["i"], wp.int32), arr(a["j"], wp.int32)
        self.rest, self.k, self.kd = arr(a["rest"], f64), arr(a["k"], f64), arr(a["kd"], f64)
        self.n, self.m = len(a["x"]), len(a["rest"])
        self._kernels = (spring_forces, integrate)
        self._wp, self._dev, self._dt = wp, dev, f64(DT)

    def step(self, steps: int = 1) -> None:
        wp = self._wp
        springs, integrate = self._kernels
        for _ in range(steps):
            wp.launch(springs, dim=self.m, device=self._dev,
                      inputs=[self.x, self.v, self.si, self.sj, self.rest, self.k, self.kd, self.f])
            wp.launch(integrate, dim=self.n, device=self._dev,
                      inputs=[self.x, self.v, self.f, self.mg, self.w, self._dt])
        wp.synchronize_device(self._dev)

    def positions(self) -> np.ndarray:
        return self.x.numpy()


def peer_names() -> List[str]:
    """The peers installed here, of ``taichi`` and ``warp``."""
    names = []
    for name in ("taichi", "warp"):
        try:
            __import__(name)
        except ImportError:
            continue
        names.append(name)
    return names


def main(argv: Optional[List[str]] = None) -> int:
    """Runs the side-by-side benchmark and prints the table."""
    ap = argparse.ArgumentParser(prog="benches/peers.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256, 512])
    ap.add_argument("--seconds", type=float, default=2.0, help="measuring time per engine and size")
    ap.add_argument("--check-steps", type=int, default=20, help="steps of the agreement check")
    ap.add_argument("--peers", nargs="*", default=None, help="peers to time (default: those installed)")
    args = ap.parse_args(argv)
    if any(n < 2 for n in args.sizes) or args.seconds <= 0 or args.check_steps < 1:
        ap.error("sizes must be >= 2, seconds > 0 and check-steps >= 1")
    threads = int(os.environ.get("RAYON_NUM_THREADS", 0)) or (os.cpu_count() or 1)
    peers = peer_names() if args.peers is None else args.peers
    print(f"hooke {hooke.__version__}, {os.cpu_count()} CPUs, {threads} threads for hooke and Taichi, "
          f"peers: {', '.join(peers) or 'none installed'}; "
          f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{'N':>5} {'springs':>9} {'engine':>8} {'ms/step':>9} {'upd/s':>10} {'max |dx| m':>11} {'hooke x':>8}")
    makers: Dict[str, Callable[[hooke.Model], Any]] = {
        "taichi": lambda model: TaichiCloth(model, threads),
        "warp": WarpCloth,
    }
    for n in args.sizes:
        model = build(n)
        springs = model.spring_count
        batch = max(1, 2_000_000 // springs)
        check = hooke.Simulation(model, integrator="symplectic_euler", dt=DT)
        check.step(args.check_steps)
        sim = hooke.Simulation(model, integrator="symplectic_euler", dt=DT)
        th = median_step_time(sim.step, batch, args.seconds)
        print(f"{n:>5} {springs:>9} {'hooke':>8} {th * 1e3:>9.3f} {springs / th:>10.3e} {'':>11} {'':>8}")
        sys.stdout.flush()
        for name in peers:
            peer = makers[name](model)
            peer.step(args.check_steps)
            diff = float(np.max(np.abs(peer.positions() - check.positions)))
            tp = median_step_time(peer.step, max(1, batch // 4), args.seconds)
            print(f"{n:>5} {springs:>9} {name:>8} {tp * 1e3:>9.3f} {springs / tp:>10.3e} {diff:>11.1e} "
                  f"{tp / th:>7.2f}x")
            sys.stdout.flush()
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
