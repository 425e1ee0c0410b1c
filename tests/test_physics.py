"""Physics through the Python API, against analytic solutions (the deep suite is in Rust)."""

import numpy as np
import pytest

import hooke


@pytest.mark.parametrize("integrator, tol", [("rk4", 1e-8), ("midpoint", 2e-4), ("verlet", 2e-4),
                                             ("velocity_verlet", 2e-4)])
def test_single_spring_follows_cosine(spring_pair, integrator, tol):
    k, m, amp = 100.0, 1.0, 0.1
    sim = hooke.Simulation(spring_pair(k=k, m=m, stretch=amp), integrator=integrator, dt=1e-3)
    w = np.sqrt(k / m)
    err = 0.0
    for _ in range(20):
        sim.step(100)
        y = -sim.positions[1, 1]
        err = max(err, abs(y - (1.0 + amp * np.cos(w * sim.time))))
    assert err < tol, err  # tol: of order amp (w h)^p w t for a scheme of order p


def test_explicit_euler_energy_grows_by_one_plus_wh_squared(spring_pair):
    k, m, h = 100.0, 1.0, 1e-3
    sim = hooke.Simulation(spring_pair(k=k, m=m), integrator="euler", dt=h)
    e = [sim.energy().total]
    for _ in range(50):
        sim.step()
        e.append(sim.energy().total)
    ratios = np.array(e[1:]) / np.array(e[:-1])
    np.testing.assert_allclose(ratios, 1 + (np.sqrt(k / m) * h) ** 2, rtol=1e-9)


def test_damped_oscillator_matches_analytic(spring_pair):
    k, m, c, amp = 100.0, 1.0, 2.0, 0.1
    sim = hooke.Simulation(spring_pair(k=k, m=m, stretch=amp, damping=c), integrator="rk4", dt=1e-3)
    w0 = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(k * m))
    wd = w0 * np.sqrt(1 - zeta**2)
    for _ in range(10):
        sim.step(200)
        t = sim.time
        exact = amp * np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t))
        assert -sim.positions[1, 1] - 1.0 == pytest.approx(exact, abs=1e-9)


def test_free_network_conserves_momentum(random_network):
    model, v0 = random_network()
    for name in hooke.INTEGRATORS:
        sim = hooke.Simulation(model, integrator=name, dt=1e-4)
        sim.set_velocities(v0)
        p0 = sim.momentum()
        sim.step(100)
        np.testing.assert_allclose(sim.momentum(), p0, atol=1e-12 * np.abs(v0).sum())


def test_verlet_pendulum_keeps_its_length_and_period():
    L, g, theta0 = 1.0, 9.81, 0.2
    b = hooke.ModelBuilder(gravity=(0, -g, 0))
    pivot = b.add_particle((0, 0, 0))
    bob = b.add_particle((L * np.sin(theta0), -L * np.cos(theta0), 0))
    b.fix(pivot)
    b.add_distance_constraint(pivot, bob, kind="equal")
    sim = hooke.Simulation(b.build(), integrator=hooke.Verlet(constraint_iterations=1), dt=1e-4)
    xs, ts = [], []
    for _ in range(30000):
        sim.step()
        p = sim.positions[bob]
        assert abs(np.linalg.norm(p) - L) < 1e-9
        xs.append(p[0]); ts.append(sim.time)
    xs, ts = np.array(xs), np.array(ts)
    s = np.sign(xs)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    crossings = ts[idx] - xs[idx] * (ts[idx + 1] - ts[idx]) / (xs[idx + 1] - xs[idx])
    period = 2 * np.mean(np.diff(crossings))
    expect = 2 * np.pi * np.sqrt(L / g) * (1 + theta0**2 / 16)
    assert period == pytest.approx(expect, rel=1e-4)


def test_seed_projection_drags_a_pendulum_and_shake_does_not():
    L, theta0 = 1.0, 0.2

    def amplitude(projection):
        b = hooke.ModelBuilder()
        pivot = b.add_particle((0, 0, 0))
        bob = b.add_particle((L * np.sin(theta0), -L * np.cos(theta0), 0))
        b.fix(pivot)
        b.add_distance_constraint(pivot, bob)
        sim = hooke.Simulation(b.build(), integrator=hooke.Verlet(projection=projection), dt=1e-3)
        xs = []
        for _ in range(4000):  # two periods
            sim.step()
            xs.append(sim.positions[bob, 0])
        return max(xs[-2000:]) / (L * np.sin(theta0))

    assert hooke.Verlet().projection == "shake"
    assert amplitude("shake") == pytest.approx(1.0, abs=1e-4)
    assert amplitude("seed") < 0.995  # about 1% lost in two periods: the lecture's rule: a first-order drag of about g h / L


def test_verlet_by_name_and_by_object_run_the_same_projection():
    def run(integrator):
        b = hooke.ModelBuilder()
        pivot = b.add_particle((0, 0, 0))
        bob = b.add_particle((0.6, -0.8, 0))
        b.fix(pivot)
        b.add_distance_constraint(pivot, bob)
        sim = hooke.Simulation(b.build(), integrator=integrator, dt=1e-3)
        sim.step(3000)
        return sim.positions[bob]

    by_name, by_object = run("verlet"), run(hooke.Verlet())
    np.testing.assert_array_equal(by_name, by_object)
    np.testing.assert_array_equal(by_name, run(hooke.Verlet(projection="shake")))
    assert not np.array_equal(by_name, run(hooke.Verlet(projection="seed")))


def test_max_constraint_never_exceeds_and_never_pushes():
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    a = b.add_particle((0, 0, 0), velocity=(-0.5, 0, 0))
    c = b.add_particle((0.2, 0, 0), velocity=(0.5, 0, 0))
    b.add_distance_constraint(a, c, length=1.0, kind="max")
    sim = hooke.Simulation(b.build(), integrator="verlet", dt=1e-3)
    for _ in range(2000):
        sim.step()
        d = np.linalg.norm(sim.positions[c] - sim.positions[a])
        assert d <= 1.0 + 1e-12
        if sim.time < 0.79:  # free flight until the string goes taut at t = 0.8 s
            assert d == pytest.approx(0.2 + 1.0 * sim.time, abs=1e-9)
    assert d == pytest.approx(1.0, abs=1e-12)


def test_plane_obstacle_supports_a_resting_particle():
    k = 1e4
    b = hooke.ModelBuilder()
    b.add_particle((0, 0.05, 0), mass=1.0)
    b.add_plane(point=(0, 0, 0), normal=(0, 1, 0), stiffness=k, damping=50.0)
    sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-4)
    sim.run(seconds=2.0, progress=False)
    # rests at depth m g / k below the plane
    assert sim.positions[0, 1] == pytest.approx(-9.81 / k, rel=1e-3)
    assert sim.last_step.contacts == 1
    assert sim.energy().contact == pytest.approx(0.5 * k * (9.81 / k) ** 2, rel=2e-3)


def test_friction_stops_a_sliding_particle():
    b = hooke.ModelBuilder()
    b.add_particle((0, -9.81 / 1e4, 0), mass=1.0, velocity=(1.0, 0, 0))
    b.add_plane(stiffness=1e4, damping=50.0, friction=0.5)
    sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-4)
    sim.run(seconds=0.1, progress=False)
    # Coulomb: decelerates at mu g while sliding
    assert sim.velocities[0, 0] == pytest.approx(1.0 - 0.5 * 9.81 * 0.1, abs=2e-2)
    sim.run(seconds=0.5, progress=False)
    assert abs(sim.velocities[0, 0]) < 1e-2
    assert sim.positions[0, 0] == pytest.approx(1.0**2 / (2 * 0.5 * 9.81), rel=3e-2)
