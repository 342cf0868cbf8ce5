"""Overlap areas and chords of a pair, for the area-potential contact law (``AreaSpring``).

With a contact energy W = w(S) of the overlap area S, translating particle 2 by dx
changes S by G . dx, where G = the sum over the arcs of boundary 2 inside particle 1
of the arc's chord (b - a) rotated clockwise (the outward normal integrated along the
arc); rotating it about its centroid c2 by dtheta changes S by -(sum (m - c2) . (b - a))
dtheta, m = the chord midpoint (divergence theorem on the region between each arc and
its chord: the rotation field is divergence-free). So the force on particle 1 is
w'(S) G, on particle 2 -w'(S) G, and the moments are those of one force per arc at its
chord midpoint, i.e. of the resultant on one line of action. The kernels return that
line's point P (nearest the chord-length-weighted mean of the midpoints), G and S;
docs/engine.md ("The area law") has the derivation.

Area row (n, 6) = [touching, S, px, py, gx, gy] (``AREA_COLUMNS``): touching = S > 0
with at least two crossings; S in m^2 (per metre of thickness: the 2D area); P world;
G (m), |G| = the total chord length, G / |G| = the normal (toward particle 1). A
particle inside the other (no crossings) has S = its area and G = 0: W is constant
there, so there is no force (touching 0).

S is the sum over the arcs (both boundaries) of the arc's segment area (between arc and
chord, ``_segment``) plus the polygon of the crossings (zero for one lens); a segment is
the unit-frame sector 1/2 int p x dp (``_sector``: Fourier table prefix plus a 5-point
Gauss-Legendre partial interval, polygon prefix plus a triangle) minus the triangle
(centroid, ends), or (ab/2)(dt - sin dt) for an ellipse. Walls: the crossings of the
wall line with the outline tree (``_tree_kernels.line_crossings``), the particle's arcs
past the line and the line's pieces inside the particle.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import prange

from ._generic_kernels import (
    _MAX_CROSS,
    _one_inside,
    _pair_crossings,
    _pair_frames,
    _pair_scratch,
)
from ._packing import GL_T, GL_W
from ._regions import _PAR1, _PAR2, _fill_params, _inside_arcs, _param_point
from ._shape_layout import (
    _A,
    _AREA,
    _B,
    _EX,
    _EY,
    _HDR,
    _KIND,
    _LEN,
    _NTAB,
    _RB,
    _SEC,
    _TW,
    _VX,
    _VY,
    ELLIPSE,
    FOURIER,
    _row,
)
from ._support import _support_bound
from ._threads import chunk_bounds, use_threads
from ._tree_kernels import line_crossings, tree_scratch
from ._tree_queries import inside

AREA_COLUMNS = ("touching", "area", "px", "py", "gx", "gy")


@numba.njit(cache=True)
def _sector(sp, s):
    """1/2 int p x dp along the boundary from parameter 0 to s (unit frame), s in
    [0, 2 full) with full = one turn of the ``_regions._boundary_param`` parameter."""
    kind = sp[_KIND]
    if kind == ELLIPSE:
        return 0.5 * sp[_A] * sp[_B] * s
    n = int(sp[_NTAB])
    if kind == FOURIER:
        x = s * (n * 0.25)
        extra = 0.0
        if x >= n:
            x -= n
            extra = sp[_AREA]
        fl = np.floor(x)
        i = int(fl)
        if i >= n:  # s a hair below 4 rounding up
            i = n - 1
        t = x - i
        o = _HDR + _TW * i
        c0, c1, c2, c3 = sp[o], sp[o + 1], sp[o + 2], sp[o + 3]
        q0 = (i % (n // 4)) / (n * 0.25)  # quadrant fraction at the interval start
        h = 1.0 / (n * 0.25)
        acc = 0.0
        for g in range(5):
            tt = t * GL_T[g]
            r = c0 + tt * (c1 + tt * (c2 + tt * c3))
            f = q0 + tt * h
            acc += GL_W[g] * r * r / ((1.0 - f) * (1.0 - f) + f * f)
        return extra + sp[o + _SEC] + 0.5 * h * t * acc
    extra = 0.0
    if s >= n:
        s -= n
        extra = sp[_AREA]
    i = min(int(np.floor(s)), n - 1)
    o = _row(sp, i)
    tau = (s - i) * sp[o + _LEN]
    # 1/2 v_i x (v_i + tau e_i) = tau/2 v_i x e_i
    return (
        extra + sp[o + _SEC] + 0.5 * tau * (sp[o + _VX] * sp[o + _EY] - sp[o + _VY] * sp[o + _EX])
    )


@numba.njit(cache=True)
def _segment(sa, pa, pb):
    """Signed area enclosed by sa's boundary arc from parameter pa to pb (> pa, unwrapped)
    followed by its chord back (unit frame).

    Ellipse: (ab / 2)(dt - sin dt), with a series for small dt (no cancellation). Fourier and
    polygon: sector difference minus the triangle (centroid, p(pa), p(pb)) with the end
    points taken at the parameters, so that both terms describe the same arc.
    """
    if sa[_KIND] == ELLIPSE:
        dt = pb - pa
        if dt < 1e-2:
            d2 = dt * dt
            diff = dt * d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0 - d2 / 5040.0))
        else:
            diff = dt - np.sin(dt)
        return 0.5 * sa[_A] * sa[_B] * diff
    ax, ay = _param_point(sa, pa)
    bx, by = _param_point(sa, pb)
    return (_sector(sa, pb) - _sector(sa, pa)) - 0.5 * (ax * by - ay * bx)


@numba.njit(cache=True, inline="always")
def _add_chord(sums, ax, ay, bx, by):
    """The force's chord sums (gx, gy, sum m.u, sum |u|, sum |u| mx, sum |u| my) plus one
    chord a -> b of particle 2's boundary (or of the wall line): rot_cw(u), m . u, |u|,
    |u| m, with u = b - a and m the midpoint."""
    gx, gy, mu, total, wx, wy = sums
    ux, uy = bx - ax, by - ay
    mx, my = 0.5 * (ax + bx), 0.5 * (ay + by)
    length = np.sqrt(ux * ux + uy * uy)
    return (
        gx + uy, gy - ux, mu + (mx * ux + my * uy), total + length,
        wx + length * mx, wy + length * my,
    )  # fmt: skip


@numba.njit(cache=True)
def _body_arcs(sa, sb, fa, fb, cross, ncross, col, arcs, is2):
    """The arcs of sa's boundary inside sb: their sums (S, gx, gy, sum m.u, sum |u|,
    sum |u| mx, sum |u| my) (world-local; the chord terms only for particle 2, is2)."""
    narc = _inside_arcs(sa, sb, fa, fb, cross, ncross, col, arcs)
    size = fa[4]
    area = 0.0
    sums = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(narc):
        a, b = int(arcs[k, 0]), int(arcs[k, 1])
        ax, ay, bx, by = cross[a, 0], cross[a, 1], cross[b, 0], cross[b, 1]
        seg = size * size * _segment(sa, arcs[k, 2], arcs[k, 3])
        area += seg + 0.5 * (ax * by - ay * bx)
        if is2:
            sums = _add_chord(sums, ax, ay, bx, by)
    return (area, *sums)


@numba.njit(cache=True, inline="always")
def _resultant_point(mu, total, wx, wy, gx, gy, glen):
    """P = mbar + alpha rot_ccw(G) / |G| on the resultant's line of action (module
    docstring): mbar = (wx, wy) / total, alpha = (mu + mbar x G) / |G|."""
    mx, my = wx / total, wy / total
    alpha = (mu + (mx * gy - my * gx)) / glen
    return mx - alpha * gy / glen, my + alpha * gx / glen


@numba.njit(cache=True)
def _area_from_crossings(s1, s2, f1, f2, cross, ncross, arcs, row):
    """Area row (world-local point) of a pair with ncross >= 2 crossings in cross."""
    _fill_params(s1, s2, f1, f2, cross, ncross)
    area1 = _body_arcs(s1, s2, f1, f2, cross, ncross, _PAR1, arcs, False)[0]
    area2, gx, gy, mu, total, wx, wy = _body_arcs(s2, s1, f2, f1, cross, ncross, _PAR2, arcs, True)
    area = area1 + area2
    glen = np.sqrt(gx * gx + gy * gy)
    if not (area > 0.0 and glen > 0.0 and total > 0.0):
        return
    row[0] = 1.0
    row[1] = area
    row[2], row[3] = _resultant_point(mu, total, wx, wy, gx, gy, glen)
    row[4], row[5] = gx, gy


@numba.njit(cache=True)
def _pair_area_one(s1, s2, size1, pose1, size2, pose2, row, scratch, arcs):
    """Area row (6,) of one pair (world coordinates); PairScratch and arcs scratch given."""
    for k in range(6):
        row[k] = 0.0
    go, c1, n1, c2, n2, x2, y2, dist = _pair_frames(s1, s2, pose1, pose2, size1, size2)
    if not go or dist == 0.0:  # apart; coincident centroids: no defined force (G = 0)
        return
    f1 = np.array([0.0, 0.0, c1, n1, size1])
    f2 = np.array([x2, y2, c2, n2, size2])
    ncross = _pair_crossings(s1, s2, f1, f2, scratch)
    if ncross >= 2:
        _area_from_crossings(s1, s2, f1, f2, scratch.cross, ncross, arcs, row)
        row[2] += pose1[0]
        row[3] += pose1[1]
    elif ncross == 0:
        inside12, inside21 = _one_inside(s1, s2, f1, f2)
        if inside12 or inside21:  # containment: S = the inner area, constant, no force
            row[1] = (size1 * size1 * s1[_AREA]) if inside12 else (size2 * size2 * s2[_AREA])


@numba.njit(cache=True)
def _pair_area_rows(s1, s2, size1, pose1, size2, pose2, out, start, stop):
    """Rows start..stop-1 of a pair batch on the calling thread."""
    scratch = _pair_scratch()
    arcs = np.empty((scratch.cross.shape[0], 4))
    for i in range(start, stop):
        _pair_area_one(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], scratch, arcs)


@numba.njit(cache=True, parallel=True)
def _pair_area_parallel(s1, s2, size1, pose1, size2, pose2, out, bounds):
    for c in prange(len(bounds) - 1):
        _pair_area_rows(s1, s2, size1, pose1, size2, pose2, out, bounds[c], bounds[c + 1])


def pair_area(data1, data2, size1, pose1, size2, pose2, out) -> None:
    """Area rows of n pairs into out (n, 6) (``AREA_COLUMNS``); data from pack_shape,
    size (n,), pose (n, 3) float64 contiguous."""
    n = len(size1)
    if n == 0:
        return
    if use_threads(n):
        _pair_area_parallel(data1, data2, size1, pose1, size2, pose2, out, chunk_bounds(n))
    else:
        _pair_area_rows(data1, data2, size1, pose1, size2, pose2, out, 0, n)


# ---------------------------------------------------------------------- walls
@numba.njit(cache=True)
def _sort_by(values, n, order):
    """order[:n] = indices 0..n-1 sorted by values (insertion sort; n is small)."""
    for k in range(n):
        j = k
        while j > 0 and values[order[j - 1]] > values[k]:
            order[j] = order[j - 1]
            j -= 1
        order[j] = k


@numba.njit(cache=True)
def _wall_area_one(sp, size, pose, alpha, d_o, row, cross, key, order, stack):
    """Area row (6,) of a particle and the wall line x sin(alpha) - y cos(alpha) = d_o,
    the wall on the side away from the particle's centroid, in the particle's unit frame:
    the line's crossings with the outline tree (``_tree_kernels.line_crossings``); the
    particle's arcs past the line and the line's pieces inside the particle bound the
    overlap (the pieces run along rot_ccw(n), n toward the particle: the half-plane's
    anticlockwise boundary). cross (m, 3), key (m,), order (m,) int64, stack: scratch."""
    for k in range(6):
        row[k] = 0.0
    wx, wy = np.sin(alpha), -np.cos(alpha)
    fc = pose[0] * wx + pose[1] * wy - d_o
    if abs(fc) >= size * sp[_RB]:
        return
    side = 1.0 if fc >= 0.0 else -1.0
    cs, sn = np.cos(pose[2]), np.sin(pose[2])
    # n toward the particle, in the unit frame; the line is q . n = -|fc| / size
    nx, ny = side * (cs * wx + sn * wy), side * (-sn * wx + cs * wy)
    if _support_bound(sp, -nx, -ny) * size <= abs(fc):
        return
    dl = -abs(fc) / size
    n = line_crossings(sp, nx, ny, dl, cross, stack)
    if n < 2:
        return  # apart, or tangent (the centroid is never past the line)
    area = gx = gy = mu = total = wx_ = wy_ = 0.0
    for k in range(n):
        key[k] = cross[k, 2]
    _sort_by(key, n, order)
    kind = sp[_KIND]
    full = 4.0 if kind == FOURIER else (2.0 * np.pi if kind == ELLIPSE else sp[_NTAB])
    for k in range(n):  # the particle's arcs past the line
        i, j = order[k], order[(k + 1) % n]
        pa, pb = cross[i, 2], cross[j, 2]
        if k + 1 == n:
            pb += full
        mx, my = _param_point(sp, 0.5 * (pa + pb))
        if nx * mx + ny * my - dl >= 0.0:
            continue
        ax, ay, bx, by = cross[i, 0], cross[i, 1], cross[j, 0], cross[j, 1]
        area += _segment(sp, pa, pb) + 0.5 * (ax * by - ay * bx)
    tx, ty = -ny, nx
    for k in range(n):
        key[k] = cross[k, 0] * tx + cross[k, 1] * ty
    _sort_by(key, n, order)
    for k in range(n - 1):  # the line's pieces inside the particle
        i, j = order[k], order[k + 1]
        ax, ay, bx, by = cross[i, 0], cross[i, 1], cross[j, 0], cross[j, 1]
        if not inside(sp, 0.5 * (ax + bx), 0.5 * (ay + by)):
            continue
        area += 0.5 * (ax * by - ay * bx)
        gx, gy, mu, total, wx_, wy_ = _add_chord((gx, gy, mu, total, wx_, wy_), ax, ay, bx, by)
    glen = np.sqrt(gx * gx + gy * gy)
    if not (area > 0.0 and glen > 0.0):
        return
    px, py = _resultant_point(mu, total, wx_, wy_, gx, gy, glen)
    row[0] = 1.0
    row[1] = size * size * area
    row[2] = pose[0] + size * (cs * px - sn * py)
    row[3] = pose[1] + size * (sn * px + cs * py)
    row[4] = size * (cs * gx - sn * gy)
    row[5] = size * (sn * gx + cs * gy)


@numba.njit(cache=True)
def _wall_area_rows(sp, size, pose, wall, out, start, stop):
    m = 2 * _MAX_CROSS
    cross, key, order = np.empty((m, 3)), np.empty(m), np.empty(m, np.int64)
    stack, _ = tree_scratch()
    for i in range(start, stop):
        _wall_area_one(sp, size[i], pose[i], wall[i, 0], wall[i, 1], out[i], cross, key, order,
                       stack)  # fmt: skip


@numba.njit(cache=True, parallel=True)
def _wall_area_parallel(sp, size, pose, wall, out, bounds):
    for c in prange(len(bounds) - 1):
        _wall_area_rows(sp, size, pose, wall, out, bounds[c], bounds[c + 1])


def wall_area(data, size, pose, wall, out) -> None:
    """Area rows of n particle-wall cases into out (n, 6); wall (n, 2) = [alpha, d_o]."""
    n = len(size)
    if n == 0:
        return
    if use_threads(n):
        _wall_area_parallel(data, size, pose, wall, out, chunk_bounds(n))
    else:
        _wall_area_rows(data, size, pose, wall, out, 0, n)
