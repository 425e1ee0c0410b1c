"""Which particles a mouse grab holds: the closest point of a body's surface to the point the
mouse pressed, as weights over particles (what ``Simulation.set_drag`` takes).

>>> import numpy as np
>>> a, b, c = np.eye(3)[None, 0], np.eye(3)[None, 1], np.eye(3)[None, 2]
>>> t, w, q = closest_on_triangles(np.array([1.0, 1.0, 1.0]), a, b, c)
>>> int(t), np.round(w, 6).tolist(), np.round(q, 6).tolist()  # the centroid of the triangle
(0, [0.333333, 0.333333, 0.333333], [0.333333, 0.333333, 0.333333])
"""

from __future__ import annotations

from typing import Any, Tuple

import numpy as np
import numpy.typing as npt

__all__ = ["closest_on_triangles", "grab", "nearest_particle"]

_F = npt.NDArray[np.float64]
_I = npt.NDArray[np.int64]


def closest_on_triangles(p: _F, a: _F, b: _F, c: _F) -> Tuple[int, _F, _F]:
    """The triangle (of those with corners ``a``, ``b``, ``c``, each (T, 3)) nearest to ``p``:
    its index, the barycentric weights (3,) of its closest point to ``p``, and that point.

    Each triangle's closest point is its plane's foot of ``p`` where that lies inside, else the
    nearest of the closest points of its three edges (degenerate triangles fall back to their edges).
    """
    if len(a) == 0:
        raise ValueError("closest_on_triangles: no triangles")
    ab, ac, ap = b - a, c - a, p[None, :] - a
    d00 = np.einsum("ij,ij->i", ab, ab)
    d01 = np.einsum("ij,ij->i", ab, ac)
    d11 = np.einsum("ij,ij->i", ac, ac)
    d20 = np.einsum("ij,ij->i", ap, ab)
    d21 = np.einsum("ij,ij->i", ap, ac)
    den = d00 * d11 - d01 * d01
    ok = den > 1e-30 * np.maximum(d00 * d11, 1e-300)
    safe = np.where(ok, den, 1.0)
    v = (d11 * d20 - d01 * d21) / safe
    w = (d00 * d21 - d01 * d20) / safe
    u = 1.0 - v - w
    candidates = [np.stack([u, v, w], axis=1)]
    inside = ok & (u >= 0) & (v >= 0) & (w >= 0)
    for i, j in ((0, 1), (1, 2), (2, 0)):  # the edges: corner i to corner j
        corners = (a, b, c)
        e = corners[j] - corners[i]
        ee = np.einsum("ij,ij->i", e, e)
        t = np.clip(np.einsum("ij,ij->i", p[None, :] - corners[i], e) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
        wt = np.zeros((len(a), 3))
        wt[:, i] = 1.0 - t
        wt[:, j] = t
        candidates.append(wt)
    weights = np.stack(candidates, axis=1)  # (T, 4, 3)
    points = np.einsum("tkc,tcd->tkd", weights, np.stack([a, b, c], axis=1))
    dist = np.einsum("tkd,tkd->tk", points - p, points - p)
    dist[:, 0] = np.where(inside, dist[:, 0], np.inf)
    flat = int(np.argmin(dist))
    tri, k = divmod(flat, 4)
    return tri, weights[tri, k], points[tri, k]


def nearest_particle(positions: _F, particles: _I, point: _F) -> int:
    """The particle of ``particles`` nearest to ``point``."""
    d = np.einsum("ij,ij->i", positions[particles] - point, positions[particles] - point)
    return int(particles[int(np.argmin(d))])


def _is_embedded(body: Any, positions: _F, vertices: _F) -> bool:
    """Whether ``body``'s surface vertices are points embedded in its tets (not its particles)."""
    if len(body.tets) == 0:
        return False
    own = positions[np.asarray(body.particles)]
    return not (vertices.shape == own.shape and np.array_equal(vertices, own))


def grab(body: Any, positions: _F, point: npt.ArrayLike) -> Tuple[_I, _F, _F]:
    """The particles and weights (summing to 1) that hold the point of ``body``'s surface
    nearest to ``point``, and that surface point, at ``positions`` (N, 3).

    A surface over the body's own particles (a cloth, a soft body's boundary) gives the three
    particles of the nearest triangle with the barycentric weights of the closest point; an
    embedded surface gives the four particles of the tet that holds that point, with its
    barycentric weights in the tet (clipped to >= 0 for a point just outside every tet); a body
    without triangles (a rope) gives its particle nearest to ``point``.
    """
    p = np.asarray(point, dtype=np.float64).reshape(3)
    particles = np.asarray(body.particles, dtype=np.int64)
    tris = np.asarray(body.surface_triangles, dtype=np.int64).reshape(-1, 3)
    if len(tris) == 0:
        i = nearest_particle(positions, particles, p)
        return np.array([i], dtype=np.int64), np.ones(1), positions[i].copy()
    vertices = np.asarray(body.surface_vertices(positions), dtype=np.float64)
    tri, weights, q = closest_on_triangles(p, vertices[tris[:, 0]], vertices[tris[:, 1]], vertices[tris[:, 2]])
    if not _is_embedded(body, positions, vertices):
        keep = weights > 0
        return particles[tris[tri][keep]], weights[keep] / weights[keep].sum(), q
    from .. import mesh

    local = positions[particles]
    emb = mesh.embed(q[None, :], mesh.TetMesh(local, np.asarray(body.tets, dtype=np.int64)))
    tet = int(np.asarray(emb.tet_indices)[0])
    w = np.clip(np.asarray(emb.weights, dtype=np.float64).reshape(-1, 4)[0], 0.0, None)
    if not w.sum() > 0:
        w = np.full(4, 0.25)
    keep = w > 0
    corners = particles[np.asarray(body.tets, dtype=np.int64)[tet]]
    return corners[keep], w[keep] / w[keep].sum(), q
