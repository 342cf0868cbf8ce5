"""Support functions of packed shapes (unit frame): h(d) = max over the boundary of p . d.

Exact for ellipses and polygons; Fourier grains by a binary search on the
convex hull of the table nodes and a golden-section refinement on the
interpolated curve. ``_support_bound`` is a cheap upper bound (reject tests),
``_fill_support_column`` fills the per-node support column it reads.
"""

from __future__ import annotations

import numba
import numpy as np

from ._shape_layout import (
    _A,
    _B,
    _C0,
    _HS,
    _KIND,
    _NHULL,
    _NTAB,
    _OFF_HULL,
    _PX,
    _PY,
    _VX,
    _VY,
    ELLIPSE,
    FOURIER,
    POLYGON,
    _fourier_point_tangent,
    _point,
    _pseudo_angle,
    _row,
)


@numba.njit(cache=True)
def _hull_vertex(sp, dx, dy):
    """(support, table row) of the convex hull vertex supporting direction (dx, dy): a
    binary search over the hull's outward edge normals (Fourier nodes, polygon vertices)."""
    m = int(sp[_NHULL])
    off = int(sp[_OFF_HULL])
    a = _pseudo_angle(dx, dy)
    lo, hi = 0, m  # first edge whose outward normal angle is >= a
    while lo < hi:
        mid = (lo + hi) >> 1
        if sp[off + mid] < a:
            lo = mid + 1
        else:
            hi = mid
    k = lo if lo < m else 0
    # the candidate and its hull neighbours (guards against rounding in the angles)
    best, jb = -1e300, 0
    cx = _PX if sp[_KIND] == FOURIER else _VX  # node point columns (Fourier) or vertices
    for dk in (-1, 0, 1):
        j = int(sp[off + m + ((k + dk) % m)])
        o = _row(sp, j)
        v = sp[o + cx] * dx + sp[o + cx + 1] * dy
        if v > best:
            best, jb = v, j
    return best, jb


@numba.njit(cache=True)
def _support(sp, dx, dy):
    """Support of sp in unit direction (dx, dy), unit frame: (h, px, py) with h = max p.d."""
    kind = sp[_KIND]
    if kind == ELLIPSE:
        a, b = sp[_A], sp[_B]
        h = np.sqrt((a * dx) ** 2 + (b * dy) ** 2)
        px, py = a * a * dx / h, b * b * dy / h
        return h, px, py
    n = int(sp[_NTAB])
    if kind == POLYGON:
        best, jb = _hull_vertex(sp, dx, dy)
        o = _row(sp, jb)
        return best, sp[o + _VX], sp[o + _VY]
    best, jb = _hull_vertex(sp, dx, dy)
    # the maximum of p(u).d on the two table intervals around node jb: the zero of the
    # tangent's component along d, by false position (Illinois); golden section where the
    # tangent does not change sign across the bracket
    step = 4.0 / n
    a, b = (jb - 1) * step, (jb + 1) * step
    _, _, tx, ty = _fourier_point_tangent(sp, a)
    ga = tx * dx + ty * dy
    _, _, tx, ty = _fourier_point_tangent(sp, b)
    gb = tx * dx + ty * dy
    if ga > 0.0 > gb:
        u = _tangent_zero(sp, dx, dy, a, b, ga, gb)
    else:
        u = _golden_max(sp, dx, dy, a, b)
    px, py = _point(sp, 0, u)
    hv = px * dx + py * dy
    if hv < best:  # the node itself is better (can only happen by rounding)
        o = _row(sp, jb)
        return best, sp[o + _PX], sp[o + _PY]
    return hv, px, py


@numba.njit(cache=True)
def _tangent_zero(sp, dx, dy, a, b, ga, gb):
    """Zero of t(u).d in [a, b] (ga = t(a).d > 0 > gb) by Illinois false position (Fourier)."""
    side = 0
    c = a
    for _ in range(60):
        c = (a * gb - b * ga) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        _, _, tx, ty = _fourier_point_tangent(sp, c)
        gc = tx * dx + ty * dy
        if gc == 0.0:
            return c
        if gc < 0.0:
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
        if b - a < 1e-13:
            break
    return c


@numba.njit(cache=True)
def _golden_max(sp, dx, dy, a, b):
    """Golden-section maximization of p(u).d on [a, b] to 1e-12 (Fourier)."""
    r = 0.3819660112501051
    c, d = a + r * (b - a), b - r * (b - a)
    px, py = _point(sp, 0, c)
    fc = px * dx + py * dy
    px, py = _point(sp, 0, d)
    fd = px * dx + py * dy
    while b - a > 1e-12:
        if fc > fd:
            b, d, fd = d, c, fc
            c = a + r * (b - a)
            px, py = _point(sp, 0, c)
            fc = px * dx + py * dy
        else:
            a, c, fc = c, d, fd
            d = b - r * (b - a)
            px, py = _point(sp, 0, d)
            fd = px * dx + py * dy
    return 0.5 * (a + b)


@numba.njit(cache=True)
def _fill_support_column(sp):
    """Fourier rows' _HS = support of the (tabulated) curve in each node direction, rounded up."""
    for j in range(int(sp[_NTAB])):
        o = _row(sp, j)
        r = np.sqrt(sp[o + _PX] ** 2 + sp[o + _PY] ** 2)
        h, _, _ = _support(sp, sp[o + _PX] / r, sp[o + _PY] / r)
        sp[o + _HS] = h * (1.0 + 1e-9) + 1e-12


@numba.njit(cache=True)
def _support_bound(sp, dx, dy):
    """Upper bound of the support of sp in unit direction (dx, dy) (exact but for Fourier).

    Fourier: h is sublinear, so with d = a d_j + b d_k (a, b >= 0) between two
    node directions, h(d) <= a h(d_j) + b h(d_k).
    """
    if sp[_KIND] != FOURIER:
        return _support(sp, dx, dy)[0]
    n = int(sp[_NTAB])
    x = _pseudo_angle(dx, dy) * (n * 0.25)
    j = int(np.floor(x)) & (n - 1)
    k = (j + 1) & (n - 1)
    oj, ok = _row(sp, j), _row(sp, k)
    jx, jy, kx, ky = sp[oj + _PX], sp[oj + _PY], sp[ok + _PX], sp[ok + _PY]
    den = jx * ky - jy * kx
    a = (dx * ky - dy * kx) / den
    b = (jx * dy - jy * dx) / den
    # node vectors are R dir, so d = (a R_j) dir_j + (b R_k) dir_k
    return a * sp[oj + _C0] * sp[oj + _HS] + b * sp[ok + _C0] * sp[ok + _HS]
