"""Exact contact kernels for Fourier grains, polygons and mixed pairs (paper Appendix A).

Every shape is packed once into one flat float64 array (``pack_shape``): a
header of ``_HDR`` scalars (kind, radii, Lipschitz constants, offsets) followed
by its tables; the numba kernels never see Python objects, and passing one
array per shape keeps the calls between kernels cheap. Geometry is done in the
*unit frame* of a particle (template of unit equivalent diameter, centroid at
the origin, body axes).

- Ellipse: closed forms (boundary parameter t, p = (a cos t, b sin t)).
- Fourier grain: radius about the centroid R(psi) tabulated at ``_N_TABLE``
  nodes of the pseudo-angle u in [0, 4) (u = y / (|x| + |y|) per quadrant, no
  trigonometry needed), with exact R and dR/du at the nodes and cubic Hermite
  interpolation between them, stored as the cubic's coefficients per interval
  (interpolation error ~1e-10 of the size for grain-1, see
  docs/contact-geometry.md). Extra tables: the boundary speed bound per block
  of intervals (local step limit of the walks) and the convex hull of the
  nodes (support points by binary search).
- Polygon: exact vertices; inside test by crossing number, signed distance to
  the edges, exact segment intersections for polygon pairs.

The *gauge* of a particle (positive outside, negative inside, zero on the
boundary, Lipschitz constant ``sp[_LIP]`` per unit-frame length) drives all
searches: boundary intersections are found by walking a boundary with steps
max(h, |g| / L) (a step |g| / L cannot jump over a zero; L is the gauge's
constant times the largest boundary speed of the walker over the step),
bracketing sign changes and refining them (Illinois false position); two
samples of the same sign whose Lipschitz bound does not exclude a zero between
them trigger a golden-section search for a hidden dip (shallow lens). The
second boundary is walked too when either shape is a polygon (a smooth walker
can step over a corner) or when the first walk found fewer than two crossings;
it skips crossings already found by the first.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange
from scipy.spatial import ConvexHull

from ..errors import InputError
from ..shapes import Ellipse, FourierShape, Polygon, Shape
from ._threads import use_threads

ELLIPSE, FOURIER, POLYGON = 0, 1, 2
# header layout of a packed shape
(_KIND, _RB, _RIN, _LIP, _SPEED, _A, _B, _NTAB, _STEP, _NBLK, _OFF_BLK, _NHULL, _OFF_HULL) = range(
    13
)
_HDR = 16  # header length; the table of rows of width _TW starts here
_TW = 8  # table row width
_N_TABLE = 4096  # Fourier table nodes over the pseudo-angle u in [0, 4); a power of two
_BLOCK = 32  # table intervals per block of the local speed bound
_N_STEPS = 1024  # walk step h: 1/_N_STEPS of a full turn of the boundary parameter
_MAX_CROSS = 32  # boundary intersections kept per pair
# columns of the crossings scratch: world-local point, parameter along boundary 1 and 2,
# region label (union-find parent), sort slot
_CX, _CY, _PAR1, _PAR2, _LABEL, _ORDER = range(6)
_CROSS_W = 6
_ROOT_TOL = 1e-14  # parameter tolerance of the root refinement (unit frame)
_DIP_TOL = 1e-11  # bracket width at which a dip search gives up (unit frame parameter)
# Fourier row: cubic coefficients of R on the interval (t in [0, 1]), node point, support
# of the curve in the node direction (rounded up), unused
_C0, _C1, _C2, _C3, _PX, _PY, _HS = range(7)
# polygon row: vertex, unit edge vector, edge length
_VX, _VY, _EX, _EY, _LEN = range(5)


# --------------------------------------------------------------------------- packing
def _fourier_table(shape: FourierShape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def _hermite_coefficients(r: np.ndarray, dr_du: np.ndarray) -> np.ndarray:
    """(n, 4) coefficients c0..c3 of R(t) = c0 + c1 t + c2 t^2 + c3 t^3 per table interval."""
    h = 4.0 / len(r)
    r1, d0, d1 = np.roll(r, -1), dr_du * h, np.roll(dr_du, -1) * h
    return np.column_stack([r, d0, 3.0 * (r1 - r) - 2.0 * d0 - d1, 2.0 * (r - r1) + d0 + d1])


def _speed_blocks(coef: np.ndarray) -> np.ndarray:
    """Upper bound (2 % margin) of |dp/du| of the Hermite curve over blocks b and b + 1."""
    n = len(coef)
    t = np.linspace(0.0, 1.0, 17)
    c0, c1, c2, c3 = (coef[:, k : k + 1] for k in range(4))
    rad = c0 + t * (c1 + t * (c2 + t * c3))
    drad = (c1 + t * (2.0 * c2 + 3.0 * t * c3)) * (n / 4.0)
    f = ((np.arange(n) % (n // 4))[:, None] + t) / (n / 4.0)
    speed = np.sqrt(drad**2 + (rad / ((1.0 - f) ** 2 + f**2)) ** 2)
    block = 1.02 * speed.reshape(n // _BLOCK, -1).max(axis=1)
    return np.maximum(block, np.roll(block, -1))


def _hull_tables(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hull of the nodes: (pseudo-angles of the outward edge normals, ascending;
    node index of each edge's first vertex)."""
    pts = np.column_stack([px, py])
    idx = ConvexHull(pts).vertices  # anticlockwise
    nxt = np.roll(idx, -1)
    ex, ey = px[nxt] - px[idx], py[nxt] - py[idx]
    ang = np.array([_pseudo_angle(y, -x) for x, y in zip(ex, ey, strict=True)])  # normal (ey, -ex)
    k = int(np.argmin(ang))
    return np.roll(ang, -k), np.roll(idx, -k).astype(float)


def _header(kind: int, shape: Shape) -> np.ndarray:
    hdr = np.zeros(_HDR)
    hdr[_KIND] = kind
    hdr[_RB] = shape.bounding_radius
    return hdr


def pack_shape(shape: Shape) -> np.ndarray:
    """Numba-friendly data of a template: one float64 array (header, then tables)."""
    if not isinstance(shape, Shape):
        raise InputError(
            f"shape must be an Ellipse, FourierShape or Polygon (generic kernel), got {shape!r}"
        )
    if isinstance(shape, Ellipse):
        hdr = _header(ELLIPSE, shape)
        hdr[_RIN] = shape.b
        hdr[_LIP] = 1.0 / shape.b
        hdr[_SPEED] = shape.a
        hdr[_A], hdr[_B] = shape.a, shape.b
        hdr[_STEP] = 2.0 * np.pi / _N_STEPS
        return hdr
    if isinstance(shape, FourierShape):
        hdr = _header(FOURIER, shape)
        r, dr_du, dr_dpsi = _fourier_table(shape)
        u = 4.0 * np.arange(_N_TABLE) / _N_TABLE
        dx, dy = _direction_np(u)
        coef = _hermite_coefficients(r, dr_du)
        tab = np.zeros((_N_TABLE, _TW))
        tab[:, _C0 : _C3 + 1] = coef
        tab[:, _PX], tab[:, _PY] = r * dx, r * dy
        hdr[_RIN] = r.min()
        hdr[_LIP] = 1.02 * np.max(np.sqrt(1.0 + (dr_dpsi / r) ** 2) / r)
        f = u - np.floor(u)
        dpsi_du = 1.0 / ((1.0 - f) ** 2 + f**2)
        blocks = _speed_blocks(coef)
        hdr[_SPEED] = max(1.02 * np.max(np.sqrt(r**2 + dr_dpsi**2) * dpsi_du), blocks.max())
        hdr[_NTAB] = _N_TABLE
        hdr[_STEP] = 4.0 / _N_STEPS
        ang, hull_idx = _hull_tables(tab[:, _PX], tab[:, _PY])
        hdr[_NBLK] = len(blocks)
        hdr[_OFF_BLK] = _HDR + tab.size
        hdr[_NHULL] = len(ang)
        hdr[_OFF_HULL] = hdr[_OFF_BLK] + len(blocks)
        sp = np.concatenate([hdr, tab.ravel(), blocks, ang, hull_idx])
        _fill_support_column(sp)
        return sp
    if isinstance(shape, Polygon):
        hdr = _header(POLYGON, shape)
        v = shape.vertices
        e = np.roll(v, -1, axis=0) - v
        length = np.hypot(e[:, 0], e[:, 1])
        tab = np.zeros((len(v), _TW))
        tab[:, _VX : _VY + 1] = v
        tab[:, _EX : _EY + 1] = e / length[:, None]
        tab[:, _LEN] = length
        hdr[_RIN] = shape.inner_radius
        hdr[_LIP] = 1.0
        hdr[_SPEED] = 1.0
        hdr[_NTAB] = len(v)
        hdr[_STEP] = 2.0 * np.pi * shape.bounding_radius / _N_STEPS
        return np.concatenate([hdr, tab.ravel()])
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
def _radius(sp, u):
    """Cubic Hermite interpolation of the tabulated radius at pseudo-angle u."""
    ntab = int(sp[_NTAB])
    x = u * (ntab * 0.25)
    fl = np.floor(x)
    t = x - fl
    o = _HDR + _TW * (int(fl) & (ntab - 1))  # ntab is a power of two
    return sp[o] + t * (sp[o + 1] + t * (sp[o + 2] + t * sp[o + 3]))


@numba.njit(cache=True, inline="always")
def _row(sp, i):
    """Offset of table row i."""
    return _HDR + _TW * i


@numba.njit(cache=True, inline="always")
def _point(sp, piece, u):
    """Boundary point (unit frame) at parameter u of piece (polygon edge index, else 0)."""
    kind = sp[_KIND]
    if kind == ELLIPSE:
        return sp[_A] * np.cos(u), sp[_B] * np.sin(u)
    if kind == FOURIER:
        r = _radius(sp, u)
        cx, cy = _direction(u)
        return r * cx, r * cy
    o = _row(sp, piece)
    return sp[o + _VX] + u * sp[o + _EX], sp[o + _VY] + u * sp[o + _EY]


@numba.njit(cache=True, inline="always")
def _polygon_gauge(sp, x, y):
    """Signed distance to a polygon (unit frame): > 0 outside, < 0 inside."""
    n = int(sp[_NTAB])
    best = 1e300
    inside = False
    for i in range(n):
        o = _row(sp, i)
        x0, y0 = sp[o + _VX], sp[o + _VY]
        oj = _row(sp, i + 1 if i + 1 < n else 0)
        x1, y1 = sp[oj + _VX], sp[oj + _VY]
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
def _gauge(sp, x, y):
    """Gauge of a unit-frame point: > 0 outside, 0 on the boundary, < 0 inside."""
    kind = sp[_KIND]
    if kind == ELLIPSE:
        a, b = sp[_A], sp[_B]
        return np.sqrt((x / a) ** 2 + (y / b) ** 2) - 1.0
    if kind == FOURIER:
        rho = np.sqrt(x * x + y * y)
        return rho / _radius(sp, _pseudo_angle(x, y)) - 1.0
    return _polygon_gauge(sp, x, y)


@numba.njit(cache=True, inline="always")
def _eval(mode, sa, sb, xf, piece, u):
    """G(u): gauge of shape sb at a point of the walker mapped by xf into sb's unit frame.

    mode 0: the walker is piece ``piece`` of sa's boundary, q = T + S p(u),
    xf = (Tx, Ty, S cos, S sin). mode 1: the walker is the ray q = o + u d,
    xf = (ox, oy, dx, dy).
    """
    if mode == 0:
        px, py = _point(sa, piece, u)
        qx = xf[0] + xf[2] * px - xf[3] * py
        qy = xf[1] + xf[3] * px + xf[2] * py
    else:
        qx = xf[0] + u * xf[2]
        qy = xf[1] + u * xf[3]
    return _gauge(sb, qx, qy)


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
    ax, ay = _point(sa, piece, a)
    bx, by = _point(sa, piece, b)
    mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
    r2 = 0.25 * ((bx - ax) ** 2 + (by - ay) ** 2) * 4.0 + 1e-20
    for k in range(nknown):
        dx, dy = known[k, 0] - mx, known[k, 1] - my
        if dx * dx + dy * dy <= r2:
            return True
    return False


@numba.njit(cache=True, inline="always")
def _local_bound(sa, u, gauge_lip):
    """Local Lipschitz bound of G for a Fourier walker at u: gauge_lip times the speed bound
    of the two blocks from u's block on, and the end of those blocks (the bound's range)."""
    nblk = int(sa[_NBLK])
    width = 4.0 / nblk
    fb = np.floor(u / width)
    v = sa[int(sa[_OFF_BLK]) + (int(fb) & (nblk - 1))]
    return gauge_lip * v, (fb + 2.0) * width


@numba.njit(cache=True)
def _walk(mode, sa, sb, xf, piece, lo, hi, h, lip, gauge_lip, roots, nroot, known, nknown, first):
    """Zeros of G on [lo, hi] appended to roots[nroot:] (parameters); returns the new count.

    Steps max(h, |G| / L), L the global Lipschitz constant ``lip`` of G or, for
    a Fourier walker in mode 0 with gauge_lip > 0 (the gauge's constant times
    the scale), the local bound of the blocks the step stays in when that
    gives the longer step. A sign change between samples is refined; a
    sample where |G| is a discrete local minimum (same sign on both
    neighbours) that the Lipschitz bound cannot clear starts a dip search on
    its two neighbouring intervals (shallow lens between samples). With
    ``first`` > 0 stops after that many roots (ray searches). Crossings whose
    bracket contains a ``known`` point (walker unit frame, mode 0 only) are
    skipped.
    """
    local = mode == 0 and gauge_lip > 0.0 and sa[_KIND] == FOURIER
    u1 = lo
    g1 = _eval(mode, sa, sb, xf, piece, u1)
    u0, g0, l01 = u1, g1, lip
    cap = roots.shape[0]
    start = nroot
    while u1 < hi and nroot < cap:
        step = abs(g1) / lip
        l12, lloc, end = lip, lip, -1.0
        if local:
            lloc, end = _local_bound(sa, u1, gauge_lip)
            sloc = min(abs(g1) / lloc, end - u1)
            if sloc > step:
                step = sloc
        if step < h:
            step = h
        u2 = u1 + step
        if u2 > hi:
            u2 = hi
        if local and u2 <= end:
            l12 = lloc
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
            and (abs(g0) + abs(g1) < l01 * (u1 - u0) or abs(g1) + abs(g2) < l12 * (u2 - u1))
        ):
            sgn = 1.0 if g1 > 0.0 else -1.0
            m = _dip(mode, sa, sb, xf, piece, u0, u2, sgn * g0, sgn * g2, sgn, max(l01, l12))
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
        u0, g0, l01 = u1, g1, l12
        u1, g1 = u2, g2
    return nroot


@numba.njit(cache=True)
def _ray_first(sp, ox, oy, dx, dy, s0, s1, roots):
    """First parameter s in (s0, s1] where the ray o + s d (unit frame, |d| = 1) meets the
    boundary of sp, or NaN."""
    kind = sp[_KIND]
    if kind == ELLIPSE:
        a2, b2 = sp[_A] ** 2, sp[_B] ** 2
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
        n = int(sp[_NTAB])
        best = np.nan
        for i in range(n):
            o = _row(sp, i)
            x0, y0 = sp[o + _VX], sp[o + _VY]
            ex, ey = sp[o + _EX] * sp[o + _LEN], sp[o + _EY] * sp[o + _LEN]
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
    h = sp[_RB] * 2.0 * np.pi / _N_STEPS
    n = _walk(1, sp, sp, xf, 0, s0, s1, h, sp[_LIP], 0.0, roots, 0, roots.reshape(-1, 1), 0, 1)
    if n == 0:
        return np.nan
    return roots[0]


@numba.njit(cache=True)
def _hull_vertex(sp, dx, dy):
    """Table node of the convex hull vertex supporting direction (dx, dy) (Fourier)."""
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
    for dk in (-1, 0, 1):
        j = int(sp[off + m + ((k + dk) % m)])
        o = _row(sp, j)
        v = sp[o + _PX] * dx + sp[o + _PY] * dy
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
        best, jb = -1e300, 0
        for j in range(n):
            o = _row(sp, j)
            v = sp[o + _VX] * dx + sp[o + _VY] * dy
            if v > best:
                best, jb = v, j
        o = _row(sp, jb)
        return best, sp[o + _VX], sp[o + _VY]
    best, jb = _hull_vertex(sp, dx, dy)
    # golden-section maximization of p(u).d on the two table intervals around node jb
    step = 4.0 / n
    a, b = (jb - 1) * step, (jb + 1) * step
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
    u = 0.5 * (a + b)
    px, py = _point(sp, 0, u)
    hv = px * dx + py * dy
    if hv < best:  # the node itself is better (can only happen by rounding)
        o = _row(sp, jb)
        return best, sp[o + _PX], sp[o + _PY]
    return hv, px, py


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


# --------------------------------------------------------------------------- pair driver
@numba.njit(cache=True, inline="always")
def _to_unit(x, y, cx, cy, cs, sn, size):
    """World-local point to a particle's unit frame (centre c, rotation (cs, sn), size)."""
    wx, wy = x - cx, y - cy
    return (cs * wx + sn * wy) / size, (-sn * wx + cs * wy) / size


@numba.njit(cache=True, inline="always")
def _from_unit(px, py, cx, cy, cs, sn, size):
    return cx + size * (cs * px - sn * py), cy + size * (sn * px + cs * py)


@numba.njit(cache=True, inline="always")
def _unit1_to_unit2(c1, n1, size1, x2, y2, c2, n2, size2):
    """xf = (Tx, Ty, S cos, S sin) of the map q = T + S p from particle 1's unit frame
    (centroid at the world-local origin, rotation (c1, n1)) to particle 2's (centroid
    (x2, y2)): q = Rot(-th2)(D1 Rot(th1) p + (O1 - O2)) / D2."""
    cd, sd = c2 * c1 + n2 * n1, c2 * n1 - n2 * c1  # cos, sin of th1 - th2
    s12 = size1 / size2
    xf = np.empty(4)
    xf[0], xf[1] = _to_unit(0.0, 0.0, x2, y2, c2, n2, size2)
    xf[2], xf[3] = s12 * cd, s12 * sd
    return xf


@numba.njit(cache=True)
def _walk_boundary(sa, sb, xf, scale, known, nknown, roots, cross, ncross):
    """Walk sa's boundary against sb's gauge; append crossings (sa unit frame) to cross.

    xf maps sa's unit frame into sb's: q = T + S p, S = scale * rotation.
    """
    kind = sa[_KIND]
    gauge_lip = sb[_LIP] * scale
    lip = gauge_lip * sa[_SPEED]
    h = sa[_STEP]
    cap = cross.shape[0]
    # centre and bounding radius of sb in sa's unit frame: p = S^-1 (0 - T)
    cs, sn = xf[2] / scale, xf[3] / scale
    cx = -(cs * xf[0] + sn * xf[1]) / scale
    cy = -(-sn * xf[0] + cs * xf[1]) / scale
    rb = sb[_RB] / scale * (1.0 + 1e-9)
    if kind == POLYGON:
        n = int(sa[_NTAB])
        for i in range(n):
            o = _row(sa, i)
            x0, y0, ux, uy = sa[o + _VX], sa[o + _VY], sa[o + _EX], sa[o + _EY]
            length = sa[o + _LEN]
            t = (cx - x0) * ux + (cy - y0) * uy
            t = min(max(t, 0.0), length)
            ex, ey = x0 + t * ux - cx, y0 + t * uy - cy
            if ex * ex + ey * ey > rb * rb:
                continue
            nr = _walk(0, sa, sb, xf, i, 0.0, length, h, lip, 0.0, roots, 0, known, nknown, 0)
            for k in range(nr):
                if ncross < cap:
                    cross[ncross, 0], cross[ncross, 1] = _point(sa, i, roots[k])
                    ncross += 1
        return ncross
    full = 4.0 if kind == FOURIER else 2.0 * np.pi
    dist = np.sqrt(cx * cx + cy * cy)
    lo, hi = 0.0, full
    if dist > rb:
        r_in, r_out = sa[_RIN] * 0.98, sa[_RB] * 1.02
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
                lo = np.arctan2(ly / sa[_B], lx / sa[_A])
                hi = np.arctan2(hy / sa[_B], hx / sa[_A])
            if hi <= lo:
                hi += full
    nr = _walk(0, sa, sb, xf, 0, lo, hi, h, lip, gauge_lip, roots, 0, known, nknown, 0)
    for k in range(nr):
        if ncross < cap:
            cross[ncross, 0], cross[ncross, 1] = _point(sa, 0, roots[k])
            ncross += 1
    return ncross


@numba.njit(cache=True)
def _polygon_crossings(s1, s2, xf, cross):
    """Exact edge-edge intersections of two polygons, in polygon 2's unit frame."""
    n1, n2 = int(s1[_NTAB]), int(s2[_NTAB])
    cap = cross.shape[0]
    nc = 0
    for i in range(n1):
        oi, oj = _row(s1, i), _row(s1, i + 1 if i + 1 < n1 else 0)
        ax = xf[0] + xf[2] * s1[oi + _VX] - xf[3] * s1[oi + _VY]
        ay = xf[1] + xf[3] * s1[oi + _VX] + xf[2] * s1[oi + _VY]
        bx = xf[0] + xf[2] * s1[oj + _VX] - xf[3] * s1[oj + _VY]
        by = xf[1] + xf[3] * s1[oj + _VX] + xf[2] * s1[oj + _VY]
        ex, ey = bx - ax, by - ay
        for j in range(n2):
            o = _row(s2, j)
            fx, fy = s2[o + _EX] * s2[o + _LEN], s2[o + _EY] * s2[o + _LEN]
            den = ex * fy - ey * fx
            if den == 0.0:
                continue
            wx, wy = s2[o + _VX] - ax, s2[o + _VY] - ay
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
            if _gauge(so, qx, qy) < 0.0:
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


# --------------------------------------------------------------------------- overlap regions
@numba.njit(cache=True)
def _boundary_param(sp, x, y):
    """Parameter of a boundary point (unit frame) increasing anticlockwise along the
    boundary: Fourier pseudo-angle in [0, 4) (star-shaped), ellipse angle t in [0, 2 pi),
    polygon edge index + fraction along the nearest edge in [0, n)."""
    kind = sp[_KIND]
    if kind == FOURIER:
        return _pseudo_angle(x, y)
    if kind == ELLIPSE:
        t = np.arctan2(y / sp[_B], x / sp[_A])
        return t + 2.0 * np.pi if t < 0.0 else t
    n = int(sp[_NTAB])
    best, par = np.inf, 0.0
    for i in range(n):
        o = _row(sp, i)
        wx, wy = x - sp[o + _VX], y - sp[o + _VY]
        length = sp[o + _LEN]
        t = min(max(wx * sp[o + _EX] + wy * sp[o + _EY], 0.0), length)
        dx, dy = wx - t * sp[o + _EX], wy - t * sp[o + _EY]
        d2 = dx * dx + dy * dy
        if d2 < best:
            best, par = d2, i + t / length
    return par


@numba.njit(cache=True)
def _param_point(sp, s):
    """Unit-frame boundary point at parameter s of :func:`_boundary_param` (any real)."""
    kind = sp[_KIND]
    if kind != POLYGON:
        return _point(sp, 0, s)
    n = int(sp[_NTAB])
    fl = np.floor(s)
    i = int(fl) % n
    return _point(sp, i, (s - fl) * sp[_row(sp, i) + _LEN])


@numba.njit(cache=True, inline="always")
def _find(cross, k):
    """Root of crossing k in the union-find forest stored in cross[:, _LABEL]."""
    while cross[k, _LABEL] != k:
        k = int(cross[k, _LABEL])
    return k


@numba.njit(cache=True)
def _join_arcs(sa, sb, fa, fb, cross, ncross, col):
    """Join crossings consecutive along sa's boundary whose arc between them lies inside sb.

    fa, fb = (cx, cy, cos, sin, size) of each particle (world-local); col = the column of
    cross holding the parameter along sa's boundary.
    """
    full = 4.0 if sa[_KIND] == FOURIER else (2.0 * np.pi if sa[_KIND] == ELLIPSE else sa[_NTAB])
    for k in range(ncross):  # insertion sort of the crossing indices by parameter
        j = k
        while j > 0 and cross[int(cross[j - 1, _ORDER]), col] > cross[k, col]:
            cross[j, _ORDER] = cross[j - 1, _ORDER]
            j -= 1
        cross[j, _ORDER] = k
    for k in range(ncross):
        a = int(cross[k, _ORDER])
        b = int(cross[k + 1, _ORDER]) if k + 1 < ncross else int(cross[0, _ORDER])
        pa, pb = cross[a, col], cross[b, col]
        if k + 1 == ncross:
            pb += full
        px, py = _param_point(sa, 0.5 * (pa + pb))
        wx, wy = _from_unit(px, py, fa[0], fa[1], fa[2], fa[3], fa[4])
        qx, qy = _to_unit(wx, wy, fb[0], fb[1], fb[2], fb[3], fb[4])
        if _gauge(sb, qx, qy) < 0.0:
            ra, rb = _find(cross, a), _find(cross, b)
            if ra < rb:
                cross[rb, _LABEL] = ra
            elif rb < ra:
                cross[ra, _LABEL] = rb


@numba.njit(cache=True)
def _group_regions(s1, s2, f1, f2, cross, ncross):
    """Label each crossing (world-local, cross[:, :2]) with its overlap region.

    A region's boundary alternates arcs of boundary 1 inside particle 2 and arcs of
    boundary 2 inside particle 1, each joining two crossings consecutive along its
    boundary; joining those (arc midpoint tested by the gauge) gives the regions as
    connected components. cross[k, _LABEL] = the smallest crossing index of k's region.
    """
    for k in range(ncross):
        x1, y1 = _to_unit(cross[k, 0], cross[k, 1], f1[0], f1[1], f1[2], f1[3], f1[4])
        cross[k, _PAR1] = _boundary_param(s1, x1, y1)
        x2, y2 = _to_unit(cross[k, 0], cross[k, 1], f2[0], f2[1], f2[2], f2[3], f2[4])
        cross[k, _PAR2] = _boundary_param(s2, x2, y2)
        cross[k, _LABEL] = k
    _join_arcs(s1, s2, f1, f2, cross, ncross, _PAR1)
    _join_arcs(s2, s1, f2, f1, cross, ncross, _PAR2)
    for k in range(ncross):
        cross[k, _LABEL] = _find(cross, k)


@numba.njit(cache=True)
def _pair_one(s1, s2, size1, pose1, size2, pose2, row, roots, cross, known, regions):
    """Features of one pair into row (6,), world coordinates; scratch buffers given.

    regions True: more than two crossings are grouped into overlap regions and the
    region with the largest overlap is reported; False: the farthest pair over all
    crossings (the rule before the regions; kept for comparisons).
    """
    for k in range(6):
        row[k] = 0.0
    ox, oy = pose1[0], pose1[1]  # local origin: centroid of particle 1 (precision)
    x2, y2 = pose2[0] - ox, pose2[1] - oy
    dist = np.sqrt(x2 * x2 + y2 * y2)
    if dist >= size1 * s1[_RB] + size2 * s2[_RB]:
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
    xf12 = _unit1_to_unit2(c1, n1, size1, x2, y2, c2, n2, size2)
    cd, sd = c2 * c1 + n2 * n1, c2 * n1 - n2 * c1  # cos, sin of th1 - th2
    s12 = size1 / size2
    ncross = 0
    if s1[_KIND] == POLYGON and s2[_KIND] == POLYGON:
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
        # walk 2: a smooth walker can step over a polygon corner; between smooth curves
        # every crossing is a sign change on both walks, so walk 2 only rechecks pairs
        # where walk 1 found fewer than two crossings (apart, tangent, or a missed lens)
        if nc < 2 or s1[_KIND] == POLYGON or s2[_KIND] == POLYGON:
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
        px, py = _point(s1, 0, 0.0)
        wx, wy = _from_unit(px, py, 0.0, 0.0, c1, n1, size1)
        qx, qy = _to_unit(wx, wy, x2, y2, c2, n2, size2)
        inside12 = _gauge(s2, qx, qy) < 0.0
        px, py = _point(s2, 0, 0.0)
        wx, wy = _from_unit(px, py, x2, y2, c2, n2, size2)
        qx, qy = _to_unit(wx, wy, 0.0, 0.0, c1, n1, size1)
        inside21 = _gauge(s1, qx, qy) < 0.0
        if inside12 or inside21:
            _containment(s1, s2, f1, f2, row)
            row[2] += ox
            row[3] += oy
        return
    if regions and ncross > 2:
        _group_regions(s1, s2, f1, f2, cross, ncross)
    else:
        for k in range(ncross):
            cross[k, _LABEL] = 0.0
    best = -1.0
    for lab in range(ncross):
        if cross[lab, _LABEL] != lab:
            continue  # not a region's label
        ok, ov, mx, my, nx, ny = _region_features(s1, s2, f1, f2, cross, ncross, lab, roots)
        if ok and ov > best:
            best = ov
            row[0] = 1.0
            row[1] = ov
            row[2], row[3] = mx + ox, my + oy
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
    mx, my, nx, ny = _chord(cross[bi, 0], cross[bi, 1], cross[bj, 0], cross[bj, 1], f2)
    ax, ay = _line_hit(s1, s2, f1, f2, mx, my, nx, ny, -1.0, roots)
    bx, by = _line_hit(s2, s1, f2, f1, mx, my, nx, ny, 1.0, roots)
    return True, np.sqrt((ax - bx) ** 2 + (ay - by) ** 2), mx, my, nx, ny


def _chunks(n: int) -> np.ndarray:
    k = max(1, min(n, 8 * numba.get_num_threads()))
    return np.linspace(0, n, k + 1).astype(np.int64)


@numba.njit(cache=True, inline="always")
def _pair_scratch():
    """(roots, cross, known): the scratch buffers of ``_pair_one``."""
    return np.empty(2 * _MAX_CROSS), np.empty((2 * _MAX_CROSS, _CROSS_W)), np.empty((_MAX_CROSS, 2))


@numba.njit(cache=True)
def _pair_rows(s1, s2, size1, pose1, size2, pose2, out, start, stop, regions):
    roots, cross, known = _pair_scratch()
    for i in range(start, stop):
        _pair_one(
            s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], roots, cross, known, regions
        )


@numba.njit(cache=True, parallel=True)
def _pair_parallel(s1, s2, size1, pose1, size2, pose2, out, bounds, regions):
    for c in prange(len(bounds) - 1):
        _pair_rows(s1, s2, size1, pose1, size2, pose2, out, bounds[c], bounds[c + 1], regions)


def pair(data1, data2, size1, pose1, size2, pose2, out, regions: bool = True) -> None:
    """Particle-particle features of n pairs into out (n, 6) (see records.py).

    data1, data2 from :func:`pack_shape` (one float64 array each); size (n,), pose (n, 3)
    float64 contiguous. ``regions`` False applies the farthest pair over all crossings
    instead of the per-region rule (docs/contact-geometry.md; for comparisons only).
    """
    n = len(size1)
    if n == 0:
        return
    regions = bool(regions)
    if use_threads(n):
        _pair_parallel(data1, data2, size1, pose1, size2, pose2, out, _chunks(n), regions)
    else:
        _pair_rows(data1, data2, size1, pose1, size2, pose2, out, 0, n, regions)


# --------------------------------------------------------------------------- walls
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
