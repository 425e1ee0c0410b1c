"""Streaming a simulation live to Foxglove (or Lichtblick >= 1.22.1) over WebSocket.

>>> import hooke
>>> b = hooke.ModelBuilder()
>>> _ = b.add_rope((0, 1, 0), (1, 1, 0), segments=4)
>>> b.fix([0])
>>> sim = hooke.Simulation(b.build(), integrator="verlet", dt=1e-3)
>>> with hooke.LiveStream(sim, port=0) as live:  # port 0: a free port
...     sim.run(seconds=0.1, recorder=live, progress=False)
...     live.url.startswith("ws://127.0.0.1:")
True
"""

from __future__ import annotations

import os
from typing import Any, Optional, Sequence, Union

from . import _native
from .recording import _NativeLog

__all__ = ["LiveStream"]

PathLike = Union[str, "os.PathLike[str]"]


class LiveStream(_NativeLog):
    """Serves ``sim``'s frames over the Foxglove WebSocket protocol on ``host``:``port``
    (``port=0`` picks a free port: read it back from ``.port``), and writes them to the MCAP
    file ``path`` too if given (the same bytes, encoded once).

    The channels are those of :class:`hooke.Recorder` (``/hooke/scene``, ``/hooke/particles``,
    ``/hooke/energy``, ``/tf``, same schemas); the server also broadcasts the simulated time.
    Connect Foxglove or Lichtblick (from 1.22.1 on) to ``.url`` (``ws://host:port``); the server
    accepts the subprotocol ``foxglove.sdk.v1``. ``log()`` logs the current state (call it once
    per drawn frame); ``every``, ``compression`` and ``draw`` are as for ``Recorder``, so
    ``sim.run(seconds, recorder=live)`` streams too. A context manager: it logs the state on
    entry, and on exit (unless just logged) before stopping the server; ``close()`` stops it
    (idempotent). A port in use is an ``OSError`` naming the URL.
    """

    def __init__(
        self,
        sim: Any,
        port: int = 8765,
        host: str = "127.0.0.1",
        path: Optional[PathLike] = None,
        every: int = 10,
        compression: Optional[str] = "zstd",
        draw: Sequence[str] = ("surfaces", "loose_springs"),
    ) -> None:
        if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
            raise ValueError(f"port must be an int in 0..=65535 (0: a free port), got {port!r}")
        if not isinstance(host, str):
            raise TypeError(f"host must be a str, got {host!r}")
        if not isinstance(every, int) or isinstance(every, bool) or every < 1:
            raise ValueError(f"every must be an int >= 1, got {every!r}")
        if isinstance(draw, str):
            raise TypeError(f"draw must be a sequence of names, not the str {draw!r}")
        self._sim = sim
        self.every = every
        self.path = None if path is None else os.fspath(path)
        self._native = _native.NativeLiveStream(sim, port, host, self.path, compression, list(draw))

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self._native.port)

    @property
    def url(self) -> str:
        """``ws://host:port``: what Foxglove connects to."""
        return str(self._native.url)

    def __enter__(self) -> "LiveStream":
        self.log()
        return self

    def __repr__(self) -> str:
        return f"LiveStream({self.url!r}, path={self.path!r}, frames={self.frames}, closed={self.closed})"
