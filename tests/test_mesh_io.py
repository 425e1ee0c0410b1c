"""Mesh files through hooke.mesh, cross-checked with meshio (an independent reader and writer)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import hooke

meshio = pytest.importorskip("meshio")

SHARED = Path(os.environ.get("HOOKE_MESHES", "/nonexistent"))


@pytest.fixture(scope="module")
def tets() -> hooke.TetMesh:
    return hooke.mesh.tetrahedralize(hooke.mesh.sphere(0.5, 2), spacing=0.2, method="delaunay", seed=1)


@pytest.mark.parametrize("ext", [".vtu", ".msh", ".node"])
def test_tet_files_round_trip_bit_exactly(tmp_path: Path, tets: hooke.TetMesh, ext: str) -> None:
    path = tmp_path / f"t{ext}"
    hooke.mesh.save_tets(tets, path)
    back = hooke.mesh.load_tets(path)
    np.testing.assert_array_equal(back.vertices, tets.vertices)
    np.testing.assert_array_equal(back.tets, tets.tets)


@pytest.mark.parametrize("ext", [".vtu", ".msh"])
def test_meshio_reads_what_hooke_writes(tmp_path: Path, tets: hooke.TetMesh, ext: str) -> None:
    path = tmp_path / f"t{ext}"
    hooke.mesh.save_tets(tets, path)
    m = meshio.read(path)
    np.testing.assert_array_equal(m.points, tets.vertices)
    np.testing.assert_array_equal(m.cells_dict["tetra"], tets.tets)


@pytest.mark.parametrize(
    "ext, kwargs",
    [(".vtu", {}), (".vtu", {"binary": False}), (".msh", {"file_format": "gmsh22", "binary": False}),
     (".msh", {"file_format": "gmsh22", "binary": True}),
     (".msh", {"file_format": "gmsh", "binary": False}), (".msh", {"file_format": "gmsh", "binary": True})],
    ids=["vtu-binary", "vtu-ascii", "msh22", "msh22-binary", "msh41", "msh41-binary"],
)
def test_hooke_reads_what_meshio_writes(tmp_path: Path, tets: hooke.TetMesh, ext: str, kwargs: dict) -> None:
    path = tmp_path / f"m{ext}"
    meshio.write(path, meshio.Mesh(tets.vertices, [("tetra", tets.tets)]), **kwargs)
    back = hooke.mesh.load_tets(path)
    if kwargs.get("binary", True):
        np.testing.assert_array_equal(back.vertices, tets.vertices)
    else:  # meshio's ASCII .vtu keeps 12 significant digits
        np.testing.assert_allclose(back.vertices, tets.vertices, rtol=0, atol=1e-11)
    np.testing.assert_array_equal(back.tets, tets.tets)


def test_surfaces_round_trip_and_meshio_agrees(tmp_path: Path) -> None:
    s = hooke.mesh.torus(0.5, 0.2, 24, 12)
    path = tmp_path / "s.obj"
    hooke.mesh.save(s, path)
    back = hooke.mesh.load(path)
    np.testing.assert_array_equal(back.vertices, s.vertices)
    np.testing.assert_array_equal(back.triangles, s.triangles)
    for ext in (".stl", ".ply"):
        p = tmp_path / f"m{ext}"
        meshio.write(p, meshio.Mesh(s.vertices, [("triangle", s.triangles)]))
        m = hooke.mesh.load(p)
        assert len(m.triangles) == len(s.triangles)
        assert m.volume() == pytest.approx(s.volume(), rel=1e-6)  # STL stores float32


def test_bad_files_give_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        hooke.mesh.load(tmp_path / "nope.obj")
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    with pytest.raises(ValueError, match="bad.obj"):
        hooke.mesh.load(bad)
    node = tmp_path / "x.node"
    node.write_text("4 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 zero 0 1\n")
    (tmp_path / "x.ele").write_text("1 4 0\n1 1 2 3 4\n")
    with pytest.raises(ValueError, match=r"x\.node.*line 5"):
        hooke.mesh.load_tets(node)
    with pytest.raises(ValueError, match="extension"):
        hooke.mesh.load_tets(tmp_path / "x.xyz")


def test_binary_msh22_with_other_elements_and_a_cut_off_file(tmp_path: Path, tets: hooke.TetMesh) -> None:
    # triangles and lines beside the tets, physical tags, as meshio writes them (binary by default)
    tri = np.array([[0, 1, 2], [1, 2, 3]])
    mesh = meshio.Mesh(tets.vertices, [("line", np.array([[0, 1]])), ("triangle", tri), ("tetra", tets.tets)],
                       cell_data={"gmsh:physical": [np.array([7]), np.array([5, 5]), np.full(len(tets.tets), 3)],
                                  "gmsh:geometrical": [np.array([1]), np.array([2, 2]), np.full(len(tets.tets), 4)]})
    path = tmp_path / "m.msh"
    meshio.write(path, mesh, file_format="gmsh22")
    assert b"2.2 1 8" in path.read_bytes()[:40]
    back = hooke.mesh.load_tets(path)
    np.testing.assert_array_equal(back.vertices, tets.vertices)
    np.testing.assert_array_equal(back.tets, tets.tets)
    data = path.read_bytes()
    cut = tmp_path / "cut.msh"
    cut.write_bytes(data[: len(data) - 200])
    with pytest.raises(ValueError, match=r"cut\.msh.*byte"):
        hooke.mesh.load_tets(cut)


def test_degenerate_and_duplicate_triangles_are_dropped_by_default_and_refused_when_strict(tmp_path: Path) -> None:
    box = hooke.mesh.box((1.0, 1.0, 1.0))
    path = tmp_path / "box.obj"
    hooke.mesh.save(box, path)
    n = len(box.vertices)
    t0 = box.triangles[0] + 1
    lo = 1 + int(np.flatnonzero((box.vertices == -0.5).all(axis=1))[0])
    hi = 1 + int(np.flatnonzero(np.isclose(box.vertices, [0.5, -0.5, -0.5]).all(axis=1))[0])
    with open(path, "a") as f:
        f.write("v 0 -0.5 -0.5\n")  # the midpoint of the edge from vertex lo to vertex hi
        f.write(f"f {t0[0]} {t0[1]} {t0[2]}\n")  # a repeat of triangle 0 (Blender's Suzanne has one)
        f.write(f"f {t0[0]} {t0[0]} {t0[1]}\n")  # a repeated vertex
        f.write(f"f {lo} {n + 1} {hi}\n")  # collinear: zero area (the Ogre test model has four)
    with pytest.raises(ValueError, match=r"box\.obj.*triangle 12.*strict=True"):
        hooke.mesh.load(path, strict=True)
    with pytest.raises(ValueError, match=r"box\.obj.*triangle 12"):
        hooke.mesh.load(path, clean=False)  # the older spelling
    want = r"box\.obj: dropped 3 triangles \(1 with a repeated vertex, 1 of zero area, 1 duplicate\)"
    for kwargs in ({}, {"clean": True}):
        with pytest.warns(UserWarning, match=want):
            cleaned = hooke.mesh.load(path, **kwargs)
        np.testing.assert_array_equal(cleaned.triangles, box.triangles)
        assert len(cleaned.vertices) == n + 1  # no vertex repeats a position: all kept
        assert cleaned.volume() == pytest.approx(1.0, rel=1e-12)
    tets = hooke.mesh.tetrahedralize(cleaned, spacing=0.25)
    assert tets.volumes().sum() > 0.9
    # a clean file loads the same either way, without a warning
    hooke.mesh.save(box, tmp_path / "ok.obj")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = hooke.mesh.load(tmp_path / "ok.obj")
    np.testing.assert_array_equal(again.triangles, box.triangles)
    np.testing.assert_array_equal(again.vertices, box.vertices)
    # a file of nothing but bad triangles, or with an index out of range, still raises
    bad = tmp_path / "bad-only.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n")
    with pytest.raises(ValueError, match=r"bad-only\.obj.*no triangle is left"):
        hooke.mesh.load(bad)
    out = tmp_path / "out.obj"
    out.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n")
    with pytest.raises(ValueError, match=r"out\.obj.*out of range"):
        hooke.mesh.load(out)


def test_vertices_repeated_along_seams_are_merged_so_the_surface_closes(tmp_path: Path) -> None:
    # an export that writes each face's corners anew (as along texture seams): 4 vertices a face
    rng = np.random.default_rng(7)
    box = hooke.mesh.box((0.6, 0.4, 0.5))
    rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    verts = box.vertices @ rot.T + rng.normal(size=3)
    lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for t in box.triangles for (x, y, z) in verts[t]]
    lines += [f"f {3 * k + 1} {3 * k + 2} {3 * k + 3}" for k in range(len(box.triangles))]
    path = tmp_path / "split.obj"
    path.write_text("\n".join(lines) + "\n")
    repeats = 3 * len(box.triangles) - len(box.vertices)
    with pytest.warns(UserWarning, match=rf"split\.obj: merged {repeats} repeated vertices$"):
        m = hooke.mesh.load(path)
    assert len(m.vertices) == len(box.vertices)
    # the same closed surface: every edge shared by two triangles, the box's volume
    edges = np.sort(np.concatenate([m.triangles[:, [0, 1]], m.triangles[:, [1, 2]], m.triangles[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()
    assert m.volume() == pytest.approx(0.6 * 0.4 * 0.5, rel=1e-12)
    strict = hooke.mesh.load(path, strict=True)  # nothing to refuse: the vertices as in the file
    assert len(strict.vertices) == 3 * len(box.triangles)


@pytest.mark.skipif(not SHARED.is_dir(), reason="HOOKE_MESHES (a folder of real test surfaces) is not set")
@pytest.mark.parametrize("name, spacing", [("spot.obj", 0.05), ("stanford-bunny.obj", 0.006)])
@pytest.mark.parametrize("method", ["bcc", "delaunay"])
def test_real_surfaces_tetrahedralise_and_embed(name: str, spacing: float, method: str) -> None:
    surf = hooke.mesh.load(SHARED / name)
    tets = hooke.mesh.tetrahedralize(surf, spacing=spacing, method=method, seed=0)
    assert tets.quality()["inverted"] == 0
    used = np.unique(surf.triangles)  # the scan also has vertices that no triangle uses
    emb = hooke.mesh.embed(surf.vertices[used], tets)
    assert len(emb.outside) == 0
    assert emb.weights.min() >= -1e-10
    np.testing.assert_allclose(emb.apply(tets.vertices), surf.vertices[used], atol=1e-10)
    # the scan's volume is ill-defined (holes); the closed cow's is exact
    if surf.is_closed():
        assert 0.99 * surf.volume() <= tets.volume() <= surf.volume() + surf.area() * 2.5 * spacing
