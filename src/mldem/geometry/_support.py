"""Support functions of packed shapes (unit frame): h(d) = max over the boundary of p . d.

Exact for ellipses and polygons. Fourier grains: the maximum of p(u) . d on the
tabulated curve, by Newton's method on the zero of the tangent's component
along d. Its start and bracket come from the *support seeds*: for each of
``_SEED_BINS`` bins of the direction's pseudo-angle, the parameters u of the
support points at the bin's two edge directions. On a strictly convex arc the
support point moves monotonically with the direction, so they bracket the
root, and the start interpolated between them is within about 1e-7 of it:
two Newton steps (about 60 ns against 240 for the search below, one thread).
Bins where the support jumps between arcs (a hull edge bridging a concavity
has its normal there) hold NaN and take the search: a binned lookup on the
convex hull of the table nodes, then Newton (golden section where it cannot
bracket) on the two table intervals around the hull vertex.
``_support_bound`` is a cheap upper bound (reject tests: one lookup in the seeds);
``_fill_support_seeds`` fills the seeds.
"""

from __future__ import annotations

import numba
import numpy as np

from ._shape_layout import (
    _A,
    _B,
    _HULL_BINS,
    _KIND,
    _NHULL,
    _NTAB,
    _OFF_HULL,
    _OFF_SEED,
    _PX,
    _SEED_BINS,
    _SEED_W,
    _VX,
    _VY,
    ELLIPSE,
    FOURIER,
    POLYGON,
    _direction,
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
    if kind == POLYGON:
        best, jb = _hull_vertex(sp, dx, dy)
        o = _row(sp, jb)
        return best, sp[o + _VX], sp[o + _VY]
    found, px, py = _seeded_support_point(sp, dx, dy)
    if found:
        return px * dx + py * dy, px, py
    h, u = _fourier_support_search(sp, dx, dy)
    px, py = _point(sp, 0, u)
    return h, px, py


@numba.njit(cache=True, inline="always")
def _seeded_support_point(sp, dx, dy):
    """(found, px, py): a Fourier support point by Newton's method from the support seeds.

    The start is the cubic Hermite interpolation in the bin of the edges' parameters and
    slopes (within 1e-10 of the root for 81 % of grain-1's directions, median 1e-13; the
    linear one: 4e-8). A Newton step s <= 1e-10 in u is the last: what it leaves is |s|
    times the relative change of t'.d over |s| (about 1e-16), and its point p + s t is
    within |p''| s^2 / 2 of p(u + s). Not found (the caller searches) in a NaN bin or if
    Newton leaves the bin's bracket or has not converged in 8 steps."""
    x = _pseudo_angle(dx, dy) * (_SEED_BINS * 0.25)
    k = min(int(x), _SEED_BINS - 1)
    o = int(sp[_OFF_SEED]) + _SEED_W * k
    lo, hi, mlo, mhi = sp[o], sp[o + 1], sp[o + 2], sp[o + 3]
    if lo != lo:  # NaN: the support jumps between arcs in this bin
        return False, 0.0, 0.0
    t = x - k
    u = lo + t * (mlo + t * (3.0 * (hi - lo) - 2.0 * mlo - mhi + t * (2.0 * (lo - hi) + mlo + mhi)))
    margin = 1e-9
    for _ in range(8):
        g, dg, px, py, tx, ty = _tangent_terms(sp, u, dx, dy)
        if not dg < 0.0:
            break
        step = -g / dg
        if abs(step) <= 1e-10:
            return True, px + step * tx, py + step * ty
        u += step
        if not lo - margin <= u <= hi + margin:
            break
    return False, 0.0, 0.0


@numba.njit(cache=True)
def _fourier_support_search(sp, dx, dy):
    """(h, u): support of a Fourier shape in unit direction (dx, dy) and the pseudo-angle u
    of its point, by the hull-vertex lookup and a search of the two table intervals around
    that node (no seeds)."""
    best, jb = _hull_vertex(sp, dx, dy)
    # the maximum of p(u).d on the two table intervals around node jb: the zero of the
    # tangent's component along d, by Newton's method from the node; golden section where
    # the tangent does not change sign across the bracket
    step = 4.0 / int(sp[_NTAB])
    u = _tangent_zero(sp, dx, dy, (jb - 1) * step, (jb + 1) * step, jb * step)
    if np.isnan(u):
        u = _golden_max(sp, dx, dy, (jb - 1) * step, (jb + 1) * step)
    px, py = _point(sp, 0, u)
    hv = px * dx + py * dy
    if hv < best:  # the node itself is better (can only happen by rounding)
        return best, jb * step
    return hv, u


@numba.njit(cache=True, inline="always")
def _tangent_along(sp, u, dx, dy):
    """(t.d, dt/du.d) at pseudo-angle u of a Fourier shape: the tangent's component along d
    and its derivative (the Hermite cubic's R, R', R'' and the direction's derivatives)."""
    g, dg, _, _, _, _ = _tangent_terms(sp, u, dx, dy)
    return g, dg


@numba.njit(cache=True, inline="always")
def _tangent_terms(sp, u, dx, dy):
    """(t.d, dt/du.d, px, py, tx, ty) at pseudo-angle u of a Fourier shape: ``_tangent_along``
    with the point p(u) and the tangent t = dp/du (unit frame)."""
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
    inv = 1.0 / np.sqrt(cx * cx + cy * cy)  # one division in place of seven (~10 ns)
    ex, ey = cx * inv, cy * inv
    kp = ex * gx + ey * gy  # d|c|/du
    e1x, e1y = (gx - ex * kp) * inv, (gy - ey * kp) * inv
    kpp = (gx * gx + gy * gy - kp * kp) * inv
    e2x, e2y = (-2.0 * e1x * kp - ex * kpp) * inv, (-2.0 * e1y * kp - ey * kpp) * inv
    tx, ty = dr * ex + r * e1x, dr * ey + r * e1y
    ax = ddr * ex + 2.0 * dr * e1x + r * e2x
    ay = ddr * ey + 2.0 * dr * e1y + r * e2y
    return tx * dx + ty * dy, ax * dx + ay * dy, r * ex, r * ey, tx, ty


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
def _support_parameter(sp, a):
    """Pseudo-angle u of the Fourier support point in the direction of pseudo-angle a."""
    dx, dy = _direction(a)
    return _fourier_support_search(sp, dx, dy)[1]


@numba.njit(cache=True)
def _fill_support_seeds(sp):
    """Fourier: the support seeds at sp[_OFF_SEED:], _SEED_BINS rows of _SEED_W values
    [lo, hi, m_lo, m_hi, qx, qy]: the support points' parameters u at the bin's two edge
    directions (hi unwrapped past 4), their slopes du / da times the bin width (central
    differences of 1e-5 in a, from the search at every edge), and ``_support_bound``'s apex
    (qx, qy) where the edges' support lines meet (set in every bin).

    A bin is NaN (left to the search) where a hull edge between non-adjacent nodes (a bridge
    over a concavity: the support point jumps) has its normal in it or a neighbouring bin,
    where the edges' points are more than 16 table intervals apart, or where the search's
    point at the bin's middle is not inside [lo, hi]."""
    off = int(sp[_OFF_SEED])
    ntab = int(sp[_NTAB])
    width = 4.0 / _SEED_BINS
    eps = 1e-5
    edge = np.empty(_SEED_BINS + 1)
    slope = np.empty(_SEED_BINS + 1)
    support = np.empty(_SEED_BINS + 1)
    for k in range(_SEED_BINS + 1):
        dx, dy = _direction(k * width)
        support[k], edge[k] = _fourier_support_search(sp, dx, dy)
        d = _support_parameter(sp, k * width + eps) - _support_parameter(sp, k * width - eps)
        slope[k] = (d - 4.0 * np.floor(d / 4.0 + 0.5)) / (2.0 * eps) * width
    smooth = np.ones(_SEED_BINS, dtype=np.bool_)
    m = int(sp[_NHULL])
    hull = int(sp[_OFF_HULL])
    for e in range(m):
        j0, j1 = int(sp[hull + m + e]), int(sp[hull + m + (e + 1) % m])
        if (j1 - j0) % ntab != 1:  # a bridge: its normal's bin and both neighbours
            b = min(int(sp[hull + e] / width), _SEED_BINS - 1)
            for db in (-1, 0, 1):
                smooth[(b + db) % _SEED_BINS] = False
    for k in range(_SEED_BINS):
        o = off + _SEED_W * k
        ax, ay = _direction(k * width)
        bx, by = _direction((k + 1) * width)
        den = ax * by - ay * bx  # q . a = h_lo, q . b = h_hi
        sp[o + 4] = (support[k] * by - support[k + 1] * ay) / den
        sp[o + 5] = (support[k + 1] * ax - support[k] * bx) / den
        lo = edge[k]
        hi = lo + (edge[k + 1] - lo) % 4.0  # unwrapped past u = 4
        mid = _support_parameter(sp, (k + 0.5) * width)
        mid = lo + (mid - lo) % 4.0
        if not smooth[k] or hi - lo > 16.0 * 4.0 / ntab or not lo <= mid <= hi:
            for j in range(4):
                sp[o + j] = np.nan
        else:
            sp[o], sp[o + 1], sp[o + 2], sp[o + 3] = lo, hi, slope[k], slope[k + 1]


@numba.njit(cache=True)
def _support_bound(sp, dx, dy):
    """Upper bound of the support of sp in unit direction (dx, dy) (exact but for Fourier).

    Fourier: q . d + 1e-12, q = (qx, qy) of the direction's support seed bin, the apex of
    the wedge p . d_lo <= h_lo, p . d_hi <= h_hi (its edge directions' support lines). The
    outline lies in the wedge, and for d between d_lo and d_hi the wedge's largest p . d is
    at the apex; 1e-12 covers the rounding (grain-1: median 3e-8 above h, 99 % within 2e-7,
    at most 1e-4 in the bins of a bridge over a concavity).
    """
    if sp[_KIND] != FOURIER:
        return _support(sp, dx, dy)[0]
    x = _pseudo_angle(dx, dy) * (_SEED_BINS * 0.25)
    o = int(sp[_OFF_SEED]) + _SEED_W * min(int(x), _SEED_BINS - 1)
    return sp[o + 4] * dx + sp[o + 5] * dy + 1e-12
