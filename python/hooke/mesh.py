"""Meshes: procedural surfaces, mesh files, tetrahedralisation and barycentric embedding.

>>> import hooke
>>> surf = hooke.mesh.sphere(radius=0.5, subdivisions=2)
>>> tets = hooke.mesh.tetrahedralize(surf, spacing=0.2, method="bcc")
>>> tets.quality()["inverted"]
0
>>> emb = hooke.mesh.embed(surf.vertices, tets)
>>> bool(abs(emb.apply(tets.vertices) - surf.vertices).max() < 1e-10)
True
"""

from __future__ import annotations

import operator
import os
import warnings
from typing import Optional, Union

import numpy as np
import numpy.typing as npt

from . import _native
from ._native import Embedding, TetMesh, TriMesh

PathLike = Union[str, "os.PathLike[str]"]

__all__ = [
    "Embedding",
    "TetMesh",
    "TriMesh",
    "box",
    "capsule",
    "embed",
    "load",
    "load_tets",
    "save",
    "save_tets",
    "sphere",
    "tet_box",
    "tetrahedralize",
    "torus",
    "translated",
]


def box(size: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> TriMesh:
    """An axis-aligned box of extents ``size`` [m], centred at the origin (12 triangles)."""
    return _native.mesh_box(tuple(float(s) for s in size))


def sphere(radius: float = 0.5, subdivisions: int = 3) -> TriMesh:
    """An icosphere of ``radius`` [m] centred at the origin (``10 * 4**subdivisions + 2`` vertices)."""
    return _native.mesh_sphere(radius, subdivisions)


def torus(major_radius: float = 0.5, minor_radius: float = 0.2, segments: int = 48, sides: int = 24) -> TriMesh:
    """A torus around the y axis, centred at the origin."""
    return _native.mesh_torus(major_radius, minor_radius, segments, sides)


def capsule(radius: float = 0.25, length: float = 0.5, segments: int = 32, rings: int = 8) -> TriMesh:
    """A capsule along y: a cylinder of ``length`` between hemispheres of ``radius``, centred at the origin."""
    return _native.mesh_capsule(radius, length, segments, rings)


def translated(m: "TriMesh | TetMesh", offset: npt.ArrayLike) -> "TriMesh | TetMesh":
    """The same mesh moved by ``offset`` (3,) [m] (a new ``TriMesh`` or ``TetMesh``).

    >>> translated(box((1, 1, 1)), (0, 2, 0)).vertices[:, 1].min()
    np.float64(1.5)
    """
    shift = np.asarray(offset, dtype=np.float64)
    if isinstance(m, TetMesh):
        return TetMesh(m.vertices + shift, m.tets)
    return TriMesh(m.vertices + shift, m.triangles)


def tet_box(size: tuple[float, float, float] = (1.0, 1.0, 1.0), divisions: tuple[int, int, int] = (4, 4, 4)) -> TetMesh:
    """A box of extents ``size`` [m] centred at the origin, filled with a conforming grid of
    ``divisions`` cubes of six tets each; its boundary is exactly the box, so contact normals
    on it are exact (a tetrahedralised surface has a jagged outer layer)."""
    try:  # integers only: 2.5 is not silently 2, and 1e300 or inf is not an OverflowError
        counts = tuple(operator.index(d) for d in divisions)
    except TypeError:
        raise TypeError(f"tet_box: divisions must be three integers, got {divisions!r}") from None
    return _native.mesh_tet_box(tuple(float(s) for s in size), counts)


def tetrahedralize(surface: TriMesh, spacing: float = 0.1, method: str = "bcc", seed: int = 0) -> TetMesh:
    """Fills a closed surface with tets at ``spacing`` [m] (0.1 m unless given: pass one that
    suits the surface's size, since the number of tets grows as ``1 / spacing^3``).

    ``method="bcc"``: a body-centred cubic lattice (dihedral angles 60 and 90 degrees);
    ``method="delaunay"``: jittered lattice points (deterministic for ``seed``) joined by an
    exact-predicate Delaunay triangulation. Inside is decided by the generalised winding number,
    so scans with small holes mesh; kept are the tets inside (three or four vertices, or two and
    the centroid) plus those holding a surface vertex, so every surface vertex embeds, and the
    outer vertices are moved to 0.3 spacings outside the surface where the tets' quality
    allows: the volume (and a soft body's mass) comes within that layer's volume of the
    solid's. A surface that encloses no volume raises ``ValueError``.
    """
    return _native.mesh_tetrahedralize(surface, spacing, method, seed)


def embed(points: npt.ArrayLike, tets: TetMesh) -> Embedding:
    """Barycentric anchoring of ``points`` (P, 3) in ``tets``: ``tet_indices``, ``weights`` (rows sum to 1).

    A point in no tet keeps the nearest one, with extrapolated weights (some negative), and is
    listed in ``outside``; a ``UserWarning`` says how many lie more than a quarter of a tet's
    height outside, since those swing with every deformation of their tet.
    """
    return _native.mesh_embed(np.asarray(points, dtype=np.float64), tets)


def load(path: PathLike, strict: bool = False, *, clean: Optional[bool] = None) -> TriMesh:
    """Reads a surface: OBJ, STL (ASCII or binary) or PLY (ASCII or binary), by extension.

    Real exports carry a few flaws that bound nothing; by default they are repaired, with a
    ``UserWarning`` saying what and how many: vertices at the same position are merged into
    the first of them (the triangles renumbered onto the merged vertices), and triangles that
    repeat a vertex, have zero area or duplicate another are dropped (both of a pair with the
    same vertices in opposite orientations). With ``strict=True`` such a triangle raises
    ``ValueError`` naming the file and the triangle (an STL's facet), and the vertices are kept
    as in the file. A malformed file (a bad number, an index out of range, a cut-off binary)
    raises ``ValueError`` naming the file and line either way. ``clean=True`` / ``clean=False``
    is the older spelling of ``strict=False`` / ``strict=True``.

    >>> import os, tempfile, warnings
    >>> path = os.path.join(tempfile.mkdtemp(), "tri.obj")
    >>> with open(path, "w") as f:
    ...     _ = f.write("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 0\nf 1 2 3\nf 4 2 3\n")
    >>> with warnings.catch_warnings(record=True) as seen:
    ...     warnings.simplefilter("always")
    ...     m = load(path)
    >>> len(m.vertices), len(m.triangles)
    (3, 1)
    >>> print(str(seen[0].message).split(": ", 1)[1])
    merged 1 repeated vertex, dropped 1 triangle (1 duplicate)
    """
    if clean is not None:
        strict = not clean
    if strict:
        return _native.mesh_load(os.fspath(path))
    mesh, note = _native.mesh_load_cleaned(os.fspath(path))
    if note:
        warnings.warn(f"{os.fspath(path)}: {note}", UserWarning, stacklevel=2)
    return mesh


def save(mesh: TriMesh, path: PathLike) -> None:
    """Writes a surface (OBJ)."""
    _native.mesh_save(mesh, os.fspath(path))


def load_tets(path: PathLike) -> TetMesh:
    """Reads a tet mesh: Gmsh ``.msh`` (2.2 or 4.1, ASCII or binary), TetGen ``.node``/``.ele``, VTK ``.vtu``."""
    return _native.mesh_load_tets(os.fspath(path))


def save_tets(mesh: TetMesh, path: PathLike) -> None:
    """Writes a tet mesh: ``.msh`` (Gmsh 4.1), ``.node`` (with ``.ele``), ``.vtu`` (ParaView, meshio)."""
    _native.mesh_save_tets(mesh, os.fspath(path))
