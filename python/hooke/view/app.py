"""``hooke.view``: a simulation running live in the browser (viser), pulled with the mouse.

The simulation steps on a daemon thread: per frame, the steps that fill ``1 / fps`` simulated
seconds (paced to the wall clock with ``realtime``, else as fast as it goes), then at most
``PUBLISH_RATE`` frames a wall second go to the browser. Every call of the viewer on the
simulation (the thread's steps, the GUI's handlers, the mouse) holds one lock, so each sees the
state between two step chunks.
"""

from __future__ import annotations

import contextlib
import io
import sys
import threading
import time
import traceback
from typing import Any, Dict, List, Optional, Set

import numpy as np

from .draw import SceneDrawing
from .grab import grab, nearest_particle
from .pacing import Pacer

__all__ = ["Viewer", "view", "INSTALL_HINT"]

INSTALL_HINT = 'the viewer needs viser: pip install "hooke[view]"'

#: A step chunk holds the lock for about this long [s] at most (GUI calls wait for one chunk).
CHUNK_SECONDS = 0.02


def _viser() -> Any:
    try:
        import viser
    except ImportError as e:
        raise ImportError(INSTALL_HINT) from e
    return viser


class Viewer:
    """A live view of ``sim`` in the browser; see :func:`view`. ``url`` is the page's address."""

    def __init__(self, sim: Any, port: int = 8080, host: str = "127.0.0.1", open_browser: bool = True,
                 paused: bool = False, realtime: bool = True, fps: float = 30.0, record_dir: str = ".",
                 verbose: bool = True) -> None:
        viser = _viser()
        self.sim = sim
        self.record_dir = record_dir
        self.pacer = Pacer(sim.dt, fps=fps, realtime=realtime)
        self._lock = threading.RLock()
        self._wake = threading.Event()
        self._paused = bool(paused)
        self._frames_requested = 0
        self._closed = False
        self._dirty = True
        self._error: Optional[str] = None
        self._pinned: Set[int] = set()
        self._pin: Optional[int] = None
        self._step_seconds = 0.0  # wall time per step, measured
        self.recorder: Optional[Any] = None
        self._recorded_step = -1
        self.frames_published = 0
        self.history: Dict[str, List[float]] = {k: [] for k in ("t", "kinetic", "spring", "gravity", "contact",
                                                                  "total")}
        self._gravity = np.asarray(sim.gravity, dtype=np.float64).copy()
        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: the URL line below says it
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.port = int(self.server.get_port())
        self.url = f"http://{host}:{self.port}"
        with self._lock:
            x = np.asarray(sim.positions)
            self.drawing = SceneDrawing(self.server.scene, sim.model, x)
            self.drawing.frame_camera(self.server.initial_camera, x)
        for k, body, handle, _ in self.drawing.bodies:
            self._bind_drag(k, body, handle)
        from .controls import Controls

        self.controls = Controls(self)
        self._thread = threading.Thread(target=self._loop, name="hooke-view", daemon=True)
        self._thread.start()
        if verbose:
            print(f"hooke view: {self.url} (Ctrl-C or close() stops it)", flush=True)
        if open_browser:
            import webbrowser

            try:
                webbrowser.open(self.url)
            except Exception:  # noqa: BLE001 - no browser here: the URL is printed
                pass

    # -- the public handle -------------------------------------------------------------------

    @property
    def paused(self) -> bool:
        """Whether the simulation thread is paused."""
        return self._paused

    @property
    def realtime(self) -> bool:
        """Whether the simulation is paced to the wall clock (else it runs as fast as it can)."""
        return self.pacer.realtime

    @realtime.setter
    def realtime(self, on: bool) -> None:
        with self._lock:
            self.pacer.realtime = bool(on)
            self.pacer.restart()

    @property
    def error(self) -> Optional[str]:
        """The last error of the simulation thread (it pauses on one), or None."""
        return self._error

    def pause(self) -> None:
        """Stops stepping; on return no step is in progress and none starts until ``resume()``."""
        with self._lock:
            self._paused = True
            self._frames_requested = 0
        self.controls.sync()

    def resume(self) -> None:
        """Steps again (after ``pause()`` or an error)."""
        with self._lock:
            self._paused = False
            self._error = None
            self.pacer.restart()
        self._wake.set()
        self.controls.sync()

    def step_once(self) -> None:
        """Paused: advances one frame (the ``steps_per_frame`` steps of ``1 / fps`` seconds) and
        draws it; running: does nothing."""
        with self._lock:
            if self._paused:
                self._frames_requested += 1
        self._wake.set()

    def reset(self) -> None:
        """Back to the model's initial state (t = 0, no drag, the pins as built), the history
        cleared; the parameters set since (sliders, gravity, integrator, dt) stay."""
        with self._lock:
            self.sim.reset()
            self.sim.unpin_all()
            self._pinned.clear()
            self._pin = None
            for v in self.history.values():
                v.clear()
            self.pacer.restart()
            self._error = None
            self._dirty = True
        self._wake.set()

    def wait_frames(self, n: int = 1, timeout: float = 10.0) -> bool:
        """Waits until ``n`` more frames are published (tests, scripts); False on timeout."""
        target = self.frames_published + n
        end = time.monotonic() + timeout
        while self.frames_published < target:
            if time.monotonic() > end or self._closed:
                return False
            time.sleep(0.005)
        return True

    def close(self) -> None:
        """Stops the thread, finishes a recording and stops the server. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._wake.set()
        self._thread.join(timeout=10.0)
        self.stop_recording()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()

    def __enter__(self) -> "Viewer":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Viewer({self.url!r}, paused={self._paused}, t={self.sim.time:.3f})"

    # -- recording ---------------------------------------------------------------------------

    def start_recording(self, path: Optional[str] = None) -> str:
        """Starts writing the live session to an MCAP file (one frame per published frame);
        returns its path (default: ``hooke-view-<date>-<time>.mcap`` in ``record_dir``)."""
        import os

        from ..recording import Recorder

        with self._lock:
            if self.recorder is not None:
                return str(self.recorder.path)
            if path is None:
                path = os.path.join(self.record_dir, time.strftime("hooke-view-%Y%m%d-%H%M%S.mcap"))
            self.recorder = Recorder(path, self.sim, every=self.pacer.steps_per_frame)
            self.recorder.log()
            self._recorded_step = self.sim.steps
        self.controls.sync()
        return path

    def stop_recording(self) -> Optional[str]:
        """Finishes the recording, if any; returns its path."""
        with self._lock:
            rec, self.recorder = self.recorder, None
            if rec is None:
                return None
            rec.close()
        self.controls.sync()
        return str(rec.path)

    # -- the mouse ---------------------------------------------------------------------------

    def _bind_drag(self, k: int, body: Any, handle: Any) -> None:
        @handle.on_drag("left")
        def _(event: Any) -> None:
            self.on_drag(body, event)

        @handle.on_drag("left", modifier="shift")
        def _(event: Any) -> None:
            self.on_pin_drag(body, event)

    def on_drag(self, body: Any, event: Any) -> None:
        """A drag of ``body``'s surface (``event``: viser's ``SceneNodeDragEvent`` or any object
        with ``phase``, ``start_position``, ``end_position``): "start" grabs the surface point
        nearest ``start_position`` with the mouse spring, "update" moves its target to
        ``end_position``, "end" lets go."""
        with self._lock:
            if event.phase == "start":
                x = np.asarray(self.sim.positions)
                particles, weights, _ = grab(body, x, event.start_position)
                self.sim.set_drag(particles, weights, np.asarray(event.end_position, dtype=np.float64))
            elif event.phase == "update":
                if self.sim.drag is not None:
                    self.sim.set_drag_target(np.asarray(event.end_position, dtype=np.float64))
            else:
                self.sim.clear_drag()
            self._dirty = True
        self._wake.set()

    def on_pin_drag(self, body: Any, event: Any) -> None:
        """A shift-drag: pins the particle nearest the grabbed point and carries it to the
        pointer; it stays pinned where released (``unpin_all()`` frees it)."""
        with self._lock:
            target = np.asarray(event.end_position, dtype=np.float64)
            if event.phase == "start":
                x = np.asarray(self.sim.positions)
                particles, weights, point = grab(body, x, event.start_position)
                i = int(particles[int(np.argmax(weights))]) if len(particles) else \
                    nearest_particle(x, np.asarray(body.particles), point)
                self._pin = i
                self._pinned.add(i)
            if self._pin is not None:
                self.sim.pin(self._pin, position=target)
            if event.phase == "end":
                self._pin = None
            self._dirty = True
        self._wake.set()

    def unpin_all(self) -> None:
        """Frees every particle a shift-drag pinned: the pins as the model was built."""
        with self._lock:
            self.sim.unpin_all()
            self._pinned.clear()
            self._dirty = True
        self._wake.set()

    # -- the simulation thread ---------------------------------------------------------------

    def _loop(self) -> None:
        while not self._closed:
            try:
                if not self._frame():
                    self._wake.wait(0.05)
                    self._wake.clear()
                    if self._dirty:
                        self._publish(force=True)
            except Exception as e:  # noqa: BLE001 - shown in the page; the thread lives on, paused
                with self._lock:
                    self._paused = True
                    self._frames_requested = 0
                    self._error = f"{type(e).__name__}: {e}"
                if not isinstance(e, ArithmeticError):
                    traceback.print_exc(file=sys.stderr)
                self.controls.sync()
                self._publish(force=True)

    def _frame(self) -> bool:
        """Steps one frame if running (or a single step is asked); False if there was nothing to do."""
        with self._lock:
            if self._paused and self._frames_requested == 0:
                return False
            single = self._paused
        todo = self.pacer.steps_per_frame
        while todo > 0 and not self._closed:
            with self._lock:
                if self._paused and not single:
                    break
                chunk = todo if self._step_seconds <= 0 else max(1, min(todo, int(CHUNK_SECONDS / self._step_seconds)))
                start = time.perf_counter()
                self.sim.step(chunk)
                per = (time.perf_counter() - start) / chunk
                self._step_seconds = per if self._step_seconds <= 0 else 0.8 * self._step_seconds + 0.2 * per
                todo -= chunk
        with self._lock:
            if single:
                self._frames_requested = max(0, self._frames_requested - 1)
            t, steps = float(self.sim.time), int(self.sim.steps)
            self.pacer.sample(t, steps)
        if not single:
            self.pacer.wait(t)
        self._publish(force=single)
        return True

    def _publish(self, force: bool = False) -> None:
        """Sends the current state to the browser (at most ``PUBLISH_RATE`` a second unless ``force``)."""
        if not self.pacer.should_publish() and not force:
            return
        with self._lock:
            self._dirty = False
            x = np.array(self.sim.positions)
            e = self.sim.energy()
            t = float(self.sim.time)
            h = self.history
            if not h["t"] or t != h["t"][-1]:
                if h["t"] and t < h["t"][-1]:
                    for v in h.values():
                        v.clear()
                for name, value in (("t", t), ("kinetic", e.kinetic), ("spring", e.spring),
                                    ("gravity", e.gravity), ("contact", e.contact), ("total", e.total)):
                    h[name].append(float(value))
                if len(h["t"]) > 600:
                    for v in h.values():
                        del v[:100]
            if self.recorder is not None and self._recorded_step != self.sim.steps:
                self.recorder.log()
                self._recorded_step = self.sim.steps
        with self.server.atomic():
            self.drawing.update(x)
            self.controls.show(t, e)
        self.frames_published += 1


def view(sim: Any, port: int = 8080, open_browser: bool = True, paused: bool = False, realtime: bool = True,
         fps: float = 30.0, host: str = "127.0.0.1", record_dir: str = ".", verbose: bool = True) -> Viewer:
    """Shows ``sim`` live in the browser and returns the :class:`Viewer` (also a context manager).

    Serves the page at ``http://host:port`` (the next free port if ``port`` is taken; ``url``
    says which) and prints the address; ``open_browser`` opens it. The simulation runs on a
    daemon thread, ``fps`` frames per simulated second (the steps of ``1 / fps`` seconds each),
    paced to the wall clock with ``realtime``, at most 30 frames a wall second drawn. Dragging
    a body with the mouse pulls it with ``sim.set_drag``'s mouse spring; shift-drag pins.
    Needs ``pip install "hooke[view]"`` (viser).
    """
    return Viewer(sim, port=port, host=host, open_browser=open_browser, paused=paused, realtime=realtime,
                  fps=fps, record_dir=record_dir, verbose=verbose)
