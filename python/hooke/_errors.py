"""Exceptions raised by hooke (the native module raises these classes)."""

from __future__ import annotations

__all__ = ["DivergenceError", "InvalidIndexError", "SolverError"]


class DivergenceError(ArithmeticError):
    """The state became non-finite (NaN or infinity).

    The message names the step and the first bad particle; the simulation keeps the
    last finite state, so it can be inspected or continued with a smaller ``dt``.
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
