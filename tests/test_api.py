"""The Python surface of API.md: builders, model properties, simulation accessors."""

import numpy as np
import pytest

import hooke


def test_builder_indices_and_model_arrays():
    b = hooke.ModelBuilder(gravity=[0, -9.81, 0])
    p = b.add_particle(position=(0, 1, 0), mass=2.0, velocity=(1, 0, 0))
    ids = b.add_particles(np.array([[1, 1, 0], [2, 1, 0]]), masses=[1.0, 3.0])
    assert p == 0 and ids.dtype == np.int64 and list(ids) == [1, 2]
    s = b.add_spring(0, 1, stiffness=50.0, damping=0.2)
    ss = b.add_springs([[1, 2], [0, 2]], stiffness=10.0, rest_lengths=[0.5, 1.5])
    assert s == 0 and list(ss) == [1, 2]
    b.fix([2])
    m = b.build()
    assert (m.particle_count, m.spring_count) == (3, 3)
    np.testing.assert_array_equal(m.masses, [2.0, 1.0, 3.0])
    np.testing.assert_array_equal(m.springs, [[0, 1], [1, 2], [0, 2]])
    np.testing.assert_allclose(m.rest_lengths, [1.0, 0.5, 1.5])
    np.testing.assert_array_equal(m.stiffness, [50.0, 10.0, 10.0])
    np.testing.assert_array_equal(m.damping, [0.2, 0.1, 0.1])
    np.testing.assert_array_equal(m.fixed, [False, False, True])
    assert m.springs.dtype == np.int64 and m.fixed.dtype == bool
    np.testing.assert_array_equal(m.velocities[0], [1, 0, 0])


def test_arrays_are_copies():
    b = hooke.ModelBuilder()
    b.add_particle((0, 1, 0))
    sim = hooke.Simulation(b.build(), dt=1e-3)
    x = sim.positions
    x[0, 1] = 99.0
    assert sim.positions[0, 1] == 1.0


def test_cloth_and_rope_bodies():
    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=4, cols=5, size=(2.0, 3.0), origin=(0, 1, 0), mass=2.0, stiffness=10.0, damping=0.0)
    assert len(cloth.particles) == 20
    tris = cloth.surface_triangles
    assert tris.shape == (2 * 3 * 4, 3) and tris.max() == 19
    rope = b.add_rope((0, 0, 0), (1, 0, 0), segments=10, mass=1.1)
    m = b.build()
    assert m.particle_count == 31 and m.spring_count == (4 * 4 + 3 * 5) + 2 * 3 * 4 + (4 * 3 + 2 * 5) + 10
    np.testing.assert_allclose(m.masses[cloth.particles], 0.1)
    np.testing.assert_allclose(m.masses[rope.particles], 0.1)
    v = cloth.surface_vertices(m.positions)
    np.testing.assert_allclose(v[-1], [2.0, 1.0, 3.0])
    assert len(m.bodies) == 2


def test_cloth_anchor_springs_hold_the_rest_pose():
    b = hooke.ModelBuilder()
    b.add_cloth(rows=6, cols=6, mass=0.36, stiffness=100.0, damping=0.1, anchor_stiffness=50.0)
    m = b.build()
    assert m.anchor_count == 36
    sim = hooke.Simulation(m, integrator="symplectic_euler", dt=1e-3)
    # undamped anchors: every particle (0.01 kg) oscillates about a sag of m g / k_anchor
    sag = 0.01 * 9.81 / 50.0
    ys = []
    for _ in range(2000):
        sim.step()
        ys.append(m.positions[:, 1] - sim.positions[:, 1])
    ys = np.array(ys)
    np.testing.assert_allclose(ys.mean(axis=0), sag, rtol=1e-2)
    np.testing.assert_allclose(ys.max(axis=0), 2 * sag, rtol=2e-2)
    # at the equilibrium the anchors carry the weight exactly
    x = m.positions
    x[:, 1] -= sag
    sim.set_positions(x)
    sim.set_velocities(np.zeros_like(x))
    np.testing.assert_allclose(sim.forces(), 0.0, atol=1e-12)


def test_energy_momentum_and_forces_of_a_known_state(spring_pair):
    m = spring_pair(k=100.0, m=2.0, stretch=0.1, gravity=(0, -10.0, 0))
    sim = hooke.Simulation(m, integrator="rk4", dt=1e-3)
    sim.set_velocities([[0, 0, 0], [3.0, 0, 0]])
    e = sim.energy()
    assert e.kinetic == pytest.approx(0.5 * 2.0 * 9.0)
    assert e.spring == pytest.approx(0.5 * 100.0 * 0.01)
    assert e.gravity == pytest.approx(-2.0 * -10.0 * -1.1)  # only the free particle counts
    assert e.total == pytest.approx(e.kinetic + e.spring + e.gravity + e.contact)
    np.testing.assert_allclose(sim.momentum(), [6.0, 0, 0])
    np.testing.assert_allclose(sim.angular_momentum(), np.cross([0, -1.1, 0], [6.0, 0, 0]))
    f = sim.forces()
    np.testing.assert_allclose(f[1], [0, 100.0 * 0.1 - 20.0, 0], atol=1e-12)
    assert set(e.as_dict()) == {"kinetic", "spring", "gravity", "contact", "total"}
    kinetic, spring, gravity, contact, total = e  # unpacks like a named tuple
    assert (kinetic, total, e[-1], len(e)) == (e.kinetic, e.total, e.total, 5)


def test_strain_law_divides_by_rest_length():
    b = hooke.ModelBuilder(gravity=(0, 0, 0), spring_law="strain")
    b.add_particle((0, 0, 0)); b.add_particle((2.5, 0, 0))
    b.add_spring(0, 1, stiffness=10.0, rest_length=2.0)
    sim = hooke.Simulation(b.build(), dt=1e-3)
    np.testing.assert_allclose(sim.forces()[0], [10.0 * 0.5 / 2.0, 0, 0])
    assert sim.energy().spring == pytest.approx(0.5 * 10.0 / 2.0 * 0.25)


def test_time_steps_and_run():
    b = hooke.ModelBuilder()
    b.add_particle((0, 0, 0))
    sim = hooke.Simulation(b.build(), integrator="velocity_verlet", dt=0.01)
    sim.step()
    sim.step(9)
    assert sim.steps == 10 and sim.time == pytest.approx(0.1)
    sim.run(seconds=0.25, progress=False)
    assert sim.steps == 35
    # free fall is exact for velocity Verlet
    assert sim.positions[0, 1] == pytest.approx(-0.5 * 9.81 * 0.35**2, rel=1e-12)
    assert sim.model.particle_count == 1 and sim.integrator == "velocity_verlet"


def test_integrator_names_and_aliases():
    b = hooke.ModelBuilder()
    b.add_particle((0, 0, 0))
    m = b.build()
    for name in hooke.INTEGRATORS:
        sim = hooke.Simulation(m, integrator=name, dt=1e-3)
        sim.step(10)
    assert hooke.Simulation(m, integrator="rk2").integrator == "midpoint"
    v = hooke.Verlet(constraint_iterations=7, tolerance=1e-9)
    assert hooke.Simulation(m, integrator=v).integrator == "verlet"


def test_step_releases_the_gil():
    import threading
    import time

    b = hooke.ModelBuilder()
    b.add_cloth(rows=64, cols=64)
    sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-5)
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    start = time.perf_counter()
    sim.step(300)
    end = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if start < x < end]
    # the GIL-held alternative would give at most one tick while step() runs
    assert end - start < 0.02 or len(during) >= 3, (end - start, len(during))
