"""Per-frame export of recordings (``Recording.export``, ``hooke export``): every file read back
with meshio, points as recorded, velocities as central differences, the ``.pvd`` series."""

import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import hooke
from hooke import mesh
from hooke.cli import main

meshio = pytest.importorskip("meshio")


def scene():
    """A cloth (triangles), a rope (lone points), a soft box (its tets and boundary) and a soft
    ball with an embedded surface."""
    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=4, cols=5, mass=0.2, stiffness=300.0, damping=0.05)
    b.fix(cloth.particles[[0, 4]])
    b.add_rope((0, 1.5, 0), (1, 1.5, 0), segments=3)
    b.add_soft_body(mesh.translated(mesh.tet_box((0.3, 0.3, 0.3), (2, 2, 2)), (0, 0.5, 0)), density=300.0,
                    stiffness=2e3, damping=1.0)
    ball_surface = mesh.translated(mesh.sphere(0.12, 1), (0.6, 0.5, 0))
    ball = mesh.tetrahedralize(ball_surface, spacing=0.08)
    b.add_soft_body(ball, density=300.0, stiffness=2e3, damping=1.0, surface=ball_surface)
    b.add_plane(point=(0, 0, 0), normal=(0, 1, 0))
    return b.build()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    sim = hooke.Simulation(scene(), integrator="symplectic_euler", dt=2e-4)
    with hooke.Recorder(path, sim, every=20) as rec:
        sim.run(seconds=0.02, recorder=rec, progress=False)
    return path, hooke.read_recording(path)


def expected_surface(r):
    """Points (T, P, 3), triangles, lone-point count and a body per cell, by hand."""
    frames = len(r.times)
    parts, tris, lone, offset = [], [], 0, 0
    lone_body, tri_body = [], []
    for b, body in enumerate(r.model_info["bodies"]):
        x = np.array([r.surface(b, f)[0] for f in range(frames)])
        t = r.surface(b)[1]
        if len(t):
            tris.append(t + offset)
            tri_body += [b] * len(t)
        else:
            lone += x.shape[1]
            lone_body += [b] * x.shape[1]
        parts.append(x)
        offset += x.shape[1]
    return np.concatenate(parts, axis=1), np.concatenate(tris), lone, lone_body + tri_body


def central(x, t):
    v = np.empty_like(x)
    for i in range(len(t)):
        a, b = max(i - 1, 0), min(i + 1, len(t) - 1)
        v[i] = (x[b] - x[a]) / (t[b] - t[a])
    return v


def read_pvd(path):
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def cells_of(m, kind):
    return np.concatenate([c.data for c in m.cells if c.type == kind] or [np.zeros((0, 1), int)])


@pytest.mark.parametrize("fmt", ["obj", "ply", "vtu"])
def test_each_frame_reads_back_with_the_recorded_surface(recorded, tmp_path, fmt):
    _, r = recorded
    assert len(r.times) >= 4
    written = r.export(tmp_path, format=fmt, progress=False)
    assert written == [os.path.join(str(tmp_path), "surface.pvd")]
    points, tris, lone, body = expected_surface(r)
    series = read_pvd(written[0])
    assert [t for t, _ in series] == [float(t) for t in r.times]
    assert [f for _, f in series] == [f"surface_{i:06d}.{fmt}" for i in range(len(r.times))]
    velocity = central(points, r.times)
    for i, (_, name) in enumerate(series):
        m = meshio.read(tmp_path / name)
        assert m.points.tobytes() == points[i].tobytes()  # every format keeps the f64 bits
        np.testing.assert_array_equal(cells_of(m, "triangle"), tris)
        if fmt == "vtu":
            assert len(cells_of(m, "vertex")) == lone
            np.testing.assert_array_equal(np.concatenate(m.cell_data["body"]), body)
            np.testing.assert_allclose(m.point_data["velocity"], velocity[i], rtol=1e-12, atol=1e-12)
    if fmt == "obj":
        text = (tmp_path / series[0][1]).read_text()
        assert text.count("\np ") == lone


def test_tets_carry_velocity_as_point_data(recorded, tmp_path):
    _, r = recorded
    written = r.export(tmp_path, tets=True, progress=False)
    assert [os.path.basename(p) for p in written] == ["surface.pvd", "tets.pvd"]
    bodies = [b for b in r.model_info["bodies"] if b.get("tets")]
    assert len(bodies) == 2
    x = np.concatenate([r.positions[:, b["particles"]] for b in bodies], axis=1)
    offsets = np.cumsum([0] + [len(b["particles"]) for b in bodies])
    tets = np.concatenate([np.asarray(b["tets"]) + o for b, o in zip(bodies, offsets)])
    series = read_pvd(written[1])
    assert [t for t, _ in series] == [float(t) for t in r.times]
    v = central(x, r.times)
    for i, (_, name) in enumerate(series):
        assert name == f"tets_{i:06d}.vtu"
        m = meshio.read(tmp_path / name)
        assert m.points.tobytes() == x[i].tobytes()
        np.testing.assert_array_equal(cells_of(m, "tetra"), tets)
        np.testing.assert_allclose(m.point_data["velocity"], v[i], rtol=1e-12, atol=1e-12)
    # one-sided at the ends, central inside
    np.testing.assert_allclose(v[0], (x[1] - x[0]) / (r.times[1] - r.times[0]))
    np.testing.assert_allclose(v[2], (x[3] - x[1]) / (r.times[3] - r.times[1]))


def test_the_cli_exports_and_reports(recorded, tmp_path, capsys):
    path, r = recorded
    out = tmp_path / "frames"
    assert main(["export", str(path), "-o", str(out), "--format", "ply", "-q"]) == 0
    assert f"wrote {len(r.times)} frames" in capsys.readouterr().out
    assert sorted(os.listdir(out)) == ["surface.pvd"] + [f"surface_{i:06d}.ply" for i in range(len(r.times))]
    assert main(["export", str(path), "-o", str(tmp_path / "t"), "--tets", "-q"]) == 0
    assert (tmp_path / "t" / "tets.pvd").exists()


def test_bad_input_is_a_clear_error(recorded, tmp_path, capsys):
    path, r = recorded
    with pytest.raises(ValueError, match="unknown export format 'stl'; expected one of: obj, ply, vtu"):
        r.export(tmp_path / "a", format="stl")
    with pytest.raises(ValueError, match="tets=True needs format='vtu': obj files hold no tetrahedra"):
        r.export(tmp_path / "a", format="obj", tets=True)
    assert not (tmp_path / "a").exists()  # nothing written before the check
    assert main(["export", str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "b")]) == 2
    assert "hooke export: error:" in capsys.readouterr().err
    assert main(["export", str(path), "-o", str(tmp_path / "b"), "--format", "obj", "--tets"]) == 2
    assert "obj files hold no tetrahedra" in capsys.readouterr().err
    b = hooke.ModelBuilder()
    b.add_cloth(rows=2, cols=2)
    sim = hooke.Simulation(b.build(), dt=1e-3)
    with hooke.Recorder(tmp_path / "c.mcap", sim) as rec:
        sim.step(3)
    with pytest.raises(ValueError, match="the recording has no body with tets"):
        hooke.read_recording(tmp_path / "c.mcap").export(tmp_path / "c", tets=True)


def test_free_particles_are_lone_points_of_no_body(tmp_path):
    b = hooke.ModelBuilder()
    b.add_particles([[0, 0, 0], [1, 0, 0]], masses=1.0)
    sim = hooke.Simulation(b.build(), dt=1e-3)
    with hooke.Recorder(tmp_path / "p.mcap", sim) as rec:
        sim.step(2)
    r = hooke.read_recording(tmp_path / "p.mcap")
    r.export(tmp_path, progress=False)
    m = meshio.read(tmp_path / "surface_000001.vtu")
    assert m.points.tobytes() == r.positions[1].tobytes()
    np.testing.assert_array_equal(np.concatenate(m.cell_data["body"]), [-1, -1])
    np.testing.assert_allclose(m.point_data["velocity"], (r.positions[1] - r.positions[0]) / (r.times[1] - r.times[0]))
