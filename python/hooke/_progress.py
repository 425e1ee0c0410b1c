"""A dependency-free progress bar for long runs, drawn only on a terminal."""

from __future__ import annotations

import sys
import time
from typing import IO, Optional


class Progress:
    """Draws ``label [#####.....] 42% 1.2 s/3.0 s`` on one line of ``stream``.

    Silent unless ``enabled`` and ``stream`` is a terminal; redraws at most 10 times a second.

    >>> p = Progress(10, "run", enabled=False)
    >>> p.update(5); p.close()
    """

    def __init__(self, total: float, label: str, enabled: bool = True, stream: Optional[IO[str]] = None,
                 unit: str = "s") -> None:
        self.total = float(total)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(enabled) and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.unit = unit
        self._last = 0.0
        self._start = time.perf_counter()
        self._done = 0.0

    def update(self, done: float) -> None:
        self._done = float(done)
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last < 0.1 and self._done < self.total:
            return
        self._last = now
        frac = 0.0 if self.total <= 0 else min(1.0, self._done / self.total)
        width = 30
        bar = "#" * int(frac * width) + "." * (width - int(frac * width))
        elapsed = now - self._start
        self.stream.write(
            f"\r{self.label} [{bar}] {frac * 100:5.1f}% {self._done:.3g}/{self.total:.3g} {self.unit}"
            f"  {elapsed:.1f} s wall"
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self._last = 0.0
            self.update(self._done)
            self.stream.write("\n")
            self.stream.flush()
