"""Support functions of packed shapes (unit frame): h(d) = max over the boundary of p . d.

Exact for ellipses and polygons; Fourier grains by a binned lookup on the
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
    _HULL_BINS,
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
    _point,
    _pseudo_angle,
    _row,
)


@numba.njit(cache=True)
def _hull_vertex(sp, dx, dy):
    """(support, table row) of the convex hull vertex supporting direction (dx, dy): a
    lookup in bins of the pseudo-angles of the hull's outward edge normals, then a short scan
    (Fourier nodes, polygon vertices)."""
    m = int(sp[_NHULL])
    off = int(sp[_OFF_HULL])
    a = _pseudo_angle(dx, dy)
    # first edge whose outward normal angle is >= a: from the first edge of a's bin on
    k = int(sp[off + 2 * m + min(int(a * (_HULL_BINS * 0.25)), _HULL_BINS - 1)])
    while k < m and sp[off + k] < a:
        k += 1
    k = k if k < m else 0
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
    # tangent's component along d, by Newton's method from the node; golden section where
    # the tangent does not change sign across the bracket
    step = 4.0 / n
    u = _tangent_zero(sp, dx, dy, (jb - 1) * step, (jb + 1) * step, jb * step)
    if np.isnan(u):
        u = _golden_max(sp, dx, dy, (jb - 1) * step, (jb + 1) * step)
    px, py = _point(sp, 0, u)
    hv = px * dx + py * dy
    if hv < best:  # the node itself is better (can only happen by rounding)
        o = _row(sp, jb)
        return best, sp[o + _PX], sp[o + _PY]
    return hv, px, py


@numba.njit(cache=True, inline="always")
def _tangent_along(sp, u, dx, dy):
    """(t.d, dt/du.d) at pseudo-angle u of a Fourier shape: the tangent's component along d
    and its derivative (the Hermite cubic's R, R', R'' and the direction's derivatives)."""
    ntab = int(sp[_NTAB])
    sc = ntab * 0.25
    x = u * sc
    fl = np.floor(x)
    t = x - fl
    o = _row(sp, int(fl) & (ntab - 1))
    c1, c2, c3 = sp[o + 1], sp[o + 2], sp[o + 3]
    r = sp[o] + t * (c1 + t * (c2 + t * c3))
    dr = (c1 + t * (2.0 * c2 + 3.0 * t * c3)) * sc
    ddr = (2.0 * c2 + 6.0 * c3 * t) * sc * sc
    flu = np.floor(u)
    f = u - flu
    q = int(flu) & 3
    if q == 0:
        cx, cy, gx, gy = 1.0 - f, f, -1.0, 1.0
    elif q == 1:
        cx, cy, gx, gy = -f, 1.0 - f, -1.0, -1.0
    elif q == 2:
        cx, cy, gx, gy = f - 1.0, -f, 1.0, -1.0
    else:
        cx, cy, gx, gy = f, f - 1.0, 1.0, 1.0
    k = np.sqrt(cx * cx + cy * cy)
    ex, ey = cx / k, cy / k
    kp = ex * gx + ey * gy  # d|c|/du
    e1x, e1y = (gx - ex * kp) / k, (gy - ey * kp) / k
    kpp = (gx * gx + gy * gy - kp * kp) / k
    e2x, e2y = (-2.0 * e1x * kp - ex * kpp) / k, (-2.0 * e1y * kp - ey * kpp) / k
    tx, ty = dr * ex + r * e1x, dr * ey + r * e1y
    ax = ddr * ex + 2.0 * dr * e1x + r * e2x
    ay = ddr * ey + 2.0 * dr * e1y + r * e2y
    return tx * dx + ty * dy, ax * dx + ay * dy


@numba.njit(cache=True)
def _tangent_zero(sp, dx, dy, a, b, u):
    """Zero of t(u).d (the maximum of p(u).d) in [a, b] by Newton's method from u, kept in
    the bracket [a, b] (bisection where a step leaves it; the bracket shrinks by the sign of
    t.d, which is > 0 below the maximum). NaN when t.d does not change sign on [a, b]."""
    lo_seen, hi_seen = False, False
    for _ in range(60):
        g, dg = _tangent_along(sp, u, dx, dy)
        if g == 0.0:
            return u
        if g > 0.0:
            a, lo_seen = u, True
        else:
            b, hi_seen = u, True
        if dg < 0.0:
            step = -g / dg
            if abs(step) <= 1e-14 * (1.0 + abs(u)):
                return u + step
            nxt = u + step
            if a < nxt < b:
                u = nxt
                continue
        if b - a <= 1e-15:
            break
        u = 0.5 * (a + b)
    if not (lo_seen and hi_seen):
        return np.nan  # t.d kept one sign: the maximum is at an end (not bracketed)
    return u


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
