"""Recordings: lossless round trip, an independent reader, truncated and corrupt files."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings

import numpy as np
import pytest

import hooke


def scene():
    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=10, cols=12, mass=0.5, stiffness=500.0, damping=0.05)
    b.fix(cloth.particles[[0, 11]])
    b.add_rope((0, 1.5, 0), (1, 1.5, 0), segments=5)
    b.add_sphere(center=(0.5, 0.6, 0.5), radius=0.3, stiffness=2e3, damping=2.0)
    b.add_plane(point=(0, -0.5, 0), normal=(0, 1, 0))
    return b.build()


@pytest.mark.parametrize("compression", ["zstd", "lz4", None])
def test_positions_read_back_bit_for_bit(tmp_path, compression):
    sim = hooke.Simulation(scene(), integrator="symplectic_euler", dt=2e-4)
    path = tmp_path / "run.mcap"
    logged, times = [], []
    with hooke.Recorder(path, sim, every=25, compression=compression) as rec:
        logged.append(sim.positions); times.append(sim.time)
        for _ in range(8):
            sim.step(25)
            rec.log()
            logged.append(sim.positions); times.append(sim.time)
    rec_ = hooke.read_recording(path)
    assert rec_.positions.shape == (9, sim.model.particle_count, 3)
    assert rec_.positions.tobytes() == np.array(logged).tobytes()
    np.testing.assert_allclose(rec_.times, times, atol=1e-9)
    np.testing.assert_allclose(rec_.energy["total"][-1], sim.energy().total, rtol=1e-12)
    info = rec_.model_info
    assert (info["integrator"], info["dt"], info["particle_count"], info["spring_count"]) == (
        "symplectic_euler", 2e-4, sim.model.particle_count, sim.model.spring_count)
    np.testing.assert_array_equal(info["springs"], sim.model.springs)


def test_exit_logs_the_final_state_once_and_run_logs_every_k_steps(tmp_path):
    sim = hooke.Simulation(scene(), integrator="verlet", dt=2e-4)
    with hooke.Recorder(tmp_path / "a.mcap", sim, every=10) as rec:
        sim.run(seconds=0.021, recorder=rec, progress=False)  # 105 steps: logs at 10, 20, ..., 100
    assert rec.closed and rec.frames == 1 + 10 + 1  # entry, ten in the run, the final state on exit
    r = hooke.read_recording(tmp_path / "a.mcap")
    assert r.positions[-1].tobytes() == sim.positions.tobytes()
    with hooke.Recorder(tmp_path / "b.mcap", sim, every=5) as rec:
        pass
    assert rec.frames == 1  # the state on entry was just logged


def test_file_is_finished_when_the_block_raises(tmp_path):
    sim = hooke.Simulation(scene(), dt=2e-4)
    with pytest.raises(KeyboardInterrupt):
        with hooke.Recorder(tmp_path / "k.mcap", sim) as rec:
            sim.step(3)
            raise KeyboardInterrupt
    with open(tmp_path / "k.mcap", "rb") as f:
        assert f.read()[-8:] == b"\x89MCAP0\r\n"
    assert len(hooke.read_recording(tmp_path / "k.mcap").times) == 2


def test_an_independent_reader_decodes_everything(tmp_path):
    from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
    from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    model = scene()
    sim = hooke.Simulation(model, integrator="rk4", dt=2e-4)
    path = tmp_path / "ind.mcap"
    with hooke.Recorder(path, sim, every=20) as rec:
        sim.run(seconds=0.02, recorder=rec, progress=False)
    counts = {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        protobuf = DecoderFactory()
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "the file must be chunked and indexed"
        scenes = summary.statistics.channel_message_counts[
            next(c.id for c in summary.channels.values() if c.topic == "/hooke/scene")]
        assert 2 <= scenes <= rec.frames  # at most 60 per simulated second, always the first and last
        assert summary.statistics.message_count == 3 * rec.frames + scenes
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["hooke"]["integrator"] == "rk4" and int(meta["hooke"]["particle_count"]) == model.particle_count
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/hooke/energy":
                e = json.loads(message.data)
                assert set(e) >= {"t", "kinetic", "spring", "gravity", "contact", "total"}
                continue
            assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
            decoded = protobuf.decoder_for(channel.message_encoding, schema)(message.data)  # the file's own schema
            assert decoded.DESCRIPTOR.full_name == schema.name
            # and with the official Foxglove definitions
            official = {"/hooke/particles": PointCloud, "/hooke/scene": SceneUpdate, "/tf": FrameTransforms}[channel.topic]
            assert official.FromString(message.data) == official.FromString(decoded.SerializeToString())
            decoded = official.FromString(message.data)
            if channel.topic == "/hooke/particles":
                assert schema.name == "foxglove.PointCloud"
                assert [f.name for f in decoded.fields] == ["x", "y", "z"] and decoded.point_stride == 24
                assert all(f.type == 8 for f in decoded.fields)  # FLOAT64
                assert len(decoded.data) == 24 * model.particle_count
            elif channel.topic == "/hooke/scene":
                assert schema.name == "foxglove.SceneUpdate"
                ids = {e.id for e in decoded.entities}
                assert {"springs", "body0", "obstacle0", "obstacle1"} <= ids
                springs = next(e for e in decoded.entities if e.id == "springs")
                cloth = set(model.bodies[0].particles.tolist())
                loose = [s for s in model.springs.tolist() if not (s[0] in cloth and s[1] in cloth)]
                assert list(springs.lines[0].indices) == [k for s in loose for k in s]  # the cloth draws its own
                body = next(e for e in decoded.entities if e.id == "body0")
                assert len(body.triangles[0].indices) == 3 * 2 * 9 * 11
            elif channel.topic == "/tf":
                assert schema.name == "foxglove.FrameTransforms"
                t = decoded.transforms[0]
                assert (t.parent_frame_id, t.child_frame_id) == ("map", "world")
                assert t.rotation.x == pytest.approx(np.sqrt(0.5)) and t.rotation.w == pytest.approx(np.sqrt(0.5))
    assert counts == {**{t: rec.frames for t in ("/hooke/particles", "/hooke/energy", "/tf")}, "/hooke/scene": scenes}


def test_truncated_and_corrupt_files(tmp_path):
    sim = hooke.Simulation(scene(), dt=2e-4)
    path = tmp_path / "full.mcap"
    with hooke.Recorder(path, sim, every=10, compression=None) as rec:
        for _ in range(200):
            sim.step(1)
            rec.log()
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.warns(RuntimeWarning, match="cut.mcap"):
        r = hooke.read_recording(cut)
    assert 0 < len(r.times) < 201
    full = hooke.read_recording(path)
    assert r.positions.tobytes() == full.positions[: len(r.times)].tobytes()
    with pytest.raises(ValueError, match="not an MCAP file"):
        (tmp_path / "junk.mcap").write_bytes(b"hello world, not mcap")
        hooke.read_recording(tmp_path / "junk.mcap")
    with pytest.raises(OSError, match="missing.mcap"):
        hooke.read_recording(tmp_path / "missing.mcap")
    with pytest.raises(ValueError, match="unknown compression"):
        hooke.Recorder(tmp_path / "x.mcap", sim, compression="gzip")
    with pytest.raises(ValueError, match="every must be an int >= 1"):
        hooke.Recorder(tmp_path / "x.mcap", sim, every=0)


def test_corrupt_chunk_raises(tmp_path):
    sim = hooke.Simulation(scene(), dt=2e-4)
    path = tmp_path / "c.mcap"
    with hooke.Recorder(path, sim, compression="zstd") as rec:
        sim.step(5)
    data = bytearray(path.read_bytes())
    i = data.find(b"zstd")  # inside the first chunk header: flip bytes of its compressed payload
    assert i > 0
    for k in range(i + 40, i + 60):
        data[k] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError):
        hooke.read_recording(path)


def test_a_killed_writer_leaves_a_readable_file(tmp_path):
    path = tmp_path / "killed.mcap"
    script = textwrap.dedent(f"""
        import hooke, sys
        b = hooke.ModelBuilder()
        b.add_cloth(rows=30, cols=30)
        sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-4)
        rec = hooke.Recorder({str(path)!r}, sim, every=1)
        rec.log()
        print("started", flush=True)
        while True:
            sim.step(1)
            rec.log()
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "started"
    deadline = time.time() + 20
    while (not path.exists() or path.stat().st_size < 2_000_000) and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    with pytest.warns(RuntimeWarning, match="writer did not finish|ends mid-record"):
        r = hooke.read_recording(path)
    assert len(r.times) > 5
    assert np.isfinite(r.positions).all() and r.positions.shape[1:] == (900, 3)


def test_a_flipped_byte_in_an_uncompressed_chunk_fails_its_crc(tmp_path):
    sim = hooke.Simulation(scene(), dt=2e-4)
    path = tmp_path / "crc.mcap"
    with hooke.Recorder(path, sim, compression=None) as rec:
        for _ in range(5):
            sim.step(10)
            rec.log()
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # inside the chunk's positions: the protobuf still decodes
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="(?i)crc"):
        hooke.read_recording(path)


def _first_chunk_payload(data):
    """Offset and length of the first chunk's (compressed) records, walking the top-level records."""
    pos = 8  # magic
    while pos < len(data):
        op, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        if op == 0x06:  # Chunk: start, end, uncompressed size, crc, compression, compressed size, records
            p = pos + 9 + 8 + 8 + 8 + 4
            p += 4 + int.from_bytes(data[p:p + 4], "little")
            size = int.from_bytes(data[p:p + 8], "little")
            return p + 8, size
        pos += 9 + length
    raise AssertionError("no chunk")


@pytest.mark.parametrize("compression", ["zstd", "lz4", None])
@pytest.mark.parametrize("where", ["start", "middle"])
def test_a_corrupt_chunk_in_a_complete_file_raises_instead_of_reading_as_truncated(tmp_path, compression, where):
    # Flipped bytes at the start of an uncompressed chunk break its first record's header: the
    # reader stops on a parse error before it reaches the chunk's CRC, and a complete file must
    # not pass that off as a cut-off one.
    sim = hooke.Simulation(scene(), dt=2e-4)
    path = tmp_path / "c.mcap"
    with hooke.Recorder(path, sim, compression=compression) as rec:
        sim.step(5)
        rec.log()
    data = bytearray(path.read_bytes())
    start, size = _first_chunk_payload(data)
    at = start if where == "start" else start + size // 2
    for k in range(at, at + 16):
        data[k] ^= 0xFF
    path.write_bytes(bytes(data))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning ("truncated") would be the wrong answer
        with pytest.raises(ValueError, match="c.mcap"):
            hooke.read_recording(path)


def test_point_cloud_messages_are_the_canonical_protobuf_encoding(tmp_path):
    # The recorder writes PointCloud.data by hand after the other fields: the bytes must be
    # exactly what a protobuf library writes for the same message, and data the raw positions.
    from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
    from mcap.reader import make_reader

    sim = hooke.Simulation(scene(), integrator="symplectic_euler", dt=2e-4)
    logged = []
    with hooke.Recorder(tmp_path / "p.mcap", sim, every=7) as rec:
        logged.append(sim.positions.tobytes())
        for _ in range(5):
            sim.step(7)
            rec.log()
            logged.append(sim.positions.tobytes())
    clouds = []
    with open(tmp_path / "p.mcap", "rb") as f:
        for _, channel, message in make_reader(f, validate_crcs=True).iter_messages(topics=["/hooke/particles"]):
            clouds.append(message.data)
    assert len(clouds) == len(logged)
    for data, x in zip(clouds, logged):
        decoded = PointCloud.FromString(data)
        assert decoded.SerializeToString() == data
        assert decoded.data == x
        assert decoded.frame_id == "world" and decoded.point_stride == 24


def test_scene_updates_are_the_canonical_protobuf_encoding(tmp_path):
    # The recorder writes SceneUpdate by hand from the positions, with the styles and index
    # lists encoded once: the bytes must be what a protobuf library writes for the message,
    # for loose springs, a cloth, a soft body drawn through its embedded surface and obstacles,
    # and the points those of the logged frame.
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap.reader import make_reader

    b = hooke.ModelBuilder()
    cloth = b.add_cloth(rows=6, cols=5, mass=0.5, stiffness=500.0, damping=0.05)
    b.fix(cloth.particles[[0, 4]])
    b.add_rope((0, 1.5, 0), (1, 1.5, 0), segments=4)
    tets = hooke.mesh.translated(hooke.mesh.tet_box((0.4, 0.4, 0.4), (2, 2, 2)), (0.5, 2.0, 0.5))
    surface = hooke.mesh.translated(hooke.mesh.sphere(0.15, 1), (0.5, 2.0, 0.5))
    soft = b.add_soft_body(tets, density=100.0, stiffness=1e3, damping=1.0, surface=surface)
    b.add_sphere(center=(0.5, 0.6, 0.5), radius=0.3, stiffness=2e3, damping=2.0)
    b.add_plane(point=(0, -0.5, 0), normal=(0, 1, 0))
    model = b.build()
    sim = hooke.Simulation(model, integrator="symplectic_euler", dt=1e-3)
    logged = {}
    with hooke.Recorder(tmp_path / "s.mcap", sim, every=20) as rec:
        logged[round(sim.time * 1e9)] = sim.positions.copy()
        for _ in range(4):
            sim.step(20)  # 20 ms apart: every frame carries a scene update
            rec.log()
            logged[round(sim.time * 1e9)] = sim.positions.copy()
    scenes = 0
    with open(tmp_path / "s.mcap", "rb") as f:
        for _, _, message in make_reader(f, validate_crcs=True).iter_messages(topics=["/hooke/scene"]):
            decoded = SceneUpdate.FromString(message.data)
            assert decoded.SerializeToString() == message.data
            x = logged[message.log_time]
            entities = {e.id: e for e in decoded.entities}
            assert set(entities) == {"springs", "body0", "body2", "obstacle0", "obstacle1"}
            springs = entities["springs"].lines[0]
            assert np.array_equal([(p.x, p.y, p.z) for p in springs.points], x)
            covered = set(cloth.particles.tolist()) | set(soft.particles.tolist())
            loose = [s for s in model.springs.tolist() if not (s[0] in covered and s[1] in covered)]
            assert list(springs.indices) == [k for s in loose for k in s]
            tri = entities["body0"].triangles[0]
            assert np.array_equal([(p.x, p.y, p.z) for p in tri.points], x[cloth.particles])
            tri = entities["body2"].triangles[0]
            assert np.allclose([(p.x, p.y, p.z) for p in tri.points], soft.surface_vertices(x), rtol=0, atol=1e-12)
            assert len(tri.indices) == 3 * len(surface.triangles)
            scenes += 1
    assert scenes == len(logged) == 5


def test_zstd_chunks_are_compressed(tmp_path):
    # The recorder asks mcap for one of zstd's fast (negative) levels through a u32 option; the
    # chunks must still be zstd and smaller than their contents (a cloth at rest compresses well).
    from mcap.reader import make_reader

    sim = hooke.Simulation(scene(), integrator="symplectic_euler", dt=2e-4)
    with hooke.Recorder(tmp_path / "z.mcap", sim, every=1) as rec:
        for _ in range(20):
            sim.step(1)
            rec.log()
    with open(tmp_path / "z.mcap", "rb") as f:
        chunks = make_reader(f, validate_crcs=True).get_summary().chunk_indexes
    assert chunks and all(c.compression == "zstd" for c in chunks)
    assert sum(c.compressed_size for c in chunks) < 0.5 * sum(c.uncompressed_size for c in chunks)
    assert len(hooke.read_recording(tmp_path / "z.mcap").times) == 21


def test_a_recorder_dropped_on_another_thread_still_finishes_its_file(tmp_path):
    # made and logged on a worker thread (as a dask worker or a thread pool does), dropped on
    # the main one without close(): the file is finished all the same, summary included
    import gc
    import threading

    path = str(tmp_path / "thread.mcap")
    box = []

    def work():
        sim = hooke.Simulation(scene(), integrator="symplectic_euler", dt=2e-4)
        rec = hooke.Recorder(path, sim, every=5)
        rec.log()
        sim.step(5)
        rec.log()
        box.append(rec)

    t = threading.Thread(target=work)
    t.start()
    t.join()
    box.clear()
    gc.collect()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a file without its summary would warn
        rec = hooke.read_recording(path)
    assert len(rec.times) == 2


def test_obstacle_meshes_are_counted_and_drawn(tmp_path):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    b = hooke.ModelBuilder()
    b.add_particle((0.0, 2.0, 0.0))
    b.add_plane(point=(0, 0, 0), normal=(0, 1, 0))
    table = hooke.mesh.box((0.8, 0.1, 0.8))
    b.add_obstacle_mesh(table.vertices, table.triangles, stiffness=1e4)
    model = b.build()
    assert model.obstacle_count == 1 and model.obstacle_mesh_count == 1
    assert "obstacle_meshes=1" in repr(model)
    path = str(tmp_path / "mesh.mcap")
    sim = hooke.Simulation(model, integrator="symplectic_euler", dt=1e-3)
    with hooke.Recorder(path, sim):
        sim.step(3)
    assert hooke.read_recording(path).model_info["obstacle_mesh_count"] == 1
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        scene = next(m for _, c, _, m in reader.iter_decoded_messages(topics=["/hooke/scene"]))
    drawn = {e.id: e for e in scene.entities}
    tri = drawn["obstacle_mesh0"].triangles[0]
    pts = np.array([[p.x, p.y, p.z] for p in tri.points])
    np.testing.assert_array_equal(pts, table.vertices)
    np.testing.assert_array_equal(np.array(tri.indices).reshape(-1, 3), table.triangles)


_SCAN = r"""
import sys, warnings
import numpy as np
import hooke

path, out, compression, stride = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
compression = None if compression == "none" else compression
b = hooke.ModelBuilder()
b.add_rope((0, 1, 0), (1, 1, 0), segments=4)
sim = hooke.Simulation(b.build(), integrator="verlet", dt=1e-3)
with hooke.Recorder(path, sim, every=50, compression=compression) as rec:
    sim.run(seconds=0.5, recorder=rec, progress=False)
good = hooke.read_recording(path)
data = open(path, "rb").read()
counts = {"ok": 0, "warned": 0, "ValueError": 0, "unchanged": 0}
for k in range(0, len(data), stride):
    for value in (0xFF, data[k] ^ 0x01) if stride > 1 else (0xFF,):
        if value == data[k]:
            counts["unchanged"] += 1
            continue
        bad = bytearray(data)
        bad[k] = value
        with open(out, "wb") as f:
            f.write(bad)
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            try:
                r = hooke.read_recording(out)
            except ValueError:
                counts["ValueError"] += 1
                continue
        # whatever is returned is the true data (a prefix of it), never a corrupted value
        n = len(r.times)
        assert n <= len(good.times), (k, value, n)
        assert r.positions.tobytes() == good.positions[:n].tobytes(), (k, value)
        assert r.times.tobytes() == good.times[:n].tobytes(), (k, value)
        counts["warned" if seen or n < len(good.times) else "ok"] += 1
        if n < len(good.times):
            assert seen, (k, value, "fewer frames without a warning")
print(len(data), counts["ok"], counts["warned"], counts["ValueError"], counts["unchanged"])
"""


@pytest.mark.parametrize("compression, stride", [("lz4", 1), ("zstd", 4), ("none", 4)])
def test_every_single_byte_corruption_of_a_recording_is_an_exception_or_the_true_data(tmp_path, compression, stride):
    # Each byte of a small recording (lz4: every byte; zstd and none: every 4th) set to 0xFF
    # (and, with a stride, also flipped in its lowest bit): the reader raises ValueError, or
    # warns and returns a prefix of the true frames, or returns them all (a byte of the
    # summary, which the data does not depend on). In a subprocess, so that an abort (the mcap
    # crate's reader allocated what corrupt lengths asked for: 376 of 15 000 offsets did) fails
    # the test instead of killing pytest.
    proc = subprocess.run(
        [sys.executable, "-c", _SCAN, str(tmp_path / "r.mcap"), str(tmp_path / "bad.mcap"), compression, str(stride)],
        capture_output=True, text=True, timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    size, ok, warned, errors, unchanged = map(int, proc.stdout.split())
    tried = ok + warned + errors
    assert tried + unchanged >= size // stride  # every offset tried (a byte already 0xFF: not changed)
    assert errors > tried // 3  # the data section is covered by CRCs and length checks; the summary is not read


def test_a_cut_off_chunk_with_a_flipped_bit_is_never_returned_as_data(tmp_path):
    b = hooke.ModelBuilder()
    b.add_rope((0, 1, 0), (1, 1, 0), segments=4)
    sim = hooke.Simulation(b.build(), integrator="verlet", dt=1e-3)
    path = tmp_path / "u.mcap"
    with hooke.Recorder(path, sim, every=50, compression=None) as rec:
        sim.run(seconds=0.5, recorder=rec, progress=False)
    good = hooke.read_recording(path)
    data = bytearray(path.read_bytes())
    start, size = _first_chunk_payload(data)
    x = good.positions[-1, 2, 0]
    at = data.rfind(np.float64(x).tobytes(), start, start + size)
    assert at > 0
    data[at + 7] ^= 0x40  # the exponent: 0.49 becomes about 1e308
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(bytes(data[: start + size - 100]))
    with pytest.warns(RuntimeWarning, match="cut.mcap"):
        r = hooke.read_recording(cut)
    assert len(r.times) < len(good.times)  # the cut chunk's frames are not returned
    assert np.isfinite(r.positions).all() and (np.abs(r.positions) < 10).all()
    assert r.positions.tobytes() == good.positions[: len(r.times)].tobytes()


def _rope_sim(segments=4):
    b = hooke.ModelBuilder()
    b.add_rope((0, 1, 0), (1, 1, 0), segments=segments)
    return hooke.Simulation(b.build(), integrator="verlet", dt=1e-3)


def test_a_second_recorder_on_an_open_file_is_refused_and_the_first_keeps_its_frames(tmp_path):
    sim = _rope_sim()
    path = tmp_path / "one.mcap"
    with hooke.Recorder(path, sim, every=1) as first:
        sim.run(seconds=0.2, recorder=first, progress=False)
        with pytest.raises(ValueError, match="another Recorder of this process is writing this file"):
            hooke.Recorder(path, sim)
        with pytest.raises(ValueError, match="another Recorder"):  # the same file by another name
            hooke.Recorder(tmp_path / "." / "one.mcap", sim)
    assert len(hooke.read_recording(path).times) == first.frames == 201
    with hooke.Recorder(path, sim) as again:  # closed files can be written anew
        pass
    assert again.frames == 1


def test_a_recorder_is_bound_to_its_simulation(tmp_path):
    sim, other = _rope_sim(4), _rope_sim(7)
    rec = hooke.Recorder(tmp_path / "bound.mcap", sim)
    with pytest.raises(AttributeError):
        rec.sim = other
    with pytest.raises(ValueError, match="records a simulation of 5 particles, not one of 8"):
        rec._native.log(other)
    rec.log()
    sim.step(5)
    rec.close()  # logs the final state
    assert len(hooke.read_recording(tmp_path / "bound.mcap").times) == 2


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full on this system")
def test_a_full_disk_raises_oserror_with_enospc_naming_the_file():
    import errno

    sim = _rope_sim(200)
    with pytest.raises(OSError) as info:
        with hooke.Recorder("/dev/full", sim, every=1, compression=None) as rec:
            sim.run(seconds=0.5, recorder=rec, progress=False)
    assert info.value.errno == errno.ENOSPC and "/dev/full" in str(info.value)


_INTERRUPTED = r"""
import signal, sys, threading, time
import hooke

mode, path = sys.argv[1], sys.argv[2]
b = hooke.ModelBuilder()
b.add_cloth(rows=20, cols=20)
sim = hooke.Simulation(b.build(), integrator="symplectic_euler", dt=1e-4)
sent = []
def interrupt():
    time.sleep(0.5)
    sent.append(time.perf_counter())
    signal.raise_signal(signal.SIGINT)
threading.Thread(target=interrupt, daemon=True).start()
try:
    if mode == "step":
        sim.step(10**8)
    elif mode == "run":
        sim.run(1e4, progress=False)
    else:
        with hooke.Recorder(path, sim, every=100) as rec:
            sim.run(1e4, progress=False, recorder=rec)
except KeyboardInterrupt:
    print(time.perf_counter() - sent[0], sim.steps)
"""


@pytest.mark.parametrize("mode", ["step", "run", "record"])
def test_ctrl_c_stops_step_and_run_promptly_and_leaves_a_readable_recording(tmp_path, mode):
    path = tmp_path / "interrupted.mcap"
    proc = subprocess.run([sys.executable, "-c", _INTERRUPTED, mode, str(path)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    latency, steps = proc.stdout.split()
    # 50 ms between signal checks; the bound leaves room for a loaded machine
    assert float(latency) < 1.0, latency
    assert 0 < int(steps) < 10**7
    if mode == "record":
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # finished: no truncation warning
            r = hooke.read_recording(path)
        assert r.times[-1] == pytest.approx(int(steps) * 1e-4)


def _scene_line_lists(path):
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
    from mcap.reader import make_reader

    lines = []
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=["/hooke/scene"]):
            update = SceneUpdate()
            update.ParseFromString(message.data)
            lines += [(e.id, len(line.points), len(line.indices)) for e in update.entities for line in e.lines]
    return lines


def test_draw_springs_writes_every_spring_as_a_line_list(tmp_path):
    model = scene()
    sim = hooke.Simulation(model, integrator="symplectic_euler", dt=2e-4)
    with hooke.Recorder(tmp_path / "s.mcap", sim, every=10, draw=("springs",)) as rec:
        sim.run(seconds=0.004, recorder=rec, progress=False)
    lines = _scene_line_lists(tmp_path / "s.mcap")
    assert lines
    for entity, points, indices in lines:
        assert entity == "springs" and points == model.particle_count and indices == 2 * model.spring_count
    # the default draws only the springs no surface draws (the rope's); unknown names are refused
    sim = hooke.Simulation(model, integrator="symplectic_euler", dt=2e-4)
    with hooke.Recorder(tmp_path / "d.mcap", sim) as rec:
        pass
    loose = {i for _, _, i in _scene_line_lists(tmp_path / "d.mcap")}
    assert len(loose) == 1 and 0 < loose.pop() < 2 * model.spring_count
    with pytest.raises(ValueError, match="edges"):
        hooke.Recorder(tmp_path / "x.mcap", sim, draw=("surfaces", "edges"))
    with pytest.raises(TypeError):
        hooke.Recorder(tmp_path / "x.mcap", sim, draw="springs")


def test_recorder_at_a_frame_rate_logs_the_steps_nearest_the_frame_times(tmp_path):
    # the default is 60 frames per simulated second; at dt = 1e-3 a frame is 16.67 steps
    sim = hooke.Simulation(scene(), integrator="implicit_euler", dt=1e-3)
    with hooke.Recorder(tmp_path / "f.mcap", sim) as rec:
        assert (rec.every, rec.fps) == (None, 60.0)
        sim.run(seconds=0.1, recorder=rec, progress=False)  # frames 1..6 at 1/60 .. 6/60 s
        sim.run(seconds=0.01, recorder=rec, progress=False)  # 0.11 s: no frame is due (7/60 s)
    r = hooke.read_recording(tmp_path / "f.mcap")
    expect = [0.0] + [round(k / 60 / 1e-3) * 1e-3 for k in range(1, 7)] + [0.11]  # entry, frames, exit
    np.testing.assert_allclose(r.times, expect, atol=1e-12)
    assert all(abs(t - k / 60) <= 0.5e-3 for k, t in enumerate(r.times[:7]))
    # faster than the steps: one frame a step, never two
    sim = hooke.Simulation(scene(), integrator="implicit_euler", dt=1e-3)
    with hooke.Recorder(tmp_path / "g.mcap", sim, fps=2500) as rec:
        sim.run(seconds=0.005, recorder=rec, progress=False)
    assert rec.frames == 1 + 5
    # every= keeps its meaning, and the two do not mix
    assert hooke.Recorder._schedule(1e-4, 60.0, 499) == 500
    with pytest.raises(ValueError, match="not both"):
        hooke.Recorder(tmp_path / "x.mcap", sim, every=10, fps=60)
    for bad in (0, -1.0, float("nan"), True, "60"):
        with pytest.raises(ValueError, match="fps must be a finite number > 0"):
            hooke.Recorder(tmp_path / "x.mcap", sim, fps=bad)
