"""Built-in scenes, made procedurally (the package ships no mesh files)."""

from __future__ import annotations

from typing import Any, Dict, Tuple

from ._native import Model, ModelBuilder

__all__ = ["demo_scene"]


def demo_scene(rows: int = 32, cols: int = 32) -> Tuple[Model, Dict[str, Any]]:
    """The default scene: a 1 m cloth pinned at two corners, falling onto a sphere.

    Returns the model and the options of its run (integrator, dt, seconds).

    >>> model, opts = demo_scene(8, 8)
    >>> model.particle_count, opts["integrator"]
    (64, 'symplectic_euler')
    """
    b = ModelBuilder(gravity=(0.0, -9.81, 0.0))
    cloth = b.add_cloth(rows=rows, cols=cols, size=(1.0, 1.0), origin=(-0.5, 1.0, -0.5), mass=0.5,
                        stiffness=2e3, damping=0.05, shear=True, bend=True)
    ids = cloth.particles
    b.fix([ids[0], ids[cols - 1]])  # the two corners of the first row
    b.add_sphere(center=(0.0, 0.45, -0.35), radius=0.3, stiffness=2e3, damping=2.0, friction=0.3)
    return b.build(), {"integrator": "symplectic_euler", "dt": 1e-4, "seconds": 3.0}
