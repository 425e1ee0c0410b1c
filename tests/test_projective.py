"""Projective dynamics through the binding: options, names, agreement with implicit Euler,
stability of a stiff cloth at 30 Hz, and bad input."""

import numpy as np
import pytest

import hooke


def chain(n=6):
    b = hooke.ModelBuilder()
    for i in range(n):
        b.add_particle([0.1 * i, 0.0, 0.0], 0.1)
        if i:
            b.add_spring(i - 1, i, 50.0, 0.5)
    b.fix(0)
    return b.build()


def test_options_and_names():
    pd = hooke.ProjectiveDynamics()
    assert (pd.iterations, pd.acceleration, pd.rho) == (10, "chebyshev", None)
    assert hooke.ProjectiveDynamics(acceleration=None).acceleration is None
    assert "ProjectiveDynamics(iterations=3" in repr(hooke.ProjectiveDynamics(iterations=3, rho=0.9))
    sim = hooke.Simulation(chain(), integrator="projective_dynamics", dt=1 / 30)
    assert sim.integrator == "projective_dynamics"
    sim.step(3)
    assert sim.last_step.iterations == 10


@pytest.mark.parametrize(
    "kwargs, word",
    [({"iterations": 0}, "iterations"), ({"rho": 1.0}, "rho"), ({"acceleration": "magic"}, "acceleration")],
)
def test_bad_options_name_the_option(kwargs, word):
    with pytest.raises(ValueError, match=word):
        hooke.ProjectiveDynamics(**kwargs)


def test_converged_iterations_match_newtons_implicit_euler():
    ie = hooke.ImplicitEuler(solver="cholesky", tolerance=1e-12, newton_iterations=30, clamp_compression=False)
    a = hooke.Simulation(chain(), integrator=hooke.ProjectiveDynamics(iterations=2000, acceleration=None), dt=1 / 60)
    b = hooke.Simulation(chain(), integrator=ie, dt=1 / 60)
    for s in (a, b):
        s.step(5)
    xa, xb = np.asarray(a.positions), np.asarray(b.positions)
    # the dampers differ (Rayleigh-like here), so compare the undamped motion only loosely...
    assert np.abs(xa - xb).max() < 1e-2
    # ...and the statics tightly (at 30 Hz, where implicit Euler's numerical damping settles
    # the chain's sideways swing, which its along-the-spring dampers leave)
    a = hooke.Simulation(chain(), integrator=hooke.ProjectiveDynamics(iterations=20), dt=1 / 30)
    b = hooke.Simulation(chain(), integrator=ie, dt=1 / 30)
    for s in (a, b):
        s.step(3000)
    assert np.abs(np.asarray(a.positions) - np.asarray(b.positions)).max() < 1e-6


def test_a_stiff_cloth_at_30_hz_stays_bounded():
    b = hooke.ModelBuilder()
    b.add_cloth(rows=10, cols=10, stiffness=1e6, damping=0.0)
    b.fix(0)
    sim = hooke.Simulation(b.build(), integrator=hooke.ProjectiveDynamics(), dt=1 / 30)
    e0 = sim.energy().total
    for _ in range(60):
        sim.step()
        e = sim.energy().total
        # bounded, not monotone: the stretch 10 iterations leave holds energy (see the Rust test)
        assert np.isfinite(e) and e < 20 * e0
