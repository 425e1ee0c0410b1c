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


def test_a_cloth_draped_on_a_sphere_rests_on_it() -> None:
    """Projective dynamics takes obstacles as explicit forces at the start of the step: a cloth
    dropped on a sphere comes to rest on it, no particle deeper than a few mm, none through."""
    b = hooke.ModelBuilder()
    b.add_cloth(rows=12, cols=12, size=(1.2, 1.2), origin=(-0.6, 0.6, -0.6), mass=0.3, stiffness=500.0, damping=0.2)
    b.add_sphere(center=(0, 0, 0), radius=0.5, stiffness=3e3, damping=5.0, friction=0.3)
    sim = hooke.Simulation(b.build(), integrator=hooke.ProjectiveDynamics(iterations=10), dt=1 / 240)
    sim.run(2.0, progress=False)
    r = np.linalg.norm(sim.positions, axis=1)
    above = sim.positions[:, 1] > 0.3  # the part of the cloth lying on the cap
    assert above.sum() > 10
    assert r[above].min() > 0.5 - 0.01, r[above].min()
    assert np.abs(sim.velocities[above]).max() < 0.05


def test_soft_bodies_collide_under_projective_dynamics() -> None:
    """A soft box dropped on another under projective dynamics stops on it (the contacts act as
    explicit forces), instead of falling through to the floor."""
    b = hooke.ModelBuilder()
    tets = hooke.mesh.tet_box((0.2, 0.2, 0.2), divisions=(2, 2, 2))
    lower = b.add_soft_body(hooke.TetMesh(tets.vertices + (0, 0.1, 0), tets.tets), density=300.0, stiffness=2e3,
                            damping=2.0)
    upper = b.add_soft_body(hooke.TetMesh(tets.vertices + (0.02, 0.35, 0), tets.tets), density=300.0, stiffness=2e3,
                            damping=2.0)
    b.add_plane(stiffness=1e4, damping=20.0, friction=0.5)
    b.enable_collisions(stiffness=1e4, damping=10.0, friction=0.5)
    sim = hooke.Simulation(b.build(), integrator=hooke.ProjectiveDynamics(iterations=10), dt=1 / 480)
    sim.run(1.5, progress=False)
    x = sim.positions
    low_top = x[lower.particles, 1].max()
    up_bottom = x[upper.particles, 1].min()
    assert up_bottom > 0.12, up_bottom  # on the lower box (its top near 0.2), not on the floor
    assert up_bottom > low_top - 0.03, (up_bottom, low_top)
