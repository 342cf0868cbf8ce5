"""Exact particle-particle features from a seed contact point (NetDEM's refinement).

A model that calls a pair touching also predicts its contact point M. The
overlap around M is bounded by an arc of boundary 1 inside particle 2; its two
ends are the crossings I1, I2 of Appendix A. The search starts at the point of
boundary 1 in M's direction (boundary parameter of M: star-shaped or elliptic
outlines) and marches outward on both sides until particle 2's gauge changes
sign: steps double from the exact kernel's walk step h, are held to just past
the secant's estimate of the crossing once the gauge rises toward zero, and
stay within ``_CAP_STEPS`` h unless the gauge's Lipschitz bound certifies a
longer one. Each crossing is refined by safeguarded secant steps. Beyond
each end, boundary 1 is then walked for ``_REACH_STEPS`` h as the exact kernel
walks it. A crossing there means that the overlap region has more crossings,
or that a second region lies next to it, and the exact rule might report a
wider chord or the other region, so such a pair goes to the exact kernel. n
and M follow from I1, I2 by the exact rule (``_features._chord``), and
N1, N2 by marching along the line through M (the exact ``_line_hit`` where the
first hit is not inside the other particle). Where the overlap region has
exactly these two crossings, the features are the exact kernel's to the root
tolerance (tests/test_geometry_seeded.py).

The search is local. It can still miss crossings that the exact kernel's walk
finds: a second overlap region farther than the reach, or an arc of boundary
1 that leaves particle 2 and comes back within one step. A pair whose seed is
not usable (M's boundary point outside particle 2, no sign change within half
a turn, a polygon) gets the exact kernel instead, and is counted.
"""

from __future__ import annotations

import numba
import numpy as np

from ._features import _chord, _line_hit
from ._generic_kernels import _pair_one, _pair_scratch, listed_rows
from ._regions import _boundary_param
from ._shape_layout import (
    _KIND,
    _LIP,
    _N_STEPS,
    _RB,
    _SPEED,
    _STEP,
    FOURIER,
    POLYGON,
    _from_unit,
    _gauge,
    _point,
    _to_unit,
    _unit1_to_unit2,
)
from ._sincos import sincos_any
from ._walk import WalkGauge, WalkStep, _eval, _walk

_CAP_STEPS = 8.0  # largest march step, in walk steps of boundary 1 (unless certified)
_OVERSHOOT = 1.3  # a march step goes this far past the secant's estimate of the crossing
_SECANT_TOL = 1e-12  # relative step at which a secant refinement stops
_REACH_STEPS = 32.0  # walk steps checked for other crossings beyond each end of the arc


@numba.njit(cache=True)
def _secant_root(walk, a, ga, b, gb):
    """Zero of G (``_walk._eval`` of the WalkGauge walk) in the bracket [a, b] (ga, gb of opposite
    signs): secant steps through the two latest points, kept in the bracket (bisection
    where a step leaves it), stopped once a step is below _SECANT_TOL (1 + |x|)."""
    x0, g0, x1, g1 = a, ga, b, gb
    for _ in range(60):
        c = x1 - g1 * (x1 - x0) / (g1 - g0)
        if not (a < c < b) and not (b < c < a):
            c = 0.5 * (a + b)
        gc = _eval(walk, c)
        if gc == 0.0 or abs(c - x1) < _SECANT_TOL * (1.0 + abs(c)):
            return c
        if (gc > 0.0) == (gb > 0.0):
            b, gb = c, gc
        else:
            a, ga = c, gc
        x0, g0, x1, g1 = x1, g1, c, gc
    return c


@numba.njit(cache=True)
def _arc_end(along1, lip, u, g, step, half):
    """(crossing, outer end of its bracket): where boundary 1 leaves particle 2 (WalkGauge
    along1, mode 0), marching from u (gauge g < 0) by ``step`` (signed) with doubling
    steps; NaN when none within ``half`` of u."""
    a, ga = u, g
    h = abs(step)
    cap = h * _CAP_STEPS
    sgn = 1.0 if step > 0.0 else -1.0
    for _ in range(200):
        b = a + step
        if abs(b - u) > half:
            return np.nan, np.nan
        gb = _eval(along1, b)
        if gb > 0.0:
            return _secant_root(along1, a, ga, b, gb), b
        grow = 2.0 * abs(step)
        if gb > ga:  # rising toward the crossing: a step just past the secant's estimate
            grow = min(grow, _OVERSHOOT * abs(step) * gb / (ga - gb))
        a, ga = b, gb
        step = sgn * max(min(max(grow, h), cap), -gb / lip)
    return np.nan, np.nan


@numba.njit(cache=True)
def _seeded_hit(sp, so, frame_p, frame_o, chord, sg):
    """Where the ray from M along sg * n first leaves particle p, when that point lies
    inside particle o (world-local (x, y)); (NaN, NaN) otherwise. M must be inside p;
    chord = (mx, my, nx, ny) as ``_features._chord``.

    The exact kernel's ``_line_hit`` takes the hit inside o nearest to M over both
    directions; this one marches along sg * n only, with doubling steps from the exact
    ray walk's step, and refines the first sign change by secant steps.
    """
    mx, my, nx, ny = chord
    cx, cy, cs, sn, size = frame_p[0], frame_p[1], frame_p[2], frame_p[3], frame_p[4]
    xf = np.empty(4)
    xf[0], xf[1] = _to_unit(mx, my, cx, cy, cs, sn, size)
    xf[2], xf[3] = sg * (cs * nx + sn * ny), sg * (-sn * nx + cs * ny)
    ray = WalkGauge(1, sp, sp, xf, 0)
    a, ga = 0.0, _eval(ray, 0.0)
    if not ga < 0.0:
        return np.nan, np.nan
    step = sp[_RB] * 2.0 * np.pi / _N_STEPS
    smax = np.sqrt(xf[0] ** 2 + xf[1] ** 2) + sp[_RB] * 1.01
    while a < smax:
        b = a + step
        gb = _eval(ray, b)
        if gb > 0.0:
            r = _secant_root(ray, a, ga, b, gb)
            hx, hy = mx + sg * r * size * nx, my + sg * r * size * ny
            qx, qy = _to_unit(hx, hy, frame_o[0], frame_o[1], frame_o[2], frame_o[3], frame_o[4])
            if _gauge(so, qx, qy) < 0.0:
                return hx, hy
            return np.nan, np.nan
        a, ga = b, gb
        step *= 2.0
    return np.nan, np.nan


@numba.njit(cache=True)
def _seeded_one(s1, s2, size1, pose1, size2, pose2, row, scratch):
    """Exact features of one touching pair from the seed point M in ``row`` (world
    coordinates, records.py layout), written back into row. False: seed not usable.
    scratch: ``_generic_kernels.PairScratch``."""
    kind = s1[_KIND]
    if kind == POLYGON or s2[_KIND] == POLYGON:
        return False
    ox, oy = pose1[0], pose1[1]  # local origin: centroid of particle 1, as _pair_one
    x2, y2 = pose2[0] - ox, pose2[1] - oy
    n1, c1 = sincos_any(pose1[2])
    n2, c2 = sincos_any(pose2[2])
    f1 = np.array([0.0, 0.0, c1, n1, size1])
    f2 = np.array([x2, y2, c2, n2, size2])
    xf = _unit1_to_unit2(c1, n1, size1, x2, y2, c2, n2, size2)
    along1 = WalkGauge(0, s1, s2, xf, 0)
    mx, my = _to_unit(row[2] - ox, row[3] - oy, 0.0, 0.0, c1, n1, size1)
    u = _boundary_param(s1, mx, my)
    g = _eval(along1, u)
    if not g < 0.0:
        return False
    half = 2.0 if kind == FOURIER else np.pi
    h = s1[_STEP]
    gauge_lip = s2[_LIP] * (size1 / size2)
    lip = gauge_lip * s1[_SPEED]
    lo, out_lo = _arc_end(along1, lip, u, g, -h, half)
    hi, out_hi = _arc_end(along1, lip, u, g, h, half)
    if np.isnan(lo) or np.isnan(hi) or out_hi - out_lo >= 2.0 * half:
        return False
    # beyond each end, boundary 1 walked as the exact kernel walks it for _REACH_STEPS h:
    # a crossing there means a region of more crossings or a neighbouring region, which
    # the exact rule may report instead
    reach = _REACH_STEPS * h
    steps = WalkStep(h, lip, gauge_lip)
    roots, known = scratch.roots, scratch.known
    for a, b in ((out_hi, out_hi + reach), (out_lo - reach, out_lo)):
        if _walk(along1, a, b, steps, roots, known, 0, 1) > 0:
            return False
    px, py = _point(s1, 0, lo)
    ix, iy = _from_unit(px, py, 0.0, 0.0, c1, n1, size1)
    px, py = _point(s1, 0, hi)
    jx, jy = _from_unit(px, py, 0.0, 0.0, c1, n1, size1)
    if ix == jx and iy == jy:
        return False
    chord = _chord(ix, iy, jx, jy, f2)
    mx, my, nx, ny = chord
    ax, ay = _seeded_hit(s1, s2, f1, f2, chord, -1.0)
    if np.isnan(ax):
        ax, ay = _line_hit(s1, s2, f1, f2, chord, -1.0, roots)
    bx, by = _seeded_hit(s2, s1, f2, f1, chord, 1.0)
    if np.isnan(bx):
        bx, by = _line_hit(s2, s1, f2, f1, chord, 1.0, roots)
    ov = np.sqrt((ax - bx) ** 2 + (ay - by) ** 2)
    row[0], row[1] = 1.0, ov
    row[2], row[3] = mx + ox, my + oy
    row[4], row[5] = nx, ny
    return True


@numba.njit(cache=True, nogil=True)
def refine_rows(s1, s2, size1, pose1, size2, pose2, rows, out):
    """Replace the rows ``rows`` of out (n, 6), touching pairs with a predicted contact
    point, by exact features: seeded search, else the exact kernel. Returns the number of
    rows that needed the exact kernel. s1, s2 from ``_packing.pack_shape``."""
    scratch = _pair_scratch()
    exact = 0
    for j in range(len(rows)):
        i = rows[j]
        if not _seeded_one(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], scratch):
            _pair_one(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], scratch)
            exact += 1
    return exact


@numba.njit(cache=True, nogil=True)
def exact_rows(s1, s2, size1, pose1, size2, pose2, rows, out, cache=None, crows=None, skin=0.0):
    """The exact kernel's features for the rows ``rows`` of out (n, 6); row i through its
    near-node list cache[crows[i]] when a cache is given (``_generic_kernels.pair``)."""
    listed_rows(s1, s2, size1, pose1, size2, pose2, out, rows, cache, crows, skin)
