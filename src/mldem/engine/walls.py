"""Rigid walls: finite segments or infinite lines, with prescribed motion.

A wall is stored as two points p0, p1 on it; for an infinite line p0 is the
foot of the perpendicular from the origin and p1 = p0 + direction. The paper's
line form is x sin(alpha) - y cos(alpha) - d_o = 0 with alpha in [0, pi).
Contacts with a segment are accepted only where the contact point projects
inside the segment; its end points are not contact vertices (a particle
sliding off the end loses contact at the end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, require_finite


def line_parameters(p0: np.ndarray, p1: np.ndarray) -> tuple[float, float]:
    """(alpha, d_o) of the line through p0 and p1, alpha in [0, pi)."""
    alpha = math.atan2(p1[1] - p0[1], p1[0] - p0[0]) % math.pi
    if alpha >= math.pi:  # rounding of the modulo
        alpha = 0.0
    d_o = p0[0] * math.sin(alpha) - p0[1] * math.cos(alpha)
    return alpha, d_o


@dataclass(frozen=True)
class Wall:
    """A wall geometry: build with :meth:`segment` or :meth:`line`."""

    p0: tuple[float, float]
    p1: tuple[float, float]
    infinite: bool

    @classmethod
    def segment(cls, p0, p1) -> Wall:
        """Finite segment from p0 to p1 (m); contacts on both sides."""
        a = np.asarray(p0, dtype=float)
        b = np.asarray(p1, dtype=float)
        if a.shape != (2,) or b.shape != (2,):
            raise InputError(f"Wall.segment end points must be (x, y), got {p0!r}, {p1!r}")
        require_finite("Wall.segment end points", np.concatenate([a, b]))
        if np.hypot(*(b - a)) <= 0.0:
            raise InputError(f"Wall.segment end points must differ, got {p0!r} and {p1!r}")
        return cls((float(a[0]), float(a[1])), (float(b[0]), float(b[1])), False)

    @classmethod
    def line(cls, alpha: float, d_o: float) -> Wall:
        """Infinite line x sin(alpha) - y cos(alpha) - d_o = 0 (alpha rad, d_o m)."""
        require_finite("Wall.line alpha and d_o", [alpha, d_o])
        alpha = float(alpha)
        d_o = float(d_o)
        foot = (d_o * math.sin(alpha), -d_o * math.cos(alpha))
        return cls(foot, (foot[0] + math.cos(alpha), foot[1] + math.sin(alpha)), True)

    def config(self) -> dict:
        if self.infinite:
            alpha, d_o = line_parameters(np.array(self.p0), np.array(self.p1))
            return {"type": "line", "alpha": alpha, "d_o": d_o}
        return {"type": "segment", "p0": list(self.p0), "p1": list(self.p1)}


# column layout of the (W, WALL_WIDTH) float array the kernels read
(W_X0, W_Y0, W_X1, W_Y1, W_INF, W_ACTIVE, W_VX, W_VY, W_OM, W_CX, W_CY, W_ALPHA, W_DO) = range(13)
WALL_WIDTH = 13

# half width of the box line walls are clipped to in records (m)
LINE_CLIP = 1.0e3


def move_walls(walls: np.ndarray, dt: float) -> None:
    """Advance every moving active wall by one step of rigid motion (in place)."""
    for w in range(walls.shape[0]):
        row = walls[w]
        if row[W_ACTIVE] < 0.5 or (row[W_VX] == 0.0 and row[W_VY] == 0.0 and row[W_OM] == 0.0):
            continue
        cx, cy = row[W_CX], row[W_CY]
        c, s = math.cos(row[W_OM] * dt), math.sin(row[W_OM] * dt)
        for kx, ky in ((W_X0, W_Y0), (W_X1, W_Y1)):
            rx, ry = row[kx] - cx, row[ky] - cy
            row[kx] = cx + c * rx - s * ry + row[W_VX] * dt
            row[ky] = cy + s * rx + c * ry + row[W_VY] * dt
        row[W_CX] = cx + row[W_VX] * dt
        row[W_CY] = cy + row[W_VY] * dt
        alpha, d_o = line_parameters(row[[W_X0, W_Y0]], row[[W_X1, W_Y1]])
        row[W_ALPHA] = alpha
        row[W_DO] = d_o


def wall_row(wall: Wall) -> np.ndarray:
    """Kernel row of a static, active wall; rotation centre = segment midpoint or foot point."""
    row = np.zeros(WALL_WIDTH)
    row[[W_X0, W_Y0]] = wall.p0
    row[[W_X1, W_Y1]] = wall.p1
    row[W_INF] = 1.0 if wall.infinite else 0.0
    row[W_ACTIVE] = 1.0
    centre = np.array(wall.p0) if wall.infinite else 0.5 * (np.array(wall.p0) + np.array(wall.p1))
    row[[W_CX, W_CY]] = centre
    row[W_ALPHA], row[W_DO] = line_parameters(np.array(wall.p0), np.array(wall.p1))
    return row


def wall_endpoints(walls: np.ndarray) -> np.ndarray:
    """(W, 2, 2) end points for records; lines clipped to +-LINE_CLIP along their
    direction from the foot point; removed walls are NaN."""
    out = np.empty((walls.shape[0], 2, 2))
    for w in range(walls.shape[0]):
        row = walls[w]
        p0 = row[[W_X0, W_Y0]]
        p1 = row[[W_X1, W_Y1]]
        if row[W_ACTIVE] < 0.5:
            out[w] = np.nan
        elif row[W_INF] > 0.5:
            u = (p1 - p0) / np.hypot(*(p1 - p0))
            out[w, 0] = p0 - LINE_CLIP * u
            out[w, 1] = p0 + LINE_CLIP * u
        else:
            out[w, 0] = p0
            out[w, 1] = p1
    return out


def wall_config(wall: Wall, row: np.ndarray) -> dict:
    """JSON-able description of a wall and its current motion (row: its W_* row)."""
    return {
        **wall.config(),
        "velocity": [float(row[W_VX]), float(row[W_VY])],
        "omega": float(row[W_OM]),
        "center": [float(row[W_CX]), float(row[W_CY])],
        "active": bool(row[W_ACTIVE] > 0.5),
    }
