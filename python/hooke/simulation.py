"""``hooke.Simulation``: the native simulation plus pure-Python conveniences (``run``)."""

from __future__ import annotations

import math
from typing import Any, Optional

from . import _native
from ._progress import Progress

__all__ = ["Simulation"]


class Simulation(_native.Simulation):
    """Steps a ``Model`` forward in time.

    ``integrator`` is a name (``"euler"``, ``"symplectic_euler"``, ``"midpoint"`` or
    ``"rk2"``, ``"rk4"``, ``"verlet"``, ``"velocity_verlet"``) or a configured
    ``hooke.Verlet``. Creating one with an explicit integrator and a ``dt`` above
    ``critical_dt()`` warns (``RuntimeWarning``).

    >>> import hooke
    >>> b = hooke.ModelBuilder()
    >>> a = b.add_particle((0, 0, 0)); c = b.add_particle((0, -1, 0))
    >>> b.fix(a); _ = b.add_spring(a, c, stiffness=50.0, damping=0.5)
    >>> sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-3)
    >>> sim.run(seconds=0.5, progress=False)
    >>> sim.steps
    500
    """

    def run(self, seconds: float, progress: bool = True, recorder: Optional[Any] = None) -> None:
        """Simulates ``seconds`` more (rounded to whole steps of ``dt``).

        A progress bar is drawn on a terminal when ``progress`` is true. With a
        ``recorder`` (an object with ``log()`` and an ``every`` attribute), the state is
        logged every ``recorder.every`` steps.
        """
        if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"seconds must be finite and >= 0, got {seconds!r}")
        total = int(round(seconds / self.dt))
        every = int(getattr(recorder, "every", 0) or 0) if recorder is not None else 0
        # big batches amortise the call overhead; small ones keep the bar and the recorder live
        batch = every if every > 0 else max(1, min(total, max(1, total // 100)))
        bar = Progress(total * self.dt, f"{self.integrator} dt={self.dt:g}", enabled=progress)
        done = 0
        try:
            while done < total:
                n = min(batch, total - done)
                self.step(n)
                done += n
                if recorder is not None and every > 0:
                    recorder.log()
                bar.update(done * self.dt)
        finally:
            bar.close()
