"""Pacing of the viewer's simulation thread: substeps per frame, the wall clock, the rates shown.

Pure Python (no viser), so the arithmetic is tested on its own.

>>> p = Pacer(dt=1e-3, fps=30.0)
>>> p.steps_per_frame
33
>>> Pacer(dt=0.1, fps=30.0).steps_per_frame  # a step longer than a frame: one step per frame
1
"""

from __future__ import annotations

import time
from collections import deque
from typing import Callable, Deque, Optional, Tuple

__all__ = ["Pacer", "PUBLISH_RATE"]

#: At most this many frames a (wall) second go to the browser.
PUBLISH_RATE = 30.0

#: Behind the wall clock by more than this [s], a real-time run gives up catching up: it
#: restarts its clock where it is (a slow scene shows its factor instead of stalling the page).
MAX_LAG = 0.25

#: The rates are averaged over this much wall time [s].
WINDOW = 1.0


class Pacer:
    """Frame arithmetic of a live simulation: ``steps_per_frame`` steps of ``dt`` fill one frame
    of ``1 / fps`` simulated seconds (at least one step); with ``realtime`` the thread sleeps
    until the wall clock has caught up with the simulated time; the real-time factor and the
    step rate are measured over the last second of wall time.
    """

    def __init__(self, dt: float, fps: float = 30.0, realtime: bool = True,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        if not (fps > 0 and fps < float("inf")):
            raise ValueError(f"fps must be a finite number > 0, got {fps!r}")
        self.fps = float(fps)
        self.realtime = bool(realtime)
        self._clock = clock
        self._samples: Deque[Tuple[float, float, int]] = deque()  # (wall, simulated time, steps)
        self._origin: Optional[Tuple[float, float]] = None  # (wall, simulated time) of the pacing clock
        self._last_publish = -float("inf")
        self.dt = dt

    @property
    def dt(self) -> float:
        """The step [s]; setting it recomputes ``steps_per_frame``."""
        return self._dt

    @dt.setter
    def dt(self, value: float) -> None:
        if not (value > 0 and value < float("inf")):
            raise ValueError(f"dt must be a finite number > 0, got {value!r}")
        self._dt = float(value)
        self.steps_per_frame = max(1, int(round(1.0 / (self.fps * self._dt))))

    def restart(self) -> None:
        """Forgets the clock and the rates (after a pause, a reset or a change of dt)."""
        self._origin = None
        self._samples.clear()

    def sample(self, sim_time: float, steps: int) -> None:
        """Records the simulation's time and step count now, for the rates."""
        now = self._clock()
        self._samples.append((now, sim_time, steps))
        while len(self._samples) > 2 and now - self._samples[1][0] >= WINDOW:
            self._samples.popleft()

    def rates(self) -> Tuple[Optional[float], Optional[float]]:
        """``(real-time factor, steps per wall second)`` over the last second, None before two
        samples."""
        if len(self._samples) < 2:
            return None, None
        (w0, t0, s0), (w1, t1, s1) = self._samples[0], self._samples[-1]
        wall = w1 - w0
        if wall <= 0:
            return None, None
        return (t1 - t0) / wall, (s1 - s0) / wall

    def wait(self, sim_time: float, sleep: Callable[[float], None] = time.sleep) -> float:
        """With ``realtime``, sleeps until the wall clock reaches ``sim_time`` on the pacing
        clock (started at the first call); returns the seconds slept. More than ``MAX_LAG``
        behind, restarts the clock at ``sim_time`` instead of racing to catch up."""
        now = self._clock()
        if not self.realtime or self._origin is None:
            self._origin = (now, sim_time)
            return 0.0
        wall0, sim0 = self._origin
        ahead = (sim_time - sim0) - (now - wall0)
        if ahead < -MAX_LAG:
            self._origin = (now, sim_time)
            return 0.0
        if ahead > 0:
            sleep(ahead)
            return ahead
        return 0.0

    def should_publish(self) -> bool:
        """Whether a frame may go to the browser now (at most ``PUBLISH_RATE`` a second); if so,
        counts it as published."""
        now = self._clock()
        if now - self._last_publish < 0.9 / PUBLISH_RATE:  # some slack for the clock's jitter
            return False
        self._last_publish = now
        return True
