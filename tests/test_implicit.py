"""Implicit Euler and the Jacobians through the Python API."""

import numpy as np
import pytest
import scipy.sparse

import hooke


def network(seed=0, law="linear"):
    rng = np.random.default_rng(seed)
    b = hooke.ModelBuilder(gravity=(0, -9.81, 0), spring_law=law)
    n = 10
    b.add_particles(rng.uniform(-0.5, 0.5, (n, 3)), masses=rng.uniform(0.5, 2.0, n))
    pairs = np.array([(i, (i + 1 + k) % n) for i in range(n) for k in range(3)])
    x = b.build().positions
    lengths = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    rest = lengths * np.where(np.arange(len(pairs)) % 2 == 0, 0.7, 1.4)  # compressed and stretched
    b.add_springs(pairs, stiffness=rng.uniform(10, 100, len(pairs)), damping=rng.uniform(0, 2, len(pairs)),
                  rest_lengths=rest)
    b.add_plane(point=(0, -0.2, 0), normal=(0.1, 1, 0), stiffness=2e3, damping=3.0, friction=0.3)
    b.add_sphere(center=(0.2, 0.1, 0), radius=0.35, stiffness=1e3, damping=2.0)
    b.fix([4])
    return b.build(), rng.normal(0, 0.7, (n, 3))


@pytest.mark.parametrize("law", ["linear", "strain"])
def test_stiffness_and_damping_matrices_match_finite_differences(law):
    model, v = network(1, law)
    sim = hooke.Simulation(model, integrator="rk4", dt=1e-3)
    sim.set_velocities(v)
    K, D = sim.stiffness_matrix(), sim.damping_matrix()
    n = 3 * model.particle_count
    assert isinstance(K, scipy.sparse.csr_array) and K.shape == (n, n) and D.shape == (n, n)
    x0, v0 = sim.positions, sim.velocities
    h = 1e-6
    fd_k = np.zeros((n, n))
    fd_d = np.zeros((n, n))
    for col in range(n):
        for which, base, out in ((0, x0, fd_k), (1, v0, fd_d)):
            cols = []
            for sign in (1, -1):
                y = base.copy()
                y[col // 3, col % 3] += sign * h
                (sim.set_positions if which == 0 else sim.set_velocities)(y)
                cols.append(sim.forces().ravel())
                sim.set_positions(x0)
                sim.set_velocities(v0)
            out[:, col] = (cols[0] - cols[1]) / (2 * h)
    fd_d[:, 12:15] = D.toarray()[:, 12:15]  # the pinned particle's velocity cannot be perturbed
    np.testing.assert_allclose(K.toarray(), fd_k, atol=1e-5 * (1 + np.abs(fd_k).max()))
    np.testing.assert_allclose(D.toarray(), fd_d, atol=1e-5 * (1 + np.abs(fd_d).max()))


def test_stiffness_is_symmetric_at_rest_and_conserves_momentum():
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    rng = np.random.default_rng(3)
    b.add_particles(rng.uniform(-1, 1, (8, 3)))
    b.add_springs([(i, (i + 3) % 8) for i in range(8)], stiffness=30.0, damping=0.0,
                  rest_lengths=rng.uniform(0.5, 2.0, 8))
    K = hooke.Simulation(b.build()).stiffness_matrix().toarray()
    np.testing.assert_allclose(K, K.T, atol=1e-12)
    # every block column sums to zero: internal forces
    np.testing.assert_allclose(K.reshape(8, 3, 24).sum(axis=0), 0.0, atol=1e-10)


def test_stiff_spring_at_60_hz():
    def model():
        b = hooke.ModelBuilder(gravity=(0, -9.81, 0))
        a = b.add_particle((0, 0, 0), mass=0.01)
        c = b.add_particle((0, -1.1, 0), mass=0.01)
        b.fix(a)
        b.add_spring(a, c, stiffness=1e6, damping=0.0, rest_length=1.0)
        return b.build()

    for solver in ("cg", "cholesky"):
        sim = hooke.Simulation(model(), integrator=hooke.ImplicitEuler(solver=solver, tolerance=1e-12), dt=1 / 60)
        e = sim.energy().total
        for _ in range(120):
            sim.step()
            e1 = sim.energy().total
            assert e1 <= e + 1e-12 * abs(e)
            e = e1
        # at rest at the static extension m g / k below the rest length
        assert -sim.positions[1, 1] == pytest.approx(1.0 + 0.01 * 9.81 / 1e6, rel=1e-9)
    with pytest.warns(RuntimeWarning):
        sim = hooke.Simulation(model(), integrator="symplectic_euler", dt=1 / 60)
    with pytest.raises(hooke.DivergenceError):
        sim.step(120)


def test_solvers_agree_and_report_statistics():
    def run(integrator):
        b = hooke.ModelBuilder()
        cloth = b.add_cloth(rows=10, cols=10, stiffness=1e4, damping=1.0)
        b.fix(cloth.particles[[0, 9]])
        sim = hooke.Simulation(b.build(), integrator=integrator, dt=1 / 60)
        sim.step(30)
        return sim.positions, sim.last_step

    xc, sc = run(hooke.ImplicitEuler(solver="cholesky"))
    assert sc.iterations == 1 and sc.residual < 1e-12
    for pre in ("none", "jacobi", "block_jacobi", "multigrid"):
        xg, sg = run(hooke.ImplicitEuler(solver="cg", tolerance=1e-13, max_iterations=5000, preconditioner=pre))
        np.testing.assert_allclose(xg, xc, atol=1e-8)
        assert sg.iterations > 1 and sg.residual <= 1e-13
    assert run("implicit_euler")[1].iterations > 0


def test_options_and_errors():
    ie = hooke.ImplicitEuler(solver="cholesky", tolerance=1e-6, max_iterations=50, newton_iterations=3,
                             clamp_compression=False, preconditioner="jacobi")
    assert (ie.solver, ie.tolerance, ie.max_iterations, ie.newton_iterations, ie.clamp_compression,
            ie.preconditioner) == ("cholesky", 1e-6, 50, 3, False, "jacobi")
    with pytest.raises(ValueError, match=r"unknown solver \"lu\"; expected one of: cg, cholesky"):
        hooke.ImplicitEuler(solver="lu")
    with pytest.raises(ValueError, match=r"unknown preconditioner \"ilu\""):
        hooke.ImplicitEuler(preconditioner="ilu")
    with pytest.raises(ValueError, match=r"invalid tolerance: must be finite and > 0"):
        hooke.ImplicitEuler(tolerance=-1.0)
    with pytest.raises(ValueError, match=r"invalid newton_iterations: must be >= 1"):
        hooke.ImplicitEuler(newton_iterations=0)
    # a strongly compressed spring at a big step: indefinite without the clamp
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    b.add_particle((0, 0, 0)); b.add_particle((0.5, 0, 0))
    b.add_spring(0, 1, stiffness=1e4, damping=0.0, rest_length=1.0)
    m = b.build()
    sim = hooke.Simulation(m, integrator=hooke.ImplicitEuler(solver="cholesky", clamp_compression=False), dt=0.1)
    x = sim.positions
    with pytest.raises(hooke.SolverError, match=r"not positive definite.*clamp_compression"):
        sim.step()
    assert issubclass(hooke.SolverError, ArithmeticError)
    np.testing.assert_array_equal(sim.positions, x)
    hooke.Simulation(m, integrator=hooke.ImplicitEuler(solver="cholesky"), dt=0.1).step(5)


def _on_a_stiff_floor(y: float, velocity, friction: float):
    b = hooke.ModelBuilder(gravity=(0.0, -9.81, 0.0))
    b.add_plane(point=(0, 0, 0), normal=(0, 1, 0), stiffness=1e5, damping=0.0, friction=friction)
    b.add_particle((0.0, y, 0.0), mass=1e-4, velocity=velocity)  # a light tet-layer vertex
    return hooke.Simulation(b.build(), integrator=hooke.ImplicitEuler(solver="cholesky"), dt=1 / 240)


def test_a_fast_particle_landing_on_a_stiff_floor_gains_no_energy() -> None:
    # 5 mm above the floor at 3 m/s: a step would end 7.5 mm deep, storing k d^2 / 2 = 2.8 J
    # from a fall worth 0.45 mJ, had the penalty waited for the contact to begin
    sim = _on_a_stiff_floor(0.005, (0.0, -3.0, 0.0), friction=0.0)
    e0 = sim.energy().total
    for _ in range(20):
        sim.step()
        assert sim.energy().total <= e0 + 1e-9
    assert sim.positions[0, 1] > -0.002


def test_coulomb_friction_on_a_stiff_floor_stops_a_slide_without_reversing_it() -> None:
    # 1 mm deep (100 N of normal force on 0.1 g), sliding at 1 m/s: Coulomb friction applied
    # for a whole step would take 1.7 km/s off the slide; the step may only bring it to rest
    sim = _on_a_stiff_floor(-0.001, (1.0, 0.0, 0.0), friction=0.4)
    e0 = sim.energy().total
    sim.step()
    vx = sim.velocities[0, 0]
    assert 0.0 <= vx < 1.0
    assert sim.energy().total <= e0


def _stiff_cloth():
    b = hooke.ModelBuilder()
    c = b.add_cloth(rows=20, cols=20, stiffness=1e6)
    b.fix(c.particles[[0, 19]])
    return b.build()


def test_solves_that_end_above_the_tolerance_warn_raise_or_are_counted():
    import warnings

    starved = dict(max_iterations=1, preconditioner="none", tolerance=1e-8)
    sim = hooke.Simulation(_stiff_cloth(), integrator=hooke.ImplicitEuler(**starved), dt=1 / 60)
    with pytest.warns(RuntimeWarning, match=r"10 step\(s\) ended above the cg solver's tolerance 1e-8"):
        sim.step(10)
    assert sim.unconverged_steps == 10 and sim.last_step.residual > 1e-8
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once per simulation
        sim.step(5)
    assert sim.unconverged_steps == 15
    raising = hooke.Simulation(_stiff_cloth(), integrator=hooke.ImplicitEuler(**starved, on_unconverged="raise"),
                               dt=1 / 60)
    x0 = raising.positions
    with pytest.raises(hooke.SolverError, match=r"relative residual .* above the tolerance 1e-8"):
        raising.step()
    assert raising.steps == 0 and np.array_equal(raising.positions, x0)  # the state is kept
    quiet = hooke.Simulation(_stiff_cloth(), integrator=hooke.ImplicitEuler(**starved, on_unconverged="ignore"),
                             dt=1 / 60)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        quiet.step(3)
    assert quiet.unconverged_steps == 3
    # the default solver converges on the same cloth: no warning, nothing counted
    good = hooke.Simulation(_stiff_cloth(), integrator="implicit_euler", dt=1 / 60)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        good.step(10)
    assert good.unconverged_steps == 0 and good.last_step.residual <= hooke.ImplicitEuler().tolerance
    with pytest.raises(ValueError, match="on_unconverged"):
        hooke.ImplicitEuler(on_unconverged="shout")
