"""Tracked contacts: a touching or apart pair of smooth outlines followed from step to
step with a certificate that nothing else changed, numba.

A pair of smooth outlines (Fourier grains, ellipses) whose overlap regions are lenses
(up to ``MAX_LENSES``) has two boundary crossings P, Q per lens and, per lens, the
features of Appendix A: the chord P Q, its midpoint M, the normal n, and the two points
where the line through M along n meets the lens arcs; the deepest lens is reported.
In a bed these move by a small fraction of a leaf per step, yet the near-node lists
(``_coherent_kernels``) still re-test every leaf pair near the lens and search the two
rays from scratch. A tracked pair instead keeps, in the extension of its cache row, the
boundary parameters of each lens's P, Q and ray hits, and each call runs Newton's
method from them: four small solves per lens in place of the descent below the listed
node pairs and two ray walks.

The certificate, built at a reference map (T0, S0) of particle 1's unit frame into
particle 2's, has a radius r (particle 2's unit frame) and a centre c on outline 1 (its
unit frame: the lens arcs' midpoint; for a pair apart, where the line of centres leaves
it). The motion bound (``_track_motion``) is m = max(|dT + dS c|, |dS| L) with L =
``MOTION_LENGTH``: a point p of outline 1 then moved by at most m (1 + |p - c| / L). It
follows the contact, not the centroid: a grain rolling on another barely moves its
contact point, which the lists' bound |dT| + |dS| RB charges in full.

1. Boxes. Around each crossing, a run of leaves on each outline (``BOX_FACTOR`` r /
   sin(crossing angle) of arc on either side); all boxes are disjoint on each outline.
2. Clearance. Every leaf pair whose capsules come within r (1 + |p - c| / L) of each
   other at the reference, p over the leaf of outline 1, lies in a box (``clearance``: a
   descent of both trees with every test so widened). While m stays below r, every
   crossing of the current outlines was that close at the reference, so lies in a box.
3. At most one crossing per box. The tangent directions of each outline over its part of
   the box lie in a cone (leaf chords +- their turns); two arcs whose tangents lie in
   cones with no line direction in common cross at most once (the chord between two
   crossings would be a direction of both). The cones' gap exceeds the largest relative
   rotation the motion bound allows, 2 asin(r / (2 |S| L)).
4. Each call: Newton's method from the last crossing in each box; a root inside the box
   is then the only crossing there, so the pair has exactly the tracked crossings, two
   per lens. At the build, the midpoint of each lens arc is checked to lie inside
   the other particle; the lens arcs cannot change sides while no other crossing
   appears.
5. One box per lens (shallow lenses). Separate boxes need r below about half the lens's
   depth (the arcs between the crossings are that close). Instead one box may hold both
   crossings of a lens: its arcs are graphs y1(x), y2(x) over the chord P Q (their tangent
   cones within pi / 2 of it, as for the rays below), and where y1'' - y2'' keeps one sign
   (``_bent_apart``: y'' = curvature / cos^3 of the tangent's angle, from the curvature
   ranges each tree node stores) y1 - y2 has at most two zeros: the box holds at most
   two crossings, checked at each call with the current chord. Two distinct Newton roots
   in the box, in their order, are then exactly its crossings; where they merge (the lens
   is closing) the track is dropped.
6. Rays. The line through M along n meets each lens arc exactly once when the arc is a
   graph over the chord: its tangents, oriented from P to Q, make an angle below pi / 2
   with P Q. The tangent cones over the union of the boxes and the lens are kept and
   checked against the current chord at each call; then a bracketed Newton search on the
   arc gives the hit, and it is the plain kernel's (``_features._line_hit``: the nearest
   hit inside the other particle, which on a one-lens pair is this one). With several
   lenses, each lens's arcs lie within (|PQ| / 2) / cos(alpha) of its M (alpha the
   largest angle between its tangents and its chord), and each lens's ray reach must stay
   inside its distance to every other lens's disc, checked at each call.

A pair apart is tracked when no leaf pair comes within r: while the motion stays below r
the outlines cannot meet, so neither crossings nor containment can appear. A track whose
motion passes r turns stale (``_STALE``) and is renewed in the same call: Newton's method
from its crossings, then the whole certificate afresh at the new pose (``renew_touching``;
a pair apart: ``build_apart`` and the containment test), which alone proves the crossings
complete; that skips the near-node list, stale by then, and the plain kernel. Any other
failure (Newton leaving a box, a chord past the cones) drops the track and the call takes
the near-node path, which may start a new track. A track is refused where the
certificate fails (a second contact nearby) and tried again after ``RETRY_CALLS`` calls; a
region of more than two crossings, more than ``MAX_LENSES`` lenses, or a crossing found by
a leaf walk (no parameter on outline 2) is not tracked.

The radius: with one box per lens, r = R_MAX, halved up to R_HALVINGS times (while still
above the two-box radius) where the box grows too wide, its arcs stop being graphs or
bent apart, or the clearance fails; else, with a box per crossing, r = min(R_MAX, R_LENS
depth), halved up to R_HALVINGS times while the boxes' cones, their overlap or the
clearance fail. The clearance returns the largest radius its boxes allow: a try at r is
kept with that radius where it is at least r / 2, and where it is less the next try
starts from it. A pair apart gets the largest radius up to R_MAX (at least ``R_APART``),
in one descent. The boxes' half-width BOX_FACTOR r / sin(angle) keeps the outlines at
least about r apart at the boxes' ends (they diverge at the crossing angle, less the
lens's curvature, which R_LENS = 0.5 keeps below a quarter of that).

Features agree with the plain kernel's to the Newton tolerance (about 1e-14 to 1e-11 of a
size; tests/test_geometry_tracked.py), not bit for bit: the roots are reached from the last
step's instead of from the leaves' chords. At the build the tracked features are
compared with the plain ones and the track is refused beyond ``BUILD_AGREE``.

Track slots (float64, ``TRACK_SLOTS`` from the row's offset ``CACHE_WIDTH``; the first
six as the list's header): [state, T0x, T0y, S0cos, S0sin, r, lens count (0: apart), why
(``WHY``), calls served, calls a refusal waits, cx, cy], then ``MAX_LENSES`` lens blocks
of ``_LW`` (the offsets ``_UP`` .. ``_K2``): uP, vP, uQ, vQ, uN, vN, box P (u lo, u hi,
v lo, v hi), box Q (the same; with one box, both the lens's box), lens cone of outline 1
(its unit frame, oriented P to Q) and of outline 2, each as (cos, sin) of its middle
direction and of its half-width, this call's M, squared ray reach and disc radius,
whether the lens has one box, and its arcs' curvature ranges oriented along P Q (outline
1 in particle 2's frame, outline 2); parameters unwrapped
(``_tree_kernels._point_tangent`` is periodic), boxes whole leaves. A cache row of width
``CACHE_WIDTH`` (no extension) is never tracked; the engine zeroes rows (state none)
and does not checkpoint them, so a restarted run agrees with the continued one to the
Newton tolerance, not bit for bit.
"""

from __future__ import annotations

import numba
import numpy as np

from ._coherent_kernels import CACHE_WIDTH
from ._shape_layout import (
    _AHI,
    _ALO,
    _CX,
    _CY,
    _EPS,
    _HI,
    _KHI,
    _KIND,
    _KLO,
    _LO,
    _NLEAF,
    _RAD,
    _X0,
    _X1,
    _Y0,
    _Y1,
    POLYGON,
    _gauge,
    _node_off,
)
from ._tree_kernels import (
    _leaf_range,
    _newton_crossing,
    _point_tangent,
    mapped_chord,
    node_circles,
    push_split,
    segments_distance,
    tangent_cone_union,
)

_NONE, _TOUCHING, _APART, _REFUSED, _STALE = 0.0, 1.0, 2.0, 3.0, 4.0
TOUCHING, APART, STALE = _TOUCHING, _APART, _STALE  # served from; renewed (``renew``)
_STATE, _R = 0, 5  # [state, T0x, T0y, S0cos, S0sin, r] as the near-node list's header
_NLENS, _WHY, _LIFE, _WAIT = 6, 7, 8, 9  # lenses; why refused or dropped (``WHY``);
# calls served; calls a refusal waits
_CENTRE = 10  # (x, y): the motion bound's centre c, outline 1's unit frame
_LENS0, _LW = 12, 31  # lens blocks: offset of the first, width
MAX_LENSES = 3
# within a lens block: crossings P, Q and ray hits N (parameters of outline 1, 2), the
# boxes (u lo, u hi, v lo, v hi) of P and Q, the lens cones (lo, hi) of outline 1 (its
# unit frame) and 2, oriented P to Q; then this call's M (x, y), ray reach and radius; then
# whether the lens has one box (both crossings) and the curvature bounds of its arcs as
# graphs over P Q (outline 1, outline 2; particle 2's unit frame)
_UP, _VP, _UQ, _VQ, _UN, _VN = 0, 1, 2, 3, 4, 5
_BOX_P, _BOX_Q = 6, 10
_CONE1, _CONE2 = 14, 18  # each (cos, sin) of its middle direction, (cos, sin) of its half-width
_MX, _MY, _REACH, _RHO = 22, 23, 24, 25
_ONE_BOX, _K1, _K2 = 26, 27, 29
TRACK_SLOTS = _LENS0 + MAX_LENSES * _LW
#: the reasons a track was last refused or dropped (slot ``_WHY``)
WHY = (
    "",
    "apart, a leaf pair within the smallest radius",
    "lens: degenerate chord or depth",
    "lens: an arc's midpoint outside the other particle",
    "lens: tangent crossing",
    "lens: box wider than MAX_BOX_LEAVES",
    "lens: tangent cones of a box share a direction",
    "lens: boxes overlap or span a turn",
    "lens: a leaf pair within r outside the boxes",
    "lens: an arc not a graph over the chord",
    "tracked features differ from the plain ones",
    "dropped: moved the radius",
    "dropped: a crossing's Newton left its box",
    "dropped: a lens arc no longer a graph over the chord",
    "dropped: a ray's Newton failed",
    "dropped: a lens's rays reach another lens",
    "lens: a crossing found by a leaf walk (no parameter on outline 2)",
    "lens: one box, its arcs' curvatures as graphs not apart",
    "dropped: one box's arcs' curvatures no longer apart, or its crossings merged",
)
TRACK_WIDTH = CACHE_WIDTH + TRACK_SLOTS

BOX_FACTOR = 2.0  # box half-width: BOX_FACTOR r / sin(crossing angle) of arc
MAX_BOX_LEAVES = 128  # half-width of a box in leaves, at most
R_MAX = 1e-3  # largest certificate radius (particle 2's unit frame)
R_LENS = 0.5  # r <= R_LENS * the lens depth
R_HALVINGS = 4  # halvings of r tried where the certificate fails
RETRY_CALLS = 8  # a refused pair is tried again after this many calls (a try: ~5-10 us)
R_APART = 1e-6  # the smallest radius of a pair apart (at most R_MAX): a pair nearly
# touching is tracked and renewed (a clearance descent) rather than refused and sent down
# the list path for RETRY_CALLS calls; at 1e-5 the packing at 3.5 s refused 5.4 pairs a
# step for it, at 1e-6 2.8
# the motion bound's length L (unit frame of outline 1): points within L of the centre c
# may move up to twice the radius (``_track_motion``). At renewals in the irregular
# packing (2.2e4 of them, 2.0 s and 3.5 s into it) the bound max(|dT + dS c|, |dS| L)
# with c the lens's centre was 0.42-0.43x the bound |dT| + |dS| RB of the near-node
# lists (harmonic mean; L = RB: 0.58-0.60x, L = 0.1: 0.38-0.40x), so tracks live about
# 2.3x as long; a shorter L widens the clearance test far from c
MOTION_LENGTH = 0.25
# Newton (crossings and rays) stops after a step shorter than this fraction of a leaf
# (1e-7 of the parameter): converging quadratically from last step's root, the error
# after it is about (|F''| / 2 |F'|) step^2. Measured against the plain kernel on the
# settled bed's pairs (tests/test_geometry_tracked.py, 12 calls of 1e-6 and of 3e-4):
# largest feature difference 6.3e-12 of a size (2.2e-12 at 1e-6 of a leaf), the issue's
# bound 1e-9. 1e-6 of a leaf cost one more dependent iteration on many roots: a served
# touching row of the packing at 3.5 s took 0.75 against 0.68 us (three alternating
# replays each)
_NEWTON_TOL = 1e-5
_CHORD_MARGIN = 1e-3  # rad kept below pi / 2 between a lens arc's tangents and the chord
_SIN_MARGIN = np.sin(_CHORD_MARGIN)
BUILD_AGREE = 1e-9  # tracked against plain features at the build (particle 2's size)


@numba.njit(cache=True, inline="always")
def _wrap(a):
    """Angle a wrapped to [-pi, pi)."""
    return a - 2.0 * np.pi * np.floor((a + np.pi) / (2.0 * np.pi))


@numba.njit(cache=True)
def _range_cone(sp, lo, hi, acc_lo, acc_hi, k_lo, k_hi, stack):
    """The tangent cone and the curvature range over leaves lo .. hi - 1 (0 <= lo < hi <=
    nleaf) of sp merged into (acc_lo, acc_hi) (NaN: none yet) and (k_lo, k_hi), from the
    O(log n) tree nodes that tile the range, left to right (``_outline_tree``: cones of the
    tangent toward increasing parameter, unit frame)."""
    stack[0, 0] = 0
    top = 1
    while top > 0:
        top -= 1
        k = stack[top, 0]
        o = _node_off(sp, k)
        nlo, nhi = sp[o + _LO], sp[o + _HI]
        if nhi <= lo or nlo >= hi:
            continue
        if lo <= nlo and nhi <= hi:
            k_lo, k_hi = min(k_lo, sp[o + _KLO]), max(k_hi, sp[o + _KHI])
            if np.isnan(acc_lo):
                acc_lo, acc_hi = sp[o + _ALO], sp[o + _AHI]
            else:
                acc_lo, acc_hi = tangent_cone_union(acc_lo, acc_hi, sp[o + _ALO], sp[o + _AHI])
            continue
        stack[top, 0] = 2 * k + 2  # the right child after the left one
        stack[top + 1, 0] = 2 * k + 1
        top += 2
    return acc_lo, acc_hi, k_lo, k_hi


@numba.njit(cache=True)
def _cone(sp, i0, count, stack):
    """(lo, hi, k_lo, k_hi): angles (rad) bounding the tangent direction, oriented toward
    increasing parameter, over leaves i0 .. i0 + count - 1 (mod nleaf; count <= nleaf) of sp
    in its unit frame ((-inf, inf) where that spans pi / 2 or more), and the range of the
    signed curvature there."""
    n = int(sp[_NLEAF])
    i0 = i0 % n
    stop = i0 + count
    lo, hi, klo, khi = _range_cone(sp, i0, min(stop, n), np.nan, np.nan, np.inf, -np.inf, stack)
    if stop > n:  # across leaf 0: the run goes on from leaf 0
        lo, hi, klo, khi = _range_cone(sp, 0, stop - n, lo, hi, klo, khi, stack)
    return lo, hi, klo, khi


@numba.njit(cache=True)
def clearance(s1, s2, xf, scale, r, floor, boxes, nbox, cx, cy, stack):
    """The largest radius rho <= r (particle 2's unit frame) such that every point pair
    (p on outline 1 mapped by xf, q on outline 2) outside the first nbox boxes is farther
    apart than rho (1 + |p - c| / MOTION_LENGTH), c = (cx, cy) in outline 1's unit frame:
    the widening of ``_track_motion``, so while that stays below rho no crossing appears
    outside the boxes. Boxes are rows (i0, ni, j0, nj): leaves i0 .. i0 + ni - 1 of
    outline 1 and j0 .. j0 + nj - 1 of outline 2 (mod nleaf).

    A descent of both trees with every test widened by the current radius at the node
    (bounding circles, then capsules): each leaf pair outside the boxes within it lowers
    it to that pair's capsule distance over its widening. Returns as soon as it falls
    below floor (then a value < floor: no radius of at least floor holds, and none above
    the value returned), 0.0 when the stack (k, 2) overflows; floor = r gives the plain
    test at r (r returned, or a value below it)."""
    n1, n2 = int(s1[_NLEAF]), int(s2[_NLEAF])
    best = r
    stack[0, 0], stack[0, 1] = 0, 0
    top = 1
    while top > 0:
        top -= 1
        a, b = stack[top, 0], stack[top, 1]
        oa, ob = _node_off(s1, a), _node_off(s2, b)
        # the widening over node a: 1 + (largest |p - c| there) / MOTION_LENGTH
        ex, ey = s1[oa + _CX] - cx, s1[oa + _CY] - cy
        k = 1.0 + (np.sqrt(ex * ex + ey * ey) + s1[oa + _RAD]) / MOTION_LENGTH
        skin = best * k
        d2, ha, hb = node_circles(s1, s2, xf, scale, oa, ob)
        if d2 > (ha + hb + skin) ** 2:
            continue
        ax0, ay0, ax1, ay1 = mapped_chord(s1, xf, oa)
        gap = segments_distance(
            ax0, ay0, ax1, ay1, s2[ob + _X0], s2[ob + _Y0], s2[ob + _X1], s2[ob + _Y1]
        ) - (scale * s1[oa + _EPS] + s2[ob + _EPS])
        if gap > skin:
            continue
        lo_a, lo_b = int(s1[oa + _LO]), int(s2[ob + _LO])
        wa, wb = int(s1[oa + _HI]) - lo_a, int(s2[ob + _HI]) - lo_b
        boxed = False
        for j in range(nbox):
            if (lo_a - boxes[j, 0]) % n1 + wa <= boxes[j, 1] and (
                lo_b - boxes[j, 2]
            ) % n2 + wb <= boxes[j, 3]:
                boxed = True
                break
        if boxed:
            continue
        if wa == 1 and wb == 1:
            best = max(gap, 0.0) / k
            if best < floor:
                return best
            continue
        if top + 2 > stack.shape[0]:
            return 0.0
        top = push_split(stack, top, a, b, wa == 1, wb == 1, ha, hb)
    return best


@numba.njit(cache=True)
def clear_outside(s1, s2, xf, scale, r, boxes, nbox, cx, cy, stack):
    """True when ``clearance`` holds at radius r (the certificate's clearance test)."""
    return clearance(s1, s2, xf, scale, r, r, boxes, nbox, cx, cy, stack) >= r


@numba.njit(cache=True, inline="always")
def _track_motion(xf, tr):
    """max(|dT + dS c|, |dS| MOTION_LENGTH) between the track's reference map and xf
    (particle 2's unit frame; c its centre in outline 1's unit frame): a point p of
    outline 1 then moved by at most rho (1 + |p - c| / MOTION_LENGTH) where this is at
    most rho, since dT + dS p = (dT + dS c) + dS (p - c) and |dS (p - c)| = |dS| |p - c|."""
    dtx, dty = xf[0] - tr[1], xf[1] - tr[2]
    dsc, dss = xf[2] - tr[3], xf[3] - tr[4]
    cx, cy = tr[_CENTRE], tr[_CENTRE + 1]
    mx, my = dtx + dsc * cx - dss * cy, dty + dss * cx + dsc * cy
    return max(np.sqrt(mx * mx + my * my), np.sqrt(dsc * dsc + dss * dss) * MOTION_LENGTH)


@numba.njit(cache=True, inline="always")
def _map(xf, px, py):
    """Point of outline 1's unit frame in particle 2's: T + S p."""
    return xf[0] + xf[2] * px - xf[3] * py, xf[1] + xf[3] * px + xf[2] * py


@numba.njit(cache=True)
def _ray_hit(sp, xf, mapped, neg, pos, start, mx, my, tx, ty, tol):
    """Parameter u in (neg, pos) of outline sp (mapped by xf into particle 2's frame when
    ``mapped``) where t . (q(u) - M) = 0, given that it is < 0 at neg and > 0 at pos and
    monotone between: Newton's method from start, bisecting where a step leaves the
    bracket. Returns (ok, u, qx, qy), q the point at u: the last evaluation moved on by the
    last step along the tangent (within |q''| step^2 / 2 of q(u), the order of the error
    left in u; one evaluation of the outline fewer)."""
    u = start
    if not (neg < u < pos or pos < u < neg):
        u = 0.5 * (neg + pos)
    for _ in range(40):
        px, py, dx, dy = _point_tangent(sp, 0, u)
        if mapped:
            px, py = _map(xf, px, py)
            dx, dy = xf[2] * dx - xf[3] * dy, xf[3] * dx + xf[2] * dy
        g = tx * (px - mx) + ty * (py - my)
        if g == 0.0:
            return True, u, px, py
        if g < 0.0:
            neg = u
        else:
            pos = u
        dg = tx * dx + ty * dy
        if dg != 0.0 and abs(g / dg) <= tol:
            step = -g / dg
            return True, u + step, px + step * dx, py + step * dy
        un = u - g / dg if dg != 0.0 else 0.5 * (neg + pos)
        if not (neg < un < pos or pos < un < neg):
            un = 0.5 * (neg + pos)
        u = un
    return False, u, 0.0, 0.0


@numba.njit(cache=True, inline="always")
def _chord_angle(lo, hi, rot, tau):
    """The largest angle between a direction of [lo, hi] + rot and tau (rad)."""
    return abs(_wrap(0.5 * (lo + hi) + rot - tau)) + 0.5 * (hi - lo)


@numba.njit(cache=True, inline="always")
def _store_cone(tr, c, lo, hi):
    """The cone [lo, hi] (rad) into tr[c:c + 4] as ``_cos_chord_angle`` reads it."""
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    tr[c], tr[c + 1], tr[c + 2], tr[c + 3] = np.cos(mid), np.sin(mid), np.cos(half), np.sin(half)


@numba.njit(cache=True, inline="always")
def _cos_chord_angle(tr, c, ca, sa, tx, ty):
    """cos of the largest angle between the chord direction (tx, ty) and a direction of
    the cone stored at tr[c:c + 4] (``_CONE1``) turned by (ca, sa): the angle is the
    middle's angle theta plus the half-width w, cos(theta + w) = cos theta cos w -
    sin theta sin w (theta + w < 3 pi / 2: a cone is under pi / 2 wide). In place of two
    atan2 and a cos per call: a served touching row 0.85 against 0.93 us (means of six
    alternating replays of a packing step at 3.5 s, within the machine's noise)."""
    mx, my = ca * tr[c] - sa * tr[c + 1], sa * tr[c] + ca * tr[c + 1]
    return (mx * tx + my * ty) * tr[c + 2] - abs(mx * ty - my * tx) * tr[c + 3]


@numba.njit(cache=True, inline="always")
def _lens(s1, s2, xf, tr, o, ca, sa, tol1, tol2):
    """The features of the lens block at tr[o:] at xf, in particle 2's unit frame:
    (why, overlap, mx, my, nx, ny); warm starts, M, the rays' squared reach and the lens's
    radius updated in the block. why (``WHY``) is 0, or 12 where a Newton root leaves its
    box, 13 where a lens arc is not a graph over the chord (``_CHORD_MARGIN``), 14 where a
    ray search fails, 18 where a one-box lens's roots merged or swapped or its arcs'
    curvatures are no longer apart (``_bent_apart``)."""
    okp, up, vp, px, py = _newton_crossing(s1, s2, xf, 0, tr[o + _UP], 0, tr[o + _VP], tol1, tol2)
    okq, uq, vq, qx, qy = _newton_crossing(s1, s2, xf, 0, tr[o + _UQ], 0, tr[o + _VQ], tol1, tol2)
    b, c = o + _BOX_P, o + _BOX_Q
    if not (
        okp
        and okq
        and tr[b] <= up <= tr[b + 1]
        and tr[b + 2] <= vp <= tr[b + 3]
        and tr[c] <= uq <= tr[c + 1]
        and tr[c + 2] <= vq <= tr[c + 3]
    ):
        return 12, 0.0, 0.0, 0.0, 0.0, 0.0
    one_box = tr[o + _ONE_BOX] != 0.0
    if one_box and not (
        (uq - up) * (tr[o + _UQ] - tr[o + _UP]) > 0.0
        and (vq - vp) * (tr[o + _VQ] - tr[o + _VP]) > 0.0
        and abs(uq - up) > 4.0 * tol1
        and abs(vq - vp) > 4.0 * tol2
    ):
        return 18, 0.0, 0.0, 0.0, 0.0, 0.0
    dx, dy = qx - px, qy - py
    d = np.sqrt(dx * dx + dy * dy)
    tx, ty = dx / d, dy / d
    cos_alpha = min(
        _cos_chord_angle(tr, o + _CONE1, ca, sa, tx, ty),
        _cos_chord_angle(tr, o + _CONE2, 1.0, 0.0, tx, ty),
    )
    if not cos_alpha > _SIN_MARGIN:  # alpha < pi / 2 - _CHORD_MARGIN
        return 13, 0.0, 0.0, 0.0, 0.0, 0.0
    if one_box and not _bent_apart(
        tr[o + _K1], tr[o + _K1 + 1], tr[o + _K2], tr[o + _K2 + 1], cos_alpha
    ):
        return 18, 0.0, 0.0, 0.0, 0.0, 0.0
    mx, my = 0.5 * (px + qx), 0.5 * (py + qy)
    ok1, un, ax, ay = _ray_hit(s1, xf, True, up, uq, tr[o + _UN], mx, my, tx, ty, tol1)
    ok2, vn, bx, by = _ray_hit(s2, xf, False, vp, vq, tr[o + _VN], mx, my, tx, ty, tol2)
    if not (ok1 and ok2):
        return 14, 0.0, 0.0, 0.0, 0.0, 0.0
    tr[o + _UP], tr[o + _VP], tr[o + _UQ], tr[o + _VQ] = up, vp, uq, vq
    tr[o + _UN], tr[o + _VN] = un, vn
    # the lens arcs lie within (|PQ| / 2) / cos(alpha) of M (graphs over the chord)
    tr[o + _MX], tr[o + _MY] = mx, my
    tr[o + _REACH] = max((ax - mx) ** 2 + (ay - my) ** 2, (bx - mx) ** 2 + (by - my) ** 2)
    tr[o + _RHO] = 0.5 * d / cos_alpha
    nx, ny = ty, -tx  # the chord rotated clockwise, toward particle 1 (at T)
    if nx * xf[0] + ny * xf[1] < 0.0:
        nx, ny = -nx, -ny
    return 0, np.sqrt((ax - bx) ** 2 + (ay - by) ** 2), mx, my, nx, ny


@numba.njit(cache=True, inline="always")
def _drop(tr, why):
    """Drop the track, for the reason ``WHY[why]``; one that moved its radius turns stale
    (its crossings start the next call's ``renew_touching``, or ``build_apart``)."""
    tr[_STATE] = _STALE if why == 11 else _NONE
    tr[_WHY] = why


@numba.njit(cache=True, inline="always")
def tracked_features(s1, s2, xf, tr, size2, x2, y2, c2, n2, row):
    """Features of a tracked pair into row (6,) (point world-local, origin O1), from the
    track slots tr (updated); xf = (Tx, Ty, S cos, S sin) maps particle 1's unit frame
    into particle 2's, (x2, y2, c2, n2, size2) particle 2's frame. Of several lenses, the
    deepest (as the plain kernel's regions). Returns False (row untouched, track dropped)
    when the certificate does not hold at xf."""
    state = tr[_STATE]
    if state != _TOUCHING and state != _APART:
        return False
    if _track_motion(xf, tr) * (1.0 + 1e-12) + 1e-15 >= tr[_R]:
        _drop(tr, 11)
        return False
    if state == _APART:
        for k in range(6):
            row[k] = 0.0
        tr[_LIFE] += 1.0
        return True
    w1 = _leaf_range(s1, 0, int(s1[_NLEAF]))[2]
    w2 = _leaf_range(s2, 0, int(s2[_NLEAF]))[2]
    tol1, tol2 = _NEWTON_TOL * w1, _NEWTON_TOL * w2
    inv = 1.0 / np.sqrt(xf[2] * xf[2] + xf[3] * xf[3])
    ca, sa = xf[2] * inv, xf[3] * inv  # outline 1's rotation in particle 2's frame
    nl = int(tr[_NLENS])
    best = -1.0
    bx = by = bnx = bny = 0.0
    for j in range(nl):
        why, ov, mx, my, nx, ny = _lens(s1, s2, xf, tr, _LENS0 + j * _LW, ca, sa, tol1, tol2)
        if why:
            _drop(tr, why)
            return False
        if ov > best:
            best, bx, by, bnx, bny = ov, mx, my, nx, ny
    # each lens's rays meet its own arcs before any other lens's (the plain rays take the
    # nearest hit inside the other particle)
    for j in range(nl):
        o = _LENS0 + j * _LW
        for k in range(nl):
            if k == j:
                continue
            q = _LENS0 + k * _LW
            sep = np.sqrt((tr[o + _MX] - tr[q + _MX]) ** 2 + (tr[o + _MY] - tr[q + _MY]) ** 2)
            if not np.sqrt(tr[o + _REACH]) < sep - tr[q + _RHO]:
                _drop(tr, 15)
                return False
    row[0] = 1.0
    row[1] = size2 * best
    row[2] = x2 + size2 * (c2 * bx - n2 * by)
    row[3] = y2 + size2 * (n2 * bx + c2 * by)
    row[4], row[5] = c2 * bnx - n2 * bny, n2 * bnx + c2 * bny
    tr[_LIFE] += 1.0
    return True


@numba.njit(cache=True)
def _start(tr, xf, state, r, cx, cy):
    """Start a track: its reference map, state, radius and motion centre (outline 1's
    unit frame), no call served yet."""
    tr[_STATE] = state
    tr[1], tr[2], tr[3], tr[4] = xf[0], xf[1], xf[2], xf[3]
    tr[_R] = r
    tr[_CENTRE], tr[_CENTRE + 1] = cx, cy
    tr[_LIFE] = 0.0


@numba.njit(cache=True)
def refuse(tr, why):
    """Refuse tracking for ``RETRY_CALLS`` calls, for the reason ``WHY[why]``."""
    tr[_STATE] = _REFUSED
    tr[_WAIT] = RETRY_CALLS
    tr[_WHY] = why


@numba.njit(cache=True)
def may_build(tr):
    """Whether a track may be built now: none is held and a refusal's wait is over (each
    call counts one off the wait)."""
    state = tr[_STATE]
    if state == _NONE:
        return True
    if state == _REFUSED:
        tr[_WAIT] -= 1.0
        return tr[_WAIT] <= 0.0
    return False


@numba.njit(cache=True)
def build_apart(s1, s2, xf, scale, tr, stack):
    """Track a pair without crossing or containment at xf: the largest radius up to
    R_MAX (at least ``R_APART``) with no point pair within it (``clearance``), about the
    point c of outline 1 where the line of centres leaves it for a pair of equal sizes
    (the line's point a fraction scale / (1 + scale) of the way to particle 2's centre)."""
    boxes = np.zeros((1, 4), np.int64)
    s2_ = xf[2] * xf[2] + xf[3] * xf[3]
    f = -scale / ((1.0 + scale) * s2_)  # particle 2's centre in outline 1's frame: S^-1 (-T)
    cx, cy = f * (xf[2] * xf[0] + xf[3] * xf[1]), f * (-xf[3] * xf[0] + xf[2] * xf[1])
    r = clearance(s1, s2, xf, scale, R_MAX, R_APART, boxes, 0, cx, cy, stack)
    if r >= R_APART:
        _start(tr, xf, _APART, r, cx, cy)
        tr[_NLENS] = 0.0
        return True
    refuse(tr, 1)
    return False


@numba.njit(cache=True)
def _box(sp, u, speed, w, half):
    """(first leaf, leaf count, lo, hi) of the box of whole leaves covering the parameters
    within half / speed of u on sp (speed |dq/du| at u, leaf width w): about ``half`` of arc
    on either side (the clearance check, not this estimate, makes the certificate); count 0
    when wider than 2 ``MAX_BOX_LEAVES`` + 1 leaves."""
    h = half / speed
    i_lo, i_hi = int(np.floor((u - h) / w)), int(np.floor((u + h) / w))
    if i_hi - i_lo > 2 * MAX_BOX_LEAVES:
        return 0, 0, 0.0, 0.0
    return i_lo, i_hi - i_lo + 1, i_lo * w, (i_hi + 1) * w


@numba.njit(cache=True)
def build_touching(s1, s2, xf, scale, tr, par, stack):
    """Track a pair of one to ``MAX_LENSES`` lenses at xf from their crossings'
    parameters par (nl, 4) = (u1, v1, u2, v2) per lens (outline 1, outline 2;
    ``_tree_kernels._boundary_par``). One box per lens first, from R_MAX down to the
    two-box radius; then a box per crossing from min(R_MAX, R_LENS depth) (the shallowest
    lens's depth, estimated between the arcs' parameter midpoints), each halved up to
    ``R_HALVINGS`` times where a failure shrinks with r (module docstring). Returns True
    when the certificate holds (track slots written), else refuses the pair for a while."""
    nl = par.shape[0]
    n1, n2 = int(s1[_NLEAF]), int(s2[_NLEAF])
    per1 = _leaf_range(s1, 0, n1)[2] * n1
    per2 = _leaf_range(s2, 0, n2)[2] * n2
    lens = np.empty((nl, 4))
    depth = np.inf
    cx = cy = 0.0  # the motion bound's centre: the mean of the lens arcs' midpoints
    for j in range(nl):
        up, vp, uq, vq = par[j, 0], par[j, 1], par[j, 2], par[j, 3]
        # Q on the branch nearest P: the short lens arcs
        uq -= per1 * np.round((uq - up) / per1)
        vq -= per2 * np.round((vq - vp) / per2)
        if uq == up or vq == vp:
            refuse(tr, 2)
            return False
        lens[j, 0], lens[j, 1], lens[j, 2], lens[j, 3] = up, vp, uq, vq
        # the lens arcs lie inside the other particle (at their midpoints)
        ax, ay, _, _ = _point_tangent(s1, 0, 0.5 * (up + uq))
        cx, cy = cx + ax / nl, cy + ay / nl
        ax, ay = _map(xf, ax, ay)
        bx, by, _, _ = _point_tangent(s2, 0, 0.5 * (vp + vq))
        # particle 2's point in particle 1's unit frame: p = S^-1 (q - T)
        s2_ = xf[2] * xf[2] + xf[3] * xf[3]
        qx, qy = bx - xf[0], by - xf[1]
        bx1, by1 = (xf[2] * qx + xf[3] * qy) / s2_, (-xf[3] * qx + xf[2] * qy) / s2_
        if not (_gauge(s2, ax, ay) < 0.0 and _gauge(s1, bx1, by1) < 0.0):
            refuse(tr, 3)
            return False
        depth = min(depth, np.sqrt((ax - bx) ** 2 + (ay - by) ** 2))
    r_two = min(R_MAX, R_LENS * depth)
    if not r_two > 0.0:
        refuse(tr, 2)
        return False
    # one box per lens where that allows a larger radius than the crossings' boxes
    if (
        R_MAX > r_two
        and _halvings(s1, s2, xf, scale, tr, lens, R_MAX, r_two, True, cx, cy, stack) == 0
    ):
        return True
    r_stop = r_two * 0.5 ** (R_HALVINGS + 1)
    why = _halvings(s1, s2, xf, scale, tr, lens, r_two, r_stop, False, cx, cy, stack)
    if why == 0:
        return True
    if r_two >= R_MAX and (why == 6 or why == 7):
        # a deep lens whose arcs stay close to parallel (a bump in a pocket): the crossings'
        # boxes share a tangent direction, one box for both may still certify
        if _halvings(s1, s2, xf, scale, tr, lens, R_MAX, 0.0, True, cx, cy, stack) == 0:
            return True
    refuse(tr, why)
    return False


@numba.njit(cache=True)
def _halvings(s1, s2, xf, scale, tr, lens, r, r_stop, one_box, cx, cy, stack):
    """``_certify`` from r, up to R_HALVINGS + 1 tries while r > r_stop, each next r at
    most half the last and at most the radius its clearance found, on the failures that
    shrink with r (with one box: a box too wide, boxes overlapping, the clearance, arcs
    not graphs or not bent apart; with a box per crossing: the boxes' cones, their
    overlap, the clearance). Returns 0 (track written) or the last failure's ``WHY``."""
    why = 0
    for _ in range(R_HALVINGS + 1):
        if not r > r_stop:
            break
        why, rho = _certify(s1, s2, xf, scale, tr, lens, r, one_box, cx, cy, stack)
        if why == 0:
            return 0
        if one_box:
            retry = why == 5 or why == 7 or why == 8 or why == 9 or why == 17
        else:
            retry = why == 6 or why == 7 or why == 8
        if not retry:
            break
        r = min(0.5 * r, rho)
    return why


@numba.njit(cache=True)
def renew_touching(s1, s2, xf, scale, tr, stack):
    """A stale touching track (``_STALE``, lenses kept) certified afresh at xf: each lens's
    crossings by Newton's method from the stale ones, then ``build_touching``'s certificate
    at xf, which alone proves they are all the crossings (the stale certificate says
    nothing past its radius); the rays' warm starts are kept. Replaces a list-path call on
    a list gone stale under the track, plus a build (measured on the packing's bed at
    3.5 s: 16 us against 29 us per touching pair). Returns False (track refused or
    dropped) where a Newton solve fails or the certificate does not hold."""
    nl = int(tr[_NLENS])
    n1, n2 = int(s1[_NLEAF]), int(s2[_NLEAF])
    tol1 = _NEWTON_TOL * _leaf_range(s1, 0, n1)[2]
    tol2 = _NEWTON_TOL * _leaf_range(s2, 0, n2)[2]
    par = np.empty((nl, 4))
    rays = np.empty((nl, 2))
    for j in range(nl):
        o = _LENS0 + j * _LW
        okp, up, vp, _, _ = _newton_crossing(s1, s2, xf, 0, tr[o + _UP], 0, tr[o + _VP], tol1, tol2)
        okq, uq, vq, _, _ = _newton_crossing(s1, s2, xf, 0, tr[o + _UQ], 0, tr[o + _VQ], tol1, tol2)
        if not (okp and okq):
            tr[_STATE] = _NONE
            tr[_WHY] = 12
            return False
        par[j, 0], par[j, 1], par[j, 2], par[j, 3] = up, vp, uq, vq
        rays[j, 0], rays[j, 1] = tr[o + _UN], tr[o + _VN]
    if not build_touching(s1, s2, xf, scale, tr, par, stack):
        return False
    for j in range(nl):
        o = _LENS0 + j * _LW
        tr[o + _UN], tr[o + _VN] = rays[j, 0], rays[j, 1]
    return True


@numba.njit(cache=True, inline="always")
def _overlap_mod(a, b, c, d, per):
    """Whether the intervals [a, b] and [c, d] (each shorter than per) meet on a circle of
    circumference per."""
    shift = per * np.floor((c - a) / per)
    c, d = c - shift, d - shift  # a <= c < a + per
    return c <= b or d >= a + per


@numba.njit(cache=True)
def _certify(s1, s2, xf, scale, tr, lens, r, one_box, cx, cy, stack):
    """The certificate of radius r for the lenses (nl, 4) = (uP, vP, uQ, vQ) (Q on P's
    branch), with a box around each crossing, or with ``one_box`` one box per lens holding
    both crossings (the arcs' curvatures as graphs over P Q apart, ``_bent_apart``), the
    motion bound about c = (cx, cy) (outline 1's unit frame): (why, rho). why 0: the track
    is written, with the radius rho in [r / 2, r] that the clearance found for these boxes
    (every other test holds for any radius below r); else the failure's ``WHY`` index,
    and where the clearance failed (8) rho bounds every radius it could pass with these
    boxes (else rho = r)."""
    nl = lens.shape[0]
    n1, n2 = int(s1[_NLEAF]), int(s2[_NLEAF])
    w1 = _leaf_range(s1, 0, n1)[2]
    w2 = _leaf_range(s2, 0, n2)[2]
    per1, per2 = w1 * n1, w2 * n2
    rot = np.arctan2(xf[3], xf[2])
    # the largest relative rotation: |dS| = 2 scale sin(dphi / 2) <= r / MOTION_LENGTH
    dphi = 2.0 * np.arcsin(min(1.0, r / (2.0 * scale * MOTION_LENGTH)))
    lims = np.zeros((2 * nl, 4))  # (u lo, u hi, v lo, v hi) per crossing's box
    for c in range(2 * nl):
        u, v = lens[c // 2, 2 * (c % 2)], lens[c // 2, 2 * (c % 2) + 1]
        _, _, dx1, dy1 = _point_tangent(s1, 0, u)
        tx1, ty1 = xf[2] * dx1 - xf[3] * dy1, xf[3] * dx1 + xf[2] * dy1
        _, _, tx2, ty2 = _point_tangent(s2, 0, v)
        sp1, sp2 = np.sqrt(tx1 * tx1 + ty1 * ty1), np.sqrt(tx2 * tx2 + ty2 * ty2)
        sin_t = abs(tx1 * ty2 - ty1 * tx2) / (sp1 * sp2)
        if not (sin_t > 0.0):
            return 4, r
        half = BOX_FACTOR * r / sin_t
        i0, ni, ulo, uhi = _box(s1, u, sp1, w1, half)
        j0, nj, vlo, vhi = _box(s2, v, sp2, w2, half)
        if ni == 0 or nj == 0:
            return 5, r
        if not one_box:
            # at most one crossing in the box: tangent cones with no line direction in common
            a_lo, a_hi, _, _ = _cone(s1, i0, ni, stack)
            b_lo, b_hi, _, _ = _cone(s2, j0, nj, stack)
            if not (np.isfinite(a_lo) and np.isfinite(b_lo)):
                return 6, r
            gap = _wrap(0.5 * (a_lo + a_hi) + rot - 0.5 * (b_lo + b_hi))
            gap = abs(gap - np.pi * np.round(gap / np.pi))
            if gap - 0.5 * (a_hi - a_lo) - 0.5 * (b_hi - b_lo) <= dphi + 1e-9:
                return 6, r
        lims[c, 0], lims[c, 1], lims[c, 2], lims[c, 3] = ulo, uhi, vlo, vhi
    if one_box:  # a lens's box: from the first crossing's box to the other's
        for j in range(nl):
            p, q = 2 * j, 2 * j + 1
            for k in (0, 2):  # (lo, hi) on outline 1, then on outline 2
                lims[p, k] = min(lims[p, k], lims[q, k])
                lims[p, k + 1] = max(lims[p, k + 1], lims[q, k + 1])
            lims[q] = lims[p]
    nb = nl if one_box else 2 * nl
    boxes = np.zeros((nb, 4), np.int64)
    for b in range(nb):
        c = 2 * b if one_box else b
        i0, j0 = int(np.round(lims[c, 0] / w1)), int(np.round(lims[c, 2] / w2))
        boxes[b, 0], boxes[b, 1] = i0 % n1, int(np.round(lims[c, 1] / w1)) - i0
        boxes[b, 2], boxes[b, 3] = j0 % n2, int(np.round(lims[c, 3] / w2)) - j0
    # disjoint boxes on each outline; each lens's boxes and lens span less than a turn
    for c in range(2 * nl):
        for e in range(c + 1, 2 * nl):
            if one_box and e == c + 1 and c % 2 == 0:
                continue  # a lens's two crossings share its box
            if _overlap_mod(lims[c, 0], lims[c, 1], lims[e, 0], lims[e, 1], per1):
                return 7, r
            if _overlap_mod(lims[c, 2], lims[c, 3], lims[e, 2], lims[e, 3], per2):
                return 7, r
    for j in range(nl):
        p, q = 2 * j, 2 * j + 1
        if max(lims[p, 1], lims[q, 1]) - min(lims[p, 0], lims[q, 0]) >= per1:
            return 7, r
        if max(lims[p, 3], lims[q, 3]) - min(lims[p, 2], lims[q, 2]) >= per2:
            return 7, r
    # lens cones over the boxes and the lens, oriented from P to Q; with one box, the
    # oriented curvature bounds of its arcs (outline 1's in particle 2's frame)
    cones = np.empty((nl, 8))
    for j in range(nl):
        p, q = 2 * j, 2 * j + 1
        up, vp, uq, vq = lens[j, 0], lens[j, 1], lens[j, 2], lens[j, 3]
        lo1, hi1 = min(lims[p, 0], lims[q, 0]), max(lims[p, 1], lims[q, 1])
        lo2, hi2 = min(lims[p, 2], lims[q, 2]), max(lims[p, 3], lims[q, 3])
        i_lo, j_lo = int(np.round(lo1 / w1)), int(np.round(lo2 / w2))
        c_lo, c_hi, k1lo, k1hi = _cone(s1, i_lo, int(np.round((hi1 - lo1) / w1)), stack)
        d_lo, d_hi, k2lo, k2hi = _cone(s2, j_lo, int(np.round((hi2 - lo2) / w2)), stack)
        if not (np.isfinite(c_lo) and np.isfinite(d_lo)):  # each spans pi / 2 or more
            return 9, r
        k1lo, k1hi = k1lo / scale, k1hi / scale
        if uq < up:
            c_lo, c_hi = c_lo + np.pi, c_hi + np.pi
            k1lo, k1hi = -k1hi, -k1lo
        if vq < vp:
            d_lo, d_hi = d_lo + np.pi, d_hi + np.pi
            k2lo, k2hi = -k2hi, -k2lo
        cones[j, 0], cones[j, 1], cones[j, 2], cones[j, 3] = c_lo, c_hi, d_lo, d_hi
        cones[j, 4], cones[j, 5], cones[j, 6], cones[j, 7] = k1lo, k1hi, k2lo, k2hi
        if one_box:
            px, py, _, _ = _point_tangent(s2, 0, vp)
            qx, qy, _, _ = _point_tangent(s2, 0, vq)
            tau = np.arctan2(qy - py, qx - px)
            alpha = max(_chord_angle(c_lo, c_hi, rot, tau), _chord_angle(d_lo, d_hi, 0.0, tau))
            if not alpha < 0.5 * np.pi - _CHORD_MARGIN:
                return 9, r
            if not _bent_apart(k1lo, k1hi, k2lo, k2hi, np.cos(alpha)):
                return 17, r
    rho = clearance(s1, s2, xf, scale, r, 0.5 * r, boxes, nb, cx, cy, stack)
    if not rho >= 0.5 * r:
        return 8, rho
    _start(tr, xf, _TOUCHING, rho, cx, cy)
    tr[_NLENS] = nl
    for j in range(nl):
        o = _LENS0 + j * _LW
        p, q = 2 * j, 2 * j + 1
        up, vp, uq, vq = lens[j, 0], lens[j, 1], lens[j, 2], lens[j, 3]
        tr[o + _UP], tr[o + _VP], tr[o + _UQ], tr[o + _VQ] = up, vp, uq, vq
        tr[o + _UN], tr[o + _VN] = 0.5 * (up + uq), 0.5 * (vp + vq)
        tr[o + _BOX_P], tr[o + _BOX_P + 1] = lims[p, 0], lims[p, 1]
        tr[o + _BOX_P + 2], tr[o + _BOX_P + 3] = lims[p, 2], lims[p, 3]
        tr[o + _BOX_Q], tr[o + _BOX_Q + 1] = lims[q, 0], lims[q, 1]
        tr[o + _BOX_Q + 2], tr[o + _BOX_Q + 3] = lims[q, 2], lims[q, 3]
        _store_cone(tr, o + _CONE1, cones[j, 0], cones[j, 1])
        _store_cone(tr, o + _CONE2, cones[j, 2], cones[j, 3])
        tr[o + _ONE_BOX] = 1.0 if one_box else 0.0
        tr[o + _K1], tr[o + _K1 + 1] = cones[j, 4], cones[j, 5]
        tr[o + _K2], tr[o + _K2 + 1] = cones[j, 6], cones[j, 7]
    return 0, rho


@numba.njit(cache=True, inline="always")
def _bent_apart(k1lo, k1hi, k2lo, k2hi, cos_alpha):
    """Whether two arcs that are graphs y1(x), y2(x) over a chord, with tangents within
    alpha (< pi / 2) of it and signed curvatures (oriented along the chord) in [k1lo, k1hi]
    and [k2lo, k2hi], have y1'' - y2'' of one sign: then y1 - y2 has at most two zeros, so
    the arcs cross at most twice. y'' = curvature / cos^3(tangent angle), the factor in
    [1, 1 / cos^3 alpha]."""
    m = 1.0 / cos_alpha**3
    lo1, hi1 = min(k1lo, k1lo * m), max(k1hi, k1hi * m)
    lo2, hi2 = min(k2lo, k2lo * m), max(k2hi, k2hi * m)
    return lo1 - hi2 > 0.0 or hi1 - lo2 < 0.0


@numba.njit(cache=True, inline="always")
def smooth_pair(s1, s2):
    """Whether a pair of shapes may be tracked (no polygon)."""
    return s1[_KIND] != POLYGON and s2[_KIND] != POLYGON
