"""Animations of engine records: a GIF of the particles (and walls) over time.

Written with matplotlib's PillowWriter (Pillow is a matplotlib dependency).
Particles are coloured by speed; the view box is fixed over the whole record.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError


def _view_box(record, frames: np.ndarray, pad: float) -> tuple[float, float, float, float]:
    pos = record.position[frames]
    r = max(s.bounding_radius for s in record.shapes) * float(np.max(record.size))
    pts = [pos.reshape(-1, 2)]
    for k in frames:
        w = np.asarray(record.walls[k], dtype=float).reshape(-1, 2)
        pts.append(w[np.isfinite(w).all(axis=1) & (np.abs(w) < 100).all(axis=1)])
    p = np.concatenate(pts)
    lo, hi = np.nanmin(p, axis=0) - r - pad, np.nanmax(p, axis=0) + r + pad
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def write_gif(
    record,
    path: str | Path,
    max_frames: int = 40,
    fps: int = 10,
    title: str = "",
    width: float = 4.0,
    dpi: int = 80,
) -> Path:
    """Animate ``record`` (at most ``max_frames`` evenly spaced frames) into a GIF at ``path``.

    Particles are filled by speed |v| (m/s, colour scale fixed over the clip).
    """
    from matplotlib.animation import PillowWriter

    from ..analysis.plotting import draw_particles, draw_walls, new_figure, plt

    if max_frames < 2:
        raise InputError(f"max_frames must be >= 2, got {max_frames!r}")
    n = len(record.time)
    if n == 0:
        raise InputError("record has no frames to animate")
    frames = np.unique(np.linspace(0, n - 1, min(max_frames, n)).round().astype(int))
    x0, y0, x1, y1 = _view_box(record, frames, pad=0.02)
    speed = np.hypot(record.velocity[frames, :, 0], record.velocity[frames, :, 1])
    vmax = float(np.nanpercentile(speed, 99)) or 1.0
    height = width * (y1 - y0) / (x1 - x0)
    fig, ax = new_figure(width, min(max(height, 1.5), 12.0))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = PillowWriter(fps=fps)
    with writer.saving(fig, str(path), dpi):
        for k in frames:
            ax.clear()
            draw_particles(
                ax,
                record.shapes,
                record.shape_id,
                record.size,
                record.position[k],
                record.angle[k],
                values=np.hypot(*record.velocity[k].T),
                cmap="viridis",
                clim=(0.0, vmax),
                n_boundary=24,
            )
            draw_walls(ax, np.asarray(record.walls[k], dtype=float))
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
            ax.set_aspect("equal")
            ax.set_title(f"{title}  t = {record.time[k]:.2f} s", fontsize=8)
            ax.tick_params(labelsize=6)
            writer.grab_frame()
    plt.close(fig)
    return path
