"""Built-in scenes, made procedurally (the package ships no mesh files)."""

from __future__ import annotations

from typing import Any, Dict, Tuple

from . import mesh
from ._native import ImplicitEuler, Model, ModelBuilder

__all__ = ["cloth_scene", "demo_scene"]


def demo_scene(detail: int = 1) -> Tuple[Model, Dict[str, Any]]:
    """The default scene: soft bodies falling on each other onto the floor. A soft box lands
    first, a soft ball (a tetrahedralised icosphere with its surface embedded) on top of it, and
    a soft torus beside them; collisions between them by spatial hashing and consistent
    penetration depth, implicit Euler at 240 Hz. ``detail`` scales the mesh resolution.

    Returns the model and the options of its run (integrator, dt, seconds).

    >>> model, opts = demo_scene()
    >>> len(model.bodies), opts["integrator"].solver
    (3, 'cholesky')
    """
    if detail < 1:
        raise ValueError(f"detail must be >= 1, got {detail}")
    b = ModelBuilder(gravity=(0.0, -9.81, 0.0))
    b.add_plane(point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0), stiffness=1e5, damping=20.0, friction=0.4)
    n = 4 * detail
    box = mesh.tet_box((0.3, 0.3, 0.3), (n, n, n))
    b.add_soft_body(mesh.translated(box, (0.0, 0.25, 0.0)), density=300.0, stiffness=4e3, damping=2.0)
    ball_surface = mesh.sphere(0.12, 2 + (detail > 1))
    ball = mesh.tetrahedralize(ball_surface, spacing=0.06 / detail, method="bcc")
    b.add_soft_body(mesh.translated(ball, (0.0, 0.7, 0.0)), density=300.0, stiffness=3e3, damping=2.0,
                    surface=mesh.translated(ball_surface, (0.0, 0.7, 0.0)))
    torus_surface = mesh.torus(0.13, 0.05, 32, 16)
    torus = mesh.tetrahedralize(torus_surface, spacing=0.04 / detail, method="bcc")
    b.add_soft_body(mesh.translated(torus, (0.45, 0.5, 0.0)), density=300.0, stiffness=3e3, damping=2.0,
                    surface=mesh.translated(torus_surface, (0.45, 0.5, 0.0)))
    b.enable_collisions(stiffness=2e4, damping=20.0, self_collisions=False)
    return b.build(), {"integrator": ImplicitEuler(solver="cholesky"), "dt": 1 / 240, "seconds": 3.0}


def cloth_scene(rows: int = 32, cols: int = 32) -> Tuple[Model, Dict[str, Any]]:
    """A 1 m cloth pinned at two corners, falling onto a sphere (the first demo).

    >>> model, opts = cloth_scene(8, 8)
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
