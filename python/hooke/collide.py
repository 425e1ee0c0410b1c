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

from ._native import Contacts, colliding_points, penetration, tet_pairs

__all__ = ["Contacts", "colliding_points", "penetration", "tet_pairs"]
