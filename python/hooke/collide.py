"""Collision detection on plain arrays: Teschner's spatial hash, exact tet-tet tests and
Heidelberger's consistent penetration depth (the same code a simulation with
``ModelBuilder.enable_collisions`` runs every step).

``positions`` (V, 3), ``tets`` (T, 4) indexing them, ``body_ids`` the body of each tet (T,)
(or of each vertex, (V,)). Inside a body is inside the closed union of its tets: a vertex on
an internal face of the other body is inside, one on its boundary surface is not; vertices
used by no tet are ignored.

>>> import numpy as np, hooke
>>> box = hooke.mesh.tet_box((1.0, 1.0, 1.0), (2, 2, 2))
>>> v = np.vstack([box.vertices, box.vertices + (0.8, 0.0, 0.0)])
>>> t = np.vstack([box.tets, box.tets + len(box.vertices)])
>>> ids = np.repeat([0, 1], len(box.tets))
>>> c = hooke.collide.penetration(v, t, ids)
>>> c.particles.tolist(), c.bodies.tolist()  # the two face centres, each inside the other box
([14, 39], [1, 0])
>>> bool((c.depths > 0).all()), bool(np.allclose(np.linalg.norm(c.directions, axis=1), 1))
(True, True)
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import numpy.typing as npt

from . import _native
from ._native import Contacts

__all__ = ["Contacts", "colliding_points", "penetration", "tet_pairs"]


def colliding_points(
    positions: npt.ArrayLike,
    tets: npt.ArrayLike,
    body_ids: npt.ArrayLike,
    self_collisions: bool = False,
    cell_size: Optional[float] = None,
) -> npt.NDArray[np.int64]:
    """(K, 2) rows ``(vertex, tet)``: the vertex lies inside (or on) a tet of another body, or,
    with ``self_collisions``, of its own body but not a tet it belongs to. Sorted."""
    return _native.colliding_points(positions, tets, body_ids, self_collisions, cell_size)


def tet_pairs(
    positions: npt.ArrayLike,
    tets: npt.ArrayLike,
    body_ids: npt.ArrayLike,
    self_collisions: bool = False,
    cell_size: Optional[float] = None,
) -> npt.NDArray[np.int64]:
    """(K, 2) rows ``(a, b)``, ``a < b``: intersecting tets (exact separating-axis test)."""
    return _native.tet_pairs(positions, tets, body_ids, self_collisions, cell_size)


def penetration(
    positions: npt.ArrayLike,
    tets: npt.ArrayLike,
    body_ids: npt.ArrayLike,
    self_collisions: bool = False,
    cell_size: Optional[float] = None,
) -> Contacts:
    """Penetration depth and push-out direction of every penetrating vertex, one row per
    (vertex, body it penetrates); see ``hooke.Contacts``."""
    return _native.penetration(positions, tets, body_ids, self_collisions, cell_size)
