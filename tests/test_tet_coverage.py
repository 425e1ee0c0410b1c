"""hooke.mesh.tetrahedralize covers the solid (hooke issue 15): checked through the Python API
with a brute-force winding number and a brute-force point-in-tet test written here.
The Rust suite (crates/core/tests/tet_coverage.rs) runs the wider sweep of rotations and scales."""

from __future__ import annotations

import numpy as np
import pytest

import hooke


def _winding(tris: np.ndarray, points: np.ndarray) -> np.ndarray:
    d = tris[None, :, :, :] - points[:, None, None, :]
    a, b, c = d[:, :, 0], d[:, :, 1], d[:, :, 2]
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    num = np.einsum("ptk,ptk->pt", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("ptk,ptk->pt", a, b) * lc + np.einsum("ptk,ptk->pt", b, c) * la
           + np.einsum("ptk,ptk->pt", c, a) * lb)
    return 2.0 * np.arctan2(num, den).sum(axis=1) / (4.0 * np.pi)


def _deepest_weight(v: np.ndarray, t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """For each point, the largest smallest barycentric weight over every tet (>= 0: inside one)."""
    q = v[t]
    m = np.stack([q[:, 1] - q[:, 0], q[:, 2] - q[:, 0], q[:, 3] - q[:, 0]], axis=-1)
    lam = np.einsum("tij,ptj->pti", np.linalg.inv(m), p[:, None, :] - q[None, :, 0])
    w = np.concatenate([1 - lam.sum(-1, keepdims=True), lam], axis=-1)
    return w.min(-1).max(-1)


def _check_covers(surf: hooke.TriMesh, h: float, method: str, n: int = 300) -> None:
    tets = hooke.mesh.tetrahedralize(surf, spacing=h, method=method, seed=1)
    v, t = tets.vertices, tets.tets
    assert (tets.volumes() > 0).all()
    tris = surf.vertices[surf.triangles]
    rng = np.random.default_rng(7)
    lo, hi = surf.vertices.min(0), surf.vertices.max(0)
    p = lo + (hi - lo) * rng.random((3 * n, 3))
    p = p[_winding(tris, p) >= 0.5][:n]
    assert len(p) > n // 3
    depth = _deepest_weight(v, t, p)
    assert (depth >= -1e-9).all(), f"{(depth < -1e-9).sum()} of {len(p)} points of the solid in no tet"
    emb = hooke.mesh.embed(surf.vertices, tets)
    assert len(emb.outside) == 0 and emb.weights.min() >= -1e-9
    solid = surf.volume()
    assert solid <= tets.volume() <= solid + 1.5 * h * surf.area()
    outside = v[_winding(tris, v) < 0.5]
    # no tet vertex lies more than 2 spacings outside the solid (its distance to the surface
    # bounded from above by that to a dense sampling of the triangles)
    s = np.linspace(0, 1, 25)
    a, b = np.meshgrid(s, s)
    keep = a + b <= 1
    a, b = a[keep], b[keep]
    dense = (tris[:, None, 0] + a[None, :, None] * (tris[:, None, 1] - tris[:, None, 0])
             + b[None, :, None] * (tris[:, None, 2] - tris[:, None, 0])).reshape(-1, 3)
    far = max(np.linalg.norm(dense - x, axis=1).min() for x in outside) if len(outside) else 0.0
    assert far <= 2.0 * h


@pytest.mark.parametrize("method", ["bcc", "delaunay"])
def test_the_box_of_the_issue_is_covered(method: str) -> None:
    # 20 of 400 points of this box lay in no tet before
    _check_covers(hooke.mesh.box((1.0, 0.6, 0.8)), 0.1, method)


@pytest.mark.parametrize("method", ["bcc", "delaunay"])
def test_the_four_vertex_tetrahedron_is_covered(method: str) -> None:
    # delaunay raised "surface vertex 1 lies outside the Delaunay triangulation" before
    s = hooke.TriMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    _check_covers(s, 0.1, method)


@pytest.mark.parametrize("method", ["bcc", "delaunay"])
def test_a_surface_smaller_than_the_spacing_is_refused_naming_it(method: str) -> None:
    with pytest.raises(ValueError, match="spacing.*0.1"):
        hooke.mesh.tetrahedralize(hooke.mesh.sphere(0.01, 2), spacing=0.1, method=method)
