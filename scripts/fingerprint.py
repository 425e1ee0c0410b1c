"""Prints a fingerprint of hooke's behaviour: the bits of final positions and energies of every
integrator, solver, scene file and mesh algorithm, and the bytes of a recording.

A refactoring that claims "no change in behaviour" must print the same lines before and after:

    python scripts/fingerprint.py > before.txt   # on the old commit
    python scripts/fingerprint.py > after.txt    # on the new one
    diff before.txt after.txt

Each line is ``name: sha256-prefix of the float64 bits [energy repr]``. ``--quick`` skips the 3 s
demo scene (about 10 s of wall time).
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

import hooke
from hooke import mesh
from hooke.scene_file import load_scene
from hooke.scenes import cloth_scene, demo_scene

ROOT = Path(__file__).resolve().parent.parent


def digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def report(name: str, sim: hooke.Simulation) -> None:
    e = sim.energy()
    print(f"{name}: {digest(sim.positions, sim.velocities)} total={e.total!r} kinetic={e.kinetic!r} "
          f"steps={sim.steps}", flush=True)


def main() -> None:
    quick = "--quick" in sys.argv
    integrators = ["explicit_euler", "symplectic_euler", "midpoint", "rk4", "verlet", "velocity_verlet"]
    for name in integrators:
        model, _ = cloth_scene(12, 12)
        sim = hooke.Simulation(model, integrator=name, dt=2e-4)
        sim.step(300)
        report(f"cloth12/{name}", sim)
    for solver, pre in [("cg", "multigrid"), ("cg", "jacobi"), ("cg", "block_jacobi"), ("cholesky", "multigrid")]:
        model, _ = cloth_scene(16, 16)
        sim = hooke.Simulation(model, integrator=hooke.ImplicitEuler(solver=solver, preconditioner=pre), dt=1 / 120)
        sim.step(60)
        report(f"cloth16/implicit_{solver}_{pre}", sim)
    for scene in sorted((ROOT / "scenes").glob("*.toml")):
        model, opts = load_scene(scene)
        sim = hooke.Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
        sim.step(200)
        report(f"scene/{scene.name}", sim)
    for method in ["bcc", "delaunay"]:
        for surf_name, surf in [("sphere", mesh.sphere(0.5, 3)), ("torus", mesh.torus(0.5, 0.2, 32, 16)),
                                ("box", mesh.box((1.0, 0.6, 0.8)))]:
            t = mesh.tetrahedralize(surf, spacing=0.1, method=method)
            print(f"tets/{method}/{surf_name}: {digest(t.vertices, t.tets)} n={len(t.tets)}")
    model, opts = demo_scene()
    sim = hooke.Simulation(model, integrator=opts["integrator"], dt=opts["dt"])
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "fp.mcap")
        with hooke.Recorder(path, sim, every=8) as rec:
            sim.run(seconds=48 * opts["dt"] if quick else opts["seconds"], progress=False, recorder=rec)
        data = Path(path).read_bytes()
        print(f"recording/demo: {hashlib.sha256(data).hexdigest()[:16]} bytes={len(data)}")
        r = hooke.read_recording(path)
        print(f"recording/read: {digest(r.times, r.positions)}")
    report("demo" + ("(quick)" if quick else ""), sim)


if __name__ == "__main__":
    main()
