"""Boundary walks of the generic kernels: where a boundary or a ray crosses a gauge.

The walked function is G(u), the gauge of a target shape at the point u of a
walker (``WalkGauge``): a piece of another shape's boundary, or a ray. Its
zeros are found by stepping max(h, |G| / L) (a step |G| / L cannot jump over
a zero; L is the gauge's constant times the largest boundary speed of the
walker over the step), bracketing sign changes and refining them (Illinois
false position); two samples of the same sign whose Lipschitz bound does not
exclude a zero between them trigger a golden-section search for a hidden dip
(shallow lens). ``_walk_boundary`` walks a whole boundary (polygon edges
near the other shape one by one, smooth outlines over the arc that can reach
it), ``_polygon_crossings`` intersects two polygons exactly, ``_ray_first``
finds where a ray leaves a shape.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ._shape_layout import (
    _A,
    _B,
    _EX,
    _EY,
    _KIND,
    _LEN,
    _LIP,
    _N_STEPS,
    _NBLK,
    _NTAB,
    _OFF_BLK,
    _RB,
    _RIN,
    _SPEED,
    _STEP,
    _VX,
    _VY,
    ELLIPSE,
    FOURIER,
    POLYGON,
    _gauge,
    _point,
    _pseudo_angle,
    _row,
)
from ._tree_queries import polygon_ray_first

_ROOT_TOL = 1e-14  # parameter tolerance of the root refinement (unit frame)
_DIP_TOL = 1e-11  # bracket width at which a dip search gives up (unit frame parameter)


class WalkGauge(NamedTuple):
    """The walked function G(u): gauge of ``target`` at the walker's point u (unit frames).

    mode 0: the walker is piece ``piece`` (polygon edge index, else 0) of the boundary of
    ``walker``, q = T + S p(u), xf = (Tx, Ty, S cos, S sin) maps the walker's unit frame
    into the target's. mode 1: the walker is the ray q = o + u d in the target's unit
    frame, xf = (ox, oy, dx, dy); ``walker`` is unused (pass the target).
    """

    mode: int
    walker: np.ndarray  # packed shape (pack_shape) whose boundary is walked
    target: np.ndarray  # packed shape whose gauge is evaluated
    xf: np.ndarray  # (4,) float64
    piece: int


class WalkStep(NamedTuple):
    """Step control of a walk, in the walker's parameter.

    h: shortest step; lip: global Lipschitz constant of G; gauge_lip: the gauge's
    constant times the scale (> 0 enables the local bound of a Fourier walker in mode
    0, 0 disables it).
    """

    h: float
    lip: float
    gauge_lip: float


# The hot loops unpack a WalkGauge once and call _gauge_at with its fields: reading the
# arrays out of the tuple at every evaluation cost 5-9 % of the pair kernel's speed
# (refcount operations on each read; grain-grain and ellipse-grain pairs, one thread).
@numba.njit(cache=True, inline="always")
def _gauge_at(mode, walker, target, xf, piece, u):
    """G(u) of the WalkGauge (mode, walker, target, xf, piece), fields given one by one."""
    if mode == 0:
        px, py = _point(walker, piece, u)
        qx = xf[0] + xf[2] * px - xf[3] * py
        qy = xf[1] + xf[3] * px + xf[2] * py
    else:
        qx = xf[0] + u * xf[2]
        qy = xf[1] + u * xf[3]
    return _gauge(target, qx, qy)


@numba.njit(cache=True, inline="always")
def _eval(g, u):
    """G(u) of the WalkGauge g (outside hot loops; see _gauge_at)."""
    return _gauge_at(g.mode, g.walker, g.target, g.xf, g.piece, u)


@numba.njit(cache=True)
def _root(g, a, b, ga, gb):
    """Zero of G (WalkGauge g) in [a, b] (ga, gb of opposite signs) by Illinois false
    position."""
    mode, sa, sb, xf, piece = g
    side = 0
    c = a
    for _ in range(100):
        den = gb - ga  # 0 only for two zero values (coincident outlines): bisect
        c = (a * gb - b * ga) / den if den != 0.0 else 0.5 * (a + b)
        if not (a < c < b) and not (b < c < a):
            c = 0.5 * (a + b)
        gc = _gauge_at(mode, sa, sb, xf, piece, c)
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
def _dip(g, a, b, fa, fb, sgn, lip):
    """Search [a, b] for a point where sgn*G <= 0 (WalkGauge g) given sgn*G(a), sgn*G(b) > 0.

    Golden section on sgn*G (assumed unimodal over one walk step), stopped as
    soon as a point with sgn*G <= 0 is found (returned), or the Lipschitz bound
    proves sgn*G > 0 on the bracket, or the bracket is shorter than _DIP_TOL.
    Returns the parameter of the point found, or NaN.
    """
    mode, sa, sb, xf, piece = g
    r = 0.3819660112501051
    c = a + r * (b - a)
    d = b - r * (b - a)
    fc = sgn * _gauge_at(mode, sa, sb, xf, piece, c)
    fd = sgn * _gauge_at(mode, sa, sb, xf, piece, d)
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
            fc = sgn * _gauge_at(mode, sa, sb, xf, piece, c)
        else:
            a, fa = c, fc
            c, fc = d, fd
            d = b - r * (b - a)
            fd = sgn * _gauge_at(mode, sa, sb, xf, piece, d)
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
def _walk(g, lo, hi, steps, roots, known, nknown, first):
    """Zeros of G (WalkGauge g) on [lo, hi] into roots (parameters); returns their count.

    Steps max(h, |G| / L) (WalkStep ``steps``), L the global Lipschitz constant
    ``lip`` of G or, for a Fourier walker in mode 0 with gauge_lip > 0 (the
    gauge's constant times the scale), the local bound of the blocks the step
    stays in when that gives the longer step. A sign change between samples is refined; a
    sample where |G| is a discrete local minimum (same sign on both
    neighbours) that the Lipschitz bound cannot clear starts a dip search on
    its two neighbouring intervals (shallow lens between samples). With
    ``first`` > 0 stops after that many roots (ray searches). Crossings whose
    bracket contains a ``known`` point (walker unit frame, mode 0 only) are
    skipped.
    """
    mode, sa, sb, xf, piece = g
    h, lip, gauge_lip = steps.h, steps.lip, steps.gauge_lip
    local = mode == 0 and gauge_lip > 0.0 and sa[_KIND] == FOURIER
    u1 = lo
    g1 = _gauge_at(mode, sa, sb, xf, piece, u1)
    u0, g0, l01 = u1, g1, lip
    cap = roots.shape[0]
    nroot = 0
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
        g2 = _gauge_at(mode, sa, sb, xf, piece, u2)
        if (g1 > 0.0) != (g2 > 0.0):
            if not (mode == 0 and _near_known(sa, piece, u1, u2, known, nknown)):
                roots[nroot] = _root(g, u1, u2, g1, g2)
                nroot += 1
        elif (
            (g0 > 0.0) == (g1 > 0.0)
            and u0 < u1
            and abs(g1) <= abs(g0)
            and abs(g1) <= abs(g2)
            and (abs(g0) + abs(g1) < l01 * (u1 - u0) or abs(g1) + abs(g2) < l12 * (u2 - u1))
        ):
            sgn = 1.0 if g1 > 0.0 else -1.0
            m = _dip(g, u0, u2, sgn * g0, sgn * g2, sgn, max(l01, l12))
            if not np.isnan(m):
                gm = _gauge_at(mode, sa, sb, xf, piece, m)
                if not (mode == 0 and _near_known(sa, piece, u0, u2, known, nknown)):
                    roots[nroot] = _root(g, u0, m, g0, gm)
                    nroot += 1
                    if nroot < cap:
                        roots[nroot] = _root(g, m, u2, gm, g2)
                        nroot += 1
        if first > 0 and nroot >= first:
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
        return polygon_ray_first(sp, ox, oy, dx, dy, s0, s1)
    xf = np.empty(4)
    xf[0], xf[1], xf[2], xf[3] = ox, oy, dx, dy
    steps = WalkStep(sp[_RB] * 2.0 * np.pi / _N_STEPS, sp[_LIP], 0.0)
    n = _walk(WalkGauge(1, sp, sp, xf, 0), s0, s1, steps, roots, roots.reshape(-1, 1), 0, 1)
    if n == 0:
        return np.nan
    return roots[0]


@numba.njit(cache=True)
def _walk_boundary(sa, sb, xf, scale, known, nknown, roots, cross):
    """Walk sa's boundary against sb's gauge; crossings (sa unit frame) into cross (m, 2+);
    returns their count. Crossings near the first nknown rows of ``known`` are skipped.

    xf maps sa's unit frame into sb's: q = T + S p, S = scale * rotation; roots: scratch.
    """
    ncross = 0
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
            edge = WalkGauge(0, sa, sb, xf, i)
            nr = _walk(edge, 0.0, length, WalkStep(h, lip, 0.0), roots, known, nknown, 0)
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
    steps = WalkStep(h, lip, gauge_lip)
    nr = _walk(WalkGauge(0, sa, sb, xf, 0), lo, hi, steps, roots, known, nknown, 0)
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
