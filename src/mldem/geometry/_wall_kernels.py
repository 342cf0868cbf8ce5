"""Particle-wall features of the generic shapes (paper Appendix A.2), numba kernels.

A is the support point of the particle toward the wall (the deepest point),
overlap = its distance past the wall line p . (sin alpha, -cos alpha) = d_o,
n = the wall normal on the particle's side, N = where the line A O1 meets the
wall, M = midpoint of A and N. Ellipse walls have their closed form in
``_ellipse_kernels``.
"""

from __future__ import annotations

import numba
from numba import prange

from ._shape_layout import _RB
from ._sincos import sincos_any
from ._support import _support, _support_bound
from ._threads import chunk_bounds, use_threads


@numba.njit(cache=True, inline="always")
def _wall_one(sp, size, x, y, theta, alpha, d_o):
    """Particle-wall features (Appendix A.2) of a particle of size at pose (x, y, theta):
    (touching, overlap, Mx, My, nx, ny), all zero when apart.

    Scalars in and out: a row view passed to a call that is not inlined costs about
    30 ns of reference counting, a third of a row (measured on 1.1e5 apart rows)."""
    wx, ms = sincos_any(alpha)  # (wx, wy) = (sin alpha, -cos alpha)
    wy = -ms
    fc = x * wx + y * wy - d_o
    if abs(fc) >= size * sp[_RB]:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    side = 1.0 if fc >= 0.0 else -1.0
    nx, ny = side * wx, side * wy
    sn, cs = sincos_any(theta)
    # deepest point: support toward the wall, direction -n in the body frame
    ux, uy = -(cs * nx + sn * ny), -(-sn * nx + cs * ny)
    if size * _support_bound(sp, ux, uy) <= abs(fc):  # cheap reject: the bound is >= h
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    _, px, py = _support(sp, ux, uy)
    ax = x + size * (cs * px - sn * py)
    ay = y + size * (sn * px + cs * py)
    fa = ax * wx + ay * wy - d_o
    depth = -side * fa
    if depth <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    lam = fa / (fa - fc)
    bx, by = ax + lam * (x - ax), ay + lam * (y - ay)
    return 1.0, depth, 0.5 * (ax + bx), 0.5 * (ay + by), nx, ny


@numba.njit(cache=True)
def _wall_rows(sp, size, pose, wall, out, start, stop):
    """Rows start..stop-1 of a wall batch on the calling thread."""
    for i in range(start, stop):
        row = _wall_one(sp, size[i], pose[i, 0], pose[i, 1], pose[i, 2], wall[i, 0], wall[i, 1])
        for k in range(6):
            out[i, k] = row[k]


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
