"""Recording overhead: cloth-N stepped with and without a recorder.

    python benches/recording.py [--sizes 128] [--steps 2000] [--repeats 5] [--fps 60] [--every 10]

The cloth-N scene of benches/cloth.py (symplectic Euler, dt = 1e-4), timed for the same number
of steps of `Simulation.run` without recording, recording at each frame rate (frames per
simulated second: 60 fps is one frame in 166.7 steps) and every k-th step, with each codec. A timed run ends
when the file is closed (the writer thread has written everything), so work left queued on
the writer counts. The modes run in rounds, one run of each per round, so that a change in
the machine's load hits all of them alike; the overhead printed is the median over rounds of
each round's time against that round's run without recording. The load average is printed
too: on a machine shared with other work the figures are only as good as it is idle. Two
costs per frame come with each mode, which depend on the load less than the wall times do:
`log ms`, the median time of `Recorder.log()` on the simulation's thread (the energy pass and
the copy of the positions), and `writer ms`, the writer thread's CPU time per frame (encoding,
compression, the file writes, not the metadata written on creation; Linux only, from /proc).
"""

from __future__ import annotations

import argparse
import glob
import math
import os
import statistics
import tempfile
import time
from typing import Dict, List, Optional, Tuple

import hooke

from cloth import DT, build  # benches/cloth.py: this script's folder is on sys.path

__all__ = ["main", "time_run", "writer_cpu_seconds"]

Mode = Tuple[Optional[str], str, float]  # (codec or "none", "every" or "fps", rate); None: no recording


def writer_cpu_seconds() -> float:
    """CPU time [s] of this process's recorder writer threads so far (NaN without /proc):
    from the scheduler's statistics in nanoseconds where the kernel keeps them, else from
    the clock ticks (10 ms each, coarse next to a frame's cost)."""
    total, found = 0.0, False
    for task in glob.glob("/proc/self/task/*"):
        try:
            with open(os.path.join(task, "comm")) as f:
                if not f.read().startswith("hooke-recorder"):
                    continue
            try:
                with open(os.path.join(task, "schedstat")) as f:
                    total += int(f.read().split()[0]) * 1e-9  # time on the CPU [ns]
            except (OSError, ValueError, IndexError):
                with open(os.path.join(task, "stat")) as f:
                    fields = f.read().rsplit(")", 1)[1].split()
                total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime
        except OSError:
            continue
        found = True
    return total if found else math.nan


def time_run(model: hooke.Model, steps: int, path: Optional[str], codec: Optional[str],
             kind: str = "every", rate: float = 10) -> Tuple[float, float, float]:
    """``steps`` steps of ``Simulation.run`` on a fresh simulation of ``model``, logged to
    ``path`` (none when ``path`` is None) every ``rate`` steps (``kind="every"``) or at
    ``rate`` frames per simulated second (``kind="fps"``): the wall time [s] including closing
    the file, the median time of a ``log()`` call [s] and the writer thread's CPU time per
    frame [s] (NaN without a recorder)."""
    sim = hooke.Simulation(model, integrator="symplectic_euler", dt=DT)
    rec = None
    logs: List[float] = []
    if path is not None:
        compression = None if codec == "none" else codec
        if kind == "fps":
            rec = hooke.Recorder(path, sim, compression=compression, fps=rate)
        else:
            rec = hooke.Recorder(path, sim, every=int(rate), compression=compression)
        log = rec.log

        def timed_log() -> None:
            a = time.perf_counter()
            log()
            logs.append(time.perf_counter() - a)

        rec.log = timed_log  # type: ignore[method-assign]
    # the writer's CPU from here on: creating the file (the metadata) is not a frame's cost
    setup = writer_cpu_seconds() if rec is not None else 0.0
    writer = math.nan
    t0 = time.perf_counter()
    sim.run(seconds=steps * DT, progress=False, recorder=rec)
    if rec is not None:
        writer = writer_cpu_seconds() - setup  # before close(), which ends the thread
        rec.close()
    wall = time.perf_counter() - t0
    med = statistics.median(logs) if logs else math.nan
    return wall, med, writer / max(1, len(logs))


def main(argv: Optional[List[str]] = None) -> int:
    """Runs the recording benchmark and prints the table."""
    ap = argparse.ArgumentParser(prog="benches/recording.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[128])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5, help="rounds (medians are printed)")
    ap.add_argument("--fps", type=float, nargs="*", default=[60.0], help="log at f frames per simulated second")
    ap.add_argument("--every", type=int, nargs="*", default=[10], help="log every k-th step")
    ap.add_argument("--compression", nargs="+", default=["zstd", "lz4", "none"], help="codecs to time")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.repeats < 1 or any(k < 1 for k in args.every) or any(
            not f > 0 for f in args.fps):
        ap.error("--steps, --repeats and --every must be >= 1, --fps > 0")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} CPUs")
    print(f"{'N':>5} {'mode':>24} {'ms/step':>9} {'overhead':>9} {'MB':>8} {'log ms':>7} {'writer ms':>9}")
    modes: List[Mode] = [(None, "", 0.0)] + [
        (c, kind, rate) for c in args.compression
        for kind, rates in (("fps", args.fps), ("every", args.every)) for rate in rates]
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            model = build(n)
            times: Dict[Mode, List[float]] = {m: [] for m in modes}
            costs: Dict[Mode, List[Tuple[float, float]]] = {m: [] for m in modes}
            sizes: Dict[Mode, float] = {}
            for _ in range(args.repeats):
                for mode in modes:
                    codec, kind, rate = mode
                    path = None if codec is None else os.path.join(tmp, f"r{n}_{kind}{rate:g}_{codec}.mcap")
                    wall, log, writer = time_run(model, args.steps, path, codec, kind, rate)
                    times[mode].append(wall)
                    costs[mode].append((log, writer))
                    if path is not None:
                        sizes[mode] = os.path.getsize(path) / 1e6
                        os.remove(path)
            base = times[modes[0]]
            print(f"{n:>5} {'no recording':>24} {statistics.median(base) / args.steps * 1e3:>9.3f} {'':>9} {'':>8}")
            for mode in modes[1:]:
                t = times[mode]
                overhead = statistics.median(a / b - 1 for a, b in zip(t, base)) * 100
                label = f"{mode[0]}, {mode[2]:g} fps" if mode[1] == "fps" else f"{mode[0]}, every {mode[2]:g} steps"
                log = statistics.median(c[0] for c in costs[mode]) * 1e3
                writer = statistics.median(c[1] for c in costs[mode]) * 1e3
                print(f"{n:>5} {label:>24} {statistics.median(t) / args.steps * 1e3:>9.3f} "
                      f"{overhead:>8.1f}% {sizes[mode]:>8.2f} {log:>7.3f} {writer:>9.3f}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
