"""The mouse spring from Python (``set_drag``), the live parameter changes the viewer's controls
use, and reading a simulation from one thread while another steps it."""

import math
import threading

import numpy as np
import pytest

import hooke


def _cloth(rows: int = 8, integrator: str = "implicit_euler", dt: float = 1 / 240) -> hooke.Simulation:
    b = hooke.ModelBuilder()
    b.add_cloth(rows=rows, cols=rows, stiffness=300.0, damping=0.5, mass=0.5)
    b.fix(0)
    return hooke.Simulation(b.build(), integrator=integrator, dt=dt)


def test_a_dragged_particle_follows_the_analytic_critically_damped_path() -> None:
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    b.add_particle((0, 0, 0), mass=0.3)
    sim = hooke.Simulation(b.build(), integrator="rk4", dt=1e-3)
    target = np.array([0.2, 0.1, -0.3])
    sim.set_drag([0], [1.0], target, max_force=math.inf)
    d = sim.drag
    w = 2 * math.pi * 4.0
    assert d is not None and d.stiffness == pytest.approx(0.3 * w * w) and d.damping == pytest.approx(0.6 * w)
    sim.step(300)
    t = sim.time
    expected = target * (1 - (1 + w * t) * math.exp(-w * t))
    np.testing.assert_allclose(sim.positions[0], expected, atol=1e-6)
    np.testing.assert_allclose(sim.drag.point, sim.positions[0])


def test_the_pull_is_the_only_net_force_and_momentum_grows_by_it() -> None:
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    b.add_cloth(rows=5, cols=5, stiffness=200.0, damping=1.0)
    sim = hooke.Simulation(b.build(), integrator="rk4", dt=1e-5)
    sim.set_drag([6, 7, 12], [0.2, 0.3, 0.5], (0.5, 2.0, 0.5), max_force=math.inf)  # unclamped
    pull = sim.forces().sum(axis=0)
    x = sim.positions
    point = 0.2 * x[6] + 0.3 * x[7] + 0.5 * x[12]
    d = sim.drag
    np.testing.assert_allclose(pull, d.stiffness * (np.array([0.5, 2.0, 0.5]) - point), rtol=1e-12)
    p0 = sim.momentum()
    sim.step(1)
    # the pull is the only net force: over a short step, dp = its impulse (trapezoid rule)
    impulse = 0.5 * (pull + sim.forces().sum(axis=0)) * 1e-5
    assert np.linalg.norm(sim.momentum() - p0 - impulse) < 1e-4 * np.linalg.norm(impulse)


@pytest.mark.parametrize("integrator", sorted(set(hooke.INTEGRATORS) - {"rk2"}))
def test_dragging_a_cloth_at_the_defaults_stays_bounded(integrator: str) -> None:
    dt = 1 / 240 if integrator in ("implicit_euler", "projective_dynamics") else 2e-4
    sim = _cloth(10, integrator, dt)
    far = sim.model.particle_count - 1
    start = sim.positions[far]
    sim.set_drag([far], [1.0], start + (0.4, 0.6, 0.0))
    for k in range(10):
        sim.set_drag_target(start + (0.4 * math.cos(k / 3), 0.6, 0.4 * math.sin(k / 3)))
        sim.run(0.05, progress=False)
    e = sim.energy()
    assert math.isfinite(e.total) and e.kinetic < 20.0
    assert np.linalg.norm(sim.drag.target - sim.drag.point) < 0.5
    sim.clear_drag()
    assert sim.drag is None


def test_bad_drags_are_refused_with_what_is_wrong() -> None:
    sim = _cloth(4)
    with pytest.raises(ValueError, match="out of range"):
        sim.set_drag([99], [1.0], (0, 0, 0))
    with pytest.raises(ValueError, match="weights"):
        sim.set_drag([1, 2], [-1.0, 2.0], (0, 0, 0))
    with pytest.raises(ValueError, match="drag target: must be finite"):
        sim.set_drag([1], [1.0], (0, math.nan, 0))
    with pytest.raises(ValueError, match="no drag is active"):
        sim.set_drag_target((0, 0, 0))
    with pytest.raises(ValueError, match="one per particle"):
        sim.set_drag([1, 2], [1.0], (0, 0, 0))


def test_live_parameters_take_effect_without_rebuilding() -> None:
    sim = _cloth(6, "projective_dynamics")
    sim.step(10)
    n = sim.set_spring_params(stiffness=900.0, damping=2.0)
    assert n == sim.model.spring_count
    assert np.all(sim.spring_stiffness == 900.0) and np.all(sim.model.stiffness == 900.0)
    b = hooke.ModelBuilder()
    b.add_cloth(rows=6, cols=6, stiffness=900.0, damping=2.0, mass=0.5)
    b.fix(0)
    fresh = hooke.Simulation(b.build(), integrator="projective_dynamics", dt=1 / 240)
    sim.reset()
    assert sim.steps == 0 and sim.time == 0.0
    sim.step(20)
    fresh.step(20)
    np.testing.assert_array_equal(sim.positions, fresh.positions)
    sim.gravity = (0, 0, 0)
    assert list(sim.gravity) == [0, 0, 0]
    with pytest.warns(RuntimeWarning, match="exceeds the estimated critical time step"):
        sim.set_integrator("rk4")
    assert sim.integrator == "rk4"
    with pytest.raises(ValueError, match="no contacts between soft bodies"):
        sim.set_contact_params(stiffness=1e3)
    with pytest.raises(ValueError, match="spring stiffness: must be finite and >= 0"):
        sim.set_spring_params(stiffness=-1.0)


def test_pin_holds_and_unpin_all_restores_the_built_pins() -> None:
    sim = _cloth(5)
    sim.pin(4, (1.5, 1.0, 0.0))
    sim.step(100)
    np.testing.assert_array_equal(sim.positions[4], [1.5, 1.0, 0.0])
    assert sim.model.fixed[4] and sim.model.fixed[0]
    assert sim.unpin_all() == 1
    assert not sim.model.fixed[4] and sim.model.fixed[0]


def test_contact_stiffness_changes_live() -> None:
    b = hooke.ModelBuilder()
    tets = hooke.mesh.tet_box((0.2, 0.2, 0.2), divisions=(2, 2, 2))
    b.add_soft_body(tets, density=300.0, stiffness=3e3)
    b.add_soft_body(hooke.TetMesh(tets.vertices + (0.03, 0.15, 0.02), tets.tets), density=300.0, stiffness=3e3)
    b.enable_collisions(stiffness=1e4, damping=5.0)
    sim = hooke.Simulation(b.build(), integrator="implicit_euler", dt=1 / 240)
    f1 = sim.forces()
    assert sim.set_contact_params(stiffness=2e4) == {"stiffness": 2e4, "damping": 5.0, "friction": 0.5}
    f2 = sim.forces()
    sim.set_contact_params(stiffness=0.0)
    f0 = sim.forces()
    # the bodies overlap by 5 cm and are at rest: the contact forces are k times the depths
    assert np.abs(f1 - f0).max() > 1.0
    np.testing.assert_allclose(f2 - f0, 2 * (f1 - f0), rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError, match="contact stiffness: must be finite"):
        sim.set_contact_params(stiffness=math.inf)


def test_another_thread_reads_consistent_states_while_one_steps() -> None:
    sim = _cloth(16, "symplectic_euler", 2e-4)
    errors: list = []
    worker = threading.Thread(target=lambda: sim.step(20_000))
    worker.start()
    seen = 0
    while worker.is_alive():
        try:
            snap = sim.snapshot()
            x = sim.positions
            e = sim.energy()
        except Exception as exc:  # the point of the test: nothing raises
            errors.append(exc)
            break
        assert snap.positions.shape == x.shape and math.isfinite(e.total)
        assert snap.time == pytest.approx(snap.steps * 2e-4)
        seen += 1
    worker.join()
    assert not errors, errors
    assert seen >= 1 and sim.steps == 20_000
