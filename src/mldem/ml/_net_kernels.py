"""numba kernels around the NetDEM nets: world pairs in, scaled net inputs out, and back.

``pp_prepare`` / ``pw_prepare`` move each world case to the standardized frame
(``geometry.frame``), classify it (0 = apart beyond the bounding circles,
1 = evaluate the nets, 2 = outside the trained ranges: exact fallback,
3 = touching by the centre-line rule, regressors only; a model with the
centre-line inputs also calls apart the pairs its hull gap separates) and
write the mapminmax-scaled net inputs (``features.pp_model_inputs`` /
``pw_inputs``) for class 1 and 3 rows. ``pp_finish`` / ``pw_finish`` un-scale
the regressors' outputs of the touching rows and write them, back in world
coordinates, into the kernel-layout (n, 6) array of records.py; a row whose
outputs are NaN or infinite becomes INVALID (5), left to exact geometry. Same
arithmetic as the numpy reference path (``frame.py`` + ``features.py``), one pass, no temporaries.
``pw_table_contacts`` resolves walls from a support table instead of nets
(``wall_table``); ``hull_test`` (GJK on the support table) and
``outlines_cross`` (outline probes) are the exact rules of ``hull_rule``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from ..geometry._sincos import sincos

APART, EVALUATE, FALLBACK, TOUCHING = 0, 1, 2, 3
INVALID = 5  # the nets gave NaN or infinity: exact fallback, counted apart
_TWO_PI = 2.0 * math.pi
# pp_finish / pw_finish: numba's fastmath=True less nnan and ninf, under which LLVM
# would fold their tests for NaN and infinity away (same arithmetic on finite values);
# the tests are abs(v) < inf: math.isfinite is v - v == 0, which reassoc folds too
_FINISH_FLAGS = {"nsz", "arcp", "contract", "afn", "reassoc"}


class PairFrame(NamedTuple):
    """The pp standardized frame and trained ranges of a model (object sizes)."""

    symmetry: float  # rotation symmetry order k of the theta inputs
    rel_max: float  # trained bound of the size ratio cue / object
    r_lower: np.ndarray  # (2,) = (c0, c1): closest trained centroids c0 + c1 rel
    r_upper: np.ndarray  # (2,): farthest, beyond which the bounding circles are apart
    tol: float  # relative slack on the ranges


class WallFrame(NamedTuple):
    """The pw trained distance range (object sizes) and its relative slack."""

    d_lower: float
    d_upper: float
    tol: float


class InputScaler(NamedTuple):
    """mapminmax of the net inputs: (value - lo) gain - 1, lo and gain (n_in,)."""

    lo: np.ndarray
    gain: np.ndarray


class OutputScaler(NamedTuple):
    """Inverse mapminmax of the regressors' outputs by feature column (n_out,):
    (y + 1) half_span + lo."""

    lo: np.ndarray
    half_span: np.ndarray


class CentreLineRules(NamedTuple):
    """Tables of the centre-line inputs and rules (``features``, ``hull_rule``).

    ``tables`` (2, m + 1) features.centre_line_tables when the model takes the gap
    inputs (x has 7 columns), else (0, m); ``hull`` the (3, m' + 1) support table of
    the hull rule (else (0, m')), ``hull_tol`` its tolerance per unit size,
    ``convex`` whether the template is; ``probes`` (k, 3) the outline probes of a
    non-convex template's hull rule (else (0, 3)), ``probe_tol`` their margin per
    unit size.
    """

    tables: np.ndarray
    hull: np.ndarray
    hull_tol: float
    convex: bool
    probes: np.ndarray
    probe_tol: float


@numba.njit(cache=True, inline="always")
def _scale_into(x, row, col, value, lo, gain):
    """mapminmax of one input: (value - lo) gain - 1, or 0 for a constant column."""
    x[row, col] = (value - lo[col]) * gain[col] - 1.0 if gain[col] > 0.0 else 0.0


@numba.njit(cache=True, inline="always")
def _table_position(n, phi):
    """(index, fraction) of angle phi in a periodic table of n intervals over [0, 2 pi]."""
    turns = phi * (1.0 / _TWO_PI)
    u = (turns - math.floor(turns)) * n  # floor, not %: 20x cheaper here
    i = min(int(u), n - 1)
    return i, u - i


@numba.njit(cache=True, inline="always")
def _lookup(tables, row, i, f):
    """features.periodic_lookup of one table row at position (i, f)."""
    return tables[row, i] + f * (tables[row, i + 1] - tables[row, i])


@numba.njit(cache=True, nogil=True, fastmath=True)
def pp_prepare(s1, p1, s2, p2, frame, scaler, rules, x, code):
    """Standard-frame pp inputs of n world pairs.

    s1, s2 (n,) sizes (m); p1, p2 (n, 3) poses; frame a :class:`PairFrame`,
    scaler the :class:`InputScaler`, rules the :class:`CentreLineRules` (empty
    tables: the paper's inputs). Writes x (n, n_in) float32 scaled inputs and
    code (n,) int8 (APART / EVALUATE / FALLBACK / TOUCHING where the radial gap
    is negative; APART where the hull gap is positive; with the hull rule,
    APART where the hulls are disjoint and TOUCHING where they overlap, for a
    non-convex template only where an outline probe is inside the other
    particle: :func:`outlines_cross`).
    """
    k, rel_max, r_lower, r_upper, tol = frame
    lo, gain = scaler
    tables, hull, hull_tol, convex, probes, probe_tol = rules
    use_gaps = tables.shape[0] > 0
    use_hull = hull.shape[0] > 0
    m = tables.shape[1] - 1
    for i in range(len(s1)):
        swap = s2[i] < s1[i]  # the smaller particle is the object; selects, not branches
        os = s2[i] if swap else s1[i]
        cs = s1[i] if swap else s2[i]
        ox = p2[i, 0] if swap else p1[i, 0]
        oy = p2[i, 1] if swap else p1[i, 1]
        oa = p2[i, 2] if swap else p1[i, 2]
        cx = p1[i, 0] if swap else p2[i, 0]
        cy = p1[i, 1] if swap else p2[i, 1]
        ca = p1[i, 2] if swap else p2[i, 2]
        dx, dy = cx - ox, cy - oy
        inv_os = 1.0 / os
        rel = cs * inv_os
        dist = math.sqrt(dx * dx + dy * dy) * inv_os  # the frame's rotation keeps distances
        if rel > rel_max * (1.0 + tol) or dist < (r_lower[0] + r_lower[1] * rel) * (1.0 - tol):
            code[i] = FALLBACK
            continue
        if dist > r_upper[0] + r_upper[1] * rel:
            code[i] = APART
            continue
        code[i] = EVALUATE
        if use_gaps:
            phi = math.atan2(dy, dx) - oa  # polar angle of the cue in the object's frame
            j1, f1 = _table_position(m, phi)
            j2, f2 = _table_position(m, phi + math.pi - (ca - oa))
            hull_gap = dist - _lookup(tables, 1, j1, f1) - rel * _lookup(tables, 1, j2, f2)
            if hull_gap > 0.0:
                code[i] = APART
                continue
        s, c = sincos(oa)
        xs = (c * dx + s * dy) * inv_os
        ys = (-s * dx + c * dy) * inv_os
        if use_gaps:
            radial_gap = dist - _lookup(tables, 0, j1, f1) - rel * _lookup(tables, 0, j2, f2)
            _scale_into(x, i, 5, radial_gap, lo, gain)
            _scale_into(x, i, 6, hull_gap, lo, gain)
            if radial_gap < 0.0:
                code[i] = TOUCHING
            elif use_hull:
                hulls = hull_test(hull, xs, ys, dist, phi, rel, ca - oa, hull_tol * (1.0 + rel))
                if hulls == HULLS_APART:
                    code[i] = APART
                    continue
                if hulls == HULLS_OVERLAP and (
                    convex
                    or outlines_cross(
                        tables, xs, ys, dist, phi, rel, ca - oa, probes, probe_tol * (1.0 + rel)
                    )
                ):
                    code[i] = TOUCHING
        theta = k * (ca - oa)  # cos, sin are 2 pi periodic: no reduction to [0, 2 pi)
        _scale_into(x, i, 0, rel, lo, gain)
        _scale_into(x, i, 1, xs, lo, gain)
        _scale_into(x, i, 2, ys, lo, gain)
        sin_theta, cos_theta = sincos(theta)
        _scale_into(x, i, 3, cos_theta, lo, gain)
        _scale_into(x, i, 4, sin_theta, lo, gain)


@numba.njit(cache=True, nogil=True, fastmath=_FINISH_FLAGS)
def pp_finish(s1, p1, s2, p2, rows, y, scaler, chord_rule, code, out):
    """Write the touching pairs ``rows`` (m,) from scaled regressor outputs y (m, 5);
    returns the number of rows left INVALID.

    y columns [px, py, overlap, nx, ny] in the standardized frame, un-scaled by
    the :class:`OutputScaler`; chord_rule re-signs n so that n . M <= 0
    (legacy "chord" models). The normal is normalized, a negative overlap
    clipped to 0; the record's normal points toward world particle 1. A row whose
    un-scaled outputs are not finite, or whose normal is zero, is not written: its
    code becomes INVALID (the caller resolves it exactly).
    """
    out_lo, out_half_span = scaler
    f = np.empty(5)
    invalid = 0
    for j in range(len(rows)):
        i = rows[j]
        for c in range(5):
            f[c] = (y[j, c] + 1.0) * out_half_span[c] + out_lo[c]
        nx, ny = f[3], f[4]
        if chord_rule and nx * f[0] + ny * f[1] > 0.0:
            nx, ny = -nx, -ny
        norm = math.hypot(nx, ny)  # NaN or inf if f[3] or f[4] is
        finite = abs(f[0]) < math.inf and abs(f[1]) < math.inf and abs(f[2]) < math.inf
        if not (finite and 0.0 < norm < math.inf):
            code[i] = INVALID
            invalid += 1
            continue
        nx, ny = nx / norm, ny / norm
        swapped = s2[i] < s1[i]
        if swapped:
            os, ox, oy, oa = s2[i], p2[i, 0], p2[i, 1], p2[i, 2]
            nx, ny = -nx, -ny
        else:
            os, ox, oy, oa = s1[i], p1[i, 0], p1[i, 1], p1[i, 2]
        s, c = sincos(oa)
        out[i, 0] = 1.0
        out[i, 1] = max(f[2], 0.0) * os
        out[i, 2] = ox + (c * f[0] - s * f[1]) * os
        out[i, 3] = oy + (s * f[0] + c * f[1]) * os
        out[i, 4] = c * nx - s * ny
        out[i, 5] = s * nx + c * ny
    return invalid


@numba.njit(cache=True, inline="always")
def _wall_local(s, p, wall, i):
    """(alpha_rel in [0, pi), d_rel) of case i in the particle's standardized frame."""
    al, do = wall[i, 0], wall[i, 1]
    sin_al, cos_al = sincos(al)
    d = (do - (p[i, 0] * sin_al - p[i, 1] * cos_al)) / s[i]
    rel = (al - p[i, 2]) % _TWO_PI
    if rel >= math.pi:  # w(rel - pi) = -w(rel)
        return rel - math.pi, -d
    return rel, d


@numba.njit(cache=True, nogil=True, fastmath=True)
def pw_prepare(s, p, wall, frame, scaler, x, code):
    """Standard-frame pw inputs [cos phi, sin phi, |d|] of n particle-wall cases.

    s (n,) sizes (m), p (n, 3) poses, wall (n, 2) = (alpha, d_o); frame a
    :class:`WallFrame`, scaler the :class:`InputScaler`. Writes x (n, 3) float32
    and code (n,) int8 as pp_prepare.
    """
    d_lower, d_upper, tol = frame
    lo, gain = scaler
    for i in range(len(s)):
        a, d = _wall_local(s, p, wall, i)
        dist = abs(d)
        if dist < d_lower * (1.0 - tol):
            code[i] = FALLBACK
            continue
        if dist > d_upper:
            code[i] = APART
            continue
        code[i] = EVALUATE
        sign = 1.0 if d >= 0.0 else -1.0
        sin_a, cos_a = sincos(a)
        _scale_into(x, i, 0, sign * sin_a, lo, gain)
        _scale_into(x, i, 1, -sign * cos_a, lo, gain)
        _scale_into(x, i, 2, dist, lo, gain)


@numba.njit(cache=True, nogil=True, fastmath=_FINISH_FLAGS)
def pw_finish(s, p, wall, rows, y, scaler, code, out):
    """Write the touching cases ``rows`` from scaled outputs y (m, 3) = [px, py, overlap],
    un-scaled by the :class:`OutputScaler`; returns the number of rows left INVALID
    (non-finite outputs, as pp_finish).

    The normal is exact: from the wall's foot point toward the particle.
    """
    out_lo, out_half_span = scaler
    invalid = 0
    for j in range(len(rows)):
        i = rows[j]
        a, d = _wall_local(s, p, wall, i)
        px = (y[j, 0] + 1.0) * out_half_span[0] + out_lo[0]
        py = (y[j, 1] + 1.0) * out_half_span[1] + out_lo[1]
        ov = (y[j, 2] + 1.0) * out_half_span[2] + out_lo[2]
        if not (abs(px) < math.inf and abs(py) < math.inf and abs(ov) < math.inf):
            code[i] = INVALID
            invalid += 1
            continue
        sign = -1.0 if d > 0.0 else (1.0 if d < 0.0 else 0.0)
        sin_a, cos_a = sincos(a)
        nx, ny = sign * sin_a, -sign * cos_a
        sn, c = sincos(p[i, 2])
        out[i, 0] = 1.0
        out[i, 1] = max(ov, 0.0) * s[i]
        out[i, 2] = p[i, 0] + (c * px - sn * py) * s[i]
        out[i, 3] = p[i, 1] + (sn * px + c * py) * s[i]
        out[i, 4] = c * nx - sn * ny
        out[i, 5] = sn * nx + c * ny
    return invalid


@numba.njit(cache=True, nogil=True, fastmath=True)
def pw_table_contacts(s, p, wall, table, out):
    """Particle-wall records of n cases from a support table, no nets (``wall_table``).

    s (n,) sizes (m), p (n, 3) poses, wall (n, 2) = (alpha, d_o); table (3, m + 1)
    [h, A_x, A_y] of wall_table.support_table. Writes out (n, 6) in the layout of
    records.py; the particle's side is its centroid's (the + side on the line).
    """
    m = table.shape[1] - 1
    for i in range(len(s)):
        a, d = _wall_local(s, p, wall, i)
        for c in range(6):
            out[i, c] = 0.0
        sign = 1.0 if d > 0.0 else -1.0  # the wall's side, seen from the centroid
        dist = abs(d)
        j, f = _table_position(m, a - sign * (0.5 * math.pi))  # foot direction sign w(a)
        h = _lookup(table, 0, j, f)
        if h <= dist:
            continue
        sin_a, cos_a = sincos(a)
        ux, uy = sign * sin_a, -sign * cos_a
        t = 0.5 * (1.0 + dist / h)
        px, py = t * _lookup(table, 1, j, f), t * _lookup(table, 2, j, f)
        sn, c = sincos(p[i, 2])
        out[i, 0] = 1.0
        out[i, 1] = (h - dist) * s[i]
        out[i, 2] = p[i, 0] + (c * px - sn * py) * s[i]
        out[i, 3] = p[i, 1] + (sn * px + c * py) * s[i]
        out[i, 4] = -(c * ux - sn * uy)
        out[i, 5] = -(sn * ux + c * uy)


HULLS_OVERLAP, HULLS_UNDECIDED, HULLS_APART = -1, 0, 1
_HULL_ITERATIONS = 24


@numba.njit(cache=True, inline="always")
def _difference_support(sup, m, psi, ux, uy, cx, cy, rel, theta, ct, st):
    """Support of D = hull(object) - hull(cue) in unit direction (ux, uy) of the object
    frame, at polar angle psi, from the support table ``sup`` (wall_table.support_table):
    a point of D (px, py) and h_D(u) from the tables' h row (an upper bound up to the
    tolerance of :func:`hull_test`)."""
    j1, f1 = _table_position(m, psi)
    j2, f2 = _table_position(m, psi + math.pi - theta)  # the cue's support toward -u
    bx, by = _lookup(sup, 1, j2, f2), _lookup(sup, 2, j2, f2)
    px = _lookup(sup, 1, j1, f1) - cx - rel * (ct * bx - st * by)
    py = _lookup(sup, 2, j1, f1) - cy - rel * (st * bx + ct * by)
    h = _lookup(sup, 0, j1, f1) + rel * _lookup(sup, 0, j2, f2) - (cx * ux + cy * uy)
    return px, py, h


@numba.njit(cache=True, inline="always")
def _normal_toward(ex, ey, qx, qy):
    """A normal of the edge (ex, ey) on the side of the vector (qx, qy)."""
    if -ey * qx + ex * qy >= 0.0:
        return -ey, ex
    return ey, -ex


@numba.njit(cache=True, fastmath=True)
def hull_test(sup, cx, cy, dist, phi, rel, theta, tol):
    """Do the convex hulls of the object (unit size, at the origin, zero rotation) and
    the cue (size rel, centroid (cx, cy) at distance dist and polar angle phi, rotation
    theta) overlap?

    GJK on their Minkowski difference D, which holds the origin iff they do. Returns
    HULLS_APART when some direction u has h_D(u) < -tol (a separating axis; tol
    covers the table's interpolation, see :func:`hull_tol`), HULLS_OVERLAP when a
    triangle of table support points of D holds the origin (interpolated support
    points lie in the hulls, so the triangle lies in D), else HULLS_UNDECIDED (the
    hulls within about tol of touching, or no decision in _HULL_ITERATIONS steps).
    """
    m = sup.shape[1] - 1
    st, ct = sincos(theta)
    if dist == 0.0:
        return HULLS_OVERLAP  # both centroids, inside both hulls, coincide
    ux, uy = cx / dist, cy / dist
    ax, ay, h = _difference_support(sup, m, phi, ux, uy, cx, cy, rel, theta, ct, st)
    if h < -tol:
        return HULLS_APART
    bx, by = 0.0, 0.0
    count = 1  # simplex: a (newest), b
    vx, vy = -ax, -ay  # toward the origin
    for _ in range(_HULL_ITERATIONS):
        n = math.sqrt(vx * vx + vy * vy)
        if n == 0.0:
            return HULLS_UNDECIDED  # the origin on the simplex: on D's boundary or inside
        ux, uy = vx / n, vy / n
        psi = math.atan2(uy, ux)
        px, py, h = _difference_support(sup, m, psi, ux, uy, cx, cy, rel, theta, ct, st)
        if h < -tol:
            return HULLS_APART
        reach = px * ux + py * uy
        if reach < 0.0 or reach - (ax * ux + ay * uy) <= 1e-12:
            return HULLS_UNDECIDED  # the origin within tol of D, or no progress toward it
        if count == 1:
            vx, vy = _normal_toward(ax - px, ay - py, -px, -py)
            bx, by, ax, ay, count = ax, ay, px, py, 2
            continue
        # triangle p (newest), a, b: is the origin beyond edge p-a or edge p-b?
        wx, wy = _normal_toward(ax - px, ay - py, px - bx, py - by)  # away from b
        if -(wx * px + wy * py) > 0.0:
            bx, by, ax, ay, vx, vy = ax, ay, px, py, wx, wy
            continue
        wx, wy = _normal_toward(bx - px, by - py, px - ax, py - ay)  # away from a
        if -(wx * px + wy * py) > 0.0:
            ax, ay, vx, vy = px, py, wx, wy
            continue
        return HULLS_OVERLAP
    return HULLS_UNDECIDED


@numba.njit(cache=True)
def hull_tests(sup, rel, x, y, theta, tol, out):
    """:func:`hull_test` of n cues (rel, x, y, theta (n,)) into out (n,) int8."""
    for i in range(len(rel)):
        dist, phi = math.hypot(x[i], y[i]), math.atan2(y[i], x[i])
        out[i] = hull_test(sup, x[i], y[i], dist, phi, rel[i], theta[i], tol * (1.0 + rel[i]))


_PROBE_SPAN, _PROBE_COUNT = 0.5, 8  # outline probes: polar offsets (rad) around the centre line
_offsets = np.array(sorted(np.linspace(-_PROBE_SPAN, _PROBE_SPAN, _PROBE_COUNT), key=abs))
PROBES = np.column_stack([_offsets, np.cos(_offsets), np.sin(_offsets)])  # nearest first


@numba.njit(cache=True, inline="always")
def _inside_star(tables, m, qx, qy, scale, rot, margin):
    """Is q (relative to a particle's centroid) inside that star-shaped particle of size
    ``scale`` and rotation ``rot``, by more than ``margin``? (tables row 0: r.)"""
    j, f = _table_position(m, math.atan2(qy, qx) - rot)
    return math.sqrt(qx * qx + qy * qy) < scale * _lookup(tables, 0, j, f) - margin


@numba.njit(cache=True, fastmath=True)
def outlines_cross(tables, xs, ys, dist, phi, rel, theta, probes, margin):
    """Does a boundary point of the object (at polar angle phi + offset, phi that of the
    cue centroid (xs, ys), at distance dist) lie inside the cue, or one of the cue (at
    phi + pi + offset seen from it) inside the object? Then the outlines cross: the
    pair touches. Star-shaped templates, ``tables`` of features.centre_line_tables,
    ``probes`` (k, 3) [offset, cos, sin] (PROBES); ``margin`` (object sizes) covers the
    interpolation of r for both points."""
    m = tables.shape[1] - 1
    ux, uy = xs / dist, ys / dist
    for p in range(len(probes)):
        off, co, so = probes[p, 0], probes[p, 1], probes[p, 2]
        vx, vy = ux * co - uy * so, uy * co + ux * so  # u turned by off
        j, f = _table_position(m, phi + off)
        r = _lookup(tables, 0, j, f)
        if _inside_star(tables, m, r * vx - xs, r * vy - ys, rel, theta, margin):
            return True
        j, f = _table_position(m, phi + math.pi + off - theta)
        r = rel * _lookup(tables, 0, j, f)
        if _inside_star(tables, m, xs - r * vx, ys - r * vy, 1.0, 0.0, margin):
            return True
    return False


@numba.njit(cache=True)
def outlines_cross_all(tables, rel, x, y, theta, probes, tol, out):
    """:func:`outlines_cross` of n cues into out (n,) bool, margin tol (1 + rel)."""
    for i in range(len(rel)):
        dist, phi = math.hypot(x[i], y[i]), math.atan2(y[i], x[i])
        margin = tol * (1.0 + rel[i])
        out[i] = outlines_cross(tables, x[i], y[i], dist, phi, rel[i], theta[i], probes, margin)
