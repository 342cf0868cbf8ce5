"""Exact contact kernels for Fourier grains, polygons and mixed pairs (paper Appendix A).

The entry points of the generic kernels; ``pair`` is defined here, ``pack_shape``
and ``wall`` are re-exported from the modules that hold them:

- ``_shape_layout``: layout of a packed shape, its boundary point and gauge;
- ``_packing``: ``pack_shape`` (tables of a template, Python);
- ``_support``: support functions and bounds;
- ``_walk``: boundary walks that find the crossings of two outlines;
- ``_regions``: crossings grouped into overlap regions (union-find);
- ``_features``: the features of a region (chord, line searches, containment);
- ``_wall_kernels``: particle-wall features.

A pair: the bounding circles and the separating axis along the centre line
reject most candidates; otherwise boundary 1 is walked against particle 2's
gauge. The second boundary is walked too when either shape is a polygon (a
smooth walker can step over a corner) or when the first walk found fewer than
two crossings; it skips crossings already found by the first. More than two
crossings are grouped into overlap regions and the region of the largest
overlap is reported (docs/contact-geometry.md). Coincident centroids (identical
particles, or a concentric pair of any shapes and angles) skip the walks and get the
containment contact with n = (1, 0): a walk of two coincident outlines sees only
rounding noise.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import prange

from ._coherent_kernels import CACHE_WIDTH, cached_crossings
from ._features import _containment, _region_features
from ._packing import pack_shape
from ._regions import _CROSS_W, _LABEL, _PAR1, _PAR2, _group_regions
from ._shape_layout import (
    _KIND,
    _RB,
    POLYGON,
    _from_unit,
    _point,
    _to_unit,
    _unit1_to_unit2,
    unit1_to_unit2_tuple,
)
from ._sincos import sincos_any
from ._support import _support_bound
from ._threads import chunk_bounds, use_threads
from ._tracked_kernels import (
    _NLENS,
    APART,
    BUILD_AGREE,
    MAX_LENSES,
    STALE,
    TOUCHING,
    TRACK_SLOTS,
    TRACK_WIDTH,
    build_apart,
    build_touching,
    may_build,
    refuse,
    renew_touching,
    smooth_pair,
    tracked_features,
)
from ._tree_kernels import tree_crossings, tree_scratch
from ._tree_queries import inside
from ._walk import _polygon_crossings, _walk_boundary
from ._wall_kernels import wall

__all__ = ["pack_shape", "pair", "wall"]

_MAX_CROSS = 32  # boundary intersections kept per pair


class PairScratch(NamedTuple):
    """Scratch buffers of one thread's pairs (``_pair_scratch``).

    roots (2 _MAX_CROSS,): walk roots; cross (2 _MAX_CROSS, _CROSS_W): crossings of
    the pair (``_regions`` columns); known (_MAX_CROSS, 2): walk 1's crossings in
    particle 2's unit frame (walk path); tcross (2 _MAX_CROSS, 4), stack, pending: the
    outline trees' descent (``_tree_kernels``).
    """

    roots: np.ndarray
    cross: np.ndarray
    known: np.ndarray
    tcross: np.ndarray
    stack: np.ndarray
    pending: np.ndarray


@numba.njit(cache=True, inline="always")
def _pair_scratch():
    """A new PairScratch."""
    stack, pending = tree_scratch()
    return PairScratch(
        np.empty(2 * _MAX_CROSS),
        np.empty((2 * _MAX_CROSS, _CROSS_W)),
        np.empty((_MAX_CROSS, 2)),
        np.empty((2 * _MAX_CROSS, 4)),
        stack,
        pending,
    )


@numba.njit(cache=True)
def _pair_crossings(s1, s2, f1, f2, scratch, walk_only=False, cache=None, skin=0.0):
    """Boundary crossings of a pair into scratch.cross (world-local point, boundary
    parameters); their count. From the outline trees, or the walks where the trees' descent
    overflows its stack.

    f1 = (0, 0, cos, sin, size) of particle 1, f2 = (x2, y2, cos, sin, size) of particle
    2 (world-local, origin O1). cache: the pair's near-node row (``_coherent_kernels``,
    skin in particle 2's unit frame) or None for the full descent.
    """
    if walk_only:
        return _walk_crossings(s1, s2, f1, f2, scratch)
    c1, n1, size1 = f1[2], f1[3], f1[4]
    x2, y2, c2, n2, size2 = f2[0], f2[1], f2[2], f2[3], f2[4]
    xf12 = _unit1_to_unit2(c1, n1, size1, x2, y2, c2, n2, size2)
    tc = scratch.tcross
    if cache is None:
        nc = tree_crossings(
            s1, s2, xf12, size1 / size2, tc, scratch.roots, scratch.stack, scratch.pending
        )
    else:
        nc = cached_crossings(
            s1, s2, xf12, size1 / size2, skin, cache, tc, scratch.roots, scratch.stack,
            scratch.pending,
        )  # fmt: skip
    if nc < 0:
        return _walk_crossings(s1, s2, f1, f2, scratch)
    cross = scratch.cross
    for k in range(nc):
        cross[k, 0], cross[k, 1] = _from_unit(tc[k, 0], tc[k, 1], x2, y2, c2, n2, size2)
        cross[k, _PAR1], cross[k, _PAR2] = tc[k, 2], tc[k, 3]
    return nc


@numba.njit(cache=True)
def _walk_crossings(s1, s2, f1, f2, scratch):
    """Boundary crossings of a pair by walking the boundaries (the path before the outline
    trees; the reference of tests/test_geometry_trees.py): into scratch.cross[:, :2]
    (world-local, parameters NaN); their count.

    f1 = (0, 0, cos, sin, size) of particle 1, f2 = (x2, y2, cos, sin, size) of particle
    2 (world-local, origin O1).
    """
    roots, cross, known = scratch.roots, scratch.cross, scratch.known
    c1, n1, size1 = f1[2], f1[3], f1[4]
    x2, y2, c2, n2, size2 = f2[0], f2[1], f2[2], f2[3], f2[4]
    xf12 = _unit1_to_unit2(c1, n1, size1, x2, y2, c2, n2, size2)
    cd, sd = c2 * c1 + n2 * n1, c2 * n1 - n2 * c1  # cos, sin of th1 - th2
    s12 = size1 / size2
    if s1[_KIND] == POLYGON and s2[_KIND] == POLYGON:
        nc = _polygon_crossings(s1, s2, xf12, known)
        for k in range(nc):
            cross[k, 0], cross[k, 1] = _from_unit(known[k, 0], known[k, 1], x2, y2, c2, n2, size2)
            cross[k, _PAR1] = cross[k, _PAR2] = np.nan
        return nc
    nc = _walk_boundary(s1, s2, xf12, s12, known, 0, roots, known)
    for k in range(nc):
        cross[k, 0], cross[k, 1] = _from_unit(known[k, 0], known[k, 1], 0.0, 0.0, c1, n1, size1)
        # the same point in particle 2's unit frame, for the second walk to skip
        known[k, 0], known[k, 1] = _to_unit(cross[k, 0], cross[k, 1], x2, y2, c2, n2, size2)
    ncross = nc
    # walk 2: a smooth walker can step over a polygon corner; between smooth curves
    # every crossing is a sign change on both walks, so walk 2 only rechecks pairs
    # where walk 1 found fewer than two crossings (apart, tangent, or a missed lens)
    if nc < 2 or s1[_KIND] == POLYGON or s2[_KIND] == POLYGON:
        s21 = size2 / size1
        xf21 = np.empty(4)
        xf21[0], xf21[1] = _to_unit(x2, y2, 0.0, 0.0, c1, n1, size1)
        xf21[2], xf21[3] = s21 * cd, -s21 * sd
        sub = cross[ncross:]
        nb = _walk_boundary(s2, s1, xf21, s21, known, nc, roots, sub)
        for k in range(nb):
            sub[k, 0], sub[k, 1] = _from_unit(sub[k, 0], sub[k, 1], x2, y2, c2, n2, size2)
        ncross += nb
    for k in range(ncross):
        cross[k, _PAR1] = cross[k, _PAR2] = np.nan
    return ncross


@numba.njit(cache=True, inline="always")
def _pair_frames(s1, s2, pose1, pose2, size1, size2):
    """Cheap rejection of a pair and its frames: (go, c1, n1, c2, n2, x2, y2, dist).

    go False when the bounding circles or the separating axis along the centre line
    (convex hulls apart) reject the pair; (c, n) the cos, sin of each angle, (x2, y2)
    O2 - O1 (world-local, origin O1), dist = |O2 - O1|.
    """
    x2, y2 = pose2[0] - pose1[0], pose2[1] - pose1[1]
    dist = np.sqrt(x2 * x2 + y2 * y2)
    if dist >= size1 * s1[_RB] + size2 * s2[_RB]:
        return False, 1.0, 0.0, 1.0, 0.0, x2, y2, dist
    n1, c1 = sincos_any(pose1[2])
    n2, c2 = sincos_any(pose2[2])
    if dist > 0.0:  # separating axis along the centre line (convex hulls apart)
        ux, uy = x2 / dist, y2 / dist
        h1 = _support_bound(s1, c1 * ux + n1 * uy, -n1 * ux + c1 * uy)
        h2 = _support_bound(s2, -(c2 * ux + n2 * uy), -(-n2 * ux + c2 * uy))
        if size1 * h1 + size2 * h2 < dist:
            return False, c1, n1, c2, n2, x2, y2, dist
    return True, c1, n1, c2, n2, x2, y2, dist


@numba.njit(cache=True)
def _one_inside(s1, s2, f1, f2):
    """Whether a boundary point of particle 1 lies inside particle 2, and one of 2 inside
    1 (frames world-local): for pairs without crossings, containment either way."""
    px, py = _point(s1, 0, 0.0)
    wx, wy = _from_unit(px, py, f1[0], f1[1], f1[2], f1[3], f1[4])
    qx, qy = _to_unit(wx, wy, f2[0], f2[1], f2[2], f2[3], f2[4])
    inside12 = inside(s2, qx, qy)
    px, py = _point(s2, 0, 0.0)
    wx, wy = _from_unit(px, py, f2[0], f2[1], f2[2], f2[3], f2[4])
    qx, qy = _to_unit(wx, wy, f1[0], f1[1], f1[2], f1[3], f1[4])
    inside21 = inside(s1, qx, qy)
    return inside12, inside21


@numba.njit(cache=True)
def _pair_one(
    s1, s2, size1, pose1, size2, pose2, row, scratch, walk_only=False, cache=None, skin=0.0
):
    """Features of one pair into row (6,), world coordinates; PairScratch given; the
    crossings from the walks instead of the outline trees with walk_only, through the
    pair's near-node row ``cache`` (skin: particle 2's unit frame) when given, and tracked
    (``_tracked_kernels``) when that row has the track's slots (width ``TRACK_WIDTH``).

    More than two crossings are grouped into overlap regions and the region with the
    largest overlap is reported.
    """
    for k in range(6):
        row[k] = 0.0
    ox, oy = pose1[0], pose1[1]  # local origin: centroid of particle 1 (precision)
    go, c1, n1, c2, n2, x2, y2, dist = _pair_frames(s1, s2, pose1, pose2, size1, size2)
    if cache is None:
        tr = scratch.roots[:0]
    else:
        tr = cache[CACHE_WIDTH:]  # the track's slots (none in a row of CACHE_WIDTH)
    track = tr.shape[0] >= TRACK_SLOTS and dist > 0.0 and smooth_pair(s1, s2)
    if not go:
        # hulls apart along the centre line (bounding circles overlap): tracked apart,
        # so the next calls skip this call's separating-axis test and _pair_one
        if track and dist < size1 * s1[_RB] + size2 * s2[_RB] and may_build(tr):
            xf = _unit1_to_unit2(c1, n1, size1, x2, y2, c2, n2, size2)
            build_apart(s1, s2, xf, size1 / size2, tr, scratch.stack)
        return
    xf = _unit1_to_unit2(c1, n1, size1, x2, y2, c2, n2, size2)
    f1 = np.array([0.0, 0.0, c1, n1, size1])
    f2 = np.array([x2, y2, c2, n2, size2])
    if dist == 0.0:  # coincident centroids: the containment rule with n = (1, 0)
        _containment(s1, s2, f1, f2, row)
        row[2] += ox
        row[3] += oy
        return
    ncross = _pair_crossings(s1, s2, f1, f2, scratch, walk_only, cache, skin)
    if ncross < 2:
        if ncross == 1:
            return  # tangency within the refinement tolerance: treated as no contact
        # no boundary crossing: containment or apart
        inside12, inside21 = _one_inside(s1, s2, f1, f2)
        if inside12 or inside21:
            _containment(s1, s2, f1, f2, row)
            row[2] += ox
            row[3] += oy
        elif track and may_build(tr):
            build_apart(s1, s2, xf, size1 / size2, tr, scratch.stack)
        return
    cross = scratch.cross
    if ncross > 2:
        _group_regions(s1, s2, f1, f2, cross, ncross)
    else:
        for k in range(ncross):
            cross[k, _LABEL] = 0.0
    best = -1.0
    for lab in range(ncross):
        if cross[lab, _LABEL] != lab:
            continue  # not a region's label
        ok, ov, mx, my, nx, ny = _region_features(s1, s2, f1, f2, cross, ncross, lab, scratch.roots)
        if ok and ov > best:
            best = ov
            row[0] = 1.0
            row[1] = ov
            row[2], row[3] = mx + ox, my + oy
            row[4], row[5] = nx, ny
    if track and row[0] == 1.0 and ncross <= 2 * MAX_LENSES and may_build(tr):
        _start_track(
            s1, s2, xf, size1, size2, x2, y2, c2, n2, ox, oy, cross, ncross, tr, row, scratch
        )


@numba.njit(cache=True)
def _start_track(s1, s2, xf, size1, size2, x2, y2, c2, n2, ox, oy, cross, ncross, tr, row, scratch):
    """Track a pair whose overlap regions are all lenses (two crossings each) from its
    crossings (labelled by region) and plain features row (world): the certificate of
    ``_tracked_kernels.build_touching``, then the tracked features at the same map, kept
    only when they agree with the plain ones."""
    nl = 0
    for k in range(ncross):
        nl += cross[k, _LABEL] == k
    par = np.empty((nl, 4))
    j = 0
    for k in range(ncross):
        if cross[k, _LABEL] != k:
            continue
        m = 0
        for e in range(ncross):
            if cross[e, _LABEL] == k:
                if m < 2:
                    par[j, 2 * m], par[j, 2 * m + 1] = cross[e, _PAR1], cross[e, _PAR2]
                m += 1
        if m != 2:
            return  # a region of more than two crossings: not tracked
        j += 1
    if np.isnan(par).any():
        refuse(tr, 16)  # a crossing from a leaf walk: no parameter on outline 2
        return
    if not build_touching(s1, s2, xf, size1 / size2, tr, par, scratch.stack):
        return
    check = np.empty(6)
    ok = tracked_features(s1, s2, xf, tr, size2, x2, y2, c2, n2, check)
    check[2] += ox
    check[3] += oy
    tol = BUILD_AGREE * size2
    if not (
        ok
        and abs(check[1] - row[1]) <= tol
        and abs(check[2] - row[2]) <= tol
        and abs(check[3] - row[3]) <= tol
        and abs(check[4] - row[4]) <= BUILD_AGREE
        and abs(check[5] - row[5]) <= BUILD_AGREE
    ):
        refuse(tr, 10)


@numba.njit(cache=True)
def _pair_rows(
    s1, s2, size1, pose1, size2, pose2, out, start, stop, cache=None, rows=None, skin=0.0
):
    """Rows start..stop-1 of a pair batch on the calling thread (pair i through the
    near-node row cache[rows[i]] when a cache is given)."""
    if cache is None:
        scratch = _pair_scratch()
        for i in range(start, stop):
            _pair_one(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], scratch)
    else:
        _cached_rows(s1, s2, size1, pose1, size2, pose2, out, start, stop, cache, rows, skin)


@numba.njit(cache=True)
def _cached_rows(s1, s2, size1, pose1, size2, pose2, out, start, stop, cache, rows, skin):
    """``_pair_rows`` through the cache rows: from the track, else ``_pair_one`` on the
    near-node list in a call of its own (``_cached_row``). Written out here and in
    ``listed_rows``, not as an inlined helper taking the batch's arrays: numba's inlining kept
    reference counts on every array argument, and a tracked row cost 0.25 against 0.10 us
    apart and 0.51 against 0.36 us touching (the committed bed's rows at a fixed pose)."""
    scratch = _pair_scratch()
    for i in range(start, stop):
        c = cache[rows[i]]
        if not _tracked_row(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], c):
            _cached_row(s1, s2, size1, pose1, size2, pose2, out, i, scratch, c, skin)


@numba.njit(cache=True)
def listed_rows(s1, s2, size1, pose1, size2, pose2, out, listed, cache=None, rows=None, skin=0.0):
    """The rows ``listed`` (indices) of a pair batch (``pair``'s arrays): the full descent,
    or through the near-node row cache[rows[i]] (skin in particle 2's unit frame) when a
    cache is given, from the pair's track first when the row has the track's slots. The
    loop is written out as ``_cached_rows``'s: a call per row taking the batch's arrays
    (the former ``pair_row``) made NetDEM's exact rows cost 1.41x GeoDEM's own on the
    irregular packing's settled bed (benchmarks/investigations/tangency_engine.py at 4.5 s
    with a table that certifies no cell, so that every row goes to exact geometry: the
    pair call 1.14 against GeoDEM's 0.81 ms a step; written out, 1.02 against 0.90)."""
    scratch = _pair_scratch()
    if cache is None:
        for j in range(len(listed)):
            i = listed[j]
            _pair_one(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], scratch)
        return
    for j in range(len(listed)):
        i = listed[j]
        c = cache[rows[i]]
        if not _tracked_row(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], c):
            _cached_row(s1, s2, size1, pose1, size2, pose2, out, i, scratch, c, skin)


@numba.njit(cache=True)
def _cached_row(s1, s2, size1, pose1, size2, pose2, out, i, scratch, cache, skin):
    """Row i through its near-node row ``cache`` (``_pair_one``), from a stale track
    renewed first where the row holds one (``_renewed_row``)."""
    if cache.shape[0] >= TRACK_WIDTH and cache[CACHE_WIDTH] == STALE:
        if _renewed_row(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], scratch, cache):
            return
    _pair_one(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], scratch, False, cache, skin)


@numba.njit(cache=True)
def _renewed_row(s1, s2, size1, pose1, size2, pose2, row, scratch, cache):
    """The features of a pair from its stale track certified afresh at this pose
    (``_tracked_kernels.renew_touching``; a pair apart: ``build_apart`` and no containment
    either way), or False (the track dropped or refused, row undefined)."""
    tr = cache[CACHE_WIDTH:]
    n1, c1 = sincos_any(pose1[2])
    n2, c2 = sincos_any(pose2[2])
    x2, y2 = pose2[0] - pose1[0], pose2[1] - pose1[1]
    if x2 == 0.0 and y2 == 0.0:
        tr[0] = 0.0
        return False
    xf = _unit1_to_unit2(c1, n1, size1, x2, y2, c2, n2, size2)
    if tr[_NLENS] == 0.0:  # a pair apart
        if not build_apart(s1, s2, xf, size1 / size2, tr, scratch.stack):
            tr[0] = 0.0  # not refused: touching now, the near-node path may track it
            return False
        f1 = np.array([0.0, 0.0, c1, n1, size1])
        f2 = np.array([x2, y2, c2, n2, size2])
        inside12, inside21 = _one_inside(s1, s2, f1, f2)
        if inside12 or inside21:
            tr[0] = 0.0
            return False
        for k in range(6):
            row[k] = 0.0
        return True
    if not renew_touching(s1, s2, xf, size1 / size2, tr, scratch.stack):
        return False
    if not tracked_features(s1, s2, xf, tr, size2, x2, y2, c2, n2, row):
        return False
    row[2] += pose1[0]
    row[3] += pose1[1]
    return True


@numba.njit(cache=True, inline="always")
def _tracked_row(s1, s2, size1, pose1, size2, pose2, row, cache):
    """The features of a pair into row from its track (``_tracked_kernels``; cache: its
    cache row), or False (row undefined) where the pair holds no valid track. Kept apart
    from ``_pair_one`` and inlined with ``_cached_rows`` and ``tracked_features``: a numba call
    taking arrays costs about 0.1 us, as much as a tracked pair apart (measured)."""
    if cache.shape[0] < TRACK_WIDTH or not smooth_pair(s1, s2):
        return False
    # the frames without _pair_frames' separating-axis test (the track decides)
    x2, y2 = pose2[0] - pose1[0], pose2[1] - pose1[1]
    dist = np.sqrt(x2 * x2 + y2 * y2)
    if dist >= size1 * s1[_RB] + size2 * s2[_RB]:  # bounding circles apart, any state
        for k in range(6):
            row[k] = 0.0
        return True
    tr = cache[CACHE_WIDTH:]
    if (tr[0] != TOUCHING and tr[0] != APART) or dist == 0.0:
        return False
    n1, c1 = sincos_any(pose1[2])
    n2, c2 = sincos_any(pose2[2])
    xf = unit1_to_unit2_tuple(c1, n1, size1, x2, y2, c2, n2, size2)
    if not tracked_features(s1, s2, xf, tr, size2, x2, y2, c2, n2, row):
        return False
    if row[0] == 1.0:
        row[2] += pose1[0]
        row[3] += pose1[1]
    return True


@numba.njit(cache=True, parallel=True)
def _pair_parallel(
    s1, s2, size1, pose1, size2, pose2, out, bounds, cache=None, rows=None, skin=0.0
):
    """A pair batch on all threads, one chunk of rows bounds[c]..bounds[c + 1] per task."""
    for c in prange(len(bounds) - 1):
        _pair_rows(
            s1, s2, size1, pose1, size2, pose2, out, bounds[c], bounds[c + 1], cache, rows, skin
        )


def pair(data1, data2, size1, pose1, size2, pose2, out, cache=None, rows=None, skin=0.0) -> None:
    """Particle-particle features of n pairs into out (n, 6) (see records.py).

    data1, data2 from :func:`pack_shape` (one float64 array each); size (n,), pose (n, 3)
    float64 contiguous. cache (M, ``CACHE_WIDTH``) float64 and rows (n,) int64: pair i
    keeps its near-node list in cache[rows[i]] between calls (``_coherent_kernels``;
    zero rows are empty), with the skin ``skin`` in particle 2's unit frame; the
    same features as without a cache (rows may not repeat within a call).
    """
    n = len(size1)
    if n == 0:
        return
    if use_threads(n):
        _pair_parallel(
            data1, data2, size1, pose1, size2, pose2, out, chunk_bounds(n), cache, rows, skin
        )
    else:
        _pair_rows(data1, data2, size1, pose1, size2, pose2, out, 0, n, cache, rows, skin)


@numba.njit(cache=True)
def _pair_rows_walked(s1, s2, size1, pose1, size2, pose2, out):
    """A pair batch with the crossings from the walks (one thread)."""
    scratch = _pair_scratch()
    for i in range(len(size1)):
        _pair_one(s1, s2, size1[i], pose1[i], size2[i], pose2[i], out[i], scratch, True)


def pair_walked(data1, data2, size1, pose1, size2, pose2, out) -> None:
    """:func:`pair` with the boundary crossings found by walking both boundaries (the
    kernels before the outline trees, kept as the reference of the tree path in
    tests/test_geometry_trees.py; about 5-20x slower)."""
    if len(size1):
        _pair_rows_walked(data1, data2, size1, pose1, size2, pose2, out)
