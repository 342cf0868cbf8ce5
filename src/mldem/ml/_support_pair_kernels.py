"""Particle-particle contacts of a convex template from its support function (numba).

For convex particles 1 and 2 (sizes s1, s2, rotations a1, a2, centroids O1, O2)
particle 2 touches particle 1 iff c = O2 - O1 lies in the Minkowski sum
C = P1 + (-P2), whose support function is separable:

    H(u(phi)) = s1 h(phi - a1) + s2 h(phi + pi - a2),

h the unit template's support function, u(phi) = (cos phi, sin phi). The signed
distance of c to the boundary of C (> 0: the gap, < 0: minus the penetration
depth) is, for a convex C, inside and outside alike,

    sd = max_phi g(phi),   g(phi) = u(phi) . c - H(u(phi)),

and the maximizer u* is the common normal (from particle 1 toward particle 2).
``pp_support_contacts`` finds it by Newton's method on g' from the line of
centres, with h, h', h'' from a cubic Hermite table of (h, h') (``support_pairs``).
The depth-law features (Appendix A's chord construction) follow to leading order
in the penetration depth delta = -sd:

- overlap = delta (the chord construction's |N1 N2| is delta + O(delta^2 / rho));
- n = -u* (toward particle 1; the chord's normal differs by O(delta / rho) rad);
- M = A1 + rho2 / (rho1 + rho2) (A2 - A1), A1 (A2) particle 1's (2's) support point
  along u* (-u*) and rho = s (h + h'') the radii of curvature there: the chord of
  two osculating parabolas sits at that fraction of the way from A1 to A2.

rho is the radius of curvature of the boundary at its support point, so the
method needs smooth templates (rho > 0 at every support point; an ellipse or a
Fourier grain, ``support_pairs.check_template``). The two particles may have
different templates (one table each). For a non-convex grain the table is its
hull's, and a pair is resolved from it only when its depth is below both
particles' pocket clearance at the common normal (``support_pairs``: the overlap
lens then lies where hull and grain coincide). Pairs whose depth exceeds ``band``
(in units of the smaller size) or a clearance, or where Newton fails to converge,
get the exact kernels in the same call (the closed-form ellipse kernel,
``geometry.kernels.ellipse_pair_features``, for an ellipse model; else
``geometry.kernels.exact_rows``), and are counted: the errors above grow with delta.
Why a hand-written kernel: nothing in numpy or scipy maximizes millions of
one-dimensional functions at ~100 ns each; this is the whole cost of a pair.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..geometry._sincos import sincos
from ..geometry.kernels import ellipse_pair_features, exact_rows

_TWO_PI = 2.0 * math.pi
_MAX_NEWTON = 60  # Newton's steps, or bisections where they leave the bracket
_MAX_STEP = 0.5  # rad: Newton steps are clipped to this
_PHI_TOL = 1e-8  # rad: the last Newton step; phi is then within ~1e-15 of the maximum
_FLAGS = {"nsz", "arcp", "contract"}  # no reassociation: sincos needs its rounding


@numba.njit(cache=True, nogil=True, fastmath=_FLAGS)
def hermite(table, phi):
    """(h, h', h'') at angle phi (rad) from table (m + 1, 2) [h, dh/dphi] sampled at
    phi_i = 2 pi i / m (the last row repeats the first; m a power of two), by cubic
    Hermite interpolation."""
    m = table.shape[0] - 1
    u = phi * (m / _TWO_PI)
    k = math.floor(u)
    t = u - k
    i = int(k) & (m - 1)  # two's complement: the periodic index for negative k too
    step = _TWO_PI / m
    p0, p1 = table[i, 0], table[i + 1, 0]
    m0, m1 = table[i, 1] * step, table[i + 1, 1] * step
    dp = p0 - p1
    t2 = t * t
    h = p0 + t2 * (2.0 * t - 3.0) * dp + t * (t - 1.0) * ((t - 1.0) * m0 + t * m1)
    d1 = 6.0 * t * (t - 1.0) * dp + (t - 1.0) * (3.0 * t - 1.0) * m0 + t * (3.0 * t - 2.0) * m1
    d2 = (12.0 * t - 6.0) * dp + (6.0 * t - 4.0) * m0 + (6.0 * t - 2.0) * m1
    return h, d1 / step, d2 / (step * step)


@numba.njit(cache=True, nogil=True, fastmath=_FLAGS)
def _terms(table1, table2, a1, a2, phi):
    """sin, cos of phi and (h, h', h'') of particle 1 at phi - a1 and of particle 2 at
    phi + pi - a2 (unit templates)."""
    sn, cs = sincos(phi)
    h1, d1, e1 = hermite(table1, phi - a1)
    h2, d2, e2 = hermite(table2, phi + math.pi - a2)
    return sn, cs, h1, d1, e1, h2, d2, e2


@numba.njit(cache=True, nogil=True, fastmath=_FLAGS)
def _caps(caps, levels, depth, phi):
    """(e+, e-, q+, q-) (unit size) of the caps table at angle phi (rad) and the lowest
    cap height >= depth (unit size); NaN beyond the highest. A convex template's (no
    levels): infinite extents, no pockets."""
    if caps.shape[1] == 0:
        return math.inf, math.inf, math.inf, math.inf
    level = 0
    while level < len(levels) and levels[level] < depth:
        level += 1
    if level == len(levels):
        return math.nan, math.nan, math.nan, math.nan
    m = caps.shape[0]
    i = int(math.floor(phi * (m / _TWO_PI))) & (m - 1)
    return caps[i, level, 0], caps[i, level, 1], caps[i, level, 2], caps[i, level, 3]


@numba.njit(cache=True, nogil=True, fastmath=_FLAGS)
def lens_clear(caps1, caps2, levels, depth, s1, s2, phi1, phi2, t1, t2):
    """Whether the overlap lens of two hulls at ``depth`` (m) holds no pocket point of
    either particle (``support_pairs``). t1, t2 (m) are the support points' coordinates
    along u_perp of the common normal; the caps are read at the body angles phi1, phi2 of
    the normal (particle 2's u_perp is minus particle 1's). NaN entries (a bridge's normal
    in the interval, a depth beyond the tables) make it False."""
    e1p, e1m, q1p, q1m = _caps(caps1, levels, depth / s1, phi1)
    e2p, e2m, q2p, q2m = _caps(caps2, levels, depth / s2, phi2)
    left = max(t1 - s1 * e1m, t2 - s2 * e2p)  # the lens lies between the caps' extents
    right = min(t1 + s1 * e1p, t2 + s2 * e2m)
    clear1 = left > t1 - s1 * q1m and right < t1 + s1 * q1p
    return clear1 and left > t2 - s2 * q2p and right < t2 + s2 * q2m


@numba.njit(cache=True, nogil=True, fastmath=_FLAGS)
def pair_row(pair, reach, band, s1, p1, s2, p2, row):
    """Fill row (6,) [touching, overlap, px, py, nx, ny] of one pair; return False when
    the pair is for the exact kernels (deeper than band x min(s1, s2), pockets not clear
    of the lens, or no convergence).

    ``pair`` = (table1, caps1, table2, caps2, levels): the two templates'
    ``support_pairs.PairTables`` (one cap ``levels``). ``reach`` (2,) are the templates'
    bounding radii (unit size): pairs whose bounding circles are apart are apart without
    any table lookup.
    """
    table1, caps1, table2, caps2, levels = pair
    for c in range(6):
        row[c] = 0.0
    cx, cy = p2[0] - p1[0], p2[1] - p1[1]
    bound = reach[0] * s1 + reach[1] * s2
    if cx * cx + cy * cy >= bound * bound:
        return True
    a1, a2 = p1[2], p2[2]
    phi = math.atan2(cy, cx)
    lo, hi = -math.inf, math.inf  # g' > 0 at lo, <= 0 at hi: the maximum lies between
    converged = False
    for _ in range(_MAX_NEWTON + 1):
        sn, cs, h1, d1, e1, h2, d2, e2 = _terms(table1, table2, a1, a2, phi)
        proj = cs * cx + sn * cy
        g = proj - s1 * h1 - s2 * h2  # g, g', g'' of the module docstring
        if g > 0.0:  # u(phi) separates the hulls
            return True
        dg = cs * cy - sn * cx - s1 * d1 - s2 * d2
        ddg = -proj - s1 * e1 - s2 * e2
        if dg > 0.0:
            lo = max(lo, phi)
        else:
            hi = min(hi, phi)
        if ddg < 0.0:
            step = -dg / ddg
        else:  # not concave here (deep inside, far from the seed): go uphill
            step = _MAX_STEP if dg > 0.0 else -_MAX_STEP
        if abs(step) < _PHI_TOL:
            converged = ddg < 0.0
            break
        step = min(_MAX_STEP, max(-_MAX_STEP, step))
        if not lo < phi + step < hi:  # Newton left the bracket (a kink, a flat stretch): bisect
            if hi - lo < _PHI_TOL:  # the maximum is a kink of g (a bridge's normal)
                break
            step = 0.5 * (lo + hi) - phi
        phi += step
    if not converged:
        return False
    # the last step, to first order (errors ~ step^2 < 1e-16)
    g -= 0.5 * dg * step
    if g >= 0.0:
        return True
    if -g > band * min(s1, s2):
        return False
    phi += step
    sn, cs = sn + cs * step, cs - sn * step
    h1, d1, h2, d2 = h1 + d1 * step, d1 + e1 * step, h2 + d2 * step, d2 + e2 * step
    # support points: A1 = O1 + s1 (h u + h' u_perp), A2 = O2 - s2 (h u + h' u_perp)
    ax1 = p1[0] + s1 * (h1 * cs - d1 * sn)
    ay1 = p1[1] + s1 * (h1 * sn + d1 * cs)
    ax2 = p2[0] - s2 * (h2 * cs - d2 * sn)
    ay2 = p2[1] - s2 * (h2 * sn + d2 * cs)
    if caps1.shape[1] or caps2.shape[1]:  # a non-convex template: are its pockets clear?
        t1, t2 = s1 * d1, cx * -sn + cy * cs - s2 * d2  # along u_perp, from O1
        if not lens_clear(caps1, caps2, levels, -g, s1, s2, phi - a1, phi + math.pi - a2, t1, t2):
            return False
    rho1, rho2 = s1 * (h1 + e1), s2 * (h2 + e2)
    w = rho2 / (rho1 + rho2)
    row[0] = 1.0
    row[1] = -g
    row[2] = ax1 + w * (ax2 - ax1)
    row[3] = ay1 + w * (ay2 - ay1)
    row[4] = -cs
    row[5] = -sn
    return True


@numba.njit(cache=True, nogil=True)
def _exact_ellipse_row(semi, s1, p1, s2, p2, row):
    """The exact ellipse kernel's row for a pair; ``semi`` (2, 2) the unit templates'
    semi-axes (row per particle)."""
    c1, c2 = math.cos(p1[2]), math.cos(p2[2])
    n1, n2 = math.sin(p1[2]), math.sin(p2[2])
    exact = ellipse_pair_features(
        semi[0, 0] * s1, semi[0, 1] * s1, p1[0], p1[1], c1, n1,
        semi[1, 0] * s2, semi[1, 1] * s2, p2[0], p2[1], c2, n2,
    )  # fmt: skip
    for c in range(6):
        row[c] = exact[c]


@numba.njit(cache=True, nogil=True)
def _support_rows(
    pair, reach, band, exact, s1, p1, s2, p2, out, start, stop, cache=None, crows=None, skin=0.0
):
    """Rows start..stop of ``pp_support_contacts``; returns how many got exact rows."""
    semi, packed1, packed2 = exact
    closed_form = semi.shape[0] == 2
    left = np.empty(stop - start, dtype=np.int64)
    k = 0
    for i in range(start, stop):
        if not pair_row(pair, reach, band, s1[i], p1[i], s2[i], p2[i], out[i]):
            if closed_form:
                _exact_ellipse_row(semi, s1[i], p1[i], s2[i], p2[i], out[i])
            left[k] = i
            k += 1
    if k and not closed_form:
        exact_rows(packed1, packed2, s1, p1, s2, p2, left[:k], out, cache, crows, skin)
    return k


@numba.njit(cache=True, nogil=True)
def pp_support_contacts(
    pair, reach, band, exact, s1, p1, s2, p2, out, cache=None, crows=None, skin=0.0
):
    """Rows out (n, 6) of n pairs (sizes (n,), poses (n, 3)) of particles with tables
    ``pair`` (``pair_row``); ``exact`` = (semi, packed1,
    packed2): the semi-axes (2, 2) of two ellipse templates for the closed-form kernel,
    or an empty semi and both templates packed for the generic kernels
    (``GeometricResolver.packed_shapes``). Returns how many pairs got the exact rows.
    cache, crows, skin: the generic kernels' near-node lists for the exact rows (row i
    through cache[crows[i]], ``geometry.kernels.exact_rows``), None for the full descent."""
    n = len(s1)
    return _support_rows(pair, reach, band, exact, s1, p1, s2, p2, out, 0, n, cache, crows, skin)


@numba.njit(cache=True, parallel=True)
def pp_support_blocks(
    rows, pair, reach, band, exact, s1, p1, s2, p2, out, cache=None, crows=None, skin=0.0
):
    """``pp_support_contacts`` in blocks of ``rows`` pairs over numba's threads."""
    n = len(s1)
    n_blocks = -(-n // rows)
    counts = np.zeros(n_blocks, dtype=np.int64)
    for b in numba.prange(n_blocks):
        stop = min(n, (b + 1) * rows)
        counts[b] = _support_rows(
            pair, reach, band, exact, s1, p1, s2, p2, out, b * rows, stop, cache, crows, skin
        )
    return counts.sum()
