"""Pictures of recordings without a viewer (matplotlib): a PNG of one frame or a GIF."""

from __future__ import annotations

import os
from typing import Any, Optional

import numpy as np

from .recording import Recording

__all__ = ["render"]


def _axes_limits(ax: Any, pts: np.ndarray) -> None:
    # pts are already (x, z, y): hooke is y-up, matplotlib's 3D axes are z-up
    lo, hi = pts.min(axis=(0, 1)), pts.max(axis=(0, 1))
    mid, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-3)
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_xlabel("x [m]"); ax.set_ylabel("z [m]"); ax.set_zlabel("y [m]")


def _draw(ax: Any, rec: Recording, frame: int) -> None:
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    x = rec.positions[frame][:, [0, 2, 1]]
    info = rec.model_info
    bodies = info.get("bodies", [])
    drawn = False
    for k, body in enumerate(bodies):
        if len(body.get("triangles", [])):
            pts, tris = rec.surface(k, frame)
            pts = pts[:, [0, 2, 1]]
            ax.add_collection3d(Poly3DCollection(pts[tris], facecolor=f"C{k}", edgecolor="none", alpha=0.85))
            drawn = True
    springs = np.asarray(info.get("springs", []), dtype=np.int64).reshape(-1, 2)
    if len(springs) and not drawn:
        ax.add_collection3d(Line3DCollection(x[springs], colors="0.3", linewidths=0.5))
    ax.scatter(x[:, 0], x[:, 1], x[:, 2], s=1, c="k")
    ax.set_title(f"t = {rec.times[frame]:.3f} s")


def render(rec: Recording, out: str, frame: Optional[int] = None, frames: int = 60, fps: int = 20) -> str:
    """Renders ``rec`` to ``out``: ``.png`` (frame ``frame``, default the last) or ``.gif``
    (``frames`` frames spread over the recording). Returns the path written."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.animation import FuncAnimation, PillowWriter
    except ImportError as e:  # pragma: no cover - matplotlib is a dependency
        raise ImportError("rendering needs matplotlib: pip install matplotlib") from e
    if len(rec.times) == 0:
        raise ValueError("the recording has no frames")
    ext = os.path.splitext(out)[1].lower()
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    if ext == ".png":
        idx = len(rec.times) - 1 if frame is None else frame
        if not -len(rec.times) <= idx < len(rec.times):
            raise ValueError(f"frame {frame} is out of range (the recording has {len(rec.times)} frames)")
        _axes_limits(ax, rec.positions[:, :, [0, 2, 1]])
        _draw(ax, rec, idx)
        fig.savefig(out, dpi=100)
    elif ext == ".gif":
        picks = np.unique(np.linspace(0, len(rec.times) - 1, min(frames, len(rec.times))).astype(int))
        lim = rec.positions[:, :, [0, 2, 1]]

        def update(i: int) -> None:
            ax.clear()
            _axes_limits(ax, lim)
            _draw(ax, rec, int(picks[i]))

        FuncAnimation(fig, update, frames=len(picks)).save(out, writer=PillowWriter(fps=fps))
    else:
        plt.close(fig)
        raise ValueError(f"output must end in .png or .gif, got {out!r}")
    plt.close(fig)
    return out
