"""hooke.LiveStream: the live Foxglove WebSocket server, seen by a Python client (the
`websockets` package, if installed) and by the Node client of tests/node (npm
`@foxglove/ws-protocol` 0.8.0 with the subprotocol `foxglove.sdk.v1`)."""

import json
import os
import shutil
import socket
import struct
import subprocess
import time

import numpy as np
import pytest

import hooke

NODE_DIR = os.path.join(os.path.dirname(__file__), "node")
TOPICS = ["/hooke/energy", "/hooke/particles", "/hooke/scene", "/tf"]


def cloth_sim():
    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=6, cols=7, mass=0.5, stiffness=500.0, damping=0.05)
    b.fix(cloth.particles[[0, 6]])
    return hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-3)


def log_frame(live, sim, seen):
    """Steps, logs a frame with its scene and keeps its positions by log time [ns]."""
    sim.step(5)
    live._native.log(sim, True)
    seen[int(round(sim.time * 1e9))] = sim.positions


def test_port_url_and_errors_naming_what_is_wrong():
    sim = cloth_sim()
    with hooke.LiveStream(sim, port=0) as live:
        assert 0 < live.port < 65536 and live.url == f"ws://127.0.0.1:{live.port}"
        assert live.frames == 1 and not live.closed
        with pytest.raises(OSError, match=f"ws://127.0.0.1:{live.port}"):
            hooke.LiveStream(sim, port=live.port)  # the port is taken
        with socket.create_connection(("127.0.0.1", live.port), timeout=5):
            pass  # something listens
    assert live.closed
    live.close()  # idempotent
    for bad in (-1, 65536, 1.5, True):
        with pytest.raises(ValueError, match="port"):
            hooke.LiveStream(sim, port=bad)
    with pytest.raises(ValueError, match="compression"):
        hooke.LiveStream(sim, port=0, compression="gzip")
    with pytest.raises(ValueError, match="every"):
        hooke.LiveStream(sim, port=0, every=0)
    other = hooke.Simulation(_rope(), integrator="verlet", dt=1e-3)
    with hooke.LiveStream(sim, port=0) as live:
        with pytest.raises(ValueError, match="particles"):
            live._native.log(other)


def _rope():
    b = hooke.ModelBuilder()
    b.add_rope((0, 1, 0), (1, 1, 0), segments=3)
    return b.build()


def test_run_streams_and_the_file_gets_every_frame(tmp_path):
    sim = cloth_sim()
    path = tmp_path / "live.mcap"
    with hooke.LiveStream(sim, port=0, path=path, every=10) as live:
        sim.run(seconds=0.1, recorder=live, progress=False)
    r = hooke.read_recording(path)
    assert len(r.times) == live.frames == 11
    np.testing.assert_array_equal(r.positions[-1], sim.positions)


def _python_client_sees(url, live, sim, seen):
    """With `websockets`: serverInfo, advertise, subscribe to the scene, the first message."""
    from websockets.sync.client import connect

    with connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=10) as ws:
        assert ws.subprotocol == "foxglove.sdk.v1"
        info = json.loads(ws.recv(timeout=10))
        channels = json.loads(ws.recv(timeout=10))
        assert info["op"] == "serverInfo" and channels["op"] == "advertise"
        scene = next(c for c in channels["channels"] if c["topic"] == "/hooke/scene")
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 3, "channelId": scene["id"]}]}))
        for _ in range(200):
            log_frame(live, sim, seen)
            try:
                m = ws.recv(timeout=0.05)
            except TimeoutError:
                continue
            if isinstance(m, bytes) and m[0] == 1:  # messageData
                sub, log_time = struct.unpack_from("<IQ", m, 1)
                assert sub == 3
                return info, channels["channels"], log_time, m[13:]
    raise AssertionError("no scene message arrived")


def test_a_python_client_gets_the_scene_the_file_holds(tmp_path):
    pytest.importorskip("websockets", reason="the Python client needs the websockets package (the Node test covers the rest)")
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap.reader import make_reader

    sim = cloth_sim()
    path = tmp_path / "both.mcap"
    seen = {0: sim.positions}
    with hooke.LiveStream(sim, port=0, path=path) as live:
        info, channels, log_time, data = _python_client_sees(live.url, live, sim, seen)
    assert info["name"] == "hooke" and "time" in info["capabilities"]
    assert sorted(c["topic"] for c in channels) == TOPICS
    update = SceneUpdate.FromString(data)
    assert len(update.entities) == 1
    points = update.entities[0].triangles[0].points
    np.testing.assert_array_equal([[p.x, p.y, p.z] for p in points], seen[log_time])
    with open(path, "rb") as f:
        in_file = [m.data for _, c, m in make_reader(f).iter_messages(topics=["/hooke/scene"]) if m.log_time == log_time]
    assert in_file == [data]  # the same bytes, encoded once


def _npm_install():
    """Installs the Node client's packages into tests/node (once); the reason to skip, or None."""
    if shutil.which("node") is None or shutil.which("npm") is None:
        return "node and npm are not installed"
    marker = os.path.join(NODE_DIR, "node_modules", "@foxglove", "ws-protocol", "package.json")
    if os.path.exists(marker):
        with open(marker) as f:
            if json.load(f)["version"] == "0.8.0":
                return None
    try:
        r = subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=NODE_DIR, capture_output=True,
                           text=True, timeout=300)
    except subprocess.TimeoutExpired:
        return "npm ci timed out: @foxglove/ws-protocol 0.8.0 could not be installed"
    if r.returncode != 0:
        return f"@foxglove/ws-protocol 0.8.0 could not be installed (npm ci failed: {r.stderr.strip()[-300:]})"
    return None


def test_the_node_foxglove_client_decodes_the_scene():
    why = _npm_install()
    if why is not None:
        pytest.skip(why)
    sim = cloth_sim()
    seen = {0: sim.positions}
    with hooke.LiveStream(sim, port=0) as live:
        client = subprocess.Popen(["node", "live_client.js", live.url, "60"], cwd=NODE_DIR,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 90
        while client.poll() is None and time.monotonic() < deadline:
            log_frame(live, sim, seen)
            time.sleep(0.01)
        if client.poll() is None:
            client.kill()
        out, err = client.communicate(timeout=30)
    assert client.returncode == 0, f"node client exited {client.returncode}: {err}"
    found = json.loads(out.strip().splitlines()[-1])
    assert found["protocol"] == "foxglove.sdk.v1"
    assert found["server"] == "hooke" and "time" in found["capabilities"] and found["times"] >= 1
    assert sorted(c["topic"] for c in found["channels"]) == TOPICS
    scene = next(c for c in found["channels"] if c["topic"] == "/hooke/scene")
    assert (scene["schemaName"], scene["encoding"]) == ("foxglove.SceneUpdate", "protobuf")
    s = found["scene"]
    assert (s["entities"], s["triangle_lists"]) == (1, 1)
    np.testing.assert_array_equal(np.array(s["points"][0]), seen[int(s["log_time"])])
    e = found["energy"]
    assert set(e) >= {"t", "kinetic", "spring", "gravity", "contact", "total"} and np.isfinite(e["total"])


def test_hooke_run_foxglove_streams_and_writes_the_file(tmp_path, capsys):
    from hooke.cli import main

    scene = os.path.join(os.path.dirname(__file__), "..", "scenes", "pendulum.toml")
    out = tmp_path / "p.mcap"
    start = time.perf_counter()
    assert main(["run", scene, "-o", str(out), "--seconds", "0.3", "-q", "--foxglove", "0"]) == 0
    assert time.perf_counter() - start >= 0.3  # paced to real time
    assert "ws://127.0.0.1:" in capsys.readouterr().out
    r = hooke.read_recording(out)
    assert r.times[-1] == pytest.approx(0.3)
    with pytest.raises(SystemExit):
        main(["run", scene, "-o", str(out), "--foxglove", "70000"])
