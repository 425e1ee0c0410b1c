"""Divergence caught while still finite (docs/divergence.md), and the truthful warnings of the
integrators that are unstable at any step."""

import re
import warnings

import numpy as np
import pytest

import hooke
from hooke.sweep import run_one


def stiff_cloth(k=1e9, damping=0.1):
    """12 x 12 cloth of 1 kg at y = 1 m, two corners pinned."""
    b = hooke.ModelBuilder()
    b.add_cloth(rows=12, cols=12, stiffness=k, damping=damping)
    b.fix([0, 11])
    return b.build()


def steps_until_error(sim, max_steps):
    for _ in range(max_steps):
        try:
            sim.step()
        except hooke.DivergenceError as e:
            return sim.steps + 1, e
    return None, None


def assert_everything_finite(sim):
    e = sim.energy()
    assert np.isfinite(list(e)).all(), e
    assert np.isfinite(sim.forces()).all()
    assert np.isfinite(sim.positions).all() and np.isfinite(sim.velocities).all()
    assert np.isfinite(sim.momentum()).all()


def test_the_stiff_cloth_is_reported_within_a_few_steps_with_a_sane_state_kept():
    with pytest.warns(RuntimeWarning, match="critical time step"):
        sim = hooke.Simulation(stiff_cloth(), integrator="symplectic_euler", dt=0.05)
    step, err = steps_until_error(sim, 1000)
    assert step is not None and step <= 3, step
    assert isinstance(err, ArithmeticError)
    assert re.search(rf"diverged at step {step} .*particle \d+ moves at .* m/s: the kinetic energy", str(err)), str(err)
    assert np.abs(sim.positions).max() < 2.0  # the cloth is where it was, not at 1e26 m
    assert_everything_finite(sim)
    # the refused step is refused again from the kept state
    with pytest.raises(hooke.DivergenceError, match=rf"step {step}"):
        sim.step()


def test_a_recording_after_the_error_is_finite(tmp_path):
    with pytest.warns(RuntimeWarning):
        sim = hooke.Simulation(stiff_cloth(), integrator="symplectic_euler", dt=0.05)
    path = tmp_path / "blowup.mcap"
    with hooke.Recorder(path, sim, every=1) as rec:
        with pytest.raises(hooke.DivergenceError):
            sim.run(seconds=1.0, progress=False, recorder=rec)
        rec.log()  # the kept state, after the error
    data = hooke.read_recording(path)
    assert len(data.times) >= 1 and np.isfinite(data.positions).all()


# the steps at which the guard that caught only inf/NaN fired on this cloth: 1083, 1549, 126
# (crates/core/tests/divergence.rs); now within a fifth of them
@pytest.mark.parametrize("integrator, factor, within", [("midpoint", 0.9, 1083 // 5), ("euler", 0.5, 1549 // 5),
                                                         ("symplectic_euler", 3.0, 126 // 5)])
def test_unstable_integrators_are_reported_early(integrator, factor, within):
    model = stiff_cloth(k=1e3, damping=0.0)
    crit = hooke.Simulation(model, integrator="rk4").critical_dt()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = hooke.Simulation(model, integrator=integrator, dt=factor * crit)
    step, err = steps_until_error(sim, 5000)
    assert step is not None and step <= within, (integrator, step)
    assert np.abs(sim.positions).max() < 10.0
    assert_everything_finite(sim)


def rope(velocity_of_20=None):
    b = hooke.ModelBuilder()
    r = b.add_rope((0, 2, 0), (2, 2, 0), segments=20, mass=1.0, stiffness=1e4, damping=0.5)
    b.fix(r.particles[[0]])
    return b.build()


@pytest.mark.parametrize("integrator", ["symplectic_euler", "verlet", "rk4", "velocity_verlet", "implicit_euler"])
def test_a_kicked_rope_is_not_reported(integrator):
    model = rope()
    dt = 0.5 * hooke.Simulation(model, integrator="rk4").critical_dt()
    sim = hooke.Simulation(model, integrator=integrator, dt=dt)
    sim.step(10)
    v = sim.velocities
    v[20, 2] = 200.0  # the free end, kicked sideways
    sim.set_velocities(v)
    sim.run(seconds=2.0, progress=False)
    assert np.isfinite(sim.positions).all() and np.abs(sim.positions).max() < 10.0


@pytest.mark.parametrize("integrator", ["symplectic_euler", "rk4", "implicit_euler"])
def test_a_cloth_thrown_at_50_m_s_onto_a_floor_is_not_reported(integrator):
    b = hooke.ModelBuilder()
    body = b.add_cloth(rows=8, cols=8, size=(0.5, 0.5), stiffness=2e3, damping=0.5)
    b.add_plane((0, 0, 0), (0, 1, 0), stiffness=1e4, damping=10.0, friction=0.3)
    model = b.build()
    dt = 0.5 * hooke.Simulation(model, integrator="rk4").critical_dt()
    sim = hooke.Simulation(model, integrator=integrator, dt=dt)
    v = np.zeros((model.particle_count, 3))
    v[body.particles] = (50.0, 10.0, 0.0)
    sim.set_velocities(v)
    sim.run(seconds=3.0, progress=False)
    assert np.isfinite(sim.positions).all()


@pytest.mark.parametrize("integrator", ["euler", "symplectic_euler", "midpoint", "rk4", "verlet", "velocity_verlet"])
def test_a_long_fall_is_not_reported(integrator):
    # a particle and a damped spring pair falling for 100 s: the potential they lose is kinetic
    b = hooke.ModelBuilder()
    b.add_particle((0, 0, 0))
    p = b.add_particle((1, 0, 0), mass=0.5)
    q = b.add_particle((1.5, 0, 0), mass=0.5)
    b.add_spring(p, q, stiffness=100.0, damping=1.0)
    sim = hooke.Simulation(b.build(), integrator=integrator, dt=1e-2)
    sim.step(10_000)
    assert sim.positions[0, 1] == pytest.approx(-0.5 * 9.81 * 100.0**2, rel=1e-3)


def test_the_budget_is_taken_anew_after_set_velocities():
    # a stiff spring at rest: any speed is more than its budget allows, unless the user gave it
    b = hooke.ModelBuilder(gravity=(0, 0, 0))
    b.add_particle((0, 0, 0))
    b.add_particle((1, 0, 0))
    b.add_spring(0, 1, stiffness=1e2, damping=0.0)
    sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-3)
    sim.step()
    sim.set_velocities([[0.0, 0.0, 0.0], [0.0, 1e3, 0.0]])
    sim.step(1000)  # a rotating pair at 1 km/s: no report


def test_a_sweep_marks_a_finite_blow_up_failed(tmp_path):
    def scene(params):
        return stiff_cloth(), {"integrator": "symplectic_euler", "dt": 0.05, "steps": 20, "record_every": 1}

    res = run_one(scene, {"k": 1e9}, tmp_path)
    assert res["status"] == "failed" and res["error_type"] == "DivergenceError"
    assert res["error"].startswith("DivergenceError: simulation diverged at step")
    s = res["summary"]
    assert s["diverged"] and s["steps"] <= 2
    assert np.isfinite(s["max_speed"]) and s["max_speed"] < 10.0
    assert np.isfinite(s["final_energy"]["total"])
    rec = hooke.read_recording(res["recording"])
    assert np.isfinite(rec.positions).all() and np.abs(rec.positions).max() < 2.0


@pytest.mark.parametrize("integrator, growth", [("euler", r"1 \+ \(w dt\)\^2"), ("midpoint", r"1 \+ \(w dt\)\^4 / 4")])
def test_euler_and_midpoint_on_undamped_springs_warn_and_name_a_stable_integrator(spring_pair, integrator, growth):
    with pytest.warns(RuntimeWarning, match=rf"\"{integrator}\" is unstable at any dt .*undamped.*{growth}") as caught:
        hooke.Simulation(spring_pair(k=100.0, m=1.0), integrator=integrator, dt=1e-4)
    msg = str(caught[0].message)
    assert all(name in msg for name in ("symplectic_euler", "verlet", "rk4", "implicit_euler"))
    # the claim is true: the energy grows at a step a hundred times below the critical one
    sim = hooke.Simulation(spring_pair(k=100.0, m=1.0), integrator=integrator, dt=2e-3)
    e0 = sim.energy().total
    sim.step(1000)
    assert sim.energy().total > e0 * (1 + 1e-9)


def test_no_such_warning_with_damping_or_a_stable_integrator(spring_pair):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hooke.Simulation(spring_pair(k=100.0, m=1.0, damping=0.5), integrator="euler", dt=1e-3)
        hooke.Simulation(spring_pair(k=100.0, m=1.0, damping=0.5), integrator="midpoint", dt=1e-3)
        for name in ("symplectic_euler", "verlet", "rk4", "velocity_verlet", "implicit_euler"):
            hooke.Simulation(spring_pair(k=100.0, m=1.0), integrator=name, dt=1e-3)
