"""Throughput of a parameter sweep: 32 runs of cloth-N on a local Dask cluster against the
same 32 runs one after the other in this process (hooke.sweep.run_one, the very task the
cluster runs), and the speed-up.

    python benches/sweep.py [--runs 32] [--size 24] [--seconds 0.5] [--workers N] [--repeat 3]

Each run is an N x N cloth pinned at two corners, with its own stiffness and damping,
stepped with symplectic Euler at dt = 1e-4 s and recorded every 100 steps. The serial runs use
the core's default thread pool (all cores); each worker of the cluster runs one simulation at a
time with cores / workers threads. The cluster's start-up is timed apart, and the speed-up is
given without and with it.
"""

import argparse
import os
import shutil
import tempfile
import time

import numpy as np

import hooke
from hooke.sweep import _cpus, run_one


def cloth(params):
    n = params["size"]
    b = hooke.ModelBuilder()
    c = b.add_cloth(rows=n, cols=n, size=(1, 1), origin=(-0.5, 1, -0.5), mass=0.5,
                    stiffness=params["stiffness"], damping=params["damping"])
    b.fix(c.particles[[0, n - 1]])
    return b.build(), {"integrator": "symplectic_euler", "dt": 1e-4, "seconds": params["seconds"],
                       "record_every": 100}


def _warm_up():
    import hooke.recording  # noqa: F401
    import hooke.sweep  # noqa: F401


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=32)
    ap.add_argument("--size", type=int, default=24, help="cloth-N: N x N particles")
    ap.add_argument("--seconds", type=float, default=0.5, help="simulated time per run")
    ap.add_argument("--workers", type=int, default=None, help="local cluster workers (default: one per core)")
    ap.add_argument("--repeat", type=int, default=3, help="measurements of each, alternating; medians reported")
    args = ap.parse_args(argv)
    import distributed

    stiffness = np.geomspace(500.0, 2000.0, max(1, args.runs // 4))
    params = hooke.grid(stiffness=stiffness, damping=[0.02, 0.05, 0.1, 0.2], size=[args.size], seconds=[args.seconds])
    params = params[: args.runs]
    workers = args.workers or _cpus()
    print(f"sweep of {len(params)} runs of cloth-{args.size} ({args.size ** 2} particles), {args.seconds:g} s "
          f"simulated each ({int(round(args.seconds / 1e-4))} steps), on {_cpus()} cores")
    root = tempfile.mkdtemp(prefix="hooke-bench-sweep-")
    t_serial, t_dask, busy_serial, busy_dask = [], [], [], []
    try:
        start = time.perf_counter()
        env = {"RAYON_NUM_THREADS": str(max(1, _cpus() // workers))}  # as hooke.sweep's own local cluster
        with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                                      env=env) as cluster, distributed.Client(cluster) as client:
            client.wait_for_workers(workers)
            client.run(_warm_up)  # each worker imports hooke once: part of the start-up
            t_startup = time.perf_counter() - start
            for rep in range(args.repeat):  # alternating, so that a noisy neighbour hits both alike
                start = time.perf_counter()
                serial = [run_one(cloth, p, os.path.join(root, f"serial{rep}")) for p in params]
                t_serial.append(time.perf_counter() - start)
                start = time.perf_counter()
                results = hooke.sweep(cloth, params, out_dir=os.path.join(root, f"dask{rep}"), client=client,
                                      progress=False)
                t_dask.append(time.perf_counter() - start)
                assert all(r["status"] == "ok" for r in serial + results), [r["error"] for r in serial + results]
                busy_serial.append(sum(r["summary"]["wall_time"] for r in serial))
                busy_dask.append(sum(r["summary"]["wall_time"] for r in results))
                print(f"  repeat {rep + 1}: serial {t_serial[-1]:.2f} s, local cluster {t_dask[-1]:.2f} s", flush=True)
        for a, b in zip(serial, results):  # the same runs, the same bits
            same = np.array_equal(hooke.read_recording(a["recording"]).positions,
                                  hooke.read_recording(b["recording"]).positions)
            assert same, f"run {a['run_id']} differs between serial and Dask"
    finally:
        shutil.rmtree(root, ignore_errors=True)
    ts, td = float(np.median(t_serial)), float(np.median(t_dask))
    n = len(params)
    print(f"medians of {args.repeat}:{'':15}{'wall s':>8} {'runs/s':>8} {'speed-up':>9}")
    print(f"{'serial, in process':28}{ts:8.2f} {n / ts:8.2f} {'1.00x':>9}")
    print(f"{f'local cluster, {workers} workers':28}{td:8.2f} {n / td:8.2f} {ts / td:8.2f}x")
    print(f"{'  + cluster start-up':28}{td + t_startup:8.2f} {n / (td + t_startup):8.2f} {ts / (td + t_startup):8.2f}x")
    print(f"the runs themselves: {np.median(busy_serial):.2f} s serially, {np.median(busy_dask):.2f} s summed over "
          f"the workers; cluster start-up {t_startup:.2f} s; serial and Dask recordings identical")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
