"""numba kernels around the NetDEM nets: world pairs in, scaled net inputs out, and back.

``pp_prepare`` / ``pw_prepare`` move each world case to the standardized frame
(``geometry.frame``), classify it (0 = apart beyond the bounding circles,
1 = evaluate the nets, 2 = outside the trained ranges: exact fallback,
3 = touching by the centre-line rule, regressors only; a model with the
centre-line inputs also calls apart the pairs its hull gap separates) and
write the mapminmax-scaled net inputs (``features.pp_model_inputs`` /
``pw_inputs``) for class 1 and 3 rows. ``pp_finish`` / ``pw_finish`` un-scale
the regressors' outputs of the touching rows and write them, back in world
coordinates, into the kernel-layout (n, 6) array of records.py. Same arithmetic as the numpy
reference path (``frame.py`` + ``features.py``), one pass, no temporaries.
``pw_table_contacts`` resolves walls from a support table instead of nets
(``wall_table``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

APART, EVALUATE, FALLBACK, TOUCHING = 0, 1, 2, 3
_TWO_PI = 2.0 * math.pi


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
def pp_prepare(s1, p1, s2, p2, k, rel_max, r_lower, r_upper, lo, gain, tol, tables, x, code):
    """Standard-frame pp inputs of n world pairs.

    s1, s2 (n,) sizes (m); p1, p2 (n, 3) poses; k rotation symmetry order;
    rel_max trained size-ratio bound; r_lower, r_upper (2,) = (c0, c1) of
    c0 + c1 rel (object sizes); lo, gain (n_in,) input scaler; tol relative
    slack on the ranges; tables the (2, m + 1) features.centre_line_tables when
    the model takes the gap inputs (x has 7 columns), else (0, m). Writes x
    (n, n_in) float32 scaled inputs and code (n,) int8 (APART / EVALUATE /
    FALLBACK / TOUCHING where the radial gap is negative; APART where the hull
    gap is positive).
    """
    use_gaps = tables.shape[0] > 0
    m = tables.shape[1] - 1
    for i in range(len(s1)):
        if s2[i] < s1[i]:  # the smaller particle is the object
            os, ox, oy, oa = s2[i], p2[i, 0], p2[i, 1], p2[i, 2]
            cs, cx, cy, ca = s1[i], p1[i, 0], p1[i, 1], p1[i, 2]
        else:
            os, ox, oy, oa = s1[i], p1[i, 0], p1[i, 1], p1[i, 2]
            cs, cx, cy, ca = s2[i], p2[i, 0], p2[i, 1], p2[i, 2]
        dx, dy = cx - ox, cy - oy
        rel = cs / os
        dist = math.hypot(dx, dy) / os  # the frame's rotation keeps distances: no trig yet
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
            radial_gap = dist - _lookup(tables, 0, j1, f1) - rel * _lookup(tables, 0, j2, f2)
            _scale_into(x, i, 5, radial_gap, lo, gain)
            _scale_into(x, i, 6, hull_gap, lo, gain)
            code[i] = TOUCHING if radial_gap < 0.0 else EVALUATE
        c, s = math.cos(oa), math.sin(oa)
        xs = (c * dx + s * dy) / os
        ys = (-s * dx + c * dy) / os
        theta = k * (ca - oa)  # cos, sin are 2 pi periodic: no reduction to [0, 2 pi)
        _scale_into(x, i, 0, rel, lo, gain)
        _scale_into(x, i, 1, xs, lo, gain)
        _scale_into(x, i, 2, ys, lo, gain)
        _scale_into(x, i, 3, math.cos(theta), lo, gain)
        _scale_into(x, i, 4, math.sin(theta), lo, gain)


@numba.njit(cache=True, nogil=True, fastmath=True)
def pp_finish(s1, p1, s2, p2, rows, y, out_lo, out_half_span, chord_rule, out):
    """Write the touching pairs ``rows`` (m,) from scaled regressor outputs y (m, 5).

    y columns [px, py, overlap, nx, ny] in the standardized frame, un-scaled by
    (y + 1) out_half_span + out_lo; chord_rule re-signs n so that n . M <= 0
    (legacy "chord" models). The normal is normalized, a negative overlap
    clipped to 0; the record's normal points toward world particle 1.
    """
    for j in range(len(rows)):
        i = rows[j]
        f = np.empty(5)
        for c in range(5):
            f[c] = (y[j, c] + 1.0) * out_half_span[c] + out_lo[c]
        nx, ny = f[3], f[4]
        if chord_rule and nx * f[0] + ny * f[1] > 0.0:
            nx, ny = -nx, -ny
        norm = math.hypot(nx, ny)
        nx, ny = nx / norm, ny / norm
        swapped = s2[i] < s1[i]
        if swapped:
            os, ox, oy, oa = s2[i], p2[i, 0], p2[i, 1], p2[i, 2]
            nx, ny = -nx, -ny
        else:
            os, ox, oy, oa = s1[i], p1[i, 0], p1[i, 1], p1[i, 2]
        c, s = math.cos(oa), math.sin(oa)
        out[i, 0] = 1.0
        out[i, 1] = max(f[2], 0.0) * os
        out[i, 2] = ox + (c * f[0] - s * f[1]) * os
        out[i, 3] = oy + (s * f[0] + c * f[1]) * os
        out[i, 4] = c * nx - s * ny
        out[i, 5] = s * nx + c * ny


@numba.njit(cache=True, inline="always")
def _wall_local(s, p, wall, i):
    """(alpha_rel in [0, pi), d_rel) of case i in the particle's standardized frame."""
    al, do = wall[i, 0], wall[i, 1]
    d = (do - (p[i, 0] * math.sin(al) - p[i, 1] * math.cos(al))) / s[i]
    rel = (al - p[i, 2]) % _TWO_PI
    if rel >= math.pi:  # w(rel - pi) = -w(rel)
        return rel - math.pi, -d
    return rel, d


@numba.njit(cache=True, nogil=True, fastmath=True)
def pw_prepare(s, p, wall, d_lower, d_upper, lo, gain, tol, x, code):
    """Standard-frame pw inputs [cos phi, sin phi, |d|] of n particle-wall cases.

    s (n,) sizes (m), p (n, 3) poses, wall (n, 2) = (alpha, d_o); d_lower,
    d_upper trained distance range (object sizes). Writes x (n, 3) float32
    and code (n,) int8 as pp_prepare.
    """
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
        _scale_into(x, i, 0, sign * math.sin(a), lo, gain)
        _scale_into(x, i, 1, -sign * math.cos(a), lo, gain)
        _scale_into(x, i, 2, dist, lo, gain)


@numba.njit(cache=True, nogil=True, fastmath=True)
def pw_finish(s, p, wall, rows, y, out_lo, out_half_span, out):
    """Write the touching cases ``rows`` from scaled outputs y (m, 3) = [px, py, overlap].

    The normal is exact: from the wall's foot point toward the particle.
    """
    for j in range(len(rows)):
        i = rows[j]
        a, d = _wall_local(s, p, wall, i)
        px = (y[j, 0] + 1.0) * out_half_span[0] + out_lo[0]
        py = (y[j, 1] + 1.0) * out_half_span[1] + out_lo[1]
        ov = (y[j, 2] + 1.0) * out_half_span[2] + out_lo[2]
        sign = -1.0 if d > 0.0 else (1.0 if d < 0.0 else 0.0)
        nx, ny = sign * math.sin(a), -sign * math.cos(a)
        c, sn = math.cos(p[i, 2]), math.sin(p[i, 2])
        out[i, 0] = 1.0
        out[i, 1] = max(ov, 0.0) * s[i]
        out[i, 2] = p[i, 0] + (c * px - sn * py) * s[i]
        out[i, 3] = p[i, 1] + (sn * px + c * py) * s[i]
        out[i, 4] = c * nx - sn * ny
        out[i, 5] = sn * nx + c * ny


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
        ux, uy = sign * math.sin(a), -sign * math.cos(a)
        t = 0.5 * (1.0 + dist / h)
        px, py = t * _lookup(table, 1, j, f), t * _lookup(table, 2, j, f)
        c, sn = math.cos(p[i, 2]), math.sin(p[i, 2])
        out[i, 0] = 1.0
        out[i, 1] = (h - dist) * s[i]
        out[i, 2] = p[i, 0] + (c * px - sn * py) * s[i]
        out[i, 3] = p[i, 1] + (sn * px + c * py) * s[i]
        out[i, 4] = -(c * ux - sn * uy)
        out[i, 5] = -(sn * ux + c * uy)
