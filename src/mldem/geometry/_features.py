"""Appendix A features of a pair from its boundary crossings (world-local, origin O1).

For the crossings of one overlap region: I1, I2 = the farthest pair, n = the
chord I1 I2 rotated clockwise and signed toward particle 1, M = its midpoint,
overlap = |N1 N2| with N1, N2 where the line through M along n meets each
boundary inside the other particle (``_line_hit``, a ray search). Without any
crossing but with one particle inside the other, ``_containment`` gives the
features along the centre line.
"""

from __future__ import annotations

import numba
import numpy as np

from ._regions import _LABEL
from ._shape_layout import _RB, _from_unit, _to_unit
from ._support import _support
from ._tree_queries import inside
from ._walk import _ray_first


@numba.njit(cache=True)
def _line_hit(sp, so, frame_p, frame_o, chord, pref, roots):
    """Point where the line through M along n meets sp's boundary inside so, nearest to M.

    chord = (mx, my, nx, ny) from :func:`_chord`; frame = (cx, cy, cos, sin, size) of
    each particle (world-local); roots: scratch (m,). Tries the
    direction ``pref`` * n first. Falls back to the nearest hit of all when none
    is inside so, and to M itself when the line misses. Returns world-local (x, y).
    """
    mx, my, nx, ny = chord
    cx, cy, cs, sn, size = frame_p[0], frame_p[1], frame_p[2], frame_p[3], frame_p[4]
    ox, oy = _to_unit(mx, my, cx, cy, cs, sn, size)
    dx, dy = cs * nx + sn * ny, -sn * nx + cs * ny
    smax = np.sqrt(ox * ox + oy * oy) + sp[_RB] * 1.01
    best, best_sg = np.inf, 0.0
    near, near_sg = np.inf, 0.0
    for k in range(2):
        sg = pref if k == 0 else -pref
        s = -1e-300
        for _ in range(16):
            lim = min(smax, best)
            r = _ray_first(sp, ox, oy, sg * dx, sg * dy, s, lim, roots)
            if np.isnan(r):
                break
            if r < near:
                near, near_sg = r, sg
            hx, hy = mx + sg * r * size * nx, my + sg * r * size * ny
            qx, qy = _to_unit(hx, hy, frame_o[0], frame_o[1], frame_o[2], frame_o[3], frame_o[4])
            if inside(so, qx, qy):
                best, best_sg = r, sg
                break
            s = r + 1e-9
    if best == np.inf:
        if near == np.inf:
            return mx, my
        best, best_sg = near, near_sg
    return mx + best_sg * best * size * nx, my + best_sg * best * size * ny


@numba.njit(cache=True)
def _containment(s1, s2, f1, f2, row):
    """Containment features: n = unit(O1 - O2), overlap = max_P2 n.p - min_P1 n.p."""
    dx, dy = f1[0] - f2[0], f1[1] - f2[1]
    d = np.sqrt(dx * dx + dy * dy)
    if d > 0.0:
        nx, ny = dx / d, dy / d
    else:
        nx, ny = 1.0, 0.0
    # top of particle 2 along n
    ux, uy = f2[2] * nx + f2[3] * ny, -f2[3] * nx + f2[2] * ny
    _, px, py = _support(s2, ux, uy)
    tx, ty = _from_unit(px, py, f2[0], f2[1], f2[2], f2[3], f2[4])
    # bottom of particle 1 along n
    ux, uy = -(f1[2] * nx + f1[3] * ny), -(-f1[3] * nx + f1[2] * ny)
    _, px, py = _support(s1, ux, uy)
    lx, ly = _from_unit(px, py, f1[0], f1[1], f1[2], f1[3], f1[4])
    row[0] = 1.0
    row[1] = (tx - lx) * nx + (ty - ly) * ny
    row[2], row[3] = 0.5 * (tx + lx), 0.5 * (ty + ly)
    row[4], row[5] = nx, ny


@numba.njit(cache=True, inline="always")
def _chord(ix, iy, jx, jy, f2):
    """(mx, my, nx, ny): midpoint M of the chord I J (world-local, origin O1; I != J) and
    its normal, unit(J - I) rotated clockwise and signed toward particle 1:
    n.(O1 - O2) > 0, O2 = (f2[0], f2[1])."""
    d = np.sqrt((jx - ix) ** 2 + (jy - iy) ** 2)
    tx, ty = (jx - ix) / d, (jy - iy) / d
    nx, ny = ty, -tx  # tangent rotated clockwise
    if nx * f2[0] + ny * f2[1] > 0.0:  # toward particle 1 (the origin)
        nx, ny = -nx, -ny
    return 0.5 * (ix + jx), 0.5 * (iy + jy), nx, ny


@numba.njit(cache=True)
def _region_features(s1, s2, f1, f2, cross, ncross, lab, roots):
    """Appendix A features of the crossings labelled ``lab`` (world-local, origin O1).

    Farthest pair I1 I2, n = chord rotated clockwise toward particle 1, M = midpoint,
    overlap = |N1 N2|. Returns (ok, overlap, mx, my, nx, ny); ok False for a degenerate
    chord (fewer than two distinct crossings).
    """
    bi, bj, bd = 0, 1, -1.0
    for i in range(ncross):
        if cross[i, _LABEL] != lab:
            continue
        for j in range(i + 1, ncross):
            if cross[j, _LABEL] != lab:
                continue
            d = (cross[i, 0] - cross[j, 0]) ** 2 + (cross[i, 1] - cross[j, 1]) ** 2
            if d > bd:
                bi, bj, bd = i, j, d
    if bd <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    chord = _chord(cross[bi, 0], cross[bi, 1], cross[bj, 0], cross[bj, 1], f2)
    mx, my, nx, ny = chord
    ax, ay = _line_hit(s1, s2, f1, f2, chord, -1.0, roots)
    bx, by = _line_hit(s2, s1, f2, f1, chord, 1.0, roots)
    return True, np.sqrt((ax - bx) ** 2 + (ay - by) ** 2), mx, my, nx, ny
