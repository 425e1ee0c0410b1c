"""Parameter sweeps: many independent simulations as tasks on a Dask cluster.

``hooke.sweep(scene, params, out_dir)`` runs one simulation per entry of ``params``, each as
one Dask task that builds the model, simulates it and writes two files to ``out_dir``:

- ``<run-id>.mcap``: the recording (``hooke.Recorder``), also for a run that diverged (up to
  its last finite state);
- ``<run-id>.json``: the run's record, written last and atomically (temporary file, then
  rename): ``run_id``, ``params``, ``status`` (``"ok"`` or ``"failed"``), ``error``,
  ``recording`` and ``summary`` (see below).

The run id is a hash of the canonical JSON of the run's params (:func:`run_id`), so it does
not depend on the order of ``params``; the scene is not part of it, so give each scene (or each
version of a scene) its own ``out_dir``. A run whose ``.json`` exists, matches its params and
whose recording has the size the record says is *complete*: a later sweep into the same
``out_dir`` skips it (status ``"skipped"``), so an interrupted sweep resumes where it stopped.
A run that raises (``DivergenceError``, a bad parameter value, an error in the scene
function) is recorded as ``"failed"`` with its error, and the others go on; it is skipped on
resume too (it would fail again), unless ``rerun_failed=True``. Infrastructure errors
(``OSError``, ``MemoryError``, a worker that died) are retried ``retries`` times by Dask and
then reported as failed *without* a record, so a resumed sweep tries those runs again.

``scene`` is one of:

- a TOML scene file (a path; see :mod:`hooke.scene_file`) or its parsed dict. Each params
  entry maps dotted keys to values that replace the scene's (:func:`override`, from
  :mod:`hooke.overrides`):
  ``"dt"``, ``"seconds"``, ``"integrator"``, ``"record_every"`` (short for
  ``"simulation.<key>"``), ``"simulation.integrator.<option>"``, ``"model.gravity"``,
  ``"<element>.<key>"`` for every entry of an element table (``"springs.stiffness"``,
  ``"cloth.damping"``) or ``"<element>.<n>.<key>"`` for its n-th entry (from 0). An unknown
  key raises ``ValueError`` before anything is submitted; a bad value fails only its run.
- a function ``params -> (Model, options)``, where options holds ``integrator``, ``dt``,
  ``seconds`` (or ``steps``) and optionally ``record_every``. Dask pickles it with
  cloudpickle: define it at module level in an importable module or in the script you run
  (a script that starts a local cluster needs the ``if __name__ == "__main__":`` guard).

The summary holds ``particle_count``, ``spring_count``, ``integrator``, ``dt``, ``steps``,
``time`` [s], ``frames``, ``initial_energy`` and ``final_energy`` (dicts of kinetic, spring,
gravity, contact and total [J]), ``max_speed`` (the largest particle speed over the recorded
frames [m/s]), ``diverged``, ``wall_time`` [s], ``warnings`` (their messages, e.g. a ``dt``
above ``critical_dt()``), ``host`` and ``pid`` (where the run ran).

``sweep`` returns one result per params entry, in order: the record plus ``index``,
``outcome`` (``"ok"`` or ``"failed"``: the run's own status, also for a skipped run) and
``skipped``; ``recording`` is an absolute path. ``as_frame=True`` returns them as a pandas
DataFrame instead (:func:`to_frame`).

>>> grid(k=[1, 2], dt=[0.1, 0.2])
[{'k': 1, 'dt': 0.1}, {'k': 1, 'dt': 0.2}, {'k': 2, 'dt': 0.1}, {'k': 2, 'dt': 0.2}]
>>> run_id({"k": 1, "dt": 0.1}) == run_id({"dt": 0.1, "k": 1})
True
>>> scene = {"simulation": {"dt": 1e-3}, "springs": [{"i": 0, "j": 1}, {"i": 1, "j": 2}]}
>>> s = override(scene, {"dt": 5e-4, "springs.stiffness": 50.0, "springs.1.damping": 0.5})
>>> s["simulation"]["dt"], s["springs"]
(0.0005, [{'i': 0, 'j': 1, 'stiffness': 50.0}, {'i': 1, 'j': 2, 'stiffness': 50.0, 'damping': 0.5}])
>>> override(scene, {"springs.stifness": 1.0})
Traceback (most recent call last):
...
ValueError: params key 'springs.stifness': [[springs]] has no key 'stifness'; expected one of: i, j, stiffness, damping, rest_length
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pickle
import socket
import time
import uuid
import warnings
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ._progress import Progress
from .overrides import _plain, grid, override, run_id
from .scene_file import _read

__all__ = ["grid", "load_sweep", "override", "run_id", "run_one", "sweep", "to_frame"]

INSTALL_HINT = "hooke.sweep needs dask.distributed, an optional dependency: pip install hooke[dask]"

#: Options a scene function may return for its run.
RUN_OPTIONS = ("integrator", "dt", "seconds", "steps", "record_every")

_RECORD_FORMAT = 1
_ENERGY = ("kinetic", "spring", "gravity", "contact", "total")

PathLike = Union[str, "os.PathLike[str]"]
Scene = Union[PathLike, Mapping[str, Any], Callable[[Dict[str, Any]], Tuple[Any, Mapping[str, Any]]]]


# ---- one run ---------------------------------------------------------------------------


def _energy(e: Any) -> Dict[str, Optional[float]]:
    return {name: _finite(getattr(e, name)) for name in _ENERGY}


def _finite(x: Any) -> Optional[float]:
    x = float(x)
    return x if math.isfinite(x) else None


def _max_speed(sim: Any) -> float:
    v = sim.velocities
    return float(np.sqrt(np.max(np.einsum("ij,ij->i", v, v)))) if len(v) else 0.0


def _write_json(path: str, record: Mapping[str, Any]) -> None:
    tmp = f"{path}.{uuid.uuid4().hex[:8]}.part"
    try:
        with open(tmp, "w") as f:
            json.dump(record, f, indent=2, allow_nan=False)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _stored(job: Mapping[str, Any]) -> Optional[Dict[str, Any]]:
    """The run's record if it is complete (see the module's doc), else None."""
    out_dir, rid = job["out_dir"], job["run_id"]
    try:
        with open(os.path.join(out_dir, rid + ".json")) as f:
            record = json.load(f)
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("run_id") != rid or record.get("params") != job["params"]:
        return None
    if record.get("status") not in ("ok", "failed") or (record["status"] == "failed" and job["rerun_failed"]):
        return None
    if record.get("recording") is not None:
        mcap = os.path.join(out_dir, record["recording"])
        if not os.path.isfile(mcap) or os.path.getsize(mcap) != record.get("recording_bytes"):
            return None
    return record


def _build(job: Mapping[str, Any], scene_fn: Any) -> Tuple[Any, Dict[str, Any]]:
    from ._native import Model
    from .scene_file import load_scene

    if job["kind"] == "toml":
        model, opts = load_scene(job["scene"])
        return model, opts
    out = scene_fn(dict(job["params"]))
    if not (isinstance(out, tuple) and len(out) == 2 and isinstance(out[0], Model) and isinstance(out[1], Mapping)):
        raise TypeError(f"the scene function must return (Model, dict of options), got {type(out).__name__}")
    model, opts = out[0], dict(out[1])
    unknown = sorted(set(opts) - set(RUN_OPTIONS))
    if unknown:
        raise ValueError(f"the scene function returned unknown option(s) {', '.join(map(repr, unknown))}; "
                         f"expected: {', '.join(RUN_OPTIONS)}")
    if ("seconds" in opts) == ("steps" in opts):
        raise ValueError("the scene function's options must give exactly one of 'seconds' and 'steps'")
    return model, opts


def _execute(job: Mapping[str, Any]) -> Dict[str, Any]:
    """The task: skips a complete run, else simulates, records and writes the record."""
    stored = _stored(job)
    if stored is not None:
        return _result(job, stored, skipped=True)
    from . import __version__
    from ._errors import DivergenceError
    from .recording import Recorder
    from .simulation import Simulation

    scene_fn = job["scene"] if job["kind"] == "function" else None
    if isinstance(scene_fn, bytes):
        try:
            scene_fn = pickle.loads(scene_fn)
        except Exception as e:  # not the run's fault: no record, the run is reported failed
            raise ImportError(f"the scene function could not be loaded on this worker ({type(e).__name__}: {e}); "
                              f"define it in a module the workers can import or in the script that runs the "
                              f"sweep, or register its module with cloudpickle.register_pickle_by_value") from e
    out_dir, rid = job["out_dir"], job["run_id"]
    os.makedirs(out_dir, exist_ok=True)
    final = os.path.join(out_dir, rid + ".mcap")
    tmp = os.path.join(out_dir, f".{rid}.{uuid.uuid4().hex[:8]}.mcap.part")
    start = time.perf_counter()
    summary: Dict[str, Any] = {
        "particle_count": None, "spring_count": None, "integrator": None, "dt": None, "steps": 0, "time": 0.0,
        "frames": 0, "initial_energy": None, "final_energy": None, "max_speed": None, "diverged": False,
        "wall_time": None, "warnings": [], "host": socket.gethostname(), "pid": os.getpid(),
    }
    status, error, error_type, recording = "ok", None, None, None
    sim = None
    # (catch_warnings changes process-wide state: with several threads per worker, a run may
    # also see another's warnings; the local cluster runs one thread per worker)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            model, opts = _build(job, scene_fn)
            summary["particle_count"], summary["spring_count"] = model.particle_count, model.spring_count
            kwargs = {k: opts[k] for k in ("integrator", "dt") if opts.get(k) is not None}
            sim = Simulation(model, **kwargs)
            summary["integrator"], summary["dt"] = sim.integrator, sim.dt
            every = job["record_every"] or opts.get("record_every") or max(1, int(round(1 / 30 / sim.dt)))
            if not isinstance(every, int) or isinstance(every, bool) or every < 1:
                raise ValueError(f"record_every must be an int >= 1, got {every!r}")
            if opts.get("steps") is not None:
                total = opts["steps"]
                if not isinstance(total, int) or isinstance(total, bool) or total < 0:
                    raise ValueError(f"steps must be an int >= 0, got {total!r}")
            else:
                seconds = opts["seconds"]
                if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds >= 0):
                    raise ValueError(f"seconds must be finite and >= 0, got {seconds!r}")
                total = int(round(seconds / sim.dt))  # as Simulation.run rounds
            summary["initial_energy"] = _energy(sim.energy())
            vmax = _max_speed(sim)
            rec = Recorder(tmp, sim, every=every, compression=job["compression"])
            try:
                with rec:
                    done = 0
                    while done < total:
                        n = min(every, total - done)
                        sim.step(n)
                        done += n
                        rec.log()
                        vmax = max(vmax, _max_speed(sim))
            finally:
                summary["frames"] = rec.frames
                summary["max_speed"] = _finite(max(vmax, _max_speed(sim)))
                if rec.closed:
                    os.replace(tmp, final)
                    recording = rid + ".mcap"
        except (OSError, MemoryError):
            raise  # not the run's fault: Dask retries it, and no record is written
        except Exception as e:  # the run failed: its record says why, the sweep goes on
            status, error_type, error = "failed", type(e).__name__, f"{type(e).__name__}: {e}"
            summary["diverged"] = isinstance(e, DivergenceError)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
            summary["warnings"] = [f"{w.category.__name__}: {w.message}" for w in caught]
    if sim is not None:
        summary["steps"], summary["time"] = sim.steps, sim.time
        summary["unconverged_steps"] = sim.unconverged_steps  # implicit solves above their tolerance
        try:
            summary["final_energy"] = _energy(sim.energy())
        except ArithmeticError:
            pass
    summary["wall_time"] = time.perf_counter() - start
    record = {
        "format": _RECORD_FORMAT, "hooke_version": __version__, "run_id": rid, "params": job["params"],
        "status": status, "error_type": error_type, "error": error, "recording": recording,
        "recording_bytes": os.path.getsize(final) if recording else None, "summary": summary,
    }
    _write_json(os.path.join(out_dir, rid + ".json"), record)  # last: it marks the run complete
    return _result(job, record, skipped=False)


def _result(job: Mapping[str, Any], record: Mapping[str, Any], skipped: bool) -> Dict[str, Any]:
    res = dict(record)
    res["outcome"] = record["status"]
    res["status"] = "skipped" if skipped else record["status"]
    res["skipped"] = skipped
    if record.get("recording"):
        res["recording"] = os.path.join(job["out_dir"], record["recording"])
    return res


def _lost(job: Mapping[str, Any], e: BaseException) -> Dict[str, Any]:
    """The result of a run whose task raised (after Dask's retries): failed, with no record."""
    return {"run_id": job["run_id"], "params": job["params"], "status": "failed", "outcome": "failed",
            "skipped": False, "error_type": type(e).__name__, "error": f"{type(e).__name__}: {e}",
            "recording": None, "recording_bytes": None, "summary": None}


def _jobs(scene: Scene, params: Sequence[Mapping[str, Any]], out_dir: PathLike, record_every: Optional[int],
          compression: Optional[str], rerun_failed: bool, ship: bool = True) -> List[Dict[str, Any]]:
    if isinstance(params, Mapping) or not isinstance(params, Sequence):
        raise TypeError(f"params must be a list of dicts (hooke.grid makes one), got {type(params).__name__}")
    if record_every is not None and (not isinstance(record_every, int) or isinstance(record_every, bool)
                                     or record_every < 1):
        raise ValueError(f"record_every must be an int >= 1 or None, got {record_every!r}")
    if callable(scene):
        kind, base = "function", None
        if ship:  # pickled here, so that cloudpickle's rules apply (by value from __main__ or a
            # module registered with cloudpickle.register_pickle_by_value) and errors come early
            import cloudpickle

            try:
                scene = cloudpickle.dumps(scene)
            except Exception as e:
                raise TypeError(f"the scene function cannot be pickled to send it to the workers: "
                                f"{type(e).__name__}: {e}") from e
    elif isinstance(scene, Mapping):
        kind, base = "toml", dict(scene)
    elif isinstance(scene, (str, os.PathLike)):
        if not os.path.isfile(scene):
            raise FileNotFoundError(f"scene file {os.fspath(scene)!r} not found")
        kind, base = "toml", _read(scene)
    else:
        raise TypeError(f"scene must be a TOML scene file, its dict, or a function params -> (Model, options); "
                        f"got {type(scene).__name__}")
    out = os.path.abspath(os.fspath(out_dir))
    jobs: List[Dict[str, Any]] = []
    seen: Dict[str, int] = {}
    for i, p in enumerate(params):
        if not isinstance(p, Mapping):
            raise TypeError(f"params[{i}] must be a dict, got {type(p).__name__}")
        plain = _plain(p, f"params[{i}]")
        rid = run_id(plain)
        if rid in seen:
            raise ValueError(f"params[{seen[rid]}] and params[{i}] are the same run ({plain!r})")
        seen[rid] = i
        payload = scene if base is None else override(base, plain)
        jobs.append({"kind": kind, "scene": payload, "params": plain, "run_id": rid, "out_dir": out,
                     "record_every": record_every, "compression": compression, "rerun_failed": rerun_failed})
    return jobs


def run_one(scene: Scene, params: Mapping[str, Any], out_dir: PathLike = "runs", *,
            record_every: Optional[int] = None, compression: Optional[str] = "zstd",
            rerun_failed: bool = False) -> Dict[str, Any]:
    """One run of a sweep, in this process, without Dask: the same task ``sweep`` submits
    (and the same files, skipping and result). Useful to debug a scene or as a serial baseline."""
    job = _jobs(scene, [params], out_dir, record_every, compression, rerun_failed, ship=False)[0]
    res = _execute(job)
    res["index"] = 0
    return res


# ---- the sweep -------------------------------------------------------------------------


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError as e:
        raise ImportError(INSTALL_HINT) from e
    return distributed


def _cpus() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def _connect(client: Any, n_workers: Optional[int], distributed: Any) -> Iterator[Any]:
    if client is None:
        n = _cpus() if n_workers is None else int(n_workers)
        if n < 1:
            raise ValueError(f"n_workers must be >= 1, got {n_workers!r}")
        # one single-threaded worker process per core; each run's own parallelism is capped so
        # that the workers together use the cores once (unless RAYON_NUM_THREADS says otherwise)
        env = {"RAYON_NUM_THREADS": os.environ.get("RAYON_NUM_THREADS", str(max(1, _cpus() // n)))}
        with distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                      env=env) as cluster, distributed.Client(cluster) as c:
            yield c
    elif isinstance(client, str):
        with distributed.Client(client) as c:
            yield c
    elif hasattr(client, "submit"):
        yield client
    elif hasattr(client, "scheduler_address"):  # a Cluster object
        with distributed.Client(client) as c:
            yield c
    else:
        raise TypeError(f"client must be a dask.distributed Client, a cluster, a scheduler address or None, "
                        f"got {type(client).__name__}")


def sweep(scene: Scene, params: Sequence[Mapping[str, Any]], out_dir: PathLike = "runs", client: Any = None, *,
          record_every: Optional[int] = None, retries: int = 1, n_workers: Optional[int] = None,
          compression: Optional[str] = "zstd", rerun_failed: bool = False, progress: bool = True,
          as_frame: bool = False) -> Any:
    """Runs ``scene`` once per entry of ``params`` on Dask and returns the results in order.

    ``client``: a ``dask.distributed.Client``, a cluster object, a scheduler address
    (``"tcp://host:8786"``), or None to start a local cluster of ``n_workers`` single-threaded
    worker processes (default: one per core) for this call. ``out_dir`` (made absolute here)
    must be reachable at the same path from the workers. ``record_every``: steps between
    recorded frames for every run (default: the scene's, else 30 frames per simulated
    second). ``retries``: how often Dask reruns a task that raised an infrastructure error.
    ``progress``: a bar over the runs on a terminal. See the module's doc for the files, the
    skipping and the results.
    """
    distributed = _import_distributed()
    jobs = _jobs(scene, params, out_dir, record_every, compression, rerun_failed)
    results: List[Optional[Dict[str, Any]]] = [None] * len(jobs)
    if jobs:
        token = uuid.uuid4().hex[:8]
        with _connect(client, n_workers, distributed) as c:
            futures = {c.submit(_execute, job, key=f"hooke-run-{job['run_id']}-{token}", retries=retries,
                                pure=False): i for i, job in enumerate(jobs)}
            bar = Progress(len(jobs), "sweep", enabled=progress, unit="runs")
            done = 0
            try:
                for fut in distributed.as_completed(list(futures)):
                    i = futures[fut]
                    try:
                        res = fut.result()
                    except Exception as e:  # the task raised after its retries, or its worker died
                        res = _lost(jobs[i], e)
                    res["index"] = i
                    results[i] = res
                    done += 1
                    bar.update(done)
            except BaseException:
                c.cancel(list(futures))
                raise
            finally:
                bar.close()
    done_results = [r for r in results if r is not None]  # every entry is set by now
    return to_frame(done_results) if as_frame else done_results


def to_frame(results: Sequence[Mapping[str, Any]]) -> Any:
    """The results of a sweep as a pandas DataFrame, one row per run: ``index``, ``run_id``,
    ``status``, ``outcome``, ``error``, ``recording``, the params as ``params.<key>`` columns
    and the summary flattened (``final_energy.total``, ``max_speed``, ...)."""
    try:
        import pandas as pd
    except ImportError as e:
        raise ImportError("results as a DataFrame need pandas: pip install pandas") from e
    rows = []
    for res in results:
        row: Dict[str, Any] = {k: res.get(k) for k in ("index", "run_id", "status", "outcome", "error", "recording")}
        for k, v in (res.get("params") or {}).items():
            row[f"params.{k}"] = v
        for k, v in (res.get("summary") or {}).items():
            if isinstance(v, Mapping):
                row.update({f"{k}.{kk}": vv for kk, vv in v.items()})
            elif isinstance(v, list):
                row[k] = "; ".join(map(str, v))
            else:
                row[k] = v
        rows.append(row)
    return pd.DataFrame(rows)


# ---- sweep files (the command line) ------------------------------------------------------


def _flatten(table: Mapping[str, Any], prefix: str = "") -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def load_sweep(path: PathLike) -> Dict[str, Any]:
    """Reads a sweep file (TOML) and returns ``scene`` (a path), ``params`` and the options
    ``out``, ``record_every`` and ``retries`` (None where the file does not say)::

        scene = "pendulum.toml"      # the base scene, relative to this file
        out = "runs"                 # optional: the output folder (relative to the working directory)
        record_every = 50            # optional
        retries = 1                  # optional

        [grid]                       # a Cartesian product (hooke.grid): first key slowest
        "rope.stiffness" = [1e3, 5e3]
        seconds = [1.0]

        [[runs]]                     # and/or single runs, after the grid's
        "rope.stiffness" = 1e5

    Keys of ``[grid]`` and ``[[runs]]`` are override keys (``hooke.sweep.override``); a bare
    dotted key (``rope.stiffness = ...``) means the same as the quoted one.
    """
    name = os.fspath(path)
    data = _read(path)
    allowed = ("scene", "out", "record_every", "retries", "grid", "runs")
    unknown = sorted(set(data) - set(allowed))
    if unknown:
        raise ValueError(f"{name}: unknown key(s) {', '.join(map(repr, unknown))}; expected: {', '.join(allowed)}")
    if not isinstance(data.get("scene"), str):
        raise ValueError(f"{name}: 'scene' (the path of the base scene file) is required")
    params: List[Dict[str, Any]] = []
    if "grid" in data:
        if not isinstance(data["grid"], Mapping):
            raise ValueError(f"{name}: [grid] must be a table of lists")
        try:
            params += grid(_flatten(data["grid"]))
        except ValueError as e:
            raise ValueError(f"{name}: [grid]: {e}") from None
    runs = data.get("runs", [])
    if not isinstance(runs, list) or not all(isinstance(r, Mapping) for r in runs):
        raise ValueError(f"{name}: runs must be an array of tables ([[runs]])")
    params += [_flatten(r) for r in runs]
    if not params:
        raise ValueError(f"{name}: no runs: give a [grid] table or [[runs]] entries")
    for key in ("record_every", "retries"):
        if key in data and (not isinstance(data[key], int) or isinstance(data[key], bool)):
            raise ValueError(f"{name}: {key} must be an integer, got {data[key]!r}")
    scene = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(name)), data["scene"]))
    return {"scene": scene, "params": params, "out": data.get("out"), "record_every": data.get("record_every"),
            "retries": data.get("retries")}
