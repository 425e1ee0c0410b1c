"""Recording simulations to MCAP (Foxglove schemas) and reading them back without loss.

>>> import hooke, os, tempfile
>>> b = hooke.ModelBuilder()
>>> _ = b.add_rope((0, 1, 0), (1, 1, 0), segments=4)
>>> b.fix([0])
>>> sim = hooke.Simulation(b.build(), integrator="verlet", dt=1e-3)
>>> path = os.path.join(tempfile.mkdtemp(), "rope.mcap")
>>> with hooke.Recorder(path, sim, every=100) as rec:
...     sim.run(seconds=0.5, recorder=rec, progress=False)
>>> r = hooke.read_recording(path)
>>> r.positions.shape, float(r.times[-1])
((6, 5, 3), 0.5)
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._progress import Progress

__all__ = ["Recorder", "Recording", "read_recording"]

PathLike = Union[str, "os.PathLike[str]"]


class _NativeLog:
    """What a Recorder and a LiveStream share over their native half (``self._native``, which
    logs ``self._sim``): the simulation, the frame count, ``log()`` and the closing rule (the
    final state always logged with its scene, then the native half finished)."""

    _native: Any
    _sim: Any

    @property
    def sim(self) -> Any:
        """The simulation logged (fixed: a file or a stream holds one model)."""
        return self._sim

    @property
    def frames(self) -> int:
        """Frames logged so far."""
        return int(self._native.frames)

    @property
    def closed(self) -> bool:
        """Whether it is finished (the file written, the server stopped)."""
        return bool(self._native.closed)

    def log(self) -> None:
        """Logs the simulation's current state (a scene update at most 60 times per simulated
        second)."""
        self._native.log(self.sim)

    def close(self) -> None:
        """Logs the final state (unless just logged) and finishes. Idempotent."""
        if self._native.closed:
            return
        try:
            if self._native.last_logged_step != self.sim.steps:
                self._native.log(self.sim, True)  # the final state always with its scene
            elif not self._native.last_frame_has_scene:
                self._native.log_scene(self.sim)
        finally:
            self._native.finish()

    def __exit__(self, *exc: Any) -> None:
        self.close()


class Recorder(_NativeLog):
    """Writes ``sim``'s states to an MCAP file at ``path`` (overwritten).

    A context manager: it logs the state on entry, and on exit unless that state was just
    logged; the file is finished on normal exit, on exceptions and on KeyboardInterrupt (and,
    failing all that, when the recorder is garbage collected). How often
    ``Simulation.run(recorder=...)`` logs: ``fps`` frames per simulated second (the default,
    60: frame ``k`` at the step nearest to the simulated time ``k / fps``, so the frames keep
    to the clock whatever ``dt``; at most one a step), or ``every`` steps between logs (giving
    both is a ``ValueError``); ``log()`` logs now. ``compression``: ``"zstd"`` (the default,
    at zstd's fast level -1), ``"lz4"`` or ``None``. Positions, energy and ``/tf`` are logged
    at every frame; the heavier scene update at most 60 times per simulated second (and on the
    first and the final frame).

    ``log()`` computes the energies (a pass over all springs, about two thirds of a force
    evaluation) and copies the positions on the calling thread; a writer thread encodes,
    compresses and writes. Float64 positions compress well only while a body is near its
    initial, regular layout, so ``compression=None`` costs the least time for the most disk
    (``python benches/recording.py`` measures both; figures in docs/benchmarks.md).

    ``draw`` names what the scene updates draw besides the obstacles (always drawn), in any
    order: ``"surfaces"`` (each body's surface as a triangle list), ``"loose_springs"`` (the
    springs no body surface draws, such as ropes, as a line list), ``"springs"`` (every spring
    as the line list, cloth and soft-body springs included; replaces ``"loose_springs"``) and
    ``"particles"`` (a sphere per particle). The default, ``("surfaces", "loose_springs")``,
    writes the same files as before the option existed.
    """

    def __init__(
        self,
        path: PathLike,
        sim: Any,
        every: Optional[int] = None,
        compression: Optional[str] = "zstd",
        draw: Sequence[str] = ("surfaces", "loose_springs"),
        *,
        fps: Optional[float] = None,
    ) -> None:
        if every is not None and fps is not None:
            raise ValueError(f"give every (steps) or fps (frames per simulated second), not both: "
                             f"every={every!r}, fps={fps!r}")
        if every is not None and (not isinstance(every, int) or isinstance(every, bool) or every < 1):
            raise ValueError(f"every must be an int >= 1, got {every!r}")
        if every is None:
            if fps is None:
                fps = 60.0
            if (isinstance(fps, bool) or not isinstance(fps, (int, float)) or not math.isfinite(fps)
                    or fps <= 0):
                raise ValueError(f"fps must be a finite number > 0, got {fps!r}")
            fps = float(fps)
        if isinstance(draw, str):
            raise TypeError(f"draw must be a sequence of names, not the str {draw!r}")
        self._sim = sim
        self.every: Optional[int] = every
        self.fps: Optional[float] = fps
        self.path = os.fspath(path)
        self._native = _native.NativeRecorder(self.path, sim, compression, list(draw))

    def next_log_step(self, step: int) -> int:
        """The step count after ``step`` at which ``Simulation.run`` logs next: the next
        multiple of ``every``-step intervals counted from ``step``, or the step nearest to the
        next frame's simulated time ``k / fps`` (steps of ``sim.dt`` from time 0).

        At dt = 1e-4 s a frame of 60 fps is 166.7 steps: frames at steps 167, 333, 500, ...

        >>> [Recorder._schedule(1e-4, 60.0, s) for s in (0, 167, 333)]
        [167, 333, 500]
        """
        if self.every is not None:
            return step + self.every
        assert self.fps is not None
        return self._schedule(float(self.sim.dt), self.fps, step)

    @staticmethod
    def _schedule(dt: float, fps: float, step: int) -> int:
        # frame k is due at step round(k / (fps dt)); the first such step after `step`
        per = 1.0 / (fps * dt)  # steps per frame
        k = max(1, math.floor((step + 0.5) / per))
        while round(k * per) <= step:
            k += 1
        while k > 1 and round((k - 1) * per) > step:
            k -= 1
        return max(step + 1, int(round(k * per)))

    def __enter__(self) -> "Recorder":  # the first frame always has a scene update
        self.log()
        return self

    def __repr__(self) -> str:
        rate = f"every={self.every}" if self.every is not None else f"fps={self.fps:g}"
        return f"Recorder({self.path!r}, {rate}, frames={self.frames}, closed={self.closed})"


@dataclass
class Recording:
    """A recording read back: ``times`` (T,), ``positions`` (T, N, 3) exactly as logged,
    ``energy`` (name -> (T,) arrays: t, kinetic, spring, gravity, contact, total, contacts,
    iterations, residual) and ``model_info`` (version, integrator, dt, counts, topology)."""

    times: np.ndarray
    positions: np.ndarray
    energy: Dict[str, np.ndarray] = field(default_factory=dict)
    model_info: Dict[str, Any] = field(default_factory=dict)

    def surface(self, body: int, frame: int = -1) -> Tuple[np.ndarray, np.ndarray]:
        """Vertices (V, 3) and triangles (F, 3) of body ``body``'s surface at ``frame``: the
        embedded surface of a soft body built with one (through its barycentric weights), else
        the body's particles."""
        bodies = self.model_info.get("bodies", [])
        if not 0 <= body < len(bodies):
            raise IndexError(f"body {body} is out of range (the recording has {len(bodies)} bodies)")
        b = bodies[body]
        x = self.positions[frame][np.asarray(b["particles"], dtype=np.int64)]
        tris = np.asarray(b.get("triangles", []), dtype=np.int64).reshape(-1, 3)
        emb = b.get("embedding")
        if emb is None:
            return x, tris
        tets = np.asarray(b["tets"], dtype=np.int64)[np.asarray(emb["tet_indices"], dtype=np.int64)]
        w = np.asarray(emb["weights"], dtype=np.float64)
        return np.einsum("vk,vkd->vd", w, x[tets]), tris

    def export(self, out_dir: PathLike, format: str = "vtu", tets: bool = False,
               progress: bool = True) -> List[str]:
        """Writes every frame to ``out_dir`` (created if missing) for ParaView, meshio and the like;
        returns the paths of the ParaView series files (``.pvd``) written.

        - ``surface_000042.<format>``, one file per frame, holds the surfaces of all bodies (as
          :meth:`surface` gives them) in one mesh: triangles, and the particles of a body without
          triangles (a rope) and of no body as lone points (OBJ ``p`` elements, PLY vertices no
          face uses, VTU vertex cells). ``surface.pvd`` lists these files with the frames' times.
        - With ``tets=True`` (``format="vtu"`` only: OBJ and PLY hold no tetrahedra), also
          ``tets_000042.vtu``: the tet meshes of the soft bodies, on their particles, and
          ``tets.pvd``.

        ``format`` is ``"obj"``, ``"ply"`` (binary, double coordinates) or ``"vtu"`` (ASCII).
        VTU files also hold a ``velocity`` vector per point (central differences of the
        positions over the frames' times, one-sided at the first and last frame, zero for a single
        frame) and a ``body`` index per cell (-1 for particles of no body). Coordinates read back
        bit-identical. Frame numbers have six digits (more beyond a million frames). ``progress``
        draws a progress bar on a terminal.

        >>> import hooke, os, tempfile
        >>> b = hooke.ModelBuilder()
        >>> _ = b.add_cloth(rows=3, cols=3)
        >>> sim = hooke.Simulation(b.build(), dt=1e-3)
        >>> d = tempfile.mkdtemp()
        >>> with hooke.Recorder(os.path.join(d, "c.mcap"), sim, every=10) as rec:
        ...     sim.run(seconds=0.02, recorder=rec, progress=False)
        >>> r = hooke.read_recording(os.path.join(d, "c.mcap"))
        >>> r.export(d, "obj", progress=False) == [os.path.join(d, "surface.pvd")]
        True
        >>> sorted(f for f in os.listdir(d) if f.endswith(".obj"))[:2]
        ['surface_000000.obj', 'surface_000001.obj']
        """
        name = str(format).lower()
        if name not in ("obj", "ply", "vtu"):
            raise ValueError(f"unknown export format {str(format)!r}; expected one of: obj, ply, vtu")
        if tets and name != "vtu":
            raise ValueError(f"tets=True needs format='vtu': {name} files hold no tetrahedra")
        series = [("surface", name, _surface_frames(self))]
        if tets:
            meshes = _tet_frames(self)
            if meshes is None:
                raise ValueError("tets=True: the recording has no body with tets")
            series.append(("tets", "vtu", meshes))
        out = os.fspath(out_dir)
        os.makedirs(out, exist_ok=True)
        frames = len(self.times)
        digits = max(6, len(str(max(frames - 1, 0))))
        times = [float(t) for t in self.times]
        bar = Progress(frames * len(series), "export", enabled=progress, unit="frames")
        written = []
        try:
            for k, (stem, ext, (points, lone, tris, tet_cells, body)) in enumerate(series):
                velocity = _velocity(points, self.times) if ext == "vtu" else None
                files = [f"{stem}_{i:0{digits}d}.{ext}" for i in range(frames)]
                pvd = os.path.join(out, f"{stem}.pvd")
                for start in range(0, max(frames, 1), _EXPORT_CHUNK):
                    stop = min(start + _EXPORT_CHUNK, frames)
                    _native.mesh_export_frames(
                        ext, [os.path.join(out, f) for f in files[start:stop]], list(points[start:stop]), lone,
                        tris, tet_cells, body if ext == "vtu" else [],
                        None if velocity is None else list(velocity[start:stop]),
                        (pvd, times, files) if stop >= frames else None)
                    bar.update(k * frames + stop)
                written.append(pvd)
        finally:
            bar.close()
        return written


#: Frames written per native call (the progress bar moves between calls).
_EXPORT_CHUNK = 32

_Frames = Tuple[np.ndarray, List[int], np.ndarray, np.ndarray, List[int]]


def _surface_frames(rec: Recording) -> _Frames:
    """The surface series of ``rec``: points (T, P, 3), lone points, triangles (F, 3), tets (0, 4)
    and a body index per cell (lone points first, then triangles)."""
    frames = len(rec.times)
    bodies = rec.model_info.get("bodies", [])
    parts: List[np.ndarray] = []  # (T, V_b, 3) per body
    lone: List[int] = []
    lone_body: List[int] = []
    tris: List[np.ndarray] = []
    tri_body: List[int] = []
    offset = 0
    in_body = np.zeros(rec.positions.shape[1], dtype=bool)
    for b, body in enumerate(bodies):
        in_body[np.asarray(body["particles"], dtype=np.int64)] = True
        x = np.array([rec.surface(b, f)[0] for f in range(frames)]).reshape(frames, -1, 3)
        t = np.asarray(body.get("triangles", []), dtype=np.int64).reshape(-1, 3)
        if len(t):
            tris.append(t + offset)
            tri_body += [b] * len(t)
        else:
            lone += range(offset, offset + x.shape[1])
            lone_body += [b] * x.shape[1]
        parts.append(x)
        offset += x.shape[1]
    free = np.flatnonzero(~in_body)
    if len(free):
        parts.append(rec.positions[:, free])
        lone += range(offset, offset + len(free))
        lone_body += [-1] * len(free)
    points = np.concatenate(parts, axis=1) if parts else np.zeros((frames, 0, 3))
    triangles = np.concatenate(tris) if tris else np.zeros((0, 3), dtype=np.int64)
    return points, lone, triangles, np.zeros((0, 4), dtype=np.int64), lone_body + tri_body


def _tet_frames(rec: Recording) -> Optional[_Frames]:
    """The tet series of ``rec`` (the bodies with tets, on their particles), or None without any."""
    parts, tets, tet_body, offset = [], [], [], 0
    for b, body in enumerate(rec.model_info.get("bodies", [])):
        t = np.asarray(body.get("tets", []), dtype=np.int64).reshape(-1, 4)
        if not len(t):
            continue
        particles = np.asarray(body["particles"], dtype=np.int64)
        parts.append(rec.positions[:, particles])
        tets.append(t + offset)
        tet_body += [b] * len(t)
        offset += len(particles)
    if not parts:
        return None
    return np.concatenate(parts, axis=1), [], np.zeros((0, 3), dtype=np.int64), np.concatenate(tets), tet_body


def _velocity(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Velocities (T, N, 3) of positions ``x`` (T, N, 3) at times ``t`` (T,): central differences,
    one-sided at the first and last frame, zero for a single frame."""
    v = np.zeros_like(x, dtype=np.float64)
    if len(t) < 2:
        return v
    t = np.asarray(t, dtype=np.float64)
    v[1:-1] = (x[2:] - x[:-2]) / (t[2:] - t[:-2])[:, None, None]
    v[0] = (x[1] - x[0]) / (t[1] - t[0])
    v[-1] = (x[-1] - x[-2]) / (t[-1] - t[-2])
    return v


def _parse(value: str) -> Any:
    for conv in (int, float):
        try:
            return conv(value)
        except ValueError:
            pass
    return value


def read_recording(path: PathLike) -> Recording:
    """Reads a hooke recording.

    A file whose writer died (no summary, a cut-off chunk) is read up to its last complete
    chunk with a ``RuntimeWarning``; a corrupt chunk, or a file that is not a hooke MCAP
    recording, raises ``ValueError``; a missing or unreadable file raises ``OSError``.
    """
    times, flat, energy, meta, truncated = _native.read_recording_raw(os.fspath(path))
    info: Dict[str, Any] = {k: _parse(v) for k, v in meta.get("hooke", {}).items()}
    info["message_counts"] = {k: int(v) for k, v in meta.get("_message_counts", {}).items()}
    info["truncated"] = truncated
    topo = meta.get("hooke.topology", {})
    for k, v in topo.items():
        info[k] = json.loads(v)
    n = int(info.get("particle_count", 0))
    positions = flat.reshape(len(times), n, 3) if n else flat.reshape(len(times), 0, 3)
    if truncated:
        warnings.warn(f"{os.fspath(path)}: {truncated} ({len(times)} frames)", RuntimeWarning, stacklevel=2)
    return Recording(times=times, positions=positions, energy=dict(energy), model_info=info)
