"""``hooke.Simulation``: the native simulation plus pure-Python conveniences (``run``)."""

from __future__ import annotations

import math
import numbers
from typing import Any, Optional

from . import _native
from ._progress import Progress

__all__ = ["Simulation"]


def _csr(rows: Any, cols: Any, values: Any, n: int) -> Any:
    try:
        import scipy.sparse
    except ImportError as e:  # pragma: no cover - scipy is a dependency
        raise ImportError("stiffness_matrix() and damping_matrix() need scipy: pip install scipy") from e
    return scipy.sparse.csr_array((values, (rows, cols)), shape=(n, n))


class Simulation(_native.Simulation):
    """Steps a ``Model`` forward in time.

    ``integrator`` is a name (``"euler"``, ``"symplectic_euler"``, ``"midpoint"`` or
    ``"rk2"``, ``"rk4"``, ``"verlet"``, ``"velocity_verlet"``, ``"implicit_euler"``) or a
    configured ``hooke.Verlet`` or ``hooke.ImplicitEuler``. Creating one with an explicit integrator and a ``dt`` above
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

    def stiffness_matrix(self) -> Any:
        """``K = df/dx`` at the current state: a ``scipy.sparse.csr_array`` of shape (3N, 3N).

        The true derivative of ``forces()`` (unclamped; dampers and friction included), with
        pinned particles' rows and columns too. Row ``3 i + a``, column ``3 j + b`` is
        ``d f_i[a] / d x_j[b]``. With body collisions, the contacts of the current state count
        as found there (each contact's direction and tet held fixed: the blocks implicit Euler
        uses); ``forces()`` finds the contacts afresh at every state, so across a change of the
        contact set it jumps, where no derivative exists.

        >>> import hooke
        >>> b = hooke.ModelBuilder(gravity=(0, 0, 0))
        >>> _ = b.add_particle((0, 0, 0)); _ = b.add_particle((2, 0, 0))
        >>> _ = b.add_spring(0, 1, stiffness=10.0, rest_length=1.0)
        >>> K = hooke.Simulation(b.build()).stiffness_matrix()
        >>> K.shape, float(K[0, 3]), float(K[1, 4])  # along the spring: k; across: k (1 - l0/L)
        ((6, 6), 10.0, 5.0)
        """
        (rows, cols, values), _ = self.jacobian_triplets()
        return _csr(rows, cols, values, 3 * self.model.particle_count)

    def damping_matrix(self) -> Any:
        """``D = df/dv`` at the current state: a ``scipy.sparse.csr_array`` of shape (3N, 3N)."""
        _, (rows, cols, values) = self.jacobian_triplets()
        return _csr(rows, cols, values, 3 * self.model.particle_count)

    def run(self, seconds: float, progress: bool = True, recorder: Optional[Any] = None) -> None:
        """Simulates ``seconds`` more (rounded to whole steps of ``dt``).

        A progress bar is drawn on a terminal when ``progress`` is true. With a
        ``recorder`` (an object with ``log()`` and an ``every`` attribute), the state is
        logged every ``recorder.every`` steps (and after the last step); a recorder whose
        ``every`` is None logs at the steps its ``next_log_step(steps)`` names (a
        ``hooke.Recorder`` at a frame rate: the steps nearest its frames' times).
        """
        if not (isinstance(seconds, numbers.Real) and not isinstance(seconds, bool) and math.isfinite(seconds)
                and seconds >= 0):
            raise ValueError(f"seconds must be finite and >= 0, got {seconds!r}")
        total = int(round(seconds / self.dt))
        if total >= 2**63:
            raise ValueError(f"seconds={seconds!r} is {total:.3e} steps of dt={self.dt:g}, beyond the 2**63 - 1 "
                             "steps a simulation can count")
        every = int(getattr(recorder, "every", 0) or 0) if recorder is not None else 0
        schedule = getattr(recorder, "next_log_step", None) if recorder is not None and every == 0 else None
        # big batches amortise the call overhead; small ones keep the bar and the recorder live
        batch = every if every > 0 else max(1, min(total, max(1, total // 100)))
        bar = Progress(total * self.dt, f"{self.integrator} dt={self.dt:g}", enabled=progress)
        done = 0
        try:
            while done < total:
                n = min(batch, total - done)
                due = int(schedule(self.steps)) if schedule is not None else 0
                if schedule is not None:
                    n = max(1, min(n, due - self.steps))
                self.step(n)
                done += n
                if schedule is not None:
                    if self.steps == due:
                        recorder.log()
                elif recorder is not None and every > 0:
                    recorder.log()
                bar.update(done * self.dt)
        finally:
            bar.close()
