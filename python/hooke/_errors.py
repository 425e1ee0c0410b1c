"""Exceptions raised by hooke (the native module raises these classes)."""

from __future__ import annotations

__all__ = ["DivergenceError", "InternalError", "InvalidIndexError", "SolverError"]


class DivergenceError(ArithmeticError):
    """The simulation is blowing up.

    Raised by a step whose new state is not finite (NaN or infinity), or, while it is still
    finite, whose kinetic energy exceeds what the energy at the start (or at the last
    ``set_positions``/``set_velocities``) and gravity's work can supply by a large factor
    (``docs/divergence.md``). The message names the step and the first bad (or the fastest)
    particle; the simulation keeps the last state that passed the check, whose energy,
    forces and recording are finite, so it can be inspected or continued with a smaller
    ``dt``.
    """


class InvalidIndexError(IndexError, ValueError):
    """An index (of a particle, spring, ...) out of range.

    Both an ``IndexError`` and a ``ValueError``, so either ``except`` catches it.
    """


class SolverError(ArithmeticError):
    """The implicit Euler linear solve failed.

    Typically the system matrix is not positive definite: compressed springs make it
    indefinite when ``clamp_compression=False``. The simulation keeps its state.
    """


class InternalError(RuntimeError):
    """A bug in hooke: its native code panicked (an invariant failed).

    Raised instead of pyo3's ``PanicException`` (a ``BaseException`` that ``except Exception``
    does not catch) by the entry points that do real work: stepping, building, meshing,
    embedding, loading and reading files. The message says where; please report it.
    """
