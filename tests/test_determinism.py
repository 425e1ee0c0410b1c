"""Same input, same bits, for any RAYON_NUM_THREADS."""

import hashlib
import os
import subprocess
import sys

SCRIPT = r"""
import hashlib, hooke
b = hooke.ModelBuilder()
cloth = b.add_cloth(rows=96, cols=96, mass=1.0, stiffness=50.0, damping=0.01)
b.fix([cloth.particles[0], cloth.particles[95]])
b.add_sphere(center=(0.5, 0.6, 0.5), radius=0.3, stiffness=1e3, damping=1.0, friction=0.2)
m = b.build()
out = hashlib.sha256()
for name in ("symplectic_euler", "rk4", "verlet", "implicit_euler"):
    sim = hooke.Simulation(m, integrator=name, dt=1e-4)
    sim.step(300)
    out.update(sim.positions.tobytes()); out.update(sim.velocities.tobytes())
print(out.hexdigest())
"""


def run(threads: int) -> str:
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, check=True)
    return res.stdout.strip()


def test_identical_bytes_for_1_2_and_3_threads():
    digests = {t: run(t) for t in (1, 2, 3)}
    assert len(set(digests.values())) == 1, digests
    assert len(digests[1]) == len(hashlib.sha256().hexdigest())
