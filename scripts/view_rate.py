"""The live viewer's real-time factor: the demo scene and a 32x32 cloth, shown by ``hooke.view``
at 60 frames per simulated second as fast as possible (no browser attached), against the bare
stepping rate of the same scene. ``python scripts/view_rate.py [SECONDS]``; see docs/viewer.md.
"""

from __future__ import annotations

import socket
import sys
import time

import hooke
from hooke.scenes import cloth_scene, demo_scene


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def bare(model, opts, seconds: float) -> float:
    """Simulated seconds per wall second of plain ``step`` calls for about ``seconds``."""
    sim = hooke.Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    sim.step(10)
    start, t0 = time.perf_counter(), sim.time
    while time.perf_counter() - start < seconds:
        sim.step(max(1, int(round(1 / 60 / sim.dt))))
    return (sim.time - t0) / (time.perf_counter() - start)


def viewed(model, opts, seconds: float) -> tuple:
    """Simulated seconds per wall second, and frames drawn per wall second, in the viewer."""
    sim = hooke.Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    with hooke.view(sim, port=free_port(), open_browser=False, realtime=False, fps=60.0, verbose=False) as v:
        v.wait_frames(3, timeout=60)
        s0, f0, start = sim.snapshot(), v.frames_published, time.perf_counter()
        time.sleep(seconds)
        s1, f1, wall = sim.snapshot(), v.frames_published, time.perf_counter() - start
    return (s1.time - s0.time) / wall, (f1 - f0) / wall


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    for name, (model, opts) in (("demo", demo_scene()), ("cloth 32x32", cloth_scene(32, 32))):
        factor, drawn = viewed(model, opts, seconds)
        print(f"{name:12s} {model.particle_count:5d} particles, {opts['integrator']!s:>16}, dt = {opts['dt']:.3g} s: "
              f"viewer x{factor:.2f} real time ({drawn:.0f} frames drawn/s), bare stepping "
              f"x{bare(model, opts, seconds / 2):.2f}", flush=True)


if __name__ == "__main__":
    main()
