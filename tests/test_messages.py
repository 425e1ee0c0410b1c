"""Issue 20, item 11: each unclear message of the issue, now naming the argument, index or file."""

import math
import threading

import numpy as np
import pytest

import hooke
from hooke.scene_file import load_scene


def test_negative_counts_name_the_argument() -> None:
    with pytest.raises(ValueError, match=r"rows must be a non-negative integer in range, got -1"):
        hooke.ModelBuilder().add_cloth(rows=-1)
    with pytest.raises(ValueError, match=r"subdivisions must be a non-negative integer in range, got -2"):
        hooke.mesh.sphere(subdivisions=-2)
    with pytest.raises(ValueError, match=r"seed must be a non-negative integer in range, got -3"):
        hooke.mesh.tetrahedralize(hooke.mesh.box(), 0.5, seed=-3)


def test_a_huge_segment_count_names_segments() -> None:
    b = hooke.ModelBuilder()
    with pytest.raises((MemoryError, ValueError), match=r"segments"):
        b.add_rope((0, 0, 0), (1, 0, 0), segments=2**64 - 1)
    with pytest.raises((MemoryError, ValueError), match=r"segments"):
        b.add_rope((0, 0, 0), (1, 0, 0), segments=2**63 - 1)
    assert b.particle_count == 0


def test_a_subnormal_mass_is_refused_at_the_builder() -> None:
    b = hooke.ModelBuilder()
    b.add_particle((0, 0, 0))
    with pytest.raises(ValueError, match=r"particle 1: mass must be >= 1e-300.*got 1e-320"):
        b.add_particle((1, 0, 0), mass=1e-320)
    with pytest.raises(ValueError, match=r"particle 2: mass must be >= 1e-300"):
        b.add_particles([[0, 1, 0], [0, 2, 0]], masses=[1.0, 1e-310])
    b.add_particle((1, 0, 0), mass=1e-300)  # the smallest accepted
    assert b.particle_count == 2


def test_numpy_scalars_are_numbers() -> None:
    b = hooke.ModelBuilder()
    b.add_particle((0, 0, 0), mass=np.float32(2.0))
    sim = hooke.Simulation(b.build(), dt=np.float64(1e-3))
    sim.run(seconds=np.float32(0.01), progress=False)
    assert sim.steps == 10


def test_a_uint64_index_beyond_int64_is_out_of_range_not_negative() -> None:
    b = hooke.ModelBuilder()
    b.add_particle((0, 0, 0)); b.add_particle((1, 0, 0))
    big = np.array([2**63], dtype=np.uint64)
    with pytest.raises(IndexError, match=r"index 9223372036854775808 is out of range"):
        b.fix(big)
    with pytest.raises(IndexError, match=r"index 9223372036854775808 is out of range"):
        b.add_springs(np.array([[0, 2**63]], dtype=np.uint64))
    with pytest.raises(IndexError, match=r"index 9223372036854775808 is out of range"):
        b.add_spring(np.uint64(2**63), 0)
    with pytest.raises(IndexError, match=r"index 18446744073709551616 is out of range \(beyond int64\)"):
        b.fix([0, 2**64 - 1])  # numpy makes this list float64


def test_huge_coordinates_and_needles_are_named_as_such() -> None:
    box = hooke.mesh.box()
    with pytest.raises(ValueError, match=r"vertex 0: coordinates must be at most 1e100 in magnitude"):
        hooke.TriMesh(box.vertices * 1e200, box.triangles)
    with pytest.raises(ValueError, match=r"vertex \d+: coordinates must be at most 1e100"):
        hooke.TetMesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]) * 1e200, [[0, 1, 2, 3]])
    # a needle: three corners within 1e-3 of each other, the fourth 1e7 away
    needle = [[0, 0, 0], [1e-3, 0, 0], [0, 1e-3, 0], [0, 0, 1e7]]
    with pytest.raises(ValueError, match=r"tet 0: is a sliver or needle \(too poor in quality\)"):
        hooke.TetMesh(needle, [[0, 1, 2, 3]])
    # exactly flat stays "degenerate"
    with pytest.raises(ValueError, match=r"tet 0: is degenerate"):
        hooke.TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2, 3]])


@pytest.mark.parametrize("solver", ["cholesky", "cg"])
def test_huge_positions_under_implicit_euler_are_named(solver: str) -> None:
    b = hooke.ModelBuilder()
    a = b.add_particle((1e200, 0, 0)); c = b.add_particle((0, 0, 0))
    with pytest.raises(ValueError, match=r"spring 0: the rest length .* overflows: particles 0 and 1 are too far apart"):
        b.add_spring(a, c, stiffness=100.0)
    b.add_spring(a, c, stiffness=100.0, rest_length=1.0)
    sim = hooke.Simulation(b.build(), integrator=hooke.ImplicitEuler(solver=solver), dt=1e-3)
    with pytest.raises(hooke.SolverError, match=r"particle 0's position \[1e200, 0e0, 0e0\] m is too large") as info:
        sim.step()
    assert "compressed springs" not in str(info.value)
    np.testing.assert_array_equal(sim.positions[0], [1e200, 0, 0])  # the state is kept


def test_scene_type_errors_name_the_file_and_the_key(tmp_path) -> None:
    path = tmp_path / "scene.toml"
    path.write_text('[simulation]\ndt = 1e-3\nseconds = 0.1\n[model]\ngravity = [0.0, "down", 0.0]\n')
    with pytest.raises(ValueError, match=r"scene\.toml.*\[model\].*gravity.*3 numbers.*'down'"):
        load_scene(path)
    path.write_text('[simulation]\ndt = "fast"\n')
    with pytest.raises(ValueError, match=r"scene\.toml.*dt must be a number, got 'fast'"):
        load_scene(path)
    path.write_text('[simulation]\ndt = 1e-3\n[simulation.integrator]\nname = "implicit_euler"\ntolerance = "tight"\n')
    with pytest.raises(ValueError, match=r"scene\.toml: \[simulation\]\.integrator: tolerance: .*'tight'"):
        load_scene(path)
    path.write_text('[[soft_body]]\nsurface = {shape = "sphere", radius = "big"}\nspacing = 0.2\n')
    with pytest.raises(ValueError, match=r"scene\.toml: \[\[soft_body\]\] #1: surface \(sphere\): radius must be a number, got 'big'"):
        load_scene(path)
    path.write_text('[[soft_body]]\nmesh = "nope.obj"\nspacing = 0.1\n')
    with pytest.raises(FileNotFoundError, match=r"nope\.obj"):
        load_scene(path)


def test_two_threads_stepping_one_simulation_take_turns() -> None:
    """Two threads stepping one simulation serialise (chunk by chunk); no step is lost and none
    raises pyo3's "Already borrowed"."""
    b = hooke.ModelBuilder()
    for k in range(200):
        b.add_particle((k, 0, 0))
    b.add_springs([[k, k + 1] for k in range(199)])
    sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-4)
    workers = [threading.Thread(target=lambda: sim.step(30_000)) for _ in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert sim.steps == 60_000


def test_out_of_range_counts_are_value_errors_naming_the_argument() -> None:
    with pytest.raises(ValueError, match=r"divisions must be a non-negative integer in range, got -1"):
        hooke.mesh.tet_box((1, 1, 1), divisions=(-1, 1, 1))
    with pytest.raises(ValueError, match=r"divisions must be a non-negative integer in range, got 1180591620717411303424"):
        hooke.mesh.tet_box((1, 1, 1), divisions=(2**70, 1, 1))
    # floats are not counts (benches/fuzz_args.py: 1e300 and inf were bare OverflowErrors, 2.5 became 2)
    for bad in (2.5, 1e300, math.inf):
        with pytest.raises(TypeError, match=r"tet_box: divisions must be three integers"):
            hooke.mesh.tet_box((1, 1, 1), divisions=(bad, 1, 1))
    b = hooke.ModelBuilder()
    b.add_particle((0, 0, 0))
    sim = hooke.Simulation(b.build())
    with pytest.raises(ValueError, match=r"seconds=1180591620717411303424 is 1\.181e\+24 steps"):
        sim.run(seconds=2**70, progress=False)


def test_indices_and_counts_beyond_int64_name_the_argument() -> None:
    # benches/fuzz_args.py found these as bare OverflowErrors
    b = hooke.ModelBuilder()
    b.add_cloth(rows=3, cols=3)
    sim = hooke.Simulation(b.build(), integrator="implicit_euler", dt=1 / 60)
    for big in (2**63, 2**70, -(2**70)):
        with pytest.raises(ValueError, match=r"particle (index )?-?\d+ (is )?(negative|out of range)"):
            sim.pin(big)
        with pytest.raises(ValueError, match=r"particle (index )?-?\d+ (is )?(negative|out of range)"):
            sim.unpin(big)
        with pytest.raises(ValueError, match=r"drag particle (index )?-?\d+ (is )?(negative|out of range)"):
            sim.set_drag([big], [1.0], (0, 0, 0))
        with pytest.raises(ValueError, match=r"body (index )?-?\d+ (is )?(negative|out of range)"):
            sim.set_spring_params(stiffness=10.0, body=big)
        with pytest.raises(ValueError, match=r"max_iterations must be a non-negative integer in range"):
            hooke.ImplicitEuler(max_iterations=big)
        with pytest.raises(ValueError, match=r"iterations must be a non-negative integer in range"):
            hooke.ProjectiveDynamics(iterations=big)
        with pytest.raises(ValueError, match=r"constraint_iterations must be a non-negative integer in range"):
            hooke.Verlet(constraint_iterations=big)


def test_an_overflowing_implicit_system_says_so() -> None:
    b = hooke.ModelBuilder()
    b.add_cloth(rows=3, cols=3)
    sim = hooke.Simulation(b.build(), integrator="implicit_euler", dt=1 / 60)
    sim.set_spring_params(stiffness=1e300)
    with pytest.raises(hooke.SolverError, match=r"the implicit Euler system overflows"):
        sim.step(2)
