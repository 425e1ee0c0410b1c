"""The viewer's scene: viser nodes for a model's bodies, springs, particles and obstacles,
updated in place from the positions of each published frame. Colours as in the recordings
(crates/record/src/scene.rs): a palette colour per body, grey obstacles, grey-blue springs.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

from .grab import _is_embedded

__all__ = ["PALETTE", "SceneDrawing", "body_color", "up_direction"]

#: The recordings' body colours (RGB, 0..1), in body order, repeating.
PALETTE = ((0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16),
           (0.58, 0.4, 0.74), (0.55, 0.34, 0.29))
OBSTACLE_GREY = (0.6, 0.6, 0.6)
OBSTACLE_OPACITY = 0.6
SPRING_GREY = (0.3, 0.3, 0.35)

_F = npt.NDArray[np.float64]


def _rgb(c: Tuple[float, float, float]) -> Tuple[int, int, int]:
    return (int(round(255 * c[0])), int(round(255 * c[1])), int(round(255 * c[2])))


def body_color(k: int) -> Tuple[int, int, int]:
    """Body ``k``'s colour as 0..255 RGB.

    >>> body_color(0), body_color(6)
    ((31, 120, 181), (31, 120, 181))
    """
    return _rgb(PALETTE[k % len(PALETTE)])


def up_direction(gravity: npt.ArrayLike, obstacles: List[Dict[str, Any]]) -> Optional[str]:
    """The scene's up axis (``"+y"``, ``"-z"``, ...): against gravity's largest component, or
    along the first plane's normal without gravity; None when neither says.

    >>> up_direction((0, -9.81, 0), []), up_direction((0, 0, 0), [{"kind": "plane", "normal": (0, 0, 1)}])
    ('+y', '+z')
    """
    g = np.asarray(gravity, dtype=np.float64).reshape(3)
    if np.any(g != 0):
        axis = int(np.argmax(np.abs(g)))
        return ("-" if g[axis] > 0 else "+") + "xyz"[axis]
    for o in obstacles:
        if o.get("kind") == "plane":
            n = np.asarray(o["normal"], dtype=np.float64)
            axis = int(np.argmax(np.abs(n)))
            return ("+" if n[axis] > 0 else "-") + "xyz"[axis]
    return None


def _rotation_z_to(n: _F) -> Tuple[float, float, float, float]:
    """The quaternion (w, x, y, z) turning +z onto the unit vector ``n``."""
    n = n / np.linalg.norm(n)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, n))
    if c < -1 + 1e-12:
        return (0.0, 1.0, 0.0, 0.0)  # half a turn about x
    axis = np.cross(z, n)
    w = np.sqrt((1.0 + c) / 2.0)
    s = axis / (2.0 * w)
    return (float(w), float(s[0]), float(s[1]), float(s[2]))


def _loose_springs(model: Any) -> npt.NDArray[np.int64]:
    """The springs no body's triangles draw (an end outside every body with a surface)."""
    covered = np.zeros(model.particle_count, dtype=bool)
    for b in model.bodies:
        if len(b.surface_triangles):
            covered[np.asarray(b.particles)] = True
    ends = np.asarray(model.springs, dtype=np.int64).reshape(-1, 2)
    return np.flatnonzero(~(covered[ends[:, 0]] & covered[ends[:, 1]]))


class SceneDrawing:
    """The nodes of one model in a viser scene (``server.scene``); ``update(positions)`` moves
    them. ``springs`` and ``particles`` are the toggles of those layers (off by default: bodies
    draw their surfaces; springs no surface draws, such as ropes, are always drawn)."""

    def __init__(self, scene: Any, model: Any, positions: _F) -> None:
        self.scene = scene
        self.model = model
        x = np.asarray(positions, dtype=np.float64)
        self.bodies: List[Tuple[int, Any, Any, bool]] = []  # (body index, body, mesh handle, embedded)
        up = up_direction(model.gravity, model.obstacles)
        if up is not None:
            scene.set_up_direction(up)
        self._draw_obstacles(scene, model)
        for k, body in enumerate(model.bodies):
            tris = np.asarray(body.surface_triangles, dtype=np.uint32).reshape(-1, 3)
            if len(tris) == 0:
                continue
            vertices = np.asarray(body.surface_vertices(x), dtype=np.float64)
            handle = scene.add_mesh_simple(f"/hooke/body{k}", vertices.astype(np.float32), tris,
                                           color=body_color(k), side="double", flat_shading=False)
            self.bodies.append((k, body, handle, _is_embedded(body, x, vertices)))
        ends = np.asarray(model.springs, dtype=np.int64).reshape(-1, 2)
        self._ends = ends
        self._loose = ends[_loose_springs(model)]
        rest = np.asarray(model.rest_lengths, dtype=np.float64)
        scale = float(np.mean(rest)) if len(rest) else 0.1
        self._loose_handle = None
        if len(self._loose):
            self._loose_handle = scene.add_line_segments("/hooke/loose_springs", self._segments(x, self._loose),
                                                         _rgb(SPRING_GREY), thickness=2.0, thickness_units="screen")
        self._springs_handle = None
        if len(ends):
            self._springs_handle = scene.add_line_segments("/hooke/springs", self._segments(x, ends),
                                                           _rgb(SPRING_GREY), thickness=1.0,
                                                           thickness_units="screen", visible=False)
        colors = np.tile(np.array(_rgb(SPRING_GREY), dtype=np.uint8), (model.particle_count, 1))
        for k, body in enumerate(model.bodies):
            colors[np.asarray(body.particles)] = body_color(k)
        self._particles_handle = scene.add_point_cloud("/hooke/particles", x.astype(np.float32), colors,
                                                       point_size=0.2 * scale, point_shape="circle",
                                                       precision="float32", visible=False)

    def frame_camera(self, camera: Any, positions: _F) -> None:
        """Points ``camera`` (viser's ``initial_camera`` or a client's camera) at the particles'
        bounding box, from a raised three-quarter view."""
        x = np.asarray(positions, dtype=np.float64)
        if len(x) == 0:
            return
        lo, hi = x.min(axis=0), x.max(axis=0)
        center = (lo + hi) / 2
        size = max(float(np.linalg.norm(hi - lo)), 0.2)
        up = up_direction(self.model.gravity, self.model.obstacles) or "+z"
        axis = "xyz".index(up[1])
        sign = 1.0 if up[0] == "+" else -1.0
        # y up: in front (+z), a little to the right (+x); z up: in front (-y), to the right
        front, right = {0: (2, 1), 1: (2, 0), 2: (1, 0)}[axis]
        offset = np.zeros(3)
        offset[axis] = 0.5 * sign
        offset[front] = 1.0 if axis != 2 else -1.0
        offset[right] = 0.4
        camera.look_at = center
        camera.position = center + 1.2 * size * offset / np.linalg.norm(offset)

    @staticmethod
    def _segments(x: _F, ends: npt.NDArray[np.int64]) -> npt.NDArray[np.float32]:
        return np.stack([x[ends[:, 0]], x[ends[:, 1]]], axis=1).astype(np.float32)

    @staticmethod
    def _draw_obstacles(scene: Any, model: Any) -> None:
        grey = _rgb(OBSTACLE_GREY)
        for k, o in enumerate(model.obstacles):
            if o["kind"] == "sphere":
                scene.add_icosphere(f"/hooke/obstacle{k}", radius=float(o["radius"]), color=grey,
                                    subdivisions=4, opacity=OBSTACLE_OPACITY,
                                    position=np.asarray(o["center"], dtype=np.float64))
            elif o["kind"] == "plane":
                q = _rotation_z_to(np.asarray(o["normal"], dtype=np.float64))
                p = np.asarray(o["point"], dtype=np.float64)
                scene.add_grid(f"/hooke/obstacle{k}", width=10.0, height=10.0, plane="xy", cell_size=0.1,
                               section_size=1.0, plane_color=grey, plane_opacity=OBSTACLE_OPACITY,
                               wxyz=q, position=p)
        for k, (vertices, triangles) in enumerate(model.obstacle_meshes):
            scene.add_mesh_simple(f"/hooke/obstacle_mesh{k}", np.asarray(vertices, dtype=np.float32),
                                  np.asarray(triangles, dtype=np.uint32).reshape(-1, 3), color=grey,
                                  opacity=OBSTACLE_OPACITY, side="double")

    @property
    def springs(self) -> bool:
        """Whether every spring is drawn (as lines)."""
        return bool(self._springs_handle is not None and self._springs_handle.visible)

    @springs.setter
    def springs(self, on: bool) -> None:
        if self._springs_handle is not None:
            self._springs_handle.visible = bool(on)

    @property
    def particles(self) -> bool:
        """Whether the particles are drawn (as points)."""
        return bool(self._particles_handle.visible)

    @particles.setter
    def particles(self, on: bool) -> None:
        self._particles_handle.visible = bool(on)

    def update(self, positions: _F) -> None:
        """Moves every node to ``positions`` (N, 3); hidden layers are not sent."""
        x = np.asarray(positions, dtype=np.float64)
        for _, body, handle, _ in self.bodies:
            handle.vertices = np.asarray(body.surface_vertices(x), dtype=np.float32)
        if self._loose_handle is not None:
            self._loose_handle.points = self._segments(x, self._loose)
        if self.springs and self._springs_handle is not None:
            self._springs_handle.points = self._segments(x, self._ends)
        if self.particles:
            self._particles_handle.points = x.astype(np.float32)
