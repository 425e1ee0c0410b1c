"""Mesh files through hooke.mesh, cross-checked with meshio (an independent reader and writer)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hooke

meshio = pytest.importorskip("meshio")

SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"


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


def test_degenerate_and_duplicate_triangles_are_refused_or_cleaned(tmp_path: Path) -> None:
    box = hooke.mesh.box((1.0, 1.0, 1.0))
    path = tmp_path / "box.obj"
    hooke.mesh.save(box, path)
    n = len(box.vertices)
    t0 = box.triangles[0] + 1
    with open(path, "a") as f:
        f.write("v 0.5 -0.5 -0.5\n")  # the midpoint of an edge from (-0.5, -0.5, -0.5)
        f.write(f"f {t0[0]} {t0[1]} {t0[2]}\n")  # a repeat of triangle 0
        f.write(f"f {t0[0]} {t0[0]} {t0[1]}\n")  # a repeated vertex
        corner = 1 + int(np.flatnonzero((box.vertices == -0.5).all(axis=1))[0])
        other = 1 + int(np.flatnonzero(np.isclose(box.vertices, [0.5, -0.5, -0.5]).all(axis=1))[0])
        f.write(f"f {corner} {n + 1} {other}\n")  # collinear: zero area
    with pytest.raises(ValueError, match=r"box\.obj.*triangle 12.*clean=True"):
        hooke.mesh.load(path)
    with pytest.warns(UserWarning, match=r"dropped 3 triangles \(1 with a repeated vertex, 1 of zero area, 1 duplicate\)"):
        cleaned = hooke.mesh.load(path, clean=True)
    np.testing.assert_array_equal(cleaned.triangles, box.triangles)
    assert len(cleaned.vertices) == n + 1  # vertices are kept
    assert cleaned.volume() == pytest.approx(1.0, rel=1e-12)
    tets = hooke.mesh.tetrahedralize(cleaned, spacing=0.25)
    assert tets.volumes().sum() > 0.9
    # a clean file loads the same either way, without a warning
    hooke.mesh.save(box, tmp_path / "ok.obj")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = hooke.mesh.load(tmp_path / "ok.obj", clean=True)
    np.testing.assert_array_equal(again.triangles, box.triangles)


@pytest.mark.skipif(not SHARED.is_dir(), reason=f"{SHARED} (the shared test meshes) is not here")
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
