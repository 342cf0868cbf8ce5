"""Point and ray queries on a polygon's outline tree (``_outline_tree``), numba.

A polygon digitized from an image has hundreds to thousands of edges; the
inside test and the ray search of the features visited every edge. These
visit only the tree nodes whose bounding circles meet the query (the ray
segment; the half-line from the point along +x), and at the edges apply the
same arithmetic as the loops they replace (``_shape_layout._polygon_gauge``'s
crossing rule, ``_walk._ray_first``'s edge intersection), so the answers are
the same bit for bit; the work grows with the number of edges near the query.
"""

from __future__ import annotations

import numba
import numpy as np

from ._shape_layout import (
    _CX,
    _CY,
    _EX,
    _EY,
    _HI,
    _KIND,
    _LEN,
    _LO,
    _NTAB,
    _RAD,
    _VX,
    _VY,
    POLYGON,
    _gauge,
    _node_off,
    _row,
)

_DEPTH = 64  # pending nodes of a query (a balanced tree of n leaves needs about log2 n)


@numba.njit(cache=True)
def polygon_inside(sp, x, y):
    """True when (x, y) (unit frame) is inside the polygon sp: crossings of the half-line
    from (x, y) along +x with the edges, odd (the rule of ``_polygon_gauge``)."""
    n = int(sp[_NTAB])
    stack = np.empty(_DEPTH, np.int64)
    stack[0] = 0
    top = 1
    inside = False
    while top > 0:
        top -= 1
        o = _node_off(sp, stack[top])
        r = sp[o + _RAD]
        if abs(sp[o + _CY] - y) > r or sp[o + _CX] + r < x:
            continue
        lo, hi = int(sp[o + _LO]), int(sp[o + _HI])
        if hi - lo > 1:
            if top + 2 > _DEPTH:
                return _gauge(sp, x, y) < 0.0  # (never for a balanced tree)
            k = stack[top]
            stack[top], stack[top + 1] = 2 * k + 1, 2 * k + 2
            top += 2
            continue
        oi = _row(sp, lo)
        x0, y0 = sp[oi + _VX], sp[oi + _VY]
        oj = _row(sp, lo + 1 if lo + 1 < n else 0)
        x1, y1 = sp[oj + _VX], sp[oj + _VY]
        if (y0 > y) != (y1 > y):
            xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
            if x < xc:
                inside = not inside
    return inside


@numba.njit(cache=True, inline="always")
def inside(sp, x, y):
    """True when the unit-frame point (x, y) is inside sp (gauge < 0; polygons by the tree)."""
    if sp[_KIND] == POLYGON:
        return polygon_inside(sp, x, y)
    return _gauge(sp, x, y) < 0.0


@numba.njit(cache=True)
def polygon_ray_first(sp, ox, oy, dx, dy, s0, s1):
    """First s in (s0, s1] where the ray o + s d (unit frame) meets an edge of polygon sp,
    or NaN (the edge arithmetic of ``_walk._ray_first``)."""
    stack = np.empty(_DEPTH, np.int64)
    stack[0] = 0
    top = 1
    best = np.nan
    while top > 0:
        top -= 1
        k = stack[top]
        o = _node_off(sp, k)
        # the node's circle against the ray segment o + s d, s in (s0, min(s1, best)]
        hi_s = s1 if not (best <= s1) else best
        wx, wy = sp[o + _CX] - ox, sp[o + _CY] - oy
        s = min(max(wx * dx + wy * dy, s0), hi_s)
        ex, ey = wx - s * dx, wy - s * dy
        r = sp[o + _RAD]
        if ex * ex + ey * ey > r * r * (1.0 + 1e-12) + 1e-30:
            continue
        lo, hi = int(sp[o + _LO]), int(sp[o + _HI])
        if hi - lo > 1:
            if top + 2 > _DEPTH:
                continue  # (never for a balanced tree)
            stack[top], stack[top + 1] = 2 * k + 1, 2 * k + 2
            top += 2
            continue
        oi = _row(sp, lo)
        x0, y0 = sp[oi + _VX], sp[oi + _VY]
        fx, fy = sp[oi + _EX] * sp[oi + _LEN], sp[oi + _EY] * sp[oi + _LEN]
        den = dx * fy - dy * fx
        if den == 0.0:
            continue
        qx, qy = x0 - ox, y0 - oy
        sh = (qx * fy - qy * fx) / den
        t = (qx * dy - qy * dx) / den
        if 0.0 <= t <= 1.0 and s0 < sh <= s1 and not (sh >= best):
            best = sh
    return best
