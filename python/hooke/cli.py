"""The ``hooke`` command line: ``demo``, ``run``, ``sweep``, ``info``, ``render``, ``export``, ``view``.

The side-by-side benchmarks are scripts in the repository's ``benches/``, not commands.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any, List, Optional

__all__ = ["main"]

LAYOUT = "foxglove-layout.json"


def _demo(args: argparse.Namespace) -> int:
    from .recording import Recorder, read_recording
    from .scenes import demo_scene
    from .simulation import Simulation

    model, opts = demo_scene()
    seconds = args.seconds if args.seconds is not None else opts["seconds"]
    sim = Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    e0 = sim.energy()
    print(f"hooke demo: {len(model.bodies)} soft bodies ({model.particle_count} particles, "
          f"{model.spring_count} springs) falling on each other onto the floor; {sim.integrator}, "
          f"dt = {opts['dt']:g} s")
    start = time.perf_counter()
    every = max(1, int(round(1 / 30 / sim.dt)))  # 30 frames per simulated second
    with Recorder(args.output, sim, every=every) as rec:
        sim.run(seconds=seconds, progress=not args.quiet, recorder=rec)
    wall = time.perf_counter() - start
    e1 = sim.energy()
    print(f"steps:          {sim.steps}")
    print(f"simulated time: {sim.time:.3f} s")
    print(f"wall time:      {wall:.3f} s ({sim.steps * model.spring_count / max(wall, 1e-9):.3g} spring updates/s)")
    print(f"energy start:   {e0.total:+.6f} J (kinetic {e0.kinetic:.4f}, spring {e0.spring:.4f}, "
          f"gravity {e0.gravity:+.4f}, contact {e0.contact:.4f})")
    print(f"energy end:     {e1.total:+.6f} J (kinetic {e1.kinetic:.4f}, spring {e1.spring:.4f}, "
          f"gravity {e1.gravity:+.4f}, contact {e1.contact:.4f})")
    print(f"contacts:       {sim.last_step.contacts} (particles in the floor or in another body)")
    print(f"recording:      {args.output} ({rec.frames} frames, {os.path.getsize(args.output) / 1e6:.2f} MB)")
    if not args.no_preview:
        from .render import render

        png = os.path.splitext(args.output)[0] + ".png"
        try:
            render(read_recording(args.output), png)
            print(f"preview:        {png}")
        except ImportError as e:
            print(f"preview:        skipped ({e})")
    print(f"open it: drag {args.output} into Foxglove or Lichtblick (web or desktop app); "
          f"the layout {LAYOUT} in the hooke repository shows the 3D scene and the energy plot")
    return 0


def _run(args: argparse.Namespace) -> int:
    from .recording import Recorder
    from .scene_file import load_scene
    from .simulation import Simulation

    model, opts = load_scene(args.scene)
    seconds = args.seconds if args.seconds is not None else opts["seconds"]
    sim = Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    every = opts["record_every"] or max(1, int(round(1 / 30 / sim.dt)))
    start = time.perf_counter()
    if args.foxglove is not None:
        from .live import LiveStream

        with LiveStream(sim, port=args.foxglove, path=args.output, every=int(every)) as rec:
            print(f"streaming live to Foxglove: connect to {rec.url} (paced to real time)", flush=True)
            sim.run(seconds=seconds, progress=not args.quiet, recorder=_Paced(rec))
    else:
        with Recorder(args.output, sim, every=int(every)) as rec:
            sim.run(seconds=seconds, progress=not args.quiet, recorder=rec)
    wall = time.perf_counter() - start
    print(f"{args.scene}: {model.particle_count} particles, {model.spring_count} springs, {sim.integrator}, "
          f"dt = {sim.dt:g} s; {sim.steps} steps to t = {sim.time:.3f} s in {wall:.2f} s wall")
    print(f"energy {sim.energy().total:+.6f} J; wrote {args.output} ({rec.frames} frames)")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import INSTALL_HINT, load_sweep, sweep

    try:
        import distributed  # noqa: F401
    except ImportError:
        print(f"hooke sweep: error: {INSTALL_HINT}", file=sys.stderr)
        return 1
    spec = load_sweep(args.file)
    out = args.out or spec["out"] or "runs"
    retries = spec["retries"] if spec["retries"] is not None else 1
    where = args.scheduler or (f"a local cluster of {args.workers} workers" if args.workers
                               else "a local cluster (a worker per core)")
    print(f"hooke sweep: {len(spec['params'])} runs of {os.path.relpath(spec['scene'])} on {where}, into {out}")
    try:
        results = sweep(spec["scene"], spec["params"], out_dir=out, client=args.scheduler, n_workers=args.workers,
                        record_every=spec["record_every"], retries=retries, rerun_failed=args.rerun_failed,
                        progress=not args.quiet)
    except KeyboardInterrupt:
        print(f"hooke sweep: interrupted; the same command resumes it (finished runs in {out} are skipped)",
              file=sys.stderr)
        return 130
    keys = list(dict.fromkeys(k for r in results for k in r["params"]))
    width = {k: max(len(k), *(len(f"{r['params'].get(k, '')}") for r in results)) for k in keys}
    print("run id        status   " + "  ".join(k.rjust(width[k]) for k in keys)
          + "    steps  final energy [J]  max speed [m/s]  wall [s]")
    for r in results:
        s = r["summary"] or {}
        energy = (s.get("final_energy") or {}).get("total")
        cells = [f"{r['run_id']:<12}  {r['status']:<7}", *(f"{r['params'].get(k, '')}".rjust(width[k]) for k in keys),
                 f"{s.get('steps', ''):>7}", f"{energy:>16.6g}" if energy is not None else " " * 16,
                 f"{s['max_speed']:>15.4g}" if s.get("max_speed") is not None else " " * 15,
                 f"{s['wall_time']:>8.2f}" if s.get("wall_time") is not None else " " * 8]
        print("  ".join(cells))
        if r["error"]:
            print(f"              {r['outcome']}: {r['error']}")
    counts = {k: sum(r["status"] == k for r in results) for k in ("ok", "failed", "skipped")}
    print(f"{len(results)} runs: {counts['ok']} ok, {counts['failed']} failed, {counts['skipped']} skipped "
          f"(already complete); recordings and .json summaries in {out}")
    return 0


def _info(args: argparse.Namespace) -> int:
    import numpy as np

    from .recording import read_recording

    rec = read_recording(args.file)
    info = rec.model_info
    print(f"file:        {args.file} ({os.path.getsize(args.file) / 1e6:.2f} MB)")
    print(f"written by:  hooke {info.get('version', '?')}, integrator {info.get('integrator', '?')}, "
          f"dt = {info.get('dt', '?')} s")
    print(f"model:       {info.get('particle_count', '?')} particles, {info.get('spring_count', '?')} springs, "
          f"{info.get('body_count', '?')} bodies, {info.get('obstacle_count', '?')} obstacles"
          + (f" and {info['obstacle_mesh_count']} obstacle meshes" if info.get("obstacle_mesh_count") else ""))
    if len(rec.times):
        print(f"frames:      {len(rec.times)}, t = {rec.times[0]:.4f} .. {rec.times[-1]:.4f} s")
    else:
        print("frames:      0")
    print("channels:    " + ", ".join(f"{t} ({n} messages)" for t, n in sorted(info.get("message_counts", {}).items())))
    total = rec.energy.get("total")
    if total is not None and len(total):
        print(f"energy:      total {total[0]:+.6g} J at start, {total[-1]:+.6g} J at end "
              f"(min {np.min(total):+.6g}, max {np.max(total):+.6g})")
    if info.get("truncated"):
        print(f"warning:     {info['truncated']}")
    return 0


def _render(args: argparse.Namespace) -> int:
    from .recording import read_recording
    from .render import render

    out = render(read_recording(args.file), args.output, frame=args.frame, frames=args.frames)
    print(f"wrote {out}")
    return 0


def _export(args: argparse.Namespace) -> int:
    from .recording import read_recording

    rec = read_recording(args.file)
    written = rec.export(args.output, format=args.format, tets=args.tets, progress=not args.quiet)
    print(f"wrote {len(rec.times)} frames of {args.file} as {args.format.lower()} to {args.output}: "
          + ", ".join(written))
    return 0


def _view(args: argparse.Namespace) -> int:
    from .simulation import Simulation
    from .view import INSTALL_HINT

    try:
        import viser  # noqa: F401
    except ImportError:
        print(f"hooke view: error: {INSTALL_HINT}", file=sys.stderr)
        return 1
    from .view import view

    if args.scene is not None and args.demo:
        raise ValueError("give a SCENE.toml or --demo, not both")
    if args.scene is None:
        from .scenes import demo_scene

        model, opts = demo_scene()
        what = "the demo scene"
    else:
        from .scene_file import load_scene

        model, opts = load_scene(args.scene)
        what = args.scene
    sim = Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    print(f"hooke view: {what}: {model.particle_count} particles, {model.spring_count} springs, "
          f"{sim.integrator}, dt = {sim.dt:g} s")
    with view(sim, port=args.port, host=args.host, open_browser=not args.no_browser, paused=args.paused):
        while True:
            time.sleep(3600)


def _report(command: str, e: BaseException) -> int:
    """Prints one line for an error of ``command`` and returns the exit status."""
    message = str(e) or type(e).__name__
    if isinstance(e, ArithmeticError):  # DivergenceError: the simulation failed, the input was fine
        print(f"hooke {command}: error: {message}", file=sys.stderr)
        return 1
    if isinstance(e, (ValueError, TypeError, IndexError, KeyError, OSError, MemoryError)):
        print(f"hooke {command}: error: {message}", file=sys.stderr)
        return 2
    print(f"hooke {command}: internal error ({type(e).__name__}): {message}; rerun with --debug for the "
          "traceback", file=sys.stderr)
    return 1


def _positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


class _Paced:
    """A recorder for ``Simulation.run`` that logs to ``live`` and then waits until the wall
    clock catches up with the simulated time (``hooke run --foxglove``: watchable live)."""

    def __init__(self, live: Any) -> None:
        self.live, self.every = live, live.every
        self.start = time.perf_counter() - live.sim.time

    def log(self) -> None:
        self.live.log()
        ahead = self.live.sim.time - (time.perf_counter() - self.start)
        if ahead > 0:
            time.sleep(ahead)


def _port(text: str) -> int:
    """An argparse type: a TCP port, 0 (a free one) to 65535."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number (0 to 65535), got {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"expected a port number (0 to 65535), got {value}")
    return value


def _positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (0 < value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text}")
    return value


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of the ``hooke`` command.

    Exit status: 0 on success, 2 for a user error (a bad scene file, argument or recording: one
    line on stderr naming the file, the key and what was expected), 1 when a simulation fails
    (``DivergenceError``) or hooke itself fails, 130 on Ctrl-C. ``--debug`` shows the traceback.
    """
    parser = argparse.ArgumentParser(prog="hooke", description="hooke: mass-spring and soft-body simulation")
    parser.add_argument("--version", action="store_true", help="print the version and exit")
    parser.add_argument("--debug", action="store_true", help="show Python tracebacks of errors")
    sub = parser.add_subparsers(dest="command")
    demo = sub.add_parser("demo", help="run the built-in demo scene (soft bodies falling on each other) and record it")
    demo.add_argument("-o", "--output", default="demo.mcap", help="recording to write (default demo.mcap)")
    demo.add_argument("--seconds", type=_positive_float, default=None, help="simulated time (default 3 s)")
    demo.add_argument("--no-preview", action="store_true", help="do not write the PNG preview")
    demo.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    run = sub.add_parser("run", help="simulate a TOML scene file and record it (format: hooke.scene_file)")
    run.add_argument("scene")
    run.add_argument("-o", "--output", required=True, help="recording to write (.mcap)")
    run.add_argument("--seconds", type=_positive_float, default=None, help="override the scene's simulated time")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    run.add_argument("--foxglove", nargs="?", type=_port, const=8765, default=None, metavar="PORT",
                     help="also stream live to Foxglove on ws://127.0.0.1:PORT (default 8765; 0: a free port), "
                          "paced to real time")
    sw = sub.add_parser("sweep", help="a parameter sweep of a scene on Dask: one run (recording + .json "
                        "summary) per parameter set of a sweep file (format: hooke.sweep.load_sweep)")
    sw.add_argument("file", help="the sweep file (TOML): base scene, [grid] axes and/or [[runs]]")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="a Dask scheduler (tcp://host:8786); default: a local cluster for this sweep")
    sw.add_argument("--out", default=None, metavar="DIR", help="output folder (default: the file's 'out', or runs)")
    sw.add_argument("--workers", type=_positive_int, default=None, help="local cluster: worker processes (default: one per core)")
    sw.add_argument("--rerun-failed", action="store_true", help="rerun runs recorded as failed instead of skipping them")
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    info = sub.add_parser("info", help="what a recording holds")
    info.add_argument("file")
    rend = sub.add_parser("render", help="a picture (.png) or an animation (.gif) of a recording")
    rend.add_argument("file")
    rend.add_argument("-o", "--output", required=True, help="out.png or out.gif")
    rend.add_argument("--frame", type=int, default=None, help="PNG: which frame (default the last)")
    rend.add_argument("--frames", type=_positive_int, default=60, help="GIF: how many frames (>= 1)")
    exp = sub.add_parser("export", help="a recording's frames as mesh files (obj, ply, vtu) with a ParaView .pvd "
                         "series (see hooke.Recording.export)")
    exp.add_argument("file", help="the recording (.mcap)")
    exp.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the files (created if missing)")
    exp.add_argument("--format", default="vtu", help="obj, ply or vtu (default vtu)")
    exp.add_argument("--tets", action="store_true", help="also the tet meshes, with velocity (vtu only)")
    exp.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    vw = sub.add_parser("view", help="run a scene live in the browser and pull it with the mouse (needs "
                        'pip install "hooke[view]"); Ctrl-C stops it')
    vw.add_argument("scene", nargs="?", default=None, help="a TOML scene file (default: the demo scene)")
    vw.add_argument("--demo", action="store_true", help="the built-in demo scene (the default)")
    vw.add_argument("--port", type=_positive_int, default=8080, help="port to serve on (default 8080; the next "
                    "free one if taken)")
    vw.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1; 0.0.0.0 for "
                    "other machines)")
    vw.add_argument("--no-browser", action="store_true", help="do not open a browser")
    vw.add_argument("--paused", action="store_true", help="start paused")
    args = parser.parse_args(argv)
    if args.version:
        from . import __version__

        print(f"hooke {__version__}")
        return 0
    commands = {"demo": _demo, "run": _run, "sweep": _sweep, "info": _info, "render": _render,
                "export": _export, "view": _view}
    if args.command in commands:
        try:
            return commands[args.command](args)
        except KeyboardInterrupt:
            print(f"hooke {args.command}: interrupted", file=sys.stderr)
            return 130
        except Exception as e:
            if args.debug:
                raise
            return _report(args.command, e)
    parser.print_help()
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
