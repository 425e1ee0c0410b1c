"""``hooke.view``: run a simulation live in the browser and pull it with the mouse (viser).

``viewer = hooke.view(sim)`` serves the page, runs ``sim`` on a background thread and returns
a :class:`Viewer`; ``hooke view --demo`` does the same from the command line. Needs
``pip install "hooke[view]"``. See docs/viewer.md.
"""

from __future__ import annotations

from .app import INSTALL_HINT, Viewer, view

__all__ = ["INSTALL_HINT", "Viewer", "view"]
