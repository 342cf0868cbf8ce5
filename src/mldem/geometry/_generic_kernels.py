"""Exact contact kernels for Fourier grains, polygons and mixed pairs (paper Appendix A).

Every shape is packed once into ``(kind, prm, tab)``: an int, a float64 vector
of scalars and a float64 table (m, 5); the numba kernels never see Python
objects. Geometry is done in the *unit frame* of a particle (template of unit
equivalent diameter, centroid at the origin, body axes).

- Ellipse: closed forms (boundary parameter t, p = (a cos t, b sin t)).
- Fourier grain: radius about the centroid R(psi) tabulated at ``_N_TABLE``
  nodes of the pseudo-angle u in [0, 4) (u = y / (|x| + |y|) per quadrant, no
  trigonometry needed), with exact R and dR/du at the nodes and cubic Hermite
  interpolation between them (interpolation error ~1e-12 of the size for
  grain-1, see docs/contact-geometry.md).
- Polygon: exact vertices; inside test by crossing number, signed distance to
  the edges, exact segment intersections for polygon pairs.

The *gauge* of a particle (positive outside, negative inside, zero on the
boundary, Lipschitz constant ``prm[_LIP]`` per unit-frame length) drives all
searches: boundary intersections are found by walking each boundary with steps
max(h, |g| / L) (a step |g| / L cannot jump over a zero), bracketing sign
changes and refining them (Illinois false position); two samples of the same
sign whose Lipschitz bound does not exclude a zero between them trigger a
golden-section search for a hidden dip (shallow lens). Both boundaries are
walked and the second walk skips crossings already found by the first.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from ..errors import InputError
from ..shapes import Ellipse, FourierShape, Polygon, Shape
from ._threads import use_threads

ELLIPSE, FOURIER, POLYGON = 0, 1, 2
# prm layout
_RB, _RIN, _LIP, _SPEED, _A, _B, _NTAB, _STEP = range(8)
_PRM_WIDTH = 8
_TAB_WIDTH = 5
_N_TABLE = 4096  # Fourier table nodes over the pseudo-angle u in [0, 4); a power of two
_N_STEPS = 1024  # walk step h: 1/_N_STEPS of a full turn of the boundary parameter
_MAX_CROSS = 32  # boundary intersections kept per pair
_ROOT_TOL = 1e-14  # parameter tolerance of the root refinement (unit frame)
_DIP_TOL = 1e-11  # bracket width at which a dip search gives up (unit frame parameter)


# --------------------------------------------------------------------------- packing
def _fourier_table(shape: FourierShape) -> tuple[np.ndarray, np.ndarray]:
    """Exact radius about the centroid and its derivative in the pseudo-angle at the nodes."""
    u = 4.0 * np.arange(_N_TABLE) / _N_TABLE
    q = np.floor(u)
    f = u - q
    loc = np.arctan2(f, 1.0 - f)  # angle inside the quadrant
    psi = loc + 0.5 * np.pi * q
    theta = shape.parameter_of_angle(psi)
    for _ in range(3):  # polish the inversion of the polar angle to machine precision
        p, dp = shape._point_and_derivative(theta)
        err = np.angle(np.exp(1j * (np.arctan2(p[:, 1], p[:, 0]) - psi)))
        rate = (p[:, 0] * dp[:, 1] - p[:, 1] * dp[:, 0]) / np.sum(p * p, axis=1)
        theta = theta - err / rate
    p, dp = shape._point_and_derivative(theta)
    r = np.hypot(p[:, 0], p[:, 1])
    dr_dtheta = np.sum(p * dp, axis=1) / r
    dpsi_dtheta = (p[:, 0] * dp[:, 1] - p[:, 1] * dp[:, 0]) / r**2
    dpsi_du = 1.0 / ((1.0 - f) ** 2 + f**2)
    dr_du = dr_dtheta / dpsi_dtheta * dpsi_du
    return r, dr_du, dr_dtheta / dpsi_dtheta


def pack_shape(shape: Shape) -> tuple[int, np.ndarray, np.ndarray]:
    """Numba-friendly data of a template: (kind, prm (8,), tab (m, 5))."""
    if not isinstance(shape, Shape):
        raise InputError(
            f"shape must be an Ellipse, FourierShape or Polygon (generic kernel), got {shape!r}"
        )
    prm = np.zeros(_PRM_WIDTH)
    prm[_RB] = shape.bounding_radius
    if isinstance(shape, Ellipse):
        prm[_RIN] = shape.b
        prm[_LIP] = 1.0 / shape.b
        prm[_SPEED] = shape.a
        prm[_A], prm[_B] = shape.a, shape.b
        prm[_STEP] = 2.0 * np.pi / _N_STEPS
        return ELLIPSE, prm, np.zeros((1, _TAB_WIDTH))
    if isinstance(shape, FourierShape):
        r, dr_du, dr_dpsi = _fourier_table(shape)
        u = 4.0 * np.arange(_N_TABLE) / _N_TABLE
        dx, dy = _direction_np(u)
        tab = np.column_stack([r, dr_du, r * dx, r * dy, np.zeros_like(r)])
        prm[_RIN] = r.min()
        prm[_LIP] = 1.02 * np.max(np.sqrt(1.0 + (dr_dpsi / r) ** 2) / r)
        f = u - np.floor(u)
        dpsi_du = 1.0 / ((1.0 - f) ** 2 + f**2)
        prm[_SPEED] = 1.02 * np.max(np.sqrt(r**2 + dr_dpsi**2) * dpsi_du)
        prm[_NTAB] = _N_TABLE
        prm[_STEP] = 4.0 / _N_STEPS
        tab = np.ascontiguousarray(tab)
        _fill_support_column(FOURIER, prm, tab)
        return FOURIER, prm, tab
    if isinstance(shape, Polygon):
        v = shape.vertices
        e = np.roll(v, -1, axis=0) - v
        length = np.hypot(e[:, 0], e[:, 1])
        tab = np.column_stack([v, e / length[:, None], length])
        prm[_RIN] = shape.inner_radius
        prm[_LIP] = 1.0
        prm[_SPEED] = 1.0
        prm[_NTAB] = len(v)
        prm[_STEP] = 2.0 * np.pi * shape.bounding_radius / _N_STEPS
        return POLYGON, prm, np.ascontiguousarray(tab)
    raise InputError(
        f"shape must be an Ellipse, FourierShape or Polygon for the generic kernel, got {shape!r}"
    )


def _direction_np(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q = np.floor(u).astype(int) % 4
    f = u - np.floor(u)
    cx = np.choose(q, [1.0 - f, -f, f - 1.0, f])
    cy = np.choose(q, [f, 1.0 - f, -f, f - 1.0])
    n = np.hypot(cx, cy)
    return cx / n, cy / n


# --------------------------------------------------------------------------- primitives
@numba.njit(cache=True, inline="always")
def _pseudo_angle(x, y):
    """Monotone pseudo-angle of (x, y) in [0, 4): quadrant index + y/(|x|+|y|)-like fraction."""
    ax, ay = abs(x), abs(y)
    s = ax + ay
    if s == 0.0:
        return 0.0
    if y >= 0.0:
        if x >= 0.0:
            return ay / s
        return 1.0 + ax / s
    if x < 0.0:
        return 2.0 + ay / s
    return 3.0 + ax / s


@numba.njit(cache=True, inline="always")
def _direction(u):
    """Unit vector of pseudo-angle u (any real; taken modulo 4)."""
    fl = np.floor(u)
    f = u - fl
    q = int(fl) & 3
    if q == 0:
        cx, cy = 1.0 - f, f
    elif q == 1:
        cx, cy = -f, 1.0 - f
    elif q == 2:
        cx, cy = f - 1.0, -f
    else:
        cx, cy = f, f - 1.0
    n = np.sqrt(cx * cx + cy * cy)
    return cx / n, cy / n


@numba.njit(cache=True, inline="always")
def _radius(tab, ntab, u):
    """Cubic Hermite interpolation of the tabulated radius at pseudo-angle u."""
    x = u * (ntab * 0.25)
    fl = np.floor(x)
    t = x - fl
    i = int(fl) & (ntab - 1)  # ntab is a power of two
    j = (i + 1) & (ntab - 1)
    h = 4.0 / ntab
    r0, r1 = tab[i, 0], tab[j, 0]
    d0, d1 = tab[i, 1] * h, tab[j, 1] * h
    t2 = t * t
    t3 = t2 * t
    return (
        (2.0 * t3 - 3.0 * t2 + 1.0) * r0
        + (t3 - 2.0 * t2 + t) * d0
        + (-2.0 * t3 + 3.0 * t2) * r1
        + (t3 - t2) * d1
    )


@numba.njit(cache=True, inline="always")
def _point(kind, prm, tab, piece, u):
    """Boundary point (unit frame) at parameter u of piece (polygon edge index, else 0)."""
    if kind == ELLIPSE:
        return prm[_A] * np.cos(u), prm[_B] * np.sin(u)
    if kind == FOURIER:
        r = _radius(tab, int(prm[_NTAB]), u)
        cx, cy = _direction(u)
        return r * cx, r * cy
    return tab[piece, 0] + u * tab[piece, 2], tab[piece, 1] + u * tab[piece, 3]


@numba.njit(cache=True, inline="always")
def _polygon_gauge(tab, n, x, y):
    """Signed distance to a polygon (unit frame): > 0 outside, < 0 inside."""
    best = 1e300
    inside = False
    for i in range(n):
        x0, y0 = tab[i, 0], tab[i, 1]
        j = i + 1 if i + 1 < n else 0
        x1, y1 = tab[j, 0], tab[j, 1]
        ex, ey = x1 - x0, y1 - y0
        wx, wy = x - x0, y - y0
        t = (wx * ex + wy * ey) / (ex * ex + ey * ey)
        if t < 0.0:
            t = 0.0
        elif t > 1.0:
            t = 1.0
        dx, dy = wx - t * ex, wy - t * ey
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
        if (y0 > y) != (y1 > y):
            xc = x0 + (y - y0) * ex / ey
            if x < xc:
                inside = not inside
    d = np.sqrt(best)
    return -d if inside else d


@numba.njit(cache=True, inline="always")
def _gauge(kind, prm, tab, x, y):
    """Gauge of a unit-frame point: > 0 outside, 0 on the boundary, < 0 inside."""
    if kind == ELLIPSE:
        a, b = prm[_A], prm[_B]
        return np.sqrt((x / a) ** 2 + (y / b) ** 2) - 1.0
    if kind == FOURIER:
        rho = np.sqrt(x * x + y * y)
        return rho / _radius(tab, int(prm[_NTAB]), _pseudo_angle(x, y)) - 1.0
    return _polygon_gauge(tab, int(prm[_NTAB]), x, y)


@numba.njit(cache=True, inline="always")
def _eval(mode, sa, sb, xf, piece, u):
    """G(u): gauge of shape sb at a point of the walker mapped by xf into sb's unit frame.

    mode 0: the walker is piece ``piece`` of sa's boundary, q = T + S p(u),
    xf = (Tx, Ty, S cos, S sin). mode 1: the walker is the ray q = o + u d,
    xf = (ox, oy, dx, dy).
    """
    if mode == 0:
        px, py = _point(sa[0], sa[1], sa[2], piece, u)
        qx = xf[0] + xf[2] * px - xf[3] * py
        qy = xf[1] + xf[3] * px + xf[2] * py
    else:
        qx = xf[0] + u * xf[2]
        qy = xf[1] + u * xf[3]
    return _gauge(sb[0], sb[1], sb[2], qx, qy)


@numba.njit(cache=True)
def _root(mode, sa, sb, xf, piece, a, b, ga, gb):
    """Zero of G in [a, b] (ga, gb of opposite signs) by Illinois false position."""
    side = 0
    c = a
    for _ in range(100):
        c = (a * gb - b * ga) / (gb - ga)
        if not (a < c < b) and not (b < c < a):
            c = 0.5 * (a + b)
        gc = _eval(mode, sa, sb, xf, piece, c)
        if gc == 0.0:
            return c
        if (gc > 0.0) == (gb > 0.0):
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
        if abs(b - a) < _ROOT_TOL:
            break
    return c


@numba.njit(cache=True)
def _dip(mode, sa, sb, xf, piece, a, b, fa, fb, sgn, lip):
    """Search [a, b] for a point where sgn*G <= 0 given sgn*G(a), sgn*G(b) > 0.

    Golden section on sgn*G (assumed unimodal over one walk step), stopped as
    soon as a point with sgn*G <= 0 is found (returned), or the Lipschitz bound
    proves sgn*G > 0 on the bracket, or the bracket is shorter than _DIP_TOL.
    Returns the parameter of the point found, or NaN.
    """
    r = 0.3819660112501051
    c = a + r * (b - a)
    d = b - r * (b - a)
    fc = sgn * _eval(mode, sa, sb, xf, piece, c)
    fd = sgn * _eval(mode, sa, sb, xf, piece, d)
    for _ in range(80):
        if fc <= 0.0:
            return c
        if fd <= 0.0:
            return d
        if fa + fc >= lip * (c - a) and fc + fd >= lip * (d - c) and fd + fb >= lip * (b - d):
            return np.nan
        if b - a < _DIP_TOL:
            return np.nan
        if fc < fd:
            b, fb = d, fd
            d, fd = c, fc
            c = a + r * (b - a)
            fc = sgn * _eval(mode, sa, sb, xf, piece, c)
        else:
            a, fa = c, fc
            c, fc = d, fd
            d = b - r * (b - a)
            fd = sgn * _eval(mode, sa, sb, xf, piece, d)
    return np.nan


@numba.njit(cache=True)
def _near_known(sa, piece, a, b, known, nknown):
    """True when a known crossing (walker unit frame) lies within the chord circle of [a, b]."""
    if nknown == 0:
        return False
    ax, ay = _point(sa[0], sa[1], sa[2], piece, a)
    bx, by = _point(sa[0], sa[1], sa[2], piece, b)
    mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
    r2 = 0.25 * ((bx - ax) ** 2 + (by - ay) ** 2) * 4.0 + 1e-20
    for k in range(nknown):
        dx, dy = known[k, 0] - mx, known[k, 1] - my
        if dx * dx + dy * dy <= r2:
            return True
    return False


@numba.njit(cache=True)
def _walk(mode, sa, sb, xf, piece, lo, hi, h, lip, roots, nroot, known, nknown, first):
    """Zeros of G on [lo, hi] appended to roots[nroot:] (parameters); returns the new count.

    Steps max(h, |G| / lip). A sign change between samples is refined; a
    sample where |G| is a discrete local minimum (same sign on both
    neighbours) that the Lipschitz bound cannot clear starts a dip search on
    its two neighbouring intervals (shallow lens between samples). With
    ``first`` > 0 stops after that many roots (ray searches). Crossings whose
    bracket contains a ``known`` point (walker unit frame, mode 0 only) are
    skipped.
    """
    u1 = lo
    g1 = _eval(mode, sa, sb, xf, piece, u1)
    u0, g0 = u1, g1
    cap = roots.shape[0]
    start = nroot
    while u1 < hi and nroot < cap:
        step = abs(g1) / lip
        if step < h:
            step = h
        u2 = u1 + step
        if u2 > hi:
            u2 = hi
        g2 = _eval(mode, sa, sb, xf, piece, u2)
        if (g1 > 0.0) != (g2 > 0.0):
            if not (mode == 0 and _near_known(sa, piece, u1, u2, known, nknown)):
                roots[nroot] = _root(mode, sa, sb, xf, piece, u1, u2, g1, g2)
                nroot += 1
        elif (
            (g0 > 0.0) == (g1 > 0.0)
            and u0 < u1
            and abs(g1) <= abs(g0)
            and abs(g1) <= abs(g2)
            and (abs(g0) + abs(g1) < lip * (u1 - u0) or abs(g1) + abs(g2) < lip * (u2 - u1))
        ):
            sgn = 1.0 if g1 > 0.0 else -1.0
            m = _dip(mode, sa, sb, xf, piece, u0, u2, sgn * g0, sgn * g2, sgn, lip)
            if not np.isnan(m):
                gm = _eval(mode, sa, sb, xf, piece, m)
                if not (mode == 0 and _near_known(sa, piece, u0, u2, known, nknown)):
                    roots[nroot] = _root(mode, sa, sb, xf, piece, u0, m, g0, gm)
                    nroot += 1
                    if nroot < cap:
                        roots[nroot] = _root(mode, sa, sb, xf, piece, m, u2, gm, g2)
                        nroot += 1
        if first > 0 and nroot - start >= first:
            break
        u0, g0 = u1, g1
        u1, g1 = u2, g2
    return nroot


@numba.njit(cache=True)
def _ray_first(sp, ox, oy, dx, dy, s0, s1, roots):
    """First parameter s in (s0, s1] where the ray o + s d (unit frame, |d| = 1) meets the
    boundary of sp, or NaN."""
    kind, prm, tab = sp
    if kind == ELLIPSE:
        a2, b2 = prm[_A] ** 2, prm[_B] ** 2
        qa = dx * dx / a2 + dy * dy / b2
        qb = 2.0 * (ox * dx / a2 + oy * dy / b2)
        qc = ox * ox / a2 + oy * oy / b2 - 1.0
        disc = qb * qb - 4.0 * qa * qc
        if disc < 0.0:
            return np.nan
        sq = np.sqrt(disc)
        # numerically stable pair of roots
        q = -0.5 * (qb + sq) if qb >= 0.0 else -0.5 * (qb - sq)
        r1 = q / qa
        r2 = qc / q if q != 0.0 else r1
        lo, hi = min(r1, r2), max(r1, r2)
        if s0 < lo <= s1:
            return lo
        if s0 < hi <= s1:
            return hi
        return np.nan
    if kind == POLYGON:
        n = int(prm[_NTAB])
        best = np.nan
        for i in range(n):
            x0, y0 = tab[i, 0], tab[i, 1]
            ex, ey = tab[i, 2] * tab[i, 4], tab[i, 3] * tab[i, 4]
            den = dx * ey - dy * ex
            if den == 0.0:
                continue
            wx, wy = x0 - ox, y0 - oy
            s = (wx * ey - wy * ex) / den
            t = (wx * dy - wy * dx) / den
            if 0.0 <= t <= 1.0 and s0 < s <= s1 and not (s >= best):
                best = s
        return best
    xf = np.empty(4)
    xf[0], xf[1], xf[2], xf[3] = ox, oy, dx, dy
    h = prm[_RB] * 2.0 * np.pi / _N_STEPS
    n = _walk(1, sp, sp, xf, 0, s0, s1, h, prm[_LIP], roots, 0, roots.reshape(-1, 1), 0, 1)
    if n == 0:
        return np.nan
    return roots[0]


@numba.njit(cache=True)
def _support(sp, dx, dy):
    """Support of sp in unit direction (dx, dy), unit frame: (h, px, py) with h = max p.d."""
    kind, prm, tab = sp
    if kind == ELLIPSE:
        a, b = prm[_A], prm[_B]
        h = np.sqrt((a * dx) ** 2 + (b * dy) ** 2)
        px, py = a * a * dx / h, b * b * dy / h
        return h, px, py
    n = int(prm[_NTAB])
    best, jb = -1e300, 0
    col = 0 if kind == POLYGON else 2
    for j in range(n):
        v = tab[j, col] * dx + tab[j, col + 1] * dy
        if v > best:
            best, jb = v, j
    if kind == POLYGON:
        return best, tab[jb, 0], tab[jb, 1]
    # golden-section maximization of p(u).d on the two table intervals around node jb
    step = 4.0 / n
    a, b = (jb - 1) * step, (jb + 1) * step
    r = 0.3819660112501051
    c, d = a + r * (b - a), b - r * (b - a)
    px, py = _point(kind, prm, tab, 0, c)
    fc = px * dx + py * dy
    px, py = _point(kind, prm, tab, 0, d)
    fd = px * dx + py * dy
    while b - a > 1e-12:
        if fc > fd:
            b, d, fd = d, c, fc
            c = a + r * (b - a)
            px, py = _point(kind, prm, tab, 0, c)
            fc = px * dx + py * dy
        else:
            a, c, fc = c, d, fd
            d = b - r * (b - a)
            px, py = _point(kind, prm, tab, 0, d)
            fd = px * dx + py * dy
    u = 0.5 * (a + b)
    px, py = _point(kind, prm, tab, 0, u)
    hv = px * dx + py * dy
    if hv < best:  # the node itself is better (can only happen by rounding)
        return best, tab[jb, 2], tab[jb, 3]
    return hv, px, py


@numba.njit(cache=True)
def _fill_support_column(kind, prm, tab):
    """tab[:, 4] = support of the (tabulated) curve in each node direction, rounded up."""
    for j in range(tab.shape[0]):
        r = np.sqrt(tab[j, 2] ** 2 + tab[j, 3] ** 2)
        h, _, _ = _support((kind, prm, tab), tab[j, 2] / r, tab[j, 3] / r)
        tab[j, 4] = h * (1.0 + 1e-9) + 1e-12


@numba.njit(cache=True)
def _support_bound(sp, dx, dy):
    """Upper bound of the support of sp in unit direction (dx, dy) (exact but for Fourier).

    Fourier: h is sublinear, so with d = a d_j + b d_k (a, b >= 0) between two
    node directions, h(d) <= a h(d_j) + b h(d_k).
    """
    kind, prm, tab = sp
    if kind != FOURIER:
        return _support(sp, dx, dy)[0]
    n = int(prm[_NTAB])
    x = _pseudo_angle(dx, dy) * (n * 0.25)
    j = int(np.floor(x)) & (n - 1)
    k = (j + 1) & (n - 1)
    jx, jy, kx, ky = tab[j, 2], tab[j, 3], tab[k, 2], tab[k, 3]
    den = jx * ky - jy * kx
    a = (dx * ky - dy * kx) / den
    b = (jx * dy - jy * dx) / den
    # node vectors are R dir, so d = (a R_j) dir_j + (b R_k) dir_k
    return a * tab[j, 0] * tab[j, 4] + b * tab[k, 0] * tab[k, 4]


# --------------------------------------------------------------------------- pair driver
@numba.njit(cache=True, inline="always")
def _to_unit(x, y, cx, cy, cs, sn, size):
    """World-local point to a particle's unit frame (centre c, rotation (cs, sn), size)."""
    wx, wy = x - cx, y - cy
    return (cs * wx + sn * wy) / size, (-sn * wx + cs * wy) / size


@numba.njit(cache=True, inline="always")
def _from_unit(px, py, cx, cy, cs, sn, size):
    return cx + size * (cs * px - sn * py), cy + size * (sn * px + cs * py)


@numba.njit(cache=True)
def _walk_boundary(sa, sb, xf, scale, known, nknown, roots, cross, ncross):
    """Walk sa's boundary against sb's gauge; append crossings (sa unit frame) to cross.

    xf maps sa's unit frame into sb's: q = T + S p, S = scale * rotation.
    """
    kind, prm, tab = sa
    lip = sb[1][_LIP] * scale * prm[_SPEED]
    h = prm[_STEP]
    cap = cross.shape[0]
    # centre and bounding radius of sb in sa's unit frame: p = S^-1 (0 - T)
    cs, sn = xf[2] / scale, xf[3] / scale
    cx = -(cs * xf[0] + sn * xf[1]) / scale
    cy = -(-sn * xf[0] + cs * xf[1]) / scale
    rb = sb[1][_RB] / scale * (1.0 + 1e-9)
    if kind == POLYGON:
        n = int(prm[_NTAB])
        for i in range(n):
            x0, y0 = tab[i, 0], tab[i, 1]
            length = tab[i, 4]
            t = (cx - x0) * tab[i, 2] + (cy - y0) * tab[i, 3]
            t = min(max(t, 0.0), length)
            ex, ey = x0 + t * tab[i, 2] - cx, y0 + t * tab[i, 3] - cy
            if ex * ex + ey * ey > rb * rb:
                continue
            nr = _walk(0, sa, sb, xf, i, 0.0, length, h, lip, roots, 0, known, nknown, 0)
            for k in range(nr):
                if ncross < cap:
                    cross[ncross, 0], cross[ncross, 1] = _point(kind, prm, tab, i, roots[k])
                    ncross += 1
        return ncross
    full = 4.0 if kind == FOURIER else 2.0 * np.pi
    dist = np.sqrt(cx * cx + cy * cy)
    lo, hi = 0.0, full
    if dist > rb:
        r_in, r_out = prm[_RIN] * 0.98, prm[_RB] * 1.02
        rt = np.sqrt(dist * dist - rb * rb)
        if r_in <= rt <= r_out:
            w = np.arcsin(rb / dist)
        else:
            w = 0.0
            for r in (r_in, r_out):
                c = (dist * dist + r * r - rb * rb) / (2.0 * dist * r)
                c = min(max(c, -1.0), 1.0)
                w = max(w, np.arccos(c))
        w += 0.02
        if w < np.pi:
            ux, uy = cx / dist, cy / dist
            cw, sw = np.cos(w), np.sin(w)
            lx, ly = ux * cw + uy * sw, -ux * sw + uy * cw
            hx, hy = ux * cw - uy * sw, ux * sw + uy * cw
            if kind == FOURIER:
                lo, hi = _pseudo_angle(lx, ly), _pseudo_angle(hx, hy)
            else:
                lo = np.arctan2(ly / prm[_B], lx / prm[_A])
                hi = np.arctan2(hy / prm[_B], hx / prm[_A])
            if hi <= lo:
                hi += full
    nr = _walk(0, sa, sb, xf, 0, lo, hi, h, lip, roots, 0, known, nknown, 0)
    for k in range(nr):
        if ncross < cap:
            cross[ncross, 0], cross[ncross, 1] = _point(kind, prm, tab, 0, roots[k])
            ncross += 1
    return ncross


@numba.njit(cache=True)
def _polygon_crossings(s1, s2, xf, cross):
    """Exact edge-edge intersections of two polygons, in polygon 2's unit frame."""
    t1, t2 = s1[2], s2[2]
    n1, n2 = int(s1[1][_NTAB]), int(s2[1][_NTAB])
    cap = cross.shape[0]
    nc = 0
    for i in range(n1):
        j1 = i + 1 if i + 1 < n1 else 0
        ax = xf[0] + xf[2] * t1[i, 0] - xf[3] * t1[i, 1]
        ay = xf[1] + xf[3] * t1[i, 0] + xf[2] * t1[i, 1]
        bx = xf[0] + xf[2] * t1[j1, 0] - xf[3] * t1[j1, 1]
        by = xf[1] + xf[3] * t1[j1, 0] + xf[2] * t1[j1, 1]
        ex, ey = bx - ax, by - ay
        for j in range(n2):
            fx, fy = t2[j, 2] * t2[j, 4], t2[j, 3] * t2[j, 4]
            den = ex * fy - ey * fx
            if den == 0.0:
                continue
            wx, wy = t2[j, 0] - ax, t2[j, 1] - ay
            t = (wx * fy - wy * fx) / den
            u = (wx * ey - wy * ex) / den
            if 0.0 <= t < 1.0 and 0.0 <= u < 1.0 and nc < cap:
                cross[nc, 0], cross[nc, 1] = ax + t * ex, ay + t * ey
                nc += 1
    return nc


@numba.njit(cache=True)
def _line_hit(sp, so, frame_p, frame_o, mx, my, nx, ny, pref, roots):
    """Point where the line through M along n meets sp's boundary inside so, nearest to M.

    frame = (cx, cy, cos, sin, size) of each particle (world-local). Tries the
    direction ``pref`` * n first. Falls back to the nearest hit of all when none
    is inside so, and to M itself when the line misses. Returns world-local (x, y).
    """
    cx, cy, cs, sn, size = frame_p[0], frame_p[1], frame_p[2], frame_p[3], frame_p[4]
    ox, oy = _to_unit(mx, my, cx, cy, cs, sn, size)
    dx, dy = cs * nx + sn * ny, -sn * nx + cs * ny
    smax = np.sqrt(ox * ox + oy * oy) + sp[1][_RB] * 1.01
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
            if _gauge(so[0], so[1], so[2], qx, qy) < 0.0:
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


@numba.njit(cache=True)
def _pair_one(s1, s2, size1, pose1, size2, pose2, row, roots, cross, known):
    """Features of one pair into row (6,), world coordinates; scratch buffers given."""
    for k in range(6):
        row[k] = 0.0
    ox, oy = pose1[0], pose1[1]  # local origin: centroid of particle 1 (precision)
    x2, y2 = pose2[0] - ox, pose2[1] - oy
    dist = np.sqrt(x2 * x2 + y2 * y2)
    if dist >= size1 * s1[1][_RB] + size2 * s2[1][_RB]:
        return
    c1, n1 = np.cos(pose1[2]), np.sin(pose1[2])
    c2, n2 = np.cos(pose2[2]), np.sin(pose2[2])
    if dist > 0.0:  # separating axis along the centre line (convex hulls apart)
        ux, uy = x2 / dist, y2 / dist
        h1 = _support_bound(s1, c1 * ux + n1 * uy, -n1 * ux + c1 * uy)
        h2 = _support_bound(s2, -(c2 * ux + n2 * uy), -(-n2 * ux + c2 * uy))
        if size1 * h1 + size2 * h2 < dist:
            return
    f1 = np.array([0.0, 0.0, c1, n1, size1])
    f2 = np.array([x2, y2, c2, n2, size2])
    # transform unit1 -> unit2: q = Rot(-th2)(D1 Rot(th1) p + (O1 - O2)) / D2
    cd, sd = c2 * c1 + n2 * n1, c2 * n1 - n2 * c1  # cos, sin of th1 - th2
    s12 = size1 / size2
    xf12 = np.empty(4)
    xf12[0], xf12[1] = _to_unit(0.0, 0.0, x2, y2, c2, n2, size2)
    xf12[2], xf12[3] = s12 * cd, s12 * sd
    ncross = 0
    if s1[0] == POLYGON and s2[0] == POLYGON:
        nc = _polygon_crossings(s1, s2, xf12, known)
        for k in range(nc):
            cross[k, 0], cross[k, 1] = _from_unit(known[k, 0], known[k, 1], x2, y2, c2, n2, size2)
        ncross = nc
    else:
        nc = _walk_boundary(s1, s2, xf12, s12, known, 0, roots, known, 0)
        for k in range(nc):
            cross[k, 0], cross[k, 1] = _from_unit(known[k, 0], known[k, 1], 0.0, 0.0, c1, n1, size1)
            # the same point in particle 2's unit frame, for the second walk to skip
            known[k, 0], known[k, 1] = _to_unit(cross[k, 0], cross[k, 1], x2, y2, c2, n2, size2)
        ncross = nc
        s21 = size2 / size1
        xf21 = np.empty(4)
        xf21[0], xf21[1] = _to_unit(x2, y2, 0.0, 0.0, c1, n1, size1)
        xf21[2], xf21[3] = s21 * cd, -s21 * sd
        sub = cross[ncross:]
        nb = _walk_boundary(s2, s1, xf21, s21, known, nc, roots, sub, 0)
        for k in range(nb):
            sub[k, 0], sub[k, 1] = _from_unit(sub[k, 0], sub[k, 1], x2, y2, c2, n2, size2)
        ncross += nb
    if ncross < 2:
        if ncross == 1:
            return  # tangency within the refinement tolerance: treated as no contact
        # no boundary crossing: containment or apart
        px, py = _point(s1[0], s1[1], s1[2], 0, 0.0)
        wx, wy = _from_unit(px, py, 0.0, 0.0, c1, n1, size1)
        qx, qy = _to_unit(wx, wy, x2, y2, c2, n2, size2)
        inside12 = _gauge(s2[0], s2[1], s2[2], qx, qy) < 0.0
        px, py = _point(s2[0], s2[1], s2[2], 0, 0.0)
        wx, wy = _from_unit(px, py, x2, y2, c2, n2, size2)
        qx, qy = _to_unit(wx, wy, 0.0, 0.0, c1, n1, size1)
        inside21 = _gauge(s1[0], s1[1], s1[2], qx, qy) < 0.0
        if inside12 or inside21:
            _containment(s1, s2, f1, f2, row)
            row[2] += ox
            row[3] += oy
        return
    # farthest pair of crossings
    bi, bj, bd = 0, 1, -1.0
    for i in range(ncross):
        for j in range(i + 1, ncross):
            d = (cross[i, 0] - cross[j, 0]) ** 2 + (cross[i, 1] - cross[j, 1]) ** 2
            if d > bd:
                bi, bj, bd = i, j, d
    if bd <= 0.0:
        return
    d = np.sqrt(bd)
    tx, ty = (cross[bj, 0] - cross[bi, 0]) / d, (cross[bj, 1] - cross[bi, 1]) / d
    nx, ny = ty, -tx  # tangent rotated clockwise
    mx, my = 0.5 * (cross[bi, 0] + cross[bj, 0]), 0.5 * (cross[bi, 1] + cross[bj, 1])
    if nx * (0.0 - mx) + ny * (0.0 - my) < 0.0:
        nx, ny = -nx, -ny
    ax, ay = _line_hit(s1, s2, f1, f2, mx, my, nx, ny, -1.0, roots)
    bx, by = _line_hit(s2, s1, f2, f1, mx, my, nx, ny, 1.0, roots)
    row[0] = 1.0
    row[1] = np.sqrt((ax - bx) ** 2 + (ay - by) ** 2)
    row[2], row[3] = mx + ox, my + oy
    row[4], row[5] = nx, ny


def _chunks(n: int) -> np.ndarray:
    k = max(1, min(n, 8 * numba.get_num_threads()))
    return np.linspace(0, n, k + 1).astype(np.int64)


@numba.njit(cache=True)
def _pair_rows(s1, s2, size1, pose1, size2, pose2, out, start, stop):
    roots = np.empty(2 * _MAX_CROSS)
    cross = np.empty((2 * _MAX_CROSS, 2))
    known = np.empty((_MAX_CROSS, 2))
    for i in range(start, stop):
        _pair_one(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], roots, cross, known)


@numba.njit(cache=True, parallel=True)
def _pair_parallel(s1, s2, size1, pose1, size2, pose2, out, bounds):
    for c in prange(len(bounds) - 1):
        _pair_rows(s1, s2, size1, pose1, size2, pose2, out, bounds[c], bounds[c + 1])


def pair(data1, data2, size1, pose1, size2, pose2, out) -> None:
    """Particle-particle features of n pairs into out (n, 6) (see records.py).

    data1, data2 from :func:`pack_shape`; size (n,), pose (n, 3) float64 contiguous.
    """
    n = len(size1)
    if n == 0:
        return
    if use_threads(n):
        _pair_parallel(data1, data2, size1, pose1, size2, pose2, out, _chunks(n))
    else:
        _pair_rows(data1, data2, size1, pose1, size2, pose2, out, 0, n)


# --------------------------------------------------------------------------- walls
@numba.njit(cache=True)
def _wall_one(sp, size, pose, alpha, d_o, row):
    """Particle-wall features (Appendix A.2) into row (6,)."""
    for k in range(6):
        row[k] = 0.0
    wx, wy = np.sin(alpha), -np.cos(alpha)
    fc = pose[0] * wx + pose[1] * wy - d_o
    if abs(fc) >= size * sp[1][_RB]:
        return
    side = 1.0 if fc >= 0.0 else -1.0
    nx, ny = side * wx, side * wy
    cs, sn = np.cos(pose[2]), np.sin(pose[2])
    # deepest point: support toward the wall, direction -n in the body frame
    ux, uy = -(cs * nx + sn * ny), -(-sn * nx + cs * ny)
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
    for i in range(start, stop):
        _wall_one(sp, size[i], pose[i], wall[i, 0], wall[i, 1], out[i])


@numba.njit(cache=True, parallel=True)
def _wall_parallel(sp, size, pose, wall, out, bounds):
    for c in prange(len(bounds) - 1):
        _wall_rows(sp, size, pose, wall, out, bounds[c], bounds[c + 1])


def wall(data, size, pose, wall, out) -> None:
    """Particle-wall features of n cases into out (n, 6); wall (n, 2) = [alpha, d_o]."""
    n = len(size)
    if n == 0:
        return
    if use_threads(n):
        _wall_parallel(data, size, pose, wall, out, _chunks(n))
    else:
        _wall_rows(data, size, pose, wall, out, 0, n)
