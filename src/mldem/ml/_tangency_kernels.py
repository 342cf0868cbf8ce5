"""Particle-particle contacts of one template at equal sizes from its tangency table (numba).

Particle 1 at the origin with zero rotation, particle 2 (the same template, the same
size, unit) at c = rho (cos phi, sin phi) rotated by dth: they touch iff rho < r*(phi,
dth), the tangency distance (``tangency_table``). The table holds at each node of an
N x N periodic grid over (phi, dth) the values r*, h r*_phi, h r*_dth, h^2 r*_phi,dth
(h = 2 pi / N) for bicubic Hermite interpolation, and a = q . m (q the contact point at
tangency, m the outward normal of particle 1 there) for bilinear interpolation. From
the gradient of rho - r*(phi) in the plane of c the outward normal of the configuration
obstacle is m = (u - (r*_phi / r*) u_perp) / |...|, and for a configuration inside it:

- overlap = (r* - rho) (m . u): the depth along m, to first order (error ~ kappa
  (delta tan beta)^2 / 2, kappa the obstacle's curvature, beta the angle of m to u);
- n = -m (toward particle 1);
- M = the midpoint of the two tangency points, q1 = b + v on particle 1 (b = r* u) and
  q2 = c + v on particle 2, where v = q - b has v . m = a - r* (m . u) and
  v . m_perp = r*_dth (m . u) (from the derivative of the gap in dth, d gap / d dth =
  (q - c) x m, whose zero set is r*).

Cells that the table did not certify (a kink of r*: two contact points, a branch of
the outline overtaking another; ``tangency_table.certify``), pairs deeper than ``band``
and pairs of unequal sizes get the exact kernels (``geometry.kernels.exact_rows``) in
the same call, and are counted.
Why a hand-written kernel: it is one bicubic lookup and a few products per pair
(~0.1 us), the whole cost of the rows it serves; numpy's per-call overhead on the
engine's ~1000 pairs per step would exceed it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..geometry._sincos import sincos_any
from ..geometry.kernels import exact_rows

_TWO_PI = 2.0 * math.pi
_EQUAL_SIZES = 1e-12  # relative: sizes closer than this are one size
_FLAGS = {"nsz", "arcp", "contract"}


@numba.njit(cache=True, nogil=True, fastmath=_FLAGS)
def cell(nodes, phi, dth):
    """(i, j, s, t): the cell (i, j) of the periodic grid ``nodes`` (N, N, 5) holding
    (phi, dth) (rad) and the position (s, t) in [0, 1) within it."""
    n = nodes.shape[0]
    x = phi * (n / _TWO_PI)
    y = dth * (n / _TWO_PI)
    fx, fy = math.floor(x), math.floor(y)
    return int(fx) % n, int(fy) % n, x - fx, y - fy


@numba.njit(cache=True, nogil=True, fastmath=_FLAGS)
def _hermite_basis(s):
    """The cubic Hermite basis (h00, h10, h01, h11) at s in [0, 1] and its derivatives
    in s."""
    s2 = s * s
    h = (2.0 * s2 * s - 3.0 * s2 + 1.0, s2 * s - 2.0 * s2 + s, 3.0 * s2 - 2.0 * s2 * s, s2 * s - s2)
    g = (6.0 * s2 - 6.0 * s, 3.0 * s2 - 4.0 * s + 1.0, 6.0 * s - 6.0 * s2, 3.0 * s2 - 2.0 * s)
    return h, g


@numba.njit(cache=True, nogil=True, fastmath=_FLAGS)
def interpolate(nodes, i, j, s, t):
    """(r*, r*_phi, r*_dth, a) at position (s, t) of cell (i, j) of ``nodes`` (module
    docstring): bicubic Hermite for r* and its derivatives (rad^-1), bilinear for a."""
    n = nodes.shape[0]
    i1, j1 = (i + 1) % n, (j + 1) % n
    hs, gs = _hermite_basis(s)
    ht, gt = _hermite_basis(t)
    r = 0.0
    rs = 0.0
    rt = 0.0
    for a in range(2):
        ii = i if a == 0 else i1
        bv, bd = hs[2 * a], hs[2 * a + 1]
        dv, dd = gs[2 * a], gs[2 * a + 1]
        for b in range(2):
            jj = j if b == 0 else j1
            cv, cd = ht[2 * b], ht[2 * b + 1]
            ev, ed = gt[2 * b], gt[2 * b + 1]
            f, fx, fy, fxy = nodes[ii, jj, 0], nodes[ii, jj, 1], nodes[ii, jj, 2], nodes[ii, jj, 3]
            r += f * bv * cv + fx * bd * cv + fy * bv * cd + fxy * bd * cd
            rs += f * dv * cv + fx * dd * cv + fy * dv * cd + fxy * dd * cd
            rt += f * bv * ev + fx * bd * ev + fy * bv * ed + fxy * bd * ed
    a = (1.0 - t) * ((1.0 - s) * nodes[i, j, 4] + s * nodes[i1, j, 4]) + t * (
        (1.0 - s) * nodes[i, j1, 4] + s * nodes[i1, j1, 4]
    )
    scale = n / _TWO_PI
    return r, rs * scale, rt * scale, a


@numba.njit(cache=True)
def interpolate_many(nodes, phi, dth):
    """(m, 4) [r*, r*_phi, r*_dth, a] at m angle pairs (rad) (``interpolate``)."""
    out = np.empty((len(phi), 4))
    for k in range(len(phi)):
        i, j, s, t = cell(nodes, phi[k], dth[k])
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = interpolate(nodes, i, j, s, t)
    return out


@numba.njit(cache=True, nogil=True, fastmath=_FLAGS)
def table_row(nodes, safe, reach, band, s1, p1, s2, p2, row):
    """Fill row (6,) [touching, overlap, px, py, nx, ny] of one pair (sizes s1, s2, poses
    (3,) [x, y, angle]); return False when the pair is for the exact kernels (sizes not
    equal, an uncertified cell ``safe[i, j] == 0``, deeper than band x size). ``reach``:
    twice the template's bounding radius (unit size)."""
    for c in range(6):
        row[c] = 0.0
    if abs(s1 - s2) > _EQUAL_SIZES * s1:
        return False
    dx, dy = p2[0] - p1[0], p2[1] - p1[1]
    bound = reach * s1
    if dx * dx + dy * dy >= bound * bound:
        return True
    sn, cs = sincos_any(p1[2])
    x = (cs * dx + sn * dy) / s1  # c in particle 1's frame, unit size
    y = (cs * dy - sn * dx) / s1
    phi = math.atan2(y, x)
    dth = (p2[2] - p1[2]) % _TWO_PI
    i, j, s, t = cell(nodes, phi if phi >= 0.0 else phi + _TWO_PI, dth)
    if not safe[i, j]:
        return False
    r, r_phi, r_dth, a = interpolate(nodes, i, j, s, t)
    rho = math.sqrt(x * x + y * y)
    if rho >= r:
        return True
    ux, uy = x / rho, y / rho
    k = r_phi / r
    mu = 1.0 / math.sqrt(1.0 + k * k)  # m . u
    mx, my = mu * (ux + k * uy), mu * (uy - k * ux)  # (u - k u_perp) / |.|
    depth = (r - rho) * mu
    if depth > band:
        return False
    vm = a - r * mu  # v = q - b along m and m_perp = (-my, mx)
    vp = r_dth * mu
    half = 0.5 * (r - rho)
    px = (r - half) * ux + vm * mx - vp * my  # midpoint of q1 = b + v and q2 = c + v
    py = (r - half) * uy + vm * my + vp * mx
    row[0] = 1.0
    row[1] = depth * s1
    row[2] = p1[0] + s1 * (cs * px - sn * py)
    row[3] = p1[1] + s1 * (sn * px + cs * py)
    row[4] = -(cs * mx - sn * my)
    row[5] = -(sn * mx + cs * my)
    return True


@numba.njit(cache=True, nogil=True)
def _tangency_rows(
    nodes, safe, reach, band, exact, s1, p1, s2, p2, out, start, stop, cache, crows, skin
):
    """Rows start..stop of ``pp_tangency_contacts``; returns how many got exact rows."""
    packed1, packed2 = exact
    left = np.empty(stop - start, dtype=np.int64)
    k = 0
    for i in range(start, stop):
        if not table_row(nodes, safe, reach, band, s1[i], p1[i], s2[i], p2[i], out[i]):
            left[k] = i
            k += 1
    if k:
        exact_rows(packed1, packed2, s1, p1, s2, p2, left[:k], out, cache, crows, skin)
    return k


@numba.njit(cache=True)
def pp_tangency_contacts(
    nodes, safe, reach, band, exact, s1, p1, s2, p2, out, cache=None, crows=None, skin=0.0
):
    """Rows out (n, 6) of n pairs (sizes (n,), poses (n, 3)) of the table's template;
    ``exact`` = (packed1, packed2) (``GeometricResolver.packed_shapes``) for the rows the
    table leaves (``table_row``), through their near-node lists cache[crows[i]] when a
    cache is given. Returns how many rows got the exact kernels."""
    return _tangency_rows(
        nodes, safe, reach, band, exact, s1, p1, s2, p2, out, 0, len(s1), cache, crows, skin
    )


@numba.njit(cache=True, parallel=True)
def pp_tangency_blocks(
    rows, nodes, safe, reach, band, exact, s1, p1, s2, p2, out, cache=None, crows=None, skin=0.0
):
    """``pp_tangency_contacts`` in blocks of ``rows`` pairs over numba's threads."""
    n = len(s1)
    n_blocks = -(-n // rows)
    counts = np.zeros(n_blocks, dtype=np.int64)
    for b in numba.prange(n_blocks):
        stop = min(n, (b + 1) * rows)
        counts[b] = _tangency_rows(
            nodes, safe, reach, band, exact, s1, p1, s2, p2, out, b * rows, stop, cache, crows, skin
        )
    return counts.sum()
