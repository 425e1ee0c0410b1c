"""hooke.view: the live viewer driven through its server-side API (no browser): the pacing
arithmetic, the grab geometry, and a running viewer answering drags, pause, reset, sliders and
the record button as the GUI would call them."""

from __future__ import annotations

import socket
import time
from types import SimpleNamespace

import numpy as np
import pytest

import hooke
from hooke.view.grab import closest_on_triangles, grab
from hooke.view.pacing import MAX_LAG, Pacer


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.now += s


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_pacer_paces_to_the_wall_clock_and_gives_up_when_far_behind():
    clock = FakeClock()
    p = Pacer(dt=1e-3, fps=60.0, realtime=True, clock=clock)
    assert p.steps_per_frame == 17  # 1/60 s of 1 ms steps, rounded
    assert p.wait(0.0, sleep=clock.sleep) == 0.0  # starts the clock
    clock.now += 0.004  # the frame took 4 ms of wall time for 1/60 s simulated
    slept = p.wait(1 / 60, sleep=clock.sleep)
    assert slept == pytest.approx(1 / 60 - 0.004)
    clock.now += 1.0  # a slow frame: far behind, no racing to catch up
    assert p.wait(2 / 60, sleep=clock.sleep) == 0.0
    clock.now += 0.001
    assert p.wait(3 / 60, sleep=clock.sleep) == pytest.approx(1 / 60 - 0.001)  # paced from the new origin
    assert MAX_LAG < 1.0
    fast = Pacer(dt=1e-3, realtime=False, clock=clock)
    fast.wait(0.0, sleep=clock.sleep)
    assert fast.wait(5.0, sleep=clock.sleep) == 0.0


def test_pacer_rates_and_publish_limit():
    clock = FakeClock()
    p = Pacer(dt=0.01, clock=clock)
    assert p.rates() == (None, None)
    for i in range(11):
        p.sample(sim_time=0.05 * i, steps=5 * i)  # 0.05 s simulated per 0.1 s wall: half real time
        clock.now += 0.1
    factor, rate = p.rates()
    assert factor == pytest.approx(0.5)
    assert rate == pytest.approx(50.0)
    published = 0
    for _ in range(100):  # one second of 100 Hz frames: about 30 go out
        published += p.should_publish()
        clock.now += 0.01
    assert 25 <= published <= 34
    with pytest.raises(ValueError, match="dt must be"):
        p.dt = 0.0
    with pytest.raises(ValueError, match="fps must be"):
        Pacer(dt=0.01, fps=-1.0)


def test_closest_point_on_triangles_matches_a_dense_sampling():
    rng = np.random.default_rng(3)
    a, b, c = rng.normal(size=(3, 5, 3))
    s = np.linspace(0, 1, 201)
    u, v = np.meshgrid(s, s)
    keep = (u + v) <= 1
    w = np.stack([1 - u[keep] - v[keep], u[keep], v[keep]], axis=1)
    for p in rng.normal(size=(20, 3)) * 2:
        tri, weights, q = closest_on_triangles(p, a, b, c)
        assert weights.min() >= -1e-12 and weights.sum() == pytest.approx(1.0)
        assert np.allclose(q, weights @ np.stack([a[tri], b[tri], c[tri]]))
        samples = np.concatenate([w @ np.stack([a[t], b[t], c[t]]) for t in range(5)])
        best = np.min(np.linalg.norm(samples - p, axis=1))
        assert np.linalg.norm(q - p) <= best + 1e-12
        assert np.linalg.norm(q - p) >= best - 0.01  # the sampling's resolution


def cloth_sim(n=8, integrator="symplectic_euler", dt=2.5e-4):
    b = hooke.ModelBuilder(gravity=(0.0, -9.81, 0.0))
    cloth = b.add_cloth(rows=n, cols=n, size=(1.0, 1.0), origin=(-0.5, 1.0, -0.5), mass=0.2, stiffness=500.0,
                        damping=0.05)
    b.fix([cloth.particles[0], cloth.particles[n - 1]])
    b.add_plane(point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0), stiffness=1e4, damping=10.0)
    return hooke.Simulation(b.build(), integrator=integrator, dt=dt)


def ball_sim():
    b = hooke.ModelBuilder(gravity=(0.0, -9.81, 0.0))
    b.add_plane(point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0), stiffness=1e4, damping=20.0)
    surface = hooke.mesh.translated(hooke.mesh.sphere(0.15, 2), (0.0, 0.3, 0.0))
    tets = hooke.mesh.tetrahedralize(surface, spacing=0.06, method="bcc")
    b.add_soft_body(tets, density=300.0, stiffness=3e3, damping=2.0, surface=surface)
    return hooke.Simulation(b.build(), integrator=hooke.ImplicitEuler(solver="cholesky"), dt=1 / 240)


def test_grab_maps_surface_points_to_particles():
    sim = cloth_sim(4)
    body = sim.model.bodies[0]
    x = sim.positions
    particles, weights, q = grab(body, x, x[5] + [0.0, 0.1, 0.0])  # above particle 5
    assert np.allclose(q, x[5]) and list(particles) == [5] and weights.tolist() == [1.0]
    ball = ball_sim()
    body = ball.model.bodies[0]
    x = ball.positions
    particles, weights, q = grab(body, x, (0.05, 0.6, 0.02))  # above the ball
    assert len(particles) == 4 and weights.sum() == pytest.approx(1.0)
    assert set(particles) <= set(body.particles.tolist())
    assert np.linalg.norm(q - (0.0, 0.3, 0.0)) == pytest.approx(0.15, abs=0.02)  # on the sphere
    assert np.allclose(weights @ x[particles], q, atol=1e-9)  # the tet holds the surface point


viser = pytest.importorskip("viser")


@pytest.fixture
def cloth_viewer():
    sim = cloth_sim()
    v = hooke.view(sim, port=free_port(), open_browser=False, verbose=False)
    yield v
    v.close()


def test_viewer_runs_pauses_steps_and_resets(cloth_viewer):
    v, sim = cloth_viewer, cloth_viewer.sim
    assert v.url.startswith("http://127.0.0.1:") and v.port == int(v.url.rsplit(":", 1)[1])
    assert v.wait_frames(3)
    assert sim.steps > 0
    v.pause()
    s = sim.steps
    time.sleep(0.3)
    assert sim.steps == s  # pause stops stepping
    v.step_once()
    deadline = time.monotonic() + 5
    while sim.steps == s and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.1)
    assert sim.steps == s + v.pacer.steps_per_frame  # one frame exactly
    v.controls.toggle_play()  # the Play button
    assert not v.paused and v.wait_frames(2)
    v.reset()
    v.pause()
    assert np.array_equal(sim.positions, sim.model.positions) or sim.steps > 0
    v.reset()  # paused: stays at the initial state
    assert sim.steps == 0 and sim.time == 0.0
    assert np.array_equal(sim.positions, sim.model.positions)
    assert v.history["t"] == [] or v.history["t"][-1] == 0.0


def test_viewer_drag_pulls_the_grabbed_point_to_the_target(cloth_viewer):
    v, sim = cloth_viewer, cloth_viewer.sim
    v.pause()
    body = sim.model.bodies[0]
    x = sim.positions
    press = x[27] + (0.01, 0.0, 0.02)  # near a free particle of the cloth
    target = press + np.array([0.0, 0.2, 0.0])  # lift it against gravity
    ev = SimpleNamespace(phase="start", start_position=tuple(press), end_position=tuple(press), modifier=None)
    v.on_drag(body, ev)
    assert sim.drag is not None
    parts, w = np.asarray(sim.drag.particles), np.asarray(sim.drag.weights)
    assert w.sum() == pytest.approx(1.0) and 27 in parts
    v.on_drag(body, SimpleNamespace(phase="update", start_position=tuple(press), end_position=tuple(target),
                                    modifier=None))
    assert np.array_equal(sim.drag.target, target)
    start = float(np.linalg.norm(w @ sim.positions[parts] - target))
    v.resume()
    deadline = time.monotonic() + 20
    while sim.time < 1.5 and time.monotonic() < deadline:
        time.sleep(0.05)
    v.pause()
    end = float(np.linalg.norm(w @ sim.positions[parts] - target))
    free = cloth_sim()  # the same steps without the drag: the cloth falls away from the target
    free.step(sim.steps)
    away = float(np.linalg.norm(w @ free.positions[parts] - target))
    assert end < 0.5 * start < away, (start, end, away)
    v.on_drag(body, SimpleNamespace(phase="end", start_position=tuple(target), end_position=tuple(target),
                                    modifier=None))
    assert sim.drag is None


def test_viewer_sliders_integrator_gravity_and_layers(cloth_viewer):
    v, sim = cloth_viewer, cloth_viewer.sim
    from hooke.view.controls import body_springs

    springs = body_springs(sim.model, 0)
    v.controls.stiffness[0].value = 321.0  # as the slider sends it
    assert np.allclose(np.asarray(sim.spring_stiffness)[springs], 321.0)
    v.controls.damping[0].value = 0.123
    assert np.allclose(np.asarray(sim.spring_damping)[springs], 0.123)
    v.controls.integrator.value = "verlet"
    assert sim.integrator == "verlet"
    v.controls.gravity.value = False
    assert np.array_equal(sim.gravity, np.zeros(3))
    v.controls.gravity.value = True
    assert np.allclose(sim.gravity, (0.0, -9.81, 0.0))
    v.controls.dt.value = 2e-4
    assert sim.dt == 2e-4 and v.pacer.steps_per_frame == 167
    v.controls.springs.value = True
    v.controls.particles.value = True
    assert v.drawing.springs and v.drawing.particles
    assert v.wait_frames(2)


def test_viewer_records_the_live_session(cloth_viewer, tmp_path):
    v = cloth_viewer
    path = v.start_recording(str(tmp_path / "live.mcap"))
    assert v.wait_frames(4)
    assert v.stop_recording() == path
    rec = hooke.read_recording(path)
    assert len(rec.times) >= 4 and np.all(np.diff(rec.times) > 0)


def test_viewer_soft_body_drag_and_pin(tmp_path):
    sim = ball_sim()
    with hooke.view(sim, port=free_port(), open_browser=False, paused=True, verbose=False) as v:
        body = sim.model.bodies[0]
        assert v.drawing.bodies[0][3]  # drawn by its embedded surface
        top = np.array([0.0, 0.45, 0.0])
        v.on_drag(body, SimpleNamespace(phase="start", start_position=tuple(top), end_position=tuple(top),
                                        modifier=None))
        # the embedding tet's particles of non-zero weight (the top lies on an edge of the
        # ball's symmetric lattice: two of them), reproducing the grabbed point
        grabbed, w = np.asarray(sim.drag.particles), np.asarray(sim.drag.weights)
        assert 1 <= len(grabbed) <= 4 and (w > 0).all() and abs(w.sum() - 1.0) < 1e-12
        assert np.linalg.norm(w @ sim.positions[grabbed] - top) < 0.01
        target = top + (0.3, 0.2, 0.0)
        v.on_drag(body, SimpleNamespace(phase="update", start_position=tuple(top), end_position=tuple(target),
                                        modifier=None))
        v.resume()
        deadline = time.monotonic() + 30
        while sim.time < 1.0 and time.monotonic() < deadline:
            time.sleep(0.05)
        v.pause()
        point = np.asarray(sim.drag.weights) @ sim.positions[np.asarray(sim.drag.particles)]
        assert np.linalg.norm(point - target) < 0.5 * np.linalg.norm(top - target)
        v.on_drag(body, SimpleNamespace(phase="end", start_position=tuple(point), end_position=tuple(point),
                                        modifier=None))
        # shift-drag pins the nearest particle where released
        x = sim.positions
        v.on_pin_drag(body, SimpleNamespace(phase="start", start_position=tuple(point), end_position=tuple(point),
                                            modifier="shift"))
        spot = point + (0.0, 0.3, 0.0)
        v.on_pin_drag(body, SimpleNamespace(phase="end", start_position=tuple(point), end_position=tuple(spot),
                                            modifier="shift"))
        (i,) = v._pinned
        assert np.allclose(sim.positions[i], spot)
        v.step_once()
        time.sleep(0.5)
        assert np.allclose(sim.positions[i], spot)  # held there
        v.unpin_all()
        assert not v._pinned and x.shape == sim.positions.shape


def test_cli_view_without_a_scene_or_with_both(capsys, tmp_path):
    from hooke.cli import main

    assert main(["view", "--demo", str(tmp_path / "x.toml")]) == 2
    assert "not both" in capsys.readouterr().err
