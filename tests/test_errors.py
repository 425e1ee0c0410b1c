"""Every validation path raises a clear Python exception naming the bad value and index."""

import warnings

import numpy as np
import pytest

import hooke


def builder2():
    b = hooke.ModelBuilder()
    b.add_particle((0, 0, 0)); b.add_particle((1, 0, 0))
    return b


@pytest.mark.parametrize(
    "call, exc, match",
    [
        (lambda b: b.add_particle((0, 0, 0), mass=0.0), ValueError, r"particle 2: mass must be finite and > 0, got 0"),
        (lambda b: b.add_particle((0, 0, 0), mass=-1.0), ValueError, r"particle 2: mass"),
        (lambda b: b.add_particle((np.nan, 0, 0)), ValueError, r"particle 2: position must be finite"),
        (lambda b: b.add_particle((0, 0, 0), velocity=(0, np.inf, 0)), ValueError, r"particle 2: velocity must be finite"),
        (lambda b: b.add_particle((0, 0)), ValueError, r"position must have shape \(3,\), got \[2\]"),
        (lambda b: b.add_particles(np.zeros((4, 2))), ValueError, r"positions must have shape \(N, 3\)"),
        (lambda b: b.add_particles(np.zeros((2, 3)), masses=[1, 2, 3]), ValueError, r"masses must be a scalar or have shape \(2,\)"),
        (lambda b: b.add_particles(np.zeros((2, 3)), masses=[1, -2]), ValueError, r"particle 3: mass"),
        (lambda b: b.add_spring(0, 7), IndexError, r"particle index 7 is out of range \(there are 2\)"),
        (lambda b: b.add_spring(0, 7), ValueError, r"particle index 7 is out of range"),
        (lambda b: b.add_spring(-1, 0), IndexError, r"particle index -1 is negative"),
        (lambda b: b.add_spring(1, 1), ValueError, r"spring 0: both ends are particle 1"),
        (lambda b: b.add_spring(0, 1, stiffness=-5.0), ValueError, r"spring 0: stiffness must be >= 0, got -5"),
        (lambda b: b.add_spring(0, 1, damping=np.nan), ValueError, r"spring 0: damping must be finite, got NaN"),
        (lambda b: b.add_spring(0, 1, rest_length=-1.0), ValueError, r"spring 0: rest length must be >= 0"),
        (lambda b: b.add_springs([[0, 1, 1]]), ValueError, r"pairs must have shape \(N, 2\)"),
        (lambda b: b.add_springs([[0, 1], [0, 9]]), IndexError, r"particle index 9"),
        (lambda b: b.add_springs([[0, 1], [1, 0]], stiffness=[1.0, -1.0]), ValueError, r"spring 1: stiffness"),
        (lambda b: b.fix([0, 5]), IndexError, r"particle index 5 is out of range"),
        (lambda b: b.add_distance_constraint(0, 1, kind="rigid"), ValueError, r"unknown constraint kind \"rigid\""),
        (lambda b: b.add_distance_constraint(0, 1, length=-1), ValueError, r"constraint 0: length must be >= 0"),
        (lambda b: b.add_plane(normal=(0, 0, 0)), ValueError, r"obstacle 0: normal must be non-zero"),
        (lambda b: b.add_sphere(radius=-1), ValueError, r"obstacle 0: radius must be finite and > 0"),
        (lambda b: b.add_sphere(stiffness=np.nan), ValueError, r"obstacle 0: stiffness must be finite"),
        (lambda b: b.add_cloth(rows=1, cols=4), ValueError, r"rows and cols must be >= 2"),
        (lambda b: b.add_cloth(size=(1.0, 0.0)), ValueError, r"size must be finite and > 0"),
        (lambda b: b.add_rope((0, 0, 0), (1, 0, 0), segments=0), ValueError, r"segments must be >= 1"),
        (lambda b: b.add_anchor(0, stiffness=-1.0), ValueError, r"anchor 0: stiffness must be >= 0"),
    ],
)
def test_builder_validation(call, exc, match):
    b = builder2()
    with pytest.raises(exc, match=match):
        call(b)


def test_failed_batch_leaves_builder_unchanged():
    b = builder2()
    with pytest.raises(ValueError):
        b.add_springs([[0, 1], [1, 1]])
    with pytest.raises(ValueError):
        b.add_particles([[0, 0, 0], [np.nan, 0, 0]])
    assert (b.spring_count, b.particle_count) == (0, 2)


def test_constructor_validation():
    with pytest.raises(ValueError, match=r"unknown spring law \"cubic\""):
        hooke.ModelBuilder(spring_law="cubic")
    with pytest.raises(ValueError, match=r"gravity must be finite"):
        hooke.ModelBuilder(gravity=(0, np.nan, 0))
    with pytest.raises(ValueError, match=r"gravity must have shape \(3,\)"):
        hooke.ModelBuilder(gravity=(0, 1))
    with pytest.raises(ValueError, match=r"spring 0: rest length must be > 0 under the strain law"):
        b = hooke.ModelBuilder(spring_law="strain")
        b.add_particle((0, 0, 0)); b.add_particle((0, 0, 0))
        b.add_spring(0, 1)


def test_simulation_validation():
    m = builder2().build()
    with pytest.raises(ValueError, match=r"unknown integrator \"leapfrog\"; expected one of: euler"):
        hooke.Simulation(m, integrator="leapfrog")
    with pytest.raises(TypeError, match=r"integrator must be a name"):
        hooke.Simulation(m, integrator=3)
    for dt in (0.0, -1e-3, np.nan, np.inf):
        with pytest.raises(ValueError, match=r"invalid dt: must be finite and > 0"):
            hooke.Simulation(m, dt=dt)
    sim = hooke.Simulation(m, dt=1e-3)
    with pytest.raises(ValueError, match=r"invalid dt"):
        sim.dt = 0.0
    with pytest.raises(ValueError, match=r"positions: expected 2 rows, got 3"):
        sim.set_positions(np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"particle 1: velocities must be finite"):
        sim.set_velocities([[0, 0, 0], [0, np.nan, 0]])
    with pytest.raises(ValueError, match=r"positions must have shape \(N, 3\)"):
        sim.set_positions(np.zeros(6))
    with pytest.raises(ValueError, match=r"seconds must be finite and >= 0"):
        sim.run(seconds=-1.0)
    with pytest.raises(ValueError, match=r"unknown projection \"rattle\"; expected one of: seed, shake"):
        hooke.Verlet(projection="rattle")
    with pytest.raises(ValueError, match=r"constraint_iterations: must be >= 1"):
        hooke.Simulation(m, integrator=hooke.Verlet(constraint_iterations=0))


def test_constraints_need_verlet():
    b = builder2()
    b.add_distance_constraint(0, 1)
    m = b.build()
    with pytest.raises(ValueError, match=r"1 distance constraint\(s\), which only the \"verlet\" integrator projects"):
        hooke.Simulation(m, integrator="rk4")
    hooke.Simulation(m, integrator="verlet")


def test_divergence_keeps_the_last_finite_state(spring_pair):
    m = spring_pair(k=1e6, m=0.01)
    with pytest.warns(RuntimeWarning, match=r"exceeds the estimated critical time step"):
        sim = hooke.Simulation(m, integrator="euler", dt=1e-2)
    assert issubclass(hooke.DivergenceError, ArithmeticError)
    # reported while still finite (the kinetic energy breaks its budget), naming the free end
    with pytest.raises(hooke.DivergenceError, match=r"diverged at step \d+ .*particle 1 moves at .* kinetic energy"):
        sim.step(10_000)
    assert sim.steps < 10
    x, v = sim.positions, sim.velocities
    assert np.isfinite(x).all() and np.isfinite(v).all()
    n = sim.steps
    with pytest.raises(hooke.DivergenceError, match=rf"step {n + 1}"):
        sim.step()
    np.testing.assert_array_equal(sim.positions, x)


def test_no_warning_below_critical_dt(spring_pair):
    m = spring_pair(k=100.0, m=1.0)
    sim = hooke.Simulation(m, integrator="symplectic_euler", dt=1e-3)
    assert sim.critical_dt() == pytest.approx(2 * np.sqrt(1.0 / 100.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hooke.Simulation(m, integrator="symplectic_euler", dt=0.19)
        hooke.Simulation(m, integrator="rk4", dt=0.27)  # RK4 is stable up to 2 sqrt(2) / w
    with pytest.warns(RuntimeWarning):
        hooke.Simulation(m, integrator="rk4", dt=0.29)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: hooke.ImplicitEuler(max_iterations=-5), "max_iterations"),
        (lambda: hooke.ImplicitEuler(newton_iterations=-1), "newton_iterations"),
        (lambda: hooke.Verlet(constraint_iterations=-1), "constraint_iterations"),
    ],
)
def test_negative_counts_raise_value_errors_naming_the_argument(call, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        call()


def test_a_negative_step_count_is_a_value_error() -> None:
    b = hooke.ModelBuilder()
    b.add_particle((0.0, 0.0, 0.0))
    sim = hooke.Simulation(b.build())
    with pytest.raises(ValueError, match="steps"):
        sim.step(-1)
    assert sim.steps == 0


def test_the_divergence_error_names_the_same_critical_step_as_the_warning() -> None:
    # rk4 stays stable sqrt(2) times further than symplectic Euler: the warning at construction
    # and the error at divergence both give rk4's bound
    import re

    b = hooke.ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.add_particle((0.0, 0.0, 0.0))
    b.add_particle((1.0, 0.0, 0.0), velocity=(1.0, 0.0, 0.0))
    b.add_spring(0, 1, stiffness=1e4, damping=0.0, rest_length=0.5)
    model = b.build()
    with pytest.warns(RuntimeWarning) as caught:
        sim = hooke.Simulation(model, integrator="rk4", dt=0.05)
    warned = float(re.search(r"critical time step ([0-9.e+-]+) s", str(caught[0].message)).group(1))
    assert warned == pytest.approx(np.sqrt(2) * sim.critical_dt(), rel=1e-3)
    with pytest.raises(hooke.DivergenceError) as err:
        sim.step(10_000)
    said = float(re.search(r"critical dt of ([0-9.e+-]+) s", str(err.value)).group(1))
    assert said == pytest.approx(warned, rel=1e-3)


def test_fractional_or_non_numeric_indices_are_refused_not_truncated() -> None:
    b = hooke.ModelBuilder()
    b.add_particles([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    for bad in ([[0.5, 1.9]], [[0.0, np.inf]], [["a", "b"]], [[True, False]]):
        with pytest.raises(TypeError, match="integers"):
            b.add_springs(bad)
    with pytest.raises(TypeError, match="integers"):
        b.fix([0.9])
    with pytest.raises(TypeError, match="integers"):
        hooke.TetMesh(np.eye(4, 3), [[0, 1, 2, 3.5]])
    b.add_springs([[0.0, 1.0]])  # whole floats are indices
    b.add_springs(np.array([[1, 2]], dtype=np.int32))
    b.fix([])
    model = b.build()
    np.testing.assert_array_equal(model.springs, [[0, 1], [1, 2]])
    assert not model.fixed.any()


@pytest.mark.parametrize("make", [
    lambda: hooke.ModelBuilder().add_cloth(rows=40000, cols=40000),
    lambda: hooke.ModelBuilder().add_rope((0, 0, 0), (1, 0, 0), segments=10**9),
    lambda: hooke.mesh.torus(0.5, 0.2, 10**6, 10**6),
    lambda: hooke.mesh.capsule(0.25, 0.5, 10**6, 10**6),
], ids=["cloth", "rope", "torus", "capsule"])
def test_requests_larger_than_memory_raise_memoryerror_naming_them(make):
    with pytest.raises(MemoryError, match=r"not enough memory for a (cloth|rope|torus|capsule) .*bytes"):
        make()


def test_a_rope_of_2_to_the_62_segments_is_refused_without_a_panic():
    with pytest.raises(ValueError, match="too many"):
        hooke.ModelBuilder().add_rope((0, 0, 0), (1, 0, 0), segments=2**62)


def test_a_builder_that_refused_a_request_still_works():
    b = hooke.ModelBuilder()
    with pytest.raises(MemoryError):
        b.add_cloth(rows=40000, cols=40000)
    rope = b.add_rope((0, 0, 0), (1, 0, 0), segments=3)
    assert len(rope.particles) == 4 and b.build().particle_count == 4


def _available_bytes():
    try:
        with open("/proc/meminfo") as f:
            fields = dict(line.split(":", 1) for line in f)
        return sum(int(fields[k].split()[0]) * 1024 for k in ("MemAvailable", "SwapFree") if k in fields)
    except (OSError, ValueError, KeyError):
        return None


@pytest.mark.skipif(not (_available_bytes() or 1e12) < 2.5e10, reason="this machine could hold the system")
def test_an_implicit_system_larger_than_memory_raises_memoryerror():
    b = hooke.ModelBuilder()
    b.add_cloth(rows=1500, cols=1500)  # 2.25e6 particles, 1.35e7 springs: about 26 GB of system
    with pytest.raises(MemoryError, match="the implicit Euler system of 2250000 particles"):
        hooke.Simulation(b.build(), integrator="implicit_euler", dt=1 / 60)


@pytest.mark.parametrize("call, name", [
    (lambda: hooke.ModelBuilder().add_cloth(rows=-2, cols=4), "rows"),
    (lambda: hooke.ModelBuilder().add_cloth(rows=4, cols=-1), "cols"),
    (lambda: hooke.ModelBuilder().add_rope((0, 0, 0), (1, 0, 0), segments=-3), "segments"),
    (lambda: hooke.mesh.sphere(0.5, subdivisions=-1), "subdivisions"),
    (lambda: hooke.mesh.torus(0.5, 0.2, segments=-4), "segments"),
    (lambda: hooke.mesh.capsule(0.25, 0.5, rings=-1), "rings"),
    (lambda: hooke.mesh.tetrahedralize(hooke.mesh.box((1, 1, 1)), spacing=0.25, seed=-1), "seed"),
])
def test_negative_counts_raise_valueerror_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=rf"{name} must be a non-negative integer"):
        call()


def test_run_takes_any_real_number_of_seconds():
    b = hooke.ModelBuilder()
    b.add_rope((0, 1, 0), (1, 1, 0), segments=3)
    sim = hooke.Simulation(b.build(), integrator="verlet", dt=1e-3)
    sim.run(np.float32(0.01), progress=False)
    assert sim.steps == 10
    for bad in (True, "1", float("nan"), -1.0):
        with pytest.raises(ValueError, match="seconds must be finite"):
            sim.run(bad, progress=False)


@pytest.mark.skipif(not (_available_bytes() or 1e12) < 3e10, reason="this machine could hold the lattice")
def test_tetrahedralize_refuses_a_lattice_larger_than_memory_before_it_starts():
    # 364^3 = 4.8e7 lattice cells, under MAX_CELLS but about 34 GB of lattice, tets and copies
    with pytest.raises(MemoryError, match=r"tetrahedralising at spacing 0.0027.*lattice cells"):
        hooke.mesh.tetrahedralize(hooke.mesh.box((1, 1, 1)), spacing=1 / 364)


def test_a_panic_in_native_code_is_an_internal_error_that_except_exception_catches():
    assert issubclass(hooke.InternalError, Exception)
    try:
        hooke._native._panic_for_tests()
    except Exception as e:  # a PanicException (BaseException) would escape this
        assert isinstance(e, hooke.InternalError) and "deliberate panic" in str(e), e
    else:
        raise AssertionError("no exception")
