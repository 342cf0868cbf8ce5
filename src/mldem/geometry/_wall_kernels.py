"""Particle-wall features of the generic shapes (paper Appendix A.2), numba kernels.

A is the support point of the particle toward the wall (the deepest point),
overlap = its distance past the wall line p . (sin alpha, -cos alpha) = d_o,
n = the wall normal on the particle's side, N = where the line A O1 meets the
wall, M = midpoint of A and N. Ellipse walls have their closed form in
``_ellipse_kernels``.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from ._shape_layout import _RB
from ._support import _support, _support_bound
from ._threads import chunk_bounds, use_threads


@numba.njit(cache=True)
def _wall_one(sp, size, pose, alpha, d_o, row):
    """Particle-wall features (Appendix A.2) into row (6,)."""
    for k in range(6):
        row[k] = 0.0
    wx, wy = np.sin(alpha), -np.cos(alpha)
    fc = pose[0] * wx + pose[1] * wy - d_o
    if abs(fc) >= size * sp[_RB]:
        return
    side = 1.0 if fc >= 0.0 else -1.0
    nx, ny = side * wx, side * wy
    cs, sn = np.cos(pose[2]), np.sin(pose[2])
    # deepest point: support toward the wall, direction -n in the body frame
    ux, uy = -(cs * nx + sn * ny), -(-sn * nx + cs * ny)
    if size * _support_bound(sp, ux, uy) <= abs(fc):  # cheap reject: the bound is >= h
        return
    _, px, py = _support(sp, ux, uy)
    ax = pose[0] + size * (cs * px - sn * py)
    ay = pose[1] + size * (sn * px + cs * py)
    fa = ax * wx + ay * wy - d_o
    depth = -side * fa
    if depth <= 0.0:
        return
    lam = fa / (fa - fc)
    bx, by = ax + lam * (pose[0] - ax), ay + lam * (pose[1] - ay)
    row[0] = 1.0
    row[1] = depth
    row[2], row[3] = 0.5 * (ax + bx), 0.5 * (ay + by)
    row[4], row[5] = nx, ny


@numba.njit(cache=True)
def _wall_rows(sp, size, pose, wall, out, start, stop):
    """Rows start..stop-1 of a wall batch on the calling thread."""
    for i in range(start, stop):
        _wall_one(sp, size[i], pose[i], wall[i, 0], wall[i, 1], out[i])


@numba.njit(cache=True, parallel=True)
def _wall_parallel(sp, size, pose, wall, out, bounds):
    """A wall batch on all threads, one chunk of rows bounds[c]..bounds[c + 1] per task."""
    for c in prange(len(bounds) - 1):
        _wall_rows(sp, size, pose, wall, out, bounds[c], bounds[c + 1])


def wall(data, size, pose, wall, out) -> None:
    """Particle-wall features of n cases into out (n, 6); wall (n, 2) = [alpha, d_o]."""
    n = len(size)
    if n == 0:
        return
    if use_threads(n):
        _wall_parallel(data, size, pose, wall, out, chunk_bounds(n))
    else:
        _wall_rows(data, size, pose, wall, out, 0, n)
