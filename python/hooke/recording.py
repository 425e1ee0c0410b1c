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
import os
import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np

from . import _native

__all__ = ["Recorder", "Recording", "read_recording"]

PathLike = Union[str, "os.PathLike[str]"]


class Recorder:
    """Writes ``sim``'s states to an MCAP file at ``path`` (overwritten).

    A context manager: it logs the state on entry, and on exit unless that state was just
    logged; the file is finished on normal exit, on exceptions and on KeyboardInterrupt (and,
    failing all that, when the recorder is garbage collected). ``every`` is how many steps
    ``Simulation.run(recorder=...)`` takes between logs; ``log()`` logs now. ``compression``:
    ``"zstd"`` (the default, at zstd's fast level -1), ``"lz4"`` or ``None``. Positions, energy
    and ``/tf`` are logged at every frame; the heavier scene update at most 60 times per
    simulated second (and on the first and the final frame).

    ``log()`` computes the energies (a pass over all springs, about two thirds of a force
    evaluation) and copies the positions on the calling thread; a writer thread encodes,
    compresses and writes. Float64 positions compress well only while a body is near its
    initial, regular layout, so ``compression=None`` costs the least time for the most disk
    (``python benches/recording.py`` measures both; figures in docs/benchmarks.md).
    """

    def __init__(self, path: PathLike, sim: Any, every: int = 10, compression: Optional[str] = "zstd") -> None:
        if not isinstance(every, int) or isinstance(every, bool) or every < 1:
            raise ValueError(f"every must be an int >= 1, got {every!r}")
        self._sim = sim
        self.every = every
        self.path = os.fspath(path)
        self._native = _native.NativeRecorder(self.path, sim, compression)

    @property
    def sim(self) -> Any:
        """The simulation this recorder records (fixed: a recording holds one model)."""
        return self._sim

    @property
    def frames(self) -> int:
        """Frames logged so far."""
        return int(self._native.frames)

    @property
    def closed(self) -> bool:
        """Whether the file is finished."""
        return bool(self._native.closed)

    def log(self) -> None:
        """Logs the simulation's current state."""
        self._native.log(self.sim)

    def close(self) -> None:
        """Logs the final state (unless just logged) and finishes the file. Idempotent."""
        if self._native.closed:
            return
        try:
            if self._native.last_logged_step != self.sim.steps:
                self._native.log(self.sim, True)  # the final state always with its scene
            elif not self._native.last_frame_has_scene:
                self._native.log_scene(self.sim)
        finally:
            self._native.finish()

    def __enter__(self) -> "Recorder":  # the first frame always has a scene update
        self.log()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Recorder({self.path!r}, every={self.every}, frames={self.frames}, closed={self.closed})"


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
