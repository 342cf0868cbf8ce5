"""Boundary crossings of two outlines from their outline trees (``_outline_tree``), numba.

The two trees are descended together in particle 2's unit frame; a pair of
nodes is opened only when their capsules (chord thickened by eps) overlap, so
the work grows with the length of boundary near the other particle, not with
the number of leaves. At a pair of leaves:

- two polygon edges: the exact segment intersection (half-open at the second
  vertex of each edge, as ``_walk._polygon_crossings``);
- otherwise, where the chords cross at an angle larger than the sum of the
  leaves' turns (each arc is then a graph over either chord, so they cross at
  most once), Newton's method on p1(u) = p2(v) from the chords' intersection,
  accepted when it converges inside both leaves' parameter ranges (a crossing
  on a leaf boundary, found twice, is kept once);
- otherwise (nearly parallel arcs: tangency, a shallow lens, or a close miss)
  the leaf of boundary 1 is walked against particle 2's gauge with the
  exact kernel's walk (sign changes, dip searches), as before the trees.

Lengths in unit frames; parameters as ``_regions._boundary_param`` (Fourier
pseudo-angle, ellipse angle, polygon edge index + fraction).
"""

from __future__ import annotations

import numba
import numpy as np

from ._shape_layout import (
    _A,
    _B,
    _CX,
    _CY,
    _EPS,
    _EX,
    _EY,
    _HI,
    _KIND,
    _LEN,
    _LIP,
    _LO,
    _NLEAF,
    _RAD,
    _SPEED,
    _TURN,
    _VX,
    _VY,
    _X0,
    _X1,
    _Y0,
    _Y1,
    ELLIPSE,
    FOURIER,
    POLYGON,
    _fourier_point_tangent,
    _node_off,
    _point,
    _row,
)
from ._walk import WalkGauge, WalkStep, _walk

_SAME_CROSSING = 1e-13  # one crossing found from two leaf pairs (or a walk) agrees to ~1e-15
_STACK = 512  # node pairs pending in a descent
_NEWTON_TOL = 1e-11  # Newton stops after a step shorter than this fraction of a leaf
_FALLBACK_SUBSTEPS = 8.0  # walk steps per leaf where a leaf pair is not transversal


@numba.njit(cache=True, inline="always")
def _point_tangent(sp, piece, u):
    """Boundary point and d/du at parameter u of piece (unit frame): (px, py, tx, ty)."""
    kind = sp[_KIND]
    if kind == FOURIER:
        return _fourier_point_tangent(sp, u)
    if kind == ELLIPSE:
        cs, sn = np.cos(u), np.sin(u)
        return sp[_A] * cs, sp[_B] * sn, -sp[_A] * sn, sp[_B] * cs
    o = _row(sp, piece)
    ex, ey = sp[o + _EX], sp[o + _EY]
    return sp[o + _VX] + u * ex, sp[o + _VY] + u * ey, ex, ey


@numba.njit(cache=True)
def tangent_cone_union(alo, ahi, blo, bhi):
    """The union (lo, hi) (rad) of the tangent cones [alo, ahi], [blo, bhi] of two
    consecutive arcs, b put on the branch nearest a (consecutive arcs share the tangent at
    their junction; with both cones under pi / 2 wide, that branch is the one where they
    meet); (-inf, inf) once the union spans pi / 2 or more (too wide to bound a crossing)."""
    if not (np.isfinite(alo) and np.isfinite(blo)):
        return -np.inf, np.inf
    d = 0.5 * (blo + bhi) - 0.5 * (alo + ahi)
    shift = d - ((d + np.pi) % (2.0 * np.pi) - np.pi)
    lo, hi = min(alo, blo - shift), max(ahi, bhi - shift)
    if hi - lo < 0.5 * np.pi:
        return lo, hi
    return -np.inf, np.inf


@numba.njit(cache=True, inline="always")
def _leaf_range(sp, i, nleaf):
    """(piece, u0, u1): the walk piece and parameter range of leaf i."""
    kind = sp[_KIND]
    if kind == FOURIER:
        return 0, 4.0 * i / nleaf, 4.0 * (i + 1) / nleaf
    if kind == ELLIPSE:
        return 0, 2.0 * np.pi * i / nleaf, 2.0 * np.pi * (i + 1) / nleaf
    return i, 0.0, sp[_row(sp, i) + _LEN]


@numba.njit(cache=True, inline="always")
def _boundary_par(sp, i, piece, u):
    """The ``_regions._boundary_param`` value of parameter u on leaf i's piece."""
    kind = sp[_KIND]
    if kind == FOURIER:
        return u - 4.0 * np.floor(u * 0.25)
    if kind == ELLIPSE:
        return u - 2.0 * np.pi * np.floor(u / (2.0 * np.pi))
    return i + u / sp[_row(sp, i) + _LEN]


@numba.njit(cache=True)
def _sample_leaves(sp, nleaf, m):
    """Points and tangents at m + 1 evenly spaced parameters of every leaf: (nleaf, m + 1, 2)
    each (tree construction)."""
    pts = np.empty((nleaf, m + 1, 2))
    tan = np.empty((nleaf, m + 1, 2))
    for i in range(nleaf):
        piece, u0, u1 = _leaf_range(sp, i, nleaf)
        for k in range(m + 1):
            u = u0 + (u1 - u0) * k / m
            px, py, tx, ty = _point_tangent(sp, piece, u)
            if k == m:  # the next leaf's first point, bit for bit
                if sp[_KIND] == POLYGON:
                    o = _row(sp, i + 1 if i + 1 < nleaf else 0)
                    px, py = sp[o + _VX], sp[o + _VY]
                else:
                    px, py = _point(sp, piece, u1)
            pts[i, k, 0], pts[i, k, 1] = px, py
            tan[i, k, 0], tan[i, k, 1] = tx, ty
    return pts, tan


@numba.njit(cache=True, inline="always")
def _seg_point_d2(px, py, ax, ay, bx, by):
    """Squared distance of point p from the segment a b."""
    ex, ey = bx - ax, by - ay
    wx, wy = px - ax, py - ay
    ee = ex * ex + ey * ey
    t = (wx * ex + wy * ey) / ee if ee > 0.0 else 0.0
    t = min(max(t, 0.0), 1.0)
    dx, dy = wx - t * ex, wy - t * ey
    return dx * dx + dy * dy


@numba.njit(cache=True, inline="always")
def _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):
    """True when the segments a b and c d properly intersect (distance 0)."""
    ux, uy = bx - ax, by - ay
    vx, vy = dx - cx, dy - cy
    den = ux * vy - uy * vx
    if den != 0.0:
        wx, wy = cx - ax, cy - ay
        s = (wx * vy - wy * vx) / den
        t = (wx * uy - wy * ux) / den
        if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
            return True
    return False


@numba.njit(cache=True, inline="always")
def segments_distance(ax, ay, bx, by, cx, cy, dx, dy):
    """Distance between the segments a b and c d (0 where they cross)."""
    if _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):
        return 0.0
    d2 = min(
        _seg_point_d2(ax, ay, cx, cy, dx, dy),
        _seg_point_d2(bx, by, cx, cy, dx, dy),
        _seg_point_d2(cx, cy, ax, ay, bx, by),
        _seg_point_d2(dx, dy, ax, ay, bx, by),
    )
    return np.sqrt(d2)


@numba.njit(cache=True, inline="always")
def mapped_chord(s1, xf, oa):
    """The chord ends (ax0, ay0, ax1, ay1) of node oa of tree 1 mapped by xf."""
    ax0 = xf[0] + xf[2] * s1[oa + _X0] - xf[3] * s1[oa + _Y0]
    ay0 = xf[1] + xf[3] * s1[oa + _X0] + xf[2] * s1[oa + _Y0]
    ax1 = xf[0] + xf[2] * s1[oa + _X1] - xf[3] * s1[oa + _Y1]
    ay1 = xf[1] + xf[3] * s1[oa + _X1] + xf[2] * s1[oa + _Y1]
    return ax0, ay0, ax1, ay1


@numba.njit(cache=True, inline="always")
def _segments_within(ax, ay, bx, by, cx, cy, dx, dy, r):
    """True when the segments a b and c d come within distance r of each other."""
    if _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):
        return True
    r2 = r * r
    if _seg_point_d2(ax, ay, cx, cy, dx, dy) <= r2 or _seg_point_d2(bx, by, cx, cy, dx, dy) <= r2:
        return True
    return (
        _seg_point_d2(cx, cy, ax, ay, bx, by) <= r2 or _seg_point_d2(dx, dy, ax, ay, bx, by) <= r2
    )


@numba.njit(cache=True)
def _newton_crossing(s1, s2, xf, p1, u, p2, v, tol_u, tol_v):
    """Newton's method on T + S p1(u) = p2(v) (particle 2's unit frame) from (u, v).

    Stops after a step shorter than (tol_u, tol_v) (the error is then of the order of the
    step squared). Returns (ok, u, v, qx, qy): ok False when the Jacobian is singular or it
    does not converge in 12 steps. The crossing point q is the last evaluation moved on by
    the last step along the tangent, q + du t: within |p''| du^2 / 2 of q(u + du), the order
    of the error already left in u, without an evaluation of the outline.
    """
    for _ in range(12):
        ax, ay, atx, aty = _point_tangent(s1, p1, u)
        qx = xf[0] + xf[2] * ax - xf[3] * ay
        qy = xf[1] + xf[3] * ax + xf[2] * ay
        tx = xf[2] * atx - xf[3] * aty
        ty = xf[3] * atx + xf[2] * aty
        bx, by, btx, bty = _point_tangent(s2, p2, v)
        fx, fy = qx - bx, qy - by
        # [t, -bt] (du, dv) = -f
        det = -tx * bty + ty * btx
        if det == 0.0:
            return False, u, v, qx, qy
        du = (fx * bty - fy * btx) / det
        dv = (fx * ty - tx * fy) / det
        u += du
        v += dv
        if abs(du) <= tol_u and abs(dv) <= tol_v:
            return True, u, v, qx + du * tx, qy + du * ty
    return False, u, v, 0.0, 0.0


@numba.njit(cache=True)
def _add_crossing(cross, ncross, qx, qy, par1, par2, tol):
    """Append a crossing (particle 2's unit frame) unless one lies within tol; new count."""
    for k in range(ncross):
        if abs(cross[k, 0] - qx) <= tol and abs(cross[k, 1] - qy) <= tol:
            return ncross
    if ncross < cross.shape[0]:
        cross[ncross, 0], cross[ncross, 1] = qx, qy
        cross[ncross, 2], cross[ncross, 3] = par1, par2
        ncross += 1
    return ncross


@numba.njit(cache=True, inline="always")
def _pend(pending, npend, i):
    """Add leaf i to the pending walks unless there; the new count, -1 when full."""
    for k in range(npend):
        if pending[k] == i:
            return npend
    if npend >= pending.shape[0]:
        return -1
    pending[npend] = i
    return npend + 1


@numba.njit(cache=True)
def _leaf_pair(s1, s2, xf, scale, oa, ob, n1, n2, cross, ncross, pending, npend):
    """Crossings of leaf node oa of boundary 1 (offset in s1) and leaf node ob of boundary 2:
    appended to cross, or leaf 1 added to the pending walks. Returns (ncross, npend); npend
    -1 when the pending list is full."""
    poly1, poly2 = s1[_KIND] == POLYGON, s2[_KIND] == POLYGON
    ax0 = xf[0] + xf[2] * s1[oa + _X0] - xf[3] * s1[oa + _Y0]
    ay0 = xf[1] + xf[3] * s1[oa + _X0] + xf[2] * s1[oa + _Y0]
    ax1 = xf[0] + xf[2] * s1[oa + _X1] - xf[3] * s1[oa + _Y1]
    ay1 = xf[1] + xf[3] * s1[oa + _X1] + xf[2] * s1[oa + _Y1]
    ea = scale * s1[oa + _EPS]
    bx0, by0, bx1, by1, eb = s2[ob + _X0], s2[ob + _Y0], s2[ob + _X1], s2[ob + _Y1], s2[ob + _EPS]
    if not _segments_within(ax0, ay0, ax1, ay1, bx0, by0, bx1, by1, ea + eb):
        return ncross, npend
    i, j = int(s1[oa + _LO]), int(s2[ob + _LO])
    ux, uy = ax1 - ax0, ay1 - ay0
    vx, vy = bx1 - bx0, by1 - by0
    den = ux * vy - uy * vx
    if poly1 and poly2:
        if den == 0.0:
            return ncross, npend
        wx, wy = bx0 - ax0, by0 - ay0
        t = (wx * vy - wy * vx) / den
        w = (wx * uy - wy * ux) / den
        if 0.0 <= t < 1.0 and 0.0 <= w < 1.0 and ncross < cross.shape[0]:
            cross[ncross, 0], cross[ncross, 1] = ax0 + t * ux, ay0 + t * uy
            cross[ncross, 2], cross[ncross, 3] = i + t, j + w
            ncross += 1
        return ncross, npend
    nu = np.sqrt(ux * ux + uy * uy)
    nv = np.sqrt(vx * vx + vy * vy)
    sin_angle = abs(den) / (nu * nv) if nu > 0.0 and nv > 0.0 else 0.0
    if sin_angle < 1.0 and np.arcsin(sin_angle) <= s1[oa + _TURN] + s2[ob + _TURN] + 1e-6:
        # not transversal: walk leaf i of boundary 1 (once)
        return ncross, _pend(pending, npend, i)
    # a crossing X of the arcs lies within ea of chord a and eb of chord b, so within
    # (ea + eb) / sin(angle) of the chords' intersection: outside that, none here
    wx, wy = bx0 - ax0, by0 - ay0
    t = (wx * vy - wy * vx) / den
    w = (wx * uy - wy * ux) / den
    reach = (ea + eb) / sin_angle
    ta, tb = (reach + ea) / nu, (reach + eb) / nv
    if t < -ta or t > 1.0 + ta or w < -tb or w > 1.0 + tb:
        return ncross, npend
    p1, u0, u1 = _leaf_range(s1, i, n1)
    p2, v0, v1 = _leaf_range(s2, j, n2)
    t = min(max(t, 0.0), 1.0)
    w = min(max(w, 0.0), 1.0)
    ok, u, v, qx, qy = _newton_crossing(
        s1,
        s2,
        xf,
        p1,
        u0 + t * (u1 - u0),
        p2,
        v0 + w * (v1 - v0),
        _NEWTON_TOL * (u1 - u0),
        _NEWTON_TOL * (v1 - v0),
    )
    # a smooth arc continues past its leaf (a crossing on a leaf boundary may converge a
    # hair outside both leaves), a polygon edge does not (its line beyond the vertex is
    # not the boundary)
    du = 0.0 if poly1 else 1e-9 * (u1 - u0)
    dv = 0.0 if poly2 else 1e-9 * (v1 - v0)
    if ok and u0 - du <= u <= u1 + du and v0 - dv <= v <= v1 + dv:
        par1 = _boundary_par(s1, i, p1, u)
        par2 = _boundary_par(s2, j, p2, v)
        return _add_crossing(cross, ncross, qx, qy, par1, par2, _SAME_CROSSING), npend
    # Newton left the leaves (a second crossing nearby): walk leaf i
    return ncross, _pend(pending, npend, i)


@numba.njit(cache=True)
def _pair_descent(s1, s2, xf, scale, cross, stack, pending):
    """Both trees descended together (any pair of shapes); (ncross, npend), -1 on overflow."""
    return descend_from(s1, s2, xf, scale, 0, 0, cross, 0, stack, pending, 0)


@numba.njit(cache=True, inline="always")
def node_circles(s1, s2, xf, scale, oa, ob):
    """(squared distance of the centres, radius 1, radius 2) of the bounding circles of
    the node at offset oa of tree 1 (mapped by xf and scaled) and ob of tree 2."""
    cx = xf[0] + xf[2] * s1[oa + _CX] - xf[3] * s1[oa + _CY] - s2[ob + _CX]
    cy = xf[1] + xf[3] * s1[oa + _CX] + xf[2] * s1[oa + _CY] - s2[ob + _CY]
    return cx * cx + cy * cy, scale * s1[oa + _RAD], s2[ob + _RAD]


@numba.njit(cache=True, inline="always")
def push_split(stack, top, a, b, la, lb, ha, hb):
    """Push the two child pairs of node pair (a, b) by the descent's split rule (split
    the larger node unless it is a leaf; la, lb: a, b are leaves); the new top."""
    if lb or (not la and ha >= hb):
        stack[top, 0], stack[top, 1] = 2 * a + 1, b
        stack[top + 1, 0], stack[top + 1, 1] = 2 * a + 2, b
    else:
        stack[top, 0], stack[top, 1] = a, 2 * b + 1
        stack[top + 1, 0], stack[top + 1, 1] = a, 2 * b + 2
    return top + 2


@numba.njit(cache=True)
def descend_from(s1, s2, xf, scale, a0, b0, cross, ncross, stack, pending, npend):
    """The descent of node a0 of tree 1 and node b0 of tree 2 (``_pair_descent`` from the
    roots): crossings appended to cross after ncross, leaves to walk to pending after npend;
    returns (ncross, npend), npend -1 on overflow."""
    n1, n2 = int(s1[_NLEAF]), int(s2[_NLEAF])
    stack[0, 0], stack[0, 1] = a0, b0
    top = 1
    while top > 0:
        top -= 1
        a, b = stack[top, 0], stack[top, 1]
        oa, ob = _node_off(s1, a), _node_off(s2, b)
        d2, ha, hb = node_circles(s1, s2, xf, scale, oa, ob)  # of the capsules
        if d2 > (ha + hb) ** 2:
            continue
        la = s1[oa + _HI] - s1[oa + _LO] == 1.0
        lb = s2[ob + _HI] - s2[ob + _LO] == 1.0
        if la and lb:
            ncross, npend = _leaf_pair(
                s1, s2, xf, scale, oa, ob, n1, n2, cross, ncross, pending, npend
            )
            if npend < 0:
                return ncross, -1
            continue
        if not _capsules_meet(s1, s2, xf, scale, oa, ob):
            continue
        if top + 2 > stack.shape[0]:
            return ncross, -1
        top = push_split(stack, top, a, b, la, lb, ha, hb)
    return ncross, npend


@numba.njit(cache=True, inline="always")
def nodes_within(s1, s2, xf, scale, oa, ob, skin):
    """(within, radius 1, radius 2): whether the bounding circles and then the capsules of
    node oa (tree 1, mapped by xf and scaled) and ob come within skin of each other (the
    widened descents of ``_coherent_kernels`` and ``_tracked_kernels``)."""
    d2, ha, hb = node_circles(s1, s2, xf, scale, oa, ob)
    if d2 > (ha + hb + skin) ** 2:
        return False, ha, hb
    return _capsules_meet_within(s1, s2, xf, scale, oa, ob, skin), ha, hb


@numba.njit(cache=True, inline="always")
def _capsules_meet(s1, s2, xf, scale, oa, ob):
    """True when the capsules of node oa (boundary 1, mapped by xf) and ob meet."""
    return _capsules_meet_within(s1, s2, xf, scale, oa, ob, 0.0)


@numba.njit(cache=True, inline="always")
def _capsules_meet_within(s1, s2, xf, scale, oa, ob, skin):
    """True when the capsules of node oa (boundary 1, mapped by xf) and ob come within
    skin (particle 2's unit frame) of each other."""
    ax0, ay0, ax1, ay1 = mapped_chord(s1, xf, oa)
    r = scale * s1[oa + _EPS] + s2[ob + _EPS] + skin
    return _segments_within(
        ax0, ay0, ax1, ay1, s2[ob + _X0], s2[ob + _Y0], s2[ob + _X1], s2[ob + _Y1], r
    )


@numba.njit(cache=True)
def tree_crossings(s1, s2, xf, scale, cross, roots, stack, pending):
    """Crossings of boundaries 1 and 2 into cross (m, 4+): [qx, qy, par1, par2], q in particle
    2's unit frame; returns their count, or -1 when the descent overflowed its stack.

    xf = (Tx, Ty, S cos, S sin) maps particle 1's unit frame into particle 2's (q = T + S p,
    |S| = scale); roots (r,), stack (_STACK, 2) int64, pending (p,) int64: scratch.
    """
    ncross, npend = _pair_descent(s1, s2, xf, scale, cross, stack, pending)
    if npend < 0:
        return -1
    n1 = int(s1[_NLEAF])
    for k in range(npend):
        ncross = _walk_leaf(s1, s2, xf, scale, pending[k], n1, cross, ncross, roots, _SAME_CROSSING)
    return ncross


@numba.njit(cache=True)
def _walk_leaf(s1, s2, xf, scale, i, n1, cross, ncross, roots, tol):
    """Crossings of leaf i of boundary 1 with boundary 2 by the exact walk (substeps of the
    leaf, one substep beyond each end of a smooth piece); appended to cross, new count."""
    piece, u0, u1 = _leaf_range(s1, i, n1)
    h = (u1 - u0) / _FALLBACK_SUBSTEPS
    lo, hi = u0, u1
    if s1[_KIND] != POLYGON:
        lo, hi = u0 - h, u1 + h
    gauge_lip = s2[_LIP] * scale
    steps = WalkStep(h, gauge_lip * s1[_SPEED], 0.0)
    nr = _walk(WalkGauge(0, s1, s2, xf, piece), lo, hi, steps, roots, cross, 0, 0)
    for k in range(nr):
        u = roots[k]
        ax, ay = _point(s1, piece, u)
        qx = xf[0] + xf[2] * ax - xf[3] * ay
        qy = xf[1] + xf[3] * ax + xf[2] * ay
        par1 = _boundary_par(s1, i, piece, u)
        ncross = _add_crossing(cross, ncross, qx, qy, par1, np.nan, tol)
    return ncross


@numba.njit(cache=True)
def tree_scratch():
    """Scratch of :func:`tree_crossings`: (stack (_STACK, 2), pending (64,)) int64."""
    return np.empty((_STACK, 2), np.int64), np.empty(64, np.int64)


_LINE_SUBSTEPS = 8  # samples per leaf where a leaf is not transversal to the line


@numba.njit(cache=True, inline="always")
def _line_value(sp, piece, u, nx, ny, d):
    """f(u) = n . p(u) - d and df/du at parameter u of a smooth piece (unit frame)."""
    px, py, tx, ty = _point_tangent(sp, piece, u)
    return nx * px + ny * py - d, nx * tx + ny * ty


@numba.njit(cache=True)
def _line_root(sp, piece, lo, hi, flo, nx, ny, d):
    """The root of f in [lo, hi] where f changes sign (f(lo) = flo): Newton's method kept in
    the bracket (bisection where a step leaves it), to 1e-15 of the bracket."""
    u = 0.5 * (lo + hi)
    tol = 1e-15 * (hi - lo) + 1e-300
    for _ in range(60):
        f, df = _line_value(sp, piece, u, nx, ny, d)
        if f == 0.0:
            return u
        if (f < 0.0) == (flo < 0.0):
            lo, flo = u, f
        else:
            hi = u
        step = f / df if df != 0.0 else np.inf
        nu = u - step
        if not (lo < nu < hi):
            nu = 0.5 * (lo + hi)
        if abs(nu - u) <= tol:
            return nu
        u = nu
    return u


@numba.njit(cache=True)
def line_crossings(sp, nx, ny, d, out, stack):
    """Crossings of the outline sp (unit frame) with the line n . p = d (n unit) into out
    (m, 3) = [qx, qy, boundary parameter] (``_regions._boundary_param``); their count.

    The tree is descended to the leaves whose bounding circles meet the line. A polygon
    edge: the exact segment-line intersection (half-open: an edge owns its first vertex).
    A smooth leaf whose chord ends are both farther than its thickness on one side: none;
    ends on both sides and the chord crossing the line at an angle above the leaf's tangent
    turn (f monotone): one root, by bracketed Newton; otherwise the leaf is sampled in
    ``_LINE_SUBSTEPS`` steps and every sign change refined (two crossings closer than a
    substep, 1/8 of a leaf, are missed: a sliver of area below (leaf / 8)^3).
    stack: (s, 2) int64 scratch (column 0 used).
    """
    nleaf = int(sp[_NLEAF])
    kind = sp[_KIND]
    stack[0, 0] = 0
    top = 1
    count = 0
    while top > 0:
        top -= 1
        k = stack[top, 0]
        o = _node_off(sp, k)
        if abs(nx * sp[o + _CX] + ny * sp[o + _CY] - d) > sp[o + _RAD]:
            continue
        lo, hi = int(sp[o + _LO]), int(sp[o + _HI])
        if hi - lo > 1:
            if top + 2 > stack.shape[0]:
                return -1
            stack[top, 0], stack[top + 1, 0] = 2 * k + 1, 2 * k + 2
            top += 2
            continue
        f0 = nx * sp[o + _X0] + ny * sp[o + _Y0] - d
        f1 = nx * sp[o + _X1] + ny * sp[o + _Y1] - d
        piece, u0, u1 = _leaf_range(sp, lo, nleaf)
        if kind == POLYGON:
            if (f0 < 0.0) != (f1 < 0.0) and count < out.shape[0]:
                t = f0 / (f0 - f1)
                length = u1
                qx, qy, _, _ = _point_tangent(sp, piece, t * length)
                out[count, 0], out[count, 1], out[count, 2] = qx, qy, lo + t
                count += 1
            continue
        eps = sp[o + _EPS]
        if (f0 > eps and f1 > eps) or (f0 < -eps and f1 < -eps):
            continue
        cx, cy = sp[o + _X1] - sp[o + _X0], sp[o + _Y1] - sp[o + _Y0]
        chord = np.sqrt(cx * cx + cy * cy)
        sin_angle = abs(nx * cx + ny * cy) / chord if chord > 0.0 else 0.0
        transversal = (f0 < 0.0) != (f1 < 0.0) and sin_angle > np.sin(min(sp[o + _TURN], 1.5))
        steps = 1 if transversal else _LINE_SUBSTEPS
        h = (u1 - u0) / steps
        a, fa = u0, f0
        for s in range(steps):
            b = u1 if s == steps - 1 else u0 + (s + 1) * h
            fb = f1 if s == steps - 1 else _line_value(sp, piece, b, nx, ny, d)[0]
            if (fa < 0.0) != (fb < 0.0) and count < out.shape[0]:
                u = _line_root(sp, piece, a, b, fa, nx, ny, d)
                qx, qy, _, _ = _point_tangent(sp, piece, u)
                out[count, 0], out[count, 1] = qx, qy
                out[count, 2] = _boundary_par(sp, lo, piece, u)
                count += 1
            a, fa = b, fb
    return count
