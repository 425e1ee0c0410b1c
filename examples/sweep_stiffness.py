"""A stiffness sweep on Dask: a rope pinned at one end swings down under gravity, once for
each of six stiffnesses, with symplectic Euler at dt = 2 ms. Above about 4.5e3 N/m that dt is
past the stability limit: those runs diverge, and the sweep reports them as failed while the
others complete. Writes one recording and one .json summary per run into --out/runs (a rerun
skips the finished runs) and sweep_stiffness.png (the path of the rope's free end, per stable run).

    python examples/sweep_stiffness.py [--scheduler tcp://host:8786] [--out DIR]

Without --scheduler it starts a local cluster, one worker process per core.
"""

import argparse
import os

import hooke


def rope(params):
    """The scene: a module-level function, so that Dask can ship it to the workers."""
    b = hooke.ModelBuilder(gravity=(0, -9.81, 0))
    r = b.add_rope((0, 1, 0), (1, 1, 0), segments=10, mass=0.2, stiffness=params["stiffness"], damping=0.02)
    b.fix(r.particles[[0]])
    return b.build(), {"integrator": "symplectic_euler", "dt": 2e-3, "seconds": 1.0, "record_every": 10}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address (default: a local cluster)")
    ap.add_argument("--out", default=".")
    args = ap.parse_args(argv)
    params = hooke.grid(stiffness=[1e2, 3e2, 1e3, 3e3, 1e4, 3e4])
    results = hooke.sweep(rope, params, out_dir=os.path.join(args.out, "runs"), client=args.scheduler)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for r in results:
        k, s = r["params"]["stiffness"], r["summary"]
        if r["outcome"] == "ok":
            x = hooke.read_recording(r["recording"]).positions  # (frames, particles, 3)
            ax.plot(x[:, -1, 0], x[:, -1, 1], ".-", ms=3, label=f"k = {k:g} N/m")
            print(f"k = {k:7g} N/m: {r['status']:7}  the free end's lowest point y = {x[:, -1, 1].min():.3f} m, "
                  f"max speed {s['max_speed']:.2f} m/s, {s['steps']} steps in {s['wall_time']:.3f} s")
        else:
            print(f"k = {k:7g} N/m: {r['status']:7}  {r['error']}")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="the free end of a falling rope over 1 s (symplectic Euler, dt = 2 ms)", aspect="equal")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(args.out, "sweep_stiffness.png")
    fig.savefig(path, dpi=100)
    print(f"wrote {path}")


if __name__ == "__main__":  # the guard a local cluster's worker processes need
    main()
