"""hooke.sweep: parameter sweeps on Dask (a local cluster and separately started processes),
bit-for-bit against serial runs, resuming, failures, overrides of TOML scenes, the CLI."""

import doctest
import importlib
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import hooke
from hooke.cli import main
from hooke.scene_file import load_scene

sweep_module = importlib.import_module("hooke.sweep")  # hooke.sweep is the function
from hooke.sweep import grid, load_sweep, override, run_id, run_one  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent

try:
    import cloudpickle
    import distributed
except ImportError:  # pragma: no cover - dask is an optional dependency
    distributed = None

needs_dask = pytest.mark.skipif(distributed is None, reason="dask.distributed is not installed: pip install hooke[dask]")

if distributed is not None:
    # pytest imports this file by path, so the workers cannot import it: ship its scene
    # functions by value
    cloudpickle.register_pickle_by_value(sys.modules[__name__])


def chain(params):
    """The scene of most tests: a rope of 4 segments pinned at one end, swinging down; 100 steps."""
    b = hooke.ModelBuilder(gravity=(0, -9.81, 0))
    r = b.add_rope((0, 0, 0), (1, 0, 0), segments=4, mass=0.5, stiffness=params["k"], damping=params.get("c", 0.01))
    b.fix(r.particles[[0]])
    return b.build(), {"integrator": params.get("integrator", "rk4"), "dt": params.get("dt", 1e-3),
                       "steps": params.get("steps", 100), "record_every": 10}


def broken_disk(params):
    """A scene function that fails as infrastructure does (an OSError): not the run's fault."""
    raise OSError(f"disk went away (k = {params['k']})")


def serial_reference(params, path):
    """The run done the plain way, in this process: Simulation, Recorder, Simulation.run."""
    model, opts = chain(params)
    sim = hooke.Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    with hooke.Recorder(path, sim, every=opts["record_every"]) as rec:
        sim.run(seconds=opts["steps"] * opts["dt"], progress=False, recorder=rec)
    return hooke.read_recording(path)


TINY_SCENE = """
[simulation]
integrator = "symplectic_euler"
dt = 1e-3
seconds = 0.05
record_every = 10

[model]
fix = [0]

[[particles]]
position = [0.0, 0.0, 0.0]

[[particles]]
position = [0.0, -1.1, 0.0]

[[springs]]
i = 0
j = 1
stiffness = 100.0
rest_length = 1.0
"""


@pytest.fixture(scope="module")
def client():
    """One local cluster of 2 single-threaded worker processes, shared by the module's tests."""
    if distributed is None:
        pytest.skip("dask.distributed is not installed: pip install hooke[dask]")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


# ---- no Dask needed ----------------------------------------------------------------------


def test_grid_is_the_cartesian_product_first_axis_slowest():
    assert grid(a=[1, 2], b=["x", "y", "z"]) == [
        {"a": 1, "b": "x"}, {"a": 1, "b": "y"}, {"a": 1, "b": "z"},
        {"a": 2, "b": "x"}, {"a": 2, "b": "y"}, {"a": 2, "b": "z"},
    ]
    # a mapping for dotted keys comes first; numpy values become plain JSON values
    g = grid({"springs.stiffness": np.array([1.0, 2.0])}, dt=(1e-3,))
    assert g == [{"springs.stiffness": 1.0, "dt": 1e-3}, {"springs.stiffness": 2.0, "dt": 1e-3}]
    assert [list(p) for p in g] == [["springs.stiffness", "dt"]] * 2 and type(g[0]["springs.stiffness"]) is float
    assert grid() == [{}]


@pytest.mark.parametrize("call, message", [
    (lambda: grid(dt=1e-3), "grid axis 'dt': expected a list of values, got 0.001"),
    (lambda: grid(name="rk4"), "grid axis 'name': expected a list of values"),
    (lambda: grid(dt=[]), "grid axis 'dt' has no values"),
    (lambda: grid({"dt": [1]}, dt=[2]), "grid axis 'dt' given twice"),
])
def test_grid_rejects_bad_axes(call, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        call()


def test_run_id_is_a_hash_of_the_canonical_params():
    a = run_id({"k": 100.0, "dt": 1e-3})
    assert a == run_id({"dt": 1e-3, "k": 100.0}) == run_id({"dt": np.float64(1e-3), "k": 100.0})
    assert len(a) == 12 and int(a, 16) >= 0
    assert a != run_id({"k": 100.0, "dt": 2e-3}) and a != run_id({"k": 100.0})
    with pytest.raises(TypeError, match="is not a JSON value"):
        run_id({"k": object()})


def test_override_puts_dotted_keys_into_the_scene():
    scene = {"simulation": {"integrator": {"name": "verlet", "constraint_iterations": 5}},
             "model": {"fix": [0]}, "springs": [{"i": 0, "j": 1}, {"i": 1, "j": 2}], "sphere": {"radius": 0.3}}
    s = override(scene, {"dt": 5e-4, "simulation.seconds": 2.0, "simulation.integrator.constraint_iterations": 20,
                         "model.gravity": [0, 0, -9.81], "springs.stiffness": 50.0, "springs.1.damping": 0.5,
                         "sphere.radius": 0.4})
    assert s["simulation"] == {"integrator": {"name": "verlet", "constraint_iterations": 20}, "dt": 5e-4, "seconds": 2.0}
    assert s["model"] == {"fix": [0], "gravity": [0, 0, -9.81]}
    assert s["springs"] == [{"i": 0, "j": 1, "stiffness": 50.0}, {"i": 1, "j": 2, "stiffness": 50.0, "damping": 0.5}]
    assert s["sphere"] == [{"radius": 0.4}]
    assert scene["springs"] == [{"i": 0, "j": 1}, {"i": 1, "j": 2}] and "dt" not in scene["simulation"]  # a copy
    # a whole integrator table first, then its options
    t = override({"simulation": {"integrator": "rk4"}},
                 {"simulation.integrator.solver": "cg", "simulation.integrator": {"name": "implicit_euler"}})
    assert t["simulation"]["integrator"] == {"name": "implicit_euler", "solver": "cg"}


@pytest.mark.parametrize("key, message", [
    ("stiffness", "params key 'stiffness': unknown table 'stiffness'; expected integrator, dt, seconds"),
    ("springs.stifness", "params key 'springs.stifness': [[springs]] has no key 'stifness'; expected one of: i, j, "
                         "stiffness, damping, rest_length"),
    ("springs.2.stiffness", "params key 'springs.2.stiffness': the scene has 2 [[springs]] entries (0 to 1), not 2"),
    ("springs.x.stiffness", "params key 'springs.x.stiffness': 'x' is not an entry number of [[springs]]"),
    ("cloth.stiffness", "params key 'cloth.stiffness': the scene has no [[cloth]]"),
    ("simulation.dtt", "params key 'simulation.dtt': [simulation] has no key 'dtt'; expected one of: integrator, dt"),
    ("model.mass", "params key 'model.mass': [model] has no key 'mass'; expected one of: gravity, spring_law, fix"),
    ("simulation.integrator.solver", "the scene's integrator is 'rk4', not a table"),
    ("springs", "params key 'springs': expected 'springs.<key>' or 'springs.<n>.<key>'"),
])
def test_override_rejects_unknown_keys_by_name(key, message):
    scene = {"simulation": {"integrator": "rk4"}, "springs": [{"i": 0, "j": 1}, {"i": 1, "j": 2}]}
    with pytest.raises(ValueError) as e:
        override(scene, {key: 1.0})
    assert message in str(e.value)


def test_sweep_without_dask_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)  # makes `import distributed` fail
    with pytest.raises(ImportError, match=r"pip install hooke\[dask\]"):
        hooke.sweep(chain, [{"k": 1.0}], out_dir=tmp_path)
    assert main(["sweep", str(ROOT / "scenes" / "sweeps" / "rope.toml"), "--out", str(tmp_path)]) == 1
    assert not any(tmp_path.iterdir())


def test_the_sweep_module_examples_pass():
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in finder.find(sweep_module, "hooke.sweep"):
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.attempted >= 6 and res.failed == 0


def test_the_overrides_module_examples_pass():
    import hooke.overrides

    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in finder.find(hooke.overrides, "hooke.overrides"):
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.attempted >= 5 and res.failed == 0
    assert (sweep_module.grid, sweep_module.override, sweep_module.run_id) == (
        hooke.overrides.grid, hooke.overrides.override, hooke.overrides.run_id)  # still public in hooke.sweep


def test_run_one_in_process_records_and_summarises(tmp_path):
    res = run_one(chain, {"k": 100.0}, tmp_path)
    assert res["status"] == res["outcome"] == "ok" and res["error"] is None and not res["skipped"]
    s = res["summary"]
    assert s["steps"] == 100 and s["time"] == pytest.approx(0.1) and s["frames"] == 11 and s["pid"] == os.getpid()
    assert s["particle_count"] == 5 and s["spring_count"] == 4 and s["integrator"] == "rk4" and not s["diverged"]
    assert s["max_speed"] > 0.5 and s["final_energy"]["gravity"] < s["initial_energy"]["gravity"]
    ref = serial_reference({"k": 100.0}, tmp_path / "ref.mcap")
    rec = hooke.read_recording(res["recording"])
    assert np.array_equal(rec.times, ref.times) and np.array_equal(rec.positions, ref.positions)
    stored = json.loads((tmp_path / f"{res['run_id']}.json").read_text())
    assert stored["status"] == "ok" and stored["params"] == {"k": 100.0} and stored["recording"] == f"{res['run_id']}.mcap"
    assert stored["recording_bytes"] == os.path.getsize(res["recording"]) and stored["summary"] == s
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f"{res['run_id']}.json", f"{res['run_id']}.mcap", "ref.mcap"])
    again = run_one(chain, {"k": 100.0}, tmp_path)
    assert again["status"] == "skipped" and again["outcome"] == "ok" and again["skipped"] and again["summary"] == s


# ---- on Dask -----------------------------------------------------------------------------


@needs_dask
def test_eight_runs_on_two_worker_processes_equal_serial_runs_bit_for_bit(client, tmp_path):
    params = grid(k=[50.0, 100.0, 200.0, 400.0], c=[0.0, 0.05])
    results = hooke.sweep(chain, params, out_dir=tmp_path / "runs", client=client, progress=False)
    assert [r["params"] for r in results] == params and [r["index"] for r in results] == list(range(8))
    assert [r["status"] for r in results] == ["ok"] * 8, [r["error"] for r in results]
    assert len({r["run_id"] for r in results}) == 8
    pids = {r["summary"]["pid"] for r in results}
    assert len(pids) == 2 and os.getpid() not in pids  # both worker processes ran some
    for p, r in zip(params, results):
        assert r["recording"] == str(tmp_path / "runs" / f"{run_id(p)}.mcap")
        rec = hooke.read_recording(r["recording"])
        ref = serial_reference(p, tmp_path / "ref.mcap")
        assert rec.positions.shape == (11, 5, 3)
        assert np.array_equal(rec.times, ref.times) and np.array_equal(rec.positions, ref.positions)
        assert np.array_equal(rec.energy["total"], ref.energy["total"])
    # the runs differ from each other: the params did reach the scene
    finals = {hooke.read_recording(r["recording"]).positions[-1].tobytes() for r in results}
    assert len(finals) == 8


@needs_dask
def test_resume_skips_finished_runs_and_redoes_missing_or_partial_ones(client, tmp_path):
    params = grid(k=[100.0, 200.0, 300.0, 400.0])
    first = hooke.sweep(chain, params, out_dir=tmp_path, client=client, progress=False)
    assert [r["status"] for r in first] == ["ok"] * 4
    before = [hooke.read_recording(r["recording"]).positions for r in first]
    mcap = [pathlib.Path(r["recording"]) for r in first]
    summary = [m.with_suffix(".json") for m in mcap]
    kept = (mcap[0].stat().st_mtime_ns, summary[0].stat().st_mtime_ns)
    mcap[1].unlink()
    summary[1].unlink()  # run 1: gone
    summary[2].unlink()
    with open(mcap[2], "r+b") as f:  # run 2: interrupted while recording (a partial file, no summary)
        f.truncate(mcap[2].stat().st_size // 2)
    with open(mcap[3], "r+b") as f:  # run 3: the recording does not match its summary
        f.truncate(mcap[3].stat().st_size - 1)
    second = hooke.sweep(chain, params, out_dir=tmp_path, client=client, progress=False)
    assert [r["status"] for r in second] == ["skipped", "ok", "ok", "ok"]
    assert [r["outcome"] for r in second] == ["ok"] * 4 and [r["skipped"] for r in second] == [True, False, False, False]
    assert second[0]["summary"] == first[0]["summary"]  # the stored result
    assert (mcap[0].stat().st_mtime_ns, summary[0].stat().st_mtime_ns) == kept  # not rewritten
    for r, x in zip(second, before):
        assert np.array_equal(hooke.read_recording(r["recording"]).positions, x)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]  # no temporary files left
    third = hooke.sweep(chain, params, out_dir=tmp_path, client=client, progress=False, as_frame=True)
    pd = pytest.importorskip("pandas")
    assert isinstance(third, pd.DataFrame) and list(third["status"]) == ["skipped"] * 4
    assert list(third["params.k"]) == [100.0, 200.0, 300.0, 400.0] and list(third["outcome"]) == ["ok"] * 4
    assert {"run_id", "recording", "final_energy.total", "max_speed", "steps", "wall_time"} <= set(third.columns)


@needs_dask
def test_failing_runs_are_reported_and_the_others_complete(client, tmp_path):
    params = [{"k": 100.0}, {"k": -1.0}, {"k": 1e6, "dt": 0.05, "integrator": "euler"}, {"k": 200.0}]
    results = hooke.sweep(chain, params, out_dir=tmp_path, client=client, progress=False)
    assert [r["status"] for r in results] == ["ok", "failed", "failed", "ok"]
    bad = results[1]
    assert bad["error_type"] == "ValueError" and "stiffness must be >= 0, got -1" in bad["error"]
    assert bad["recording"] is None and bad["summary"]["steps"] == 0 and not bad["summary"]["diverged"]
    div = results[2]
    assert div["error_type"] == "DivergenceError" and div["error"].startswith("DivergenceError: ")
    assert div["summary"]["diverged"] and 0 < div["summary"]["steps"] < 100
    assert any("RuntimeWarning" in w and "critical" in w for w in div["summary"]["warnings"])
    rec = hooke.read_recording(div["recording"])  # the recording up to the last finite state is kept
    assert np.isfinite(rec.positions).all() and rec.times[-1] == pytest.approx(div["summary"]["time"])
    for r in results:  # every run has its record
        assert json.loads((tmp_path / f"{r['run_id']}.json").read_text())["status"] == r["status"]
    # failed runs would fail again: a rerun skips them, unless asked to rerun them
    again = hooke.sweep(chain, params, out_dir=tmp_path, client=client, progress=False)
    assert [r["status"] for r in again] == ["skipped"] * 4
    assert [r["outcome"] for r in again] == ["ok", "failed", "failed", "ok"] and again[1]["error"] == bad["error"]
    rerun = hooke.sweep(chain, params, out_dir=tmp_path, client=client, progress=False, rerun_failed=True)
    assert [r["status"] for r in rerun] == ["skipped", "failed", "failed", "skipped"]


@needs_dask
def test_a_task_that_raises_is_failed_without_a_record_so_resuming_retries_it(client, tmp_path):
    results = hooke.sweep(broken_disk, [{"k": 1.0}], out_dir=tmp_path, client=client, retries=0, progress=False)
    assert results[0]["status"] == "failed" and results[0]["error"] == "OSError: disk went away (k = 1.0)"
    assert not list(tmp_path.glob("*.json"))
    results = hooke.sweep(chain, [{"k": 1.0}], out_dir=tmp_path, client=client, progress=False)
    assert results[0]["status"] == "ok"


@needs_dask
def test_a_toml_scene_with_overrides(client, tmp_path):
    scene = tmp_path / "spring.toml"
    scene.write_text(TINY_SCENE)
    params = grid({"springs.stiffness": [50.0, 200.0]}, dt=[1e-3, 5e-4])
    results = hooke.sweep(scene, params, out_dir=tmp_path / "runs", client=client, progress=False)
    assert [r["status"] for r in results] == ["ok"] * 4
    assert [r["summary"]["steps"] for r in results] == [50, 100, 50, 100]  # seconds = 0.05 at each dt
    assert [r["summary"]["frames"] for r in results] == [6, 11, 6, 11]  # the scene's record_every = 10
    for p, r in zip(params, results):  # the same as loading the overridden scene by hand
        model, opts = load_scene(override(sweep_module._read(scene), p))
        assert model.stiffness[0] == p["springs.stiffness"] and opts["dt"] == p["dt"]
        sim = hooke.Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
        sim.run(seconds=opts["seconds"], progress=False)
        assert np.array_equal(hooke.read_recording(r["recording"]).positions[-1], sim.positions)
    # record_every for the whole sweep overrides the scene's
    results = hooke.sweep(scene, params[:1], out_dir=tmp_path / "every5", client=client, record_every=5, progress=False)
    assert results[0]["summary"]["frames"] == 11


@needs_dask
def test_bad_sweeps_are_rejected_before_anything_runs(client, tmp_path):
    out = tmp_path / "runs"
    with pytest.raises(ValueError, match="params key 'rope.stifness': \\[\\[rope\\]\\] has no key 'stifness'"):
        hooke.sweep(ROOT / "scenes" / "pendulum.toml", [{"rope.stiffness": 1e3}, {"rope.stifness": 1e3}],
                    out_dir=out, client=client)
    with pytest.raises(ValueError, match=r"params\[0\] and params\[2\] are the same run"):
        hooke.sweep(chain, [{"k": 1.0}, {"k": 2.0}, {"k": 1.0}], out_dir=out, client=client)
    with pytest.raises(TypeError, match=r"params\[0\]\['k'\]: .* is not a JSON value"):
        hooke.sweep(chain, [{"k": 1j}], out_dir=out, client=client)
    with pytest.raises(FileNotFoundError, match="no-such.toml"):
        hooke.sweep(tmp_path / "no-such.toml", [{}], out_dir=out, client=client)
    with pytest.raises(TypeError, match="params must be a list of dicts"):
        hooke.sweep(chain, {"k": [1.0]}, out_dir=out, client=client)
    with pytest.raises(TypeError, match="client must be"):
        hooke.sweep(chain, [{"k": 1.0}], out_dir=out, client=42)
    assert not out.exists()
    assert hooke.sweep(chain, [], out_dir=out, client=client) == []


@needs_dask
def test_client_none_starts_a_local_cluster_for_the_call(tmp_path):
    results = hooke.sweep(chain, grid(k=[100.0, 200.0]), out_dir=tmp_path, n_workers=1, progress=False)
    assert [r["status"] for r in results] == ["ok", "ok"]
    assert len({r["summary"]["pid"] for r in results}) == 1 and results[0]["summary"]["pid"] != os.getpid()


@pytest.fixture
def external_cluster(tmp_path):
    """`dask scheduler` and `dask worker` started as separate processes on localhost (the
    scheduler on a free port the OS picks, published in a scheduler file), always stopped."""
    if distributed is None:
        pytest.skip("dask.distributed is not installed: pip install hooke[dask]")
    procs, logs = [], []

    def start(name, *args):
        log = open(tmp_path / f"{name}.log", "w")
        logs.append(log)
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", name, *args], stdout=log, stderr=subprocess.STDOUT,
                                      cwd=tmp_path, start_new_session=True))  # a process group of its own

    def log_tail():
        return "\n".join(f"--- {p.name}:\n{p.read_text()[-2000:]}" for p in tmp_path.glob("*.log"))

    try:
        scheduler_file = tmp_path / "scheduler.json"
        start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(scheduler_file))
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() or not scheduler_file.read_text().strip():
            assert procs[0].poll() is None, f"dask scheduler exited:\n{log_tail()}"
            assert time.monotonic() < deadline, f"dask scheduler did not start in 60 s:\n{log_tail()}"
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        start("worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1")
        with distributed.Client(address, timeout=30) as c:
            try:
                c.wait_for_workers(1, timeout=60)
            except TimeoutError:
                pytest.fail(f"the dask worker did not register in 60 s:\n{log_tail()}")
        yield address
    finally:
        for p in procs:  # the worker's nanny has a child: stop the whole group
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)
        for log in logs:
            log.close()


@needs_dask
def test_a_sweep_on_a_separately_started_scheduler_and_worker(external_cluster, tmp_path):
    params = grid(k=[100.0, 300.0], c=[0.0, 0.1])
    results = hooke.sweep(chain, params, out_dir=tmp_path / "runs", client=external_cluster, progress=False)
    assert [r["status"] for r in results] == ["ok"] * 4, [r["error"] for r in results]
    assert len({r["summary"]["pid"] for r in results}) == 1 and results[0]["summary"]["pid"] != os.getpid()
    for p, r in zip(params, results):
        ref = serial_reference(p, tmp_path / "ref.mcap")
        assert np.array_equal(hooke.read_recording(r["recording"]).positions, ref.positions)
    # the output folder was given relative to this process, and the worker runs elsewhere
    assert all(pathlib.Path(r["recording"]).parent == tmp_path / "runs" for r in results)


# ---- the command line and the shipped files ----------------------------------------------


def test_the_shipped_sweep_file_loads_and_fits_its_scene():
    spec = load_sweep(ROOT / "scenes" / "sweeps" / "rope.toml")
    assert spec["scene"] == str(ROOT / "scenes" / "pendulum.toml") and spec["record_every"] == 50
    assert spec["params"] == grid({"rope.stiffness": [1e3, 5e3, 2e4], "rope.damping": [0.01, 0.1]}, seconds=[2.0])
    base = sweep_module._read(spec["scene"])
    for p in spec["params"]:
        override(base, p)  # every key is a key of the scene


def test_sweep_files_flatten_dotted_keys_and_reject_unknown_ones(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('scene = "base.toml"\nout = "o"\n[grid]\nsprings.stiffness = [1.0, 2.0]\n'
                 '[[runs]]\n"springs.0.damping" = 0.5\ndt = 1e-4\n')
    spec = load_sweep(f)
    assert spec["params"] == [{"springs.stiffness": 1.0}, {"springs.stiffness": 2.0},
                              {"springs.0.damping": 0.5, "dt": 1e-4}]
    assert spec["scene"] == str(tmp_path / "base.toml") and spec["out"] == "o" and spec["retries"] is None
    for text, message in [('scene = "b.toml"\naxes = 1\n[grid]\ndt = [1]\n', "unknown key(s) 'axes'"),
                          ('[grid]\ndt = [1]\n', "'scene' (the path of the base scene file) is required"),
                          ('scene = "b.toml"\n', "no runs"),
                          ('scene = "b.toml"\n[grid]\ndt = 1\n', "[grid]: grid axis 'dt': expected a list")]:
        f.write_text(text)
        with pytest.raises(ValueError) as e:
            load_sweep(f)
        assert str(f) in str(e.value) and message in str(e.value)


@needs_dask
def test_cli_sweep_end_to_end(client, tmp_path, capsys):
    out = tmp_path / "runs"
    args = ["sweep", str(ROOT / "scenes" / "sweeps" / "rope.toml"), "--scheduler", client.scheduler.address, "--out", str(out), "-q"]
    assert main(args) == 0
    text = capsys.readouterr().out
    # the stiffest rope diverges at the scene's dt: reported, and the others complete
    assert "hooke sweep: 6 runs of" in text and "6 runs: 4 ok, 2 failed, 0 skipped" in text
    assert len(list(out.glob("*.mcap"))) == 6 and len(list(out.glob("*.json"))) == 6
    rows = {line[:12]: line for line in text.splitlines() if line[:12] in {p.stem for p in out.glob("*.json")}}
    assert len(rows) == 6 and sum(" ok " in row and " 2000 " in row for row in rows.values()) == 4
    assert text.count("failed: DivergenceError: simulation diverged at step") == 2
    ok = next(out / f"{rid}.mcap" for rid, row in rows.items() if " ok " in row)
    rec = hooke.read_recording(ok)
    assert rec.times[-1] == pytest.approx(2.0) and len(rec.times) == 41  # record_every = 50 of 2000 steps
    assert main(args) == 0
    assert "6 runs: 0 ok, 0 failed, 6 skipped" in capsys.readouterr().out
    bad = tmp_path / "bad.toml"
    bad.write_text(f'scene = "{ROOT / "scenes" / "pendulum.toml"}"\n[grid]\n"rope.stifness" = [1.0]\n')
    assert main(["sweep", str(bad), "--scheduler", client.scheduler.address, "--out", str(out), "-q"]) == 2  # a user error
    assert "'rope.stifness'" in capsys.readouterr().err


@needs_dask
def test_a_progress_bar_over_the_runs_on_a_terminal(client, tmp_path, monkeypatch):
    import io

    class Tty(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", Tty())
    hooke.sweep(chain, grid(k=[100.0, 200.0]), out_dir=tmp_path, client=client)
    text = sys.stderr.getvalue()
    assert "sweep [" in text and "2/2 runs" in text and "100.0%" in text and text.endswith("\n")
    sys.stderr = io.StringIO()
    hooke.sweep(chain, grid(k=[300.0]), out_dir=tmp_path, client=client)
    assert sys.stderr.getvalue() == ""  # not a terminal: no bar


@needs_dask
def test_the_example_runs_on_a_given_scheduler(client, tmp_path):
    res = subprocess.run([sys.executable, str(ROOT / "examples" / "sweep_stiffness.py"), "--scheduler",
                          client.scheduler.address, "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    lines = [line for line in res.stdout.splitlines() if line.startswith("k = ")]
    assert len(lines) == 6 and sum(" ok " in line for line in lines) == 4
    assert sum("failed" in line and "DivergenceError" in line for line in lines) == 2
    assert (tmp_path / "sweep_stiffness.png").stat().st_size > 1000


@needs_dask
def test_the_readme_sweep_runs_as_a_script(tmp_path):
    import re

    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    block = next(b for b in blocks if "hooke.sweep(" in b)
    (tmp_path / "readme_sweep.py").write_text(block)
    res = subprocess.run([sys.executable, "readme_sweep.py"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.count("'ok'") == 6 and len(list((tmp_path / "runs").glob("*.json"))) == 6


@needs_dask
def test_cli_sweep_interrupted_says_how_to_resume(monkeypatch, tmp_path, capsys):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_module, "sweep", interrupted)
    assert main(["sweep", str(ROOT / "scenes" / "sweeps" / "rope.toml"), "--out", str(tmp_path), "-q"]) == 130
    assert "interrupted; the same command resumes it" in capsys.readouterr().err


@needs_dask
def test_a_scene_function_the_workers_cannot_load_is_a_clear_failure(client, tmp_path, monkeypatch):
    import threading

    (tmp_path / "only_here.py").write_text("def scene(params):\n    raise AssertionError('never runs')\n")
    monkeypatch.syspath_prepend(str(tmp_path))  # importable here, not on the workers
    only_here = importlib.import_module("only_here")
    results = hooke.sweep(only_here.scene, [{"k": 1.0}], out_dir=tmp_path / "runs", client=client, retries=0,
                          progress=False)
    assert results[0]["status"] == "failed" and results[0]["error_type"] == "ImportError"
    assert "the scene function could not be loaded on this worker" in results[0]["error"]
    assert "No module named 'only_here'" in results[0]["error"]
    assert not list((tmp_path / "runs").glob("*.json"))  # not the run's fault: tried again next time
    lock = threading.Lock()
    with pytest.raises(TypeError, match="the scene function cannot be pickled"):
        hooke.sweep(lambda p: lock, [{"k": 1.0}], out_dir=tmp_path / "runs", client=client)
