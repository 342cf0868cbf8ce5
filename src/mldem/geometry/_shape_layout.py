"""The packed shape of the generic kernels: its layout, and its boundary and gauge.

Every template is packed once (``_packing.pack_shape``) into one flat float64
array: a header of ``_HDR`` scalars (kind, radii, Lipschitz constants,
offsets) followed by its tables, rows of ``_TW`` values. This module names
that layout and reads it in the *unit frame* of a particle (template of unit
equivalent diameter, centroid at the origin, body axes):

- ``_point``: the boundary point at a parameter (ellipse angle t, Fourier
  pseudo-angle u in [0, 4), polygon edge index and length along the edge);
- ``_gauge``: positive outside, negative inside, zero on the boundary, with
  Lipschitz constant ``sp[_LIP]`` per unit-frame length;
- ``_to_unit`` / ``_from_unit`` / ``_unit1_to_unit2``: maps between the
  world-local frame of a pair and the particles' unit frames.
"""

from __future__ import annotations

import numba
import numpy as np

ELLIPSE, FOURIER, POLYGON = 0, 1, 2
# header layout of a packed shape
(_KIND, _RB, _RIN, _LIP, _SPEED, _A, _B, _NTAB, _STEP, _NBLK, _OFF_BLK, _NHULL, _OFF_HULL) = range(
    13
)
# offset of the Fourier support seeds (``_support``; header slot 16; ellipses and polygons 0)
_OFF_SEED = 16
_HDR = 24  # header length; the table of rows of width _TW starts here (rows 64-byte aligned)
_TW = 8  # table row width
_N_TABLE = 4096  # Fourier table nodes over the pseudo-angle u in [0, 4); a power of two
_BLOCK = 32  # table intervals per block of the local speed bound
_HULL_BINS = 1024  # bins of the hull's normal pseudo-angles (support points in O(1))
_SEED_BINS = 4096  # bins of a direction's pseudo-angle holding a Fourier support's bracket
_SEED_W = 6  # values per support seed bin: [lo, hi, m_lo, m_hi, qx, qy] (``_support``)
_N_STEPS = 1024  # walk step h: 1/_N_STEPS of a full turn of the boundary parameter
# Fourier row: cubic coefficients of R on the interval (t in [0, 1]), node point, unused,
# sector prefix (_SEC below)
_C0, _C1, _C2, _C3, _PX, _PY = range(6)
# polygon row: vertex, unit edge vector, edge length
_VX, _VY, _EX, _EY, _LEN = range(5)
# outline tree (``_outline_tree``): header slots (free slots of the _HDR header) and the node
# row (16 values, two cache lines): the bounding circle of the capsule (chord midpoint, half
# chord + thickness) and the leaf range [lo, hi) first (what the descent reads at every node),
# then the thickness, the chord's ends, the tangent turn (leaves) and the tangent cone: the
# range [lo, hi] (rad) of the direction of the arc's tangent toward increasing parameter
# (-inf, inf where it spans pi / 2 or more), then the range [lo, hi] of the signed curvature
# (d angle / d arc length of that tangent, unit frame; -inf, inf for polygons)
_NLEAF, _OFF_TREE = 13, 14
# enclosed area of the unit-frame outline (header slot 15; ``_area_kernels``)
_AREA = 15
# sector prefix (table column 7 of Fourier and polygon rows): 1/2 the integral of p x dp
# along the boundary from parameter 0 to the row's first parameter (unit frame)
_SEC = 7
_NW = 16
_CX, _CY, _RAD, _LO, _HI, _EPS, _X0, _Y0, _X1, _Y1, _TURN, _ALO, _AHI, _KLO, _KHI = range(15)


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
def _fourier_point_tangent(sp, u):
    """Boundary point and its derivative d/du of a Fourier shape at pseudo-angle u (unit
    frame): (px, py, tx, ty), from the Hermite cubic R(u) and the piecewise linear direction."""
    ntab = int(sp[_NTAB])
    x = u * (ntab * 0.25)
    fl = np.floor(x)
    t = x - fl
    o = _HDR + _TW * (int(fl) & (ntab - 1))
    c1, c2, c3 = sp[o + 1], sp[o + 2], sp[o + 3]
    r = sp[o] + t * (c1 + t * (c2 + t * c3))
    dr = (c1 + t * (2.0 * c2 + 3.0 * t * c3)) * (ntab * 0.25)
    flu = np.floor(u)
    f = u - flu
    q = int(flu) & 3
    if q == 0:
        cx, cy, dcx, dcy = 1.0 - f, f, -1.0, 1.0
    elif q == 1:
        cx, cy, dcx, dcy = -f, 1.0 - f, -1.0, -1.0
    elif q == 2:
        cx, cy, dcx, dcy = f - 1.0, -f, 1.0, -1.0
    else:
        cx, cy, dcx, dcy = f, f - 1.0, 1.0, 1.0
    inv = 1.0 / np.sqrt(cx * cx + cy * cy)
    ex, ey = cx * inv, cy * inv
    proj = ex * dcx + ey * dcy
    dex, dey = (dcx - ex * proj) * inv, (dcy - ey * proj) * inv
    return r * ex, r * ey, dr * ex + r * dex, dr * ey + r * dey


@numba.njit(cache=True, inline="always")
def _node_off(sp, k):
    """Offset of outline tree node k in sp."""
    return int(sp[_OFF_TREE]) + _NW * k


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
def _to_unit(x, y, cx, cy, cs, sn, size):
    """World-local point to a particle's unit frame (centre c, rotation (cs, sn), size)."""
    wx, wy = x - cx, y - cy
    return (cs * wx + sn * wy) / size, (-sn * wx + cs * wy) / size


@numba.njit(cache=True, inline="always")
def _from_unit(px, py, cx, cy, cs, sn, size):
    """Unit-frame point of a particle (centre c, rotation (cs, sn), size) to world-local."""
    return cx + size * (cs * px - sn * py), cy + size * (sn * px + cs * py)


@numba.njit(cache=True, inline="always")
def unit1_to_unit2_tuple(c1, n1, size1, x2, y2, c2, n2, size2):
    """xf = (Tx, Ty, S cos, S sin) of the map q = T + S p from particle 1's unit frame
    (centroid at the world-local origin, rotation (c1, n1)) to particle 2's (centroid
    (x2, y2)): q = Rot(-th2)(D1 Rot(th1) p + (O1 - O2)) / D2; a tuple (no allocation:
    the tracked path, where an array cost 0.1-0.2 us per pair)."""
    cd, sd = c2 * c1 + n2 * n1, c2 * n1 - n2 * c1  # cos, sin of th1 - th2
    s12 = size1 / size2
    tx, ty = _to_unit(0.0, 0.0, x2, y2, c2, n2, size2)
    return tx, ty, s12 * cd, s12 * sd


@numba.njit(cache=True, inline="always")
def _unit1_to_unit2(c1, n1, size1, x2, y2, c2, n2, size2):
    """:func:`unit1_to_unit2_tuple` as a (4,) array."""
    xf = np.empty(4)
    xf[0], xf[1], xf[2], xf[3] = unit1_to_unit2_tuple(c1, n1, size1, x2, y2, c2, n2, size2)
    return xf
