"""hooke: mass-spring and soft-body simulation with a fast, deterministic Rust core.

>>> import hooke
>>> b = hooke.ModelBuilder()
>>> cloth = b.add_cloth(rows=8, cols=8)
>>> b.fix(cloth.particles[[0, 7]])
>>> sim = hooke.Simulation(b.build(), integrator="verlet", dt=1e-3)
>>> sim.step(100)
>>> sim.positions.shape
(64, 3)
"""

from __future__ import annotations

from . import _native, collide, mesh
from ._errors import DivergenceError, InternalError, InvalidIndexError, SolverError
from ._native import Body, Contacts, Drag, Embedding, Energy, ImplicitEuler, Model, ModelBuilder, ProjectiveDynamics, Snapshot, StepStats, TetMesh, TriMesh, Verlet
from .recording import Recorder, Recording, read_recording
from .live import LiveStream
from .simulation import Simulation
from .sweep import grid, sweep  # the function shadows the module: from hooke.sweep import ... still works
from .view import view  # the function shadows the package: from hooke.view import Viewer still works

__version__: str = _native.__version__

#: The integrator names ``Simulation`` accepts.
INTEGRATORS = ("euler", "symplectic_euler", "midpoint", "rk2", "rk4", "verlet", "velocity_verlet", "implicit_euler")

__all__ = [
    "INTEGRATORS",
    "Body",
    "Contacts",
    "DivergenceError",
    "InternalError",
    "Embedding",
    "Drag",
    "Energy",
    "ImplicitEuler",
    "ProjectiveDynamics",
    "InvalidIndexError",
    "LiveStream",
    "Model",
    "ModelBuilder",
    "Recorder",
    "Recording",
    "Simulation",
    "Snapshot",
    "SolverError",
    "StepStats",
    "TetMesh",
    "TriMesh",
    "Verlet",
    "__version__",
    "collide",
    "grid",
    "mesh",
    "read_recording",
    "sweep",
    "view",
]
