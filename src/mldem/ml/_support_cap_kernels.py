"""Cap tables of a non-convex template's convex hull (numba): where its pockets are.

For a direction u (body frame) with support value h and support point A, the cap
of height delta is the part of the hull within delta of the support line,
{x in hull : h - x . u <= delta}. ``cap_tables`` gives, for each direction and
each height of ``levels``, the cap's extent along u_perp on either side of A
(e+, e-: the farthest hull boundary point in it) and the nearest pocket point in
it on either side (q+, q-: pockets are the hull minus the template, bounded by the
bridges and the concave outline arcs), all as distances along u_perp from A.

The outline is given as segments (chords of a dense sampling); a segment counts
at a height when its lower end, less the chord's sag bound ``sag``, is within the
height plus ``tilt`` times its distance from A along u_perp: ``tilt`` covers the
directions between this one and the next sample (a point's depth changes by
|t| dphi when the direction turns by dphi). A segment that counts contributes its
farther end to e and its nearer end (0 if it spans A) to q.

Why a hand-written kernel: the tables of a grain are ~3e4 directions x ~2e4
segments, of which each direction needs the few near its support line; a loop
that keeps those per block of directions is what numpy cannot express.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_BLOCK = 64  # directions sharing one list of the segments near their support lines


@numba.njit(cache=True, nogil=True)
def _level(levels, depth):
    """The first index whose height is >= depth, len(levels) if none."""
    for k in range(len(levels)):
        if levels[k] >= depth:
            return k
    return len(levels)


@numba.njit(cache=True, nogil=True)
def _direction(segs, keep, n_keep, is_pocket, ux, uy, ax, ay, h, levels, tilt, sag, ext, near):
    """Fold the kept segments into ext / near (L + 1, 2) for one direction."""
    n_levels = len(levels)
    for j in range(n_keep):
        k = keep[j]
        t0 = (segs[k, 0, 0] - ax) * -uy + (segs[k, 0, 1] - ay) * ux
        t1 = (segs[k, 1, 0] - ax) * -uy + (segs[k, 1, 1] - ay) * ux
        d0 = h - (segs[k, 0, 0] * ux + segs[k, 0, 1] * uy)
        d1 = h - (segs[k, 1, 0] * ux + segs[k, 1, 1] * uy)
        lv = _level(levels, min(d0, d1) - sag - tilt * max(abs(t0), abs(t1)))
        if lv == n_levels:
            continue
        if not is_pocket:
            ext[lv, 0] = max(ext[lv, 0], t0, t1)
            ext[lv, 1] = max(ext[lv, 1], -t0, -t1)
            continue
        lo, hi = min(t0, t1), max(t0, t1)
        if hi > 0.0:
            near[lv, 0] = min(near[lv, 0], max(lo, 0.0))
        if lo < 0.0:
            near[lv, 1] = min(near[lv, 1], max(-hi, 0.0))


@numba.njit(cache=True, nogil=True)
def _kept(segs, ux, uy, h, bound, keep):
    """Indices into keep of the segments within depth ``bound`` of the support line; count."""
    n = 0
    for k in range(len(segs)):
        top = max(segs[k, 0, 0] * ux + segs[k, 0, 1] * uy, segs[k, 1, 0] * ux + segs[k, 1, 1] * uy)
        if h - top <= bound:
            keep[n] = k
            n += 1
    return n


@numba.njit(cache=True, parallel=True)
def cap_tables(hull_segments, pocket_segments, phi, h, support, levels, tilt, sag, reach):
    """(n, L, 4) [e+, e-, q+, q-] for directions phi (n,) (increasing) with support values
    h (n,) and support points (n, 2); ``hull_segments`` / ``pocket_segments`` (k, 2, 2)
    the hull boundary's and the pockets' segments (bridges belong to both), ``levels``
    (L,) increasing heights (unit sizes), ``reach`` the template's bounding radius. q is
    inf where no pocket point is in the cap.

    Directions go in blocks of ``_BLOCK``: a segment whose depth at the block's first
    direction exceeds the top level by more than 2 reach x the block's span (the most a
    depth changes over it) is left out of the whole block."""
    n, n_levels = len(phi), len(levels)
    out = np.zeros((n, n_levels, 4))
    n_blocks = -(-n // _BLOCK)
    for b in numba.prange(n_blocks):
        lo, hi = b * _BLOCK, min(n, (b + 1) * _BLOCK)
        span = phi[hi - 1] - phi[lo]
        ux0, uy0 = math.cos(phi[lo]), math.sin(phi[lo])
        bound = levels[-1] + sag + 2.0 * reach * (span + tilt) + 1e-12
        keep_hull = np.empty(len(hull_segments), dtype=np.int64)
        keep_pocket = np.empty(len(pocket_segments), dtype=np.int64)
        n_hull = _kept(hull_segments, ux0, uy0, h[lo], bound, keep_hull)
        n_pocket = _kept(pocket_segments, ux0, uy0, h[lo], bound, keep_pocket)
        for d in range(lo, hi):
            ux, uy = math.cos(phi[d]), math.sin(phi[d])
            ax, ay = support[d, 0], support[d, 1]
            ext = np.zeros((n_levels + 1, 2))  # e+, e- of the segments first counted at a level
            near = np.full((n_levels + 1, 2), np.inf)  # q+, q- likewise
            _direction(hull_segments, keep_hull, n_hull, False, ux, uy, ax, ay, h[d], levels,
                       tilt, sag, ext, near)  # fmt: skip
            _direction(pocket_segments, keep_pocket, n_pocket, True, ux, uy, ax, ay, h[d],
                       levels, tilt, sag, ext, near)  # fmt: skip
            for lv in range(n_levels):  # a point within a height is within every larger one
                if lv:
                    for c in range(2):
                        ext[lv, c] = max(ext[lv, c], ext[lv - 1, c])
                        near[lv, c] = min(near[lv, c], near[lv - 1, c])
                out[d, lv, 0], out[d, lv, 1] = ext[lv, 0], ext[lv, 1]
                out[d, lv, 2], out[d, lv, 3] = near[lv, 0], near[lv, 1]
    return out
