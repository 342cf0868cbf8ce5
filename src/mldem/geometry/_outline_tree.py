"""Outline trees: a hierarchy of capsules over a packed shape's boundary (built once per template).

The boundary is cut into leaves: Fourier grains into the intervals of their
Hermite table (pseudo-angle u), ellipses into ``_N_ELLIPSE_LEAVES`` intervals
of the angle parameter, polygons into their edges. A node covers a range of
consecutive leaves; its capsule is the chord from the range's first point to
its last point, thickened by ``eps`` = the largest distance of the arc from that
chord (measured on ``_SAMPLES`` points per leaf, plus a margin bounding the
curve between samples), so the arc lies inside it. A leaf also stores ``turn``,
the largest angle between the arc's tangent and its chord: two leaves whose
chords cross at an angle larger than the sum of their turns are both graphs
over either chord, so they cross at most once (``_tree_kernels``). Every node stores
the cone of its arc's tangent directions (``_ALO``, ``_AHI``: a leaf's chord angle
+- its turn, a node's the union of its children's), so the cone over any run of
leaves takes O(log n) nodes (``_tracked_kernels``), and the range of its signed
curvature (``_KLO``, ``_KHI``: over a leaf, the curvatures of its sample intervals (turn
over length) widened by the largest change between neighbouring intervals; a node's the
hull of its children's), which bounds how many times two arcs can cross (at most twice
where the difference of their curvatures as graphs keeps one sign).

Nodes are stored heap-wise (root 0, children 2k + 1 and 2k + 2 halving the leaf
range) as rows of ``_NW`` values, appended to the packed shape; the header
slots ``_NLEAF`` and ``_OFF_TREE`` locate them.
"""

from __future__ import annotations

import numpy as np

from ._shape_layout import (
    _AHI,
    _ALO,
    _HI,
    _KHI,
    _KIND,
    _KLO,
    _LO,
    _NTAB,
    _NW,
    _TURN,
    _X0,
    _X1,
    _Y0,
    _Y1,
    ELLIPSE,
    FOURIER,
    POLYGON,
)
from ._tree_kernels import _sample_leaves, tangent_cone_union

_N_ELLIPSE_LEAVES = 1024
_SAMPLES = 32  # sample intervals per leaf for eps and turn


def leaf_count(sp: np.ndarray) -> int:
    """Number of leaves of the packed shape sp."""
    kind = int(sp[_KIND])
    if kind == ELLIPSE:
        return _N_ELLIPSE_LEAVES
    if kind in (FOURIER, POLYGON):
        return int(sp[_NTAB])
    raise ValueError(f"unknown shape kind {kind}")


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances of points p (..., 2) from the segment a b (2,)."""
    e = b - a
    ee = float(e @ e)
    w = p - a
    t = np.clip((w @ e) / ee, 0.0, 1.0) if ee > 0.0 else np.zeros(p.shape[:-1])
    return np.linalg.norm(w - t[..., None] * e, axis=-1)


def build_tree(sp: np.ndarray) -> np.ndarray:
    """(n_nodes, _NW) rows [cx, cy, rad, lo, hi, eps, x0, y0, x1, y1, turn, cone lo, cone hi,
    curvature lo, curvature hi, 0] of the tree of sp (unit frame).

    eps: the arc of leaves lo..hi-1 lies within eps of the chord (x0, y0)-(x1, y1), so within
    the circle (cx, cy, rad) about the chord's midpoint;
    turn (leaves only, else 0): largest angle (rad) between the arc's tangent and the
    chord. The margin added to eps bounds the arc between samples: the chord of a
    sample interval of length l departs from the arc by at most l^2 kappa / 8.
    """
    n = leaf_count(sp)
    pts, tan = _sample_leaves(sp, n, _SAMPLES)  # (n, S + 1, 2) each
    seg = np.linalg.norm(np.diff(pts, axis=1), axis=2)  # (n, S)
    # curvature estimate from the turning of the sampled tangent
    ang = np.arctan2(tan[..., 1], tan[..., 0])
    dturn = np.abs(np.angle(np.exp(1j * np.diff(ang, axis=1))))
    kappa = dturn / np.maximum(seg, 1e-300)
    margin = 2.0 * (seg**2 * kappa).max(axis=1) / 8.0 + 1e-13  # (n,) per leaf
    curvature = _leaf_curvature(sp, ang, seg)
    size = 1
    while size < n:
        size *= 2
    rows = np.zeros((2 * size, _NW))
    used = np.zeros(2 * size, bool)
    stack = [(0, 0, n)]
    while stack:
        k, lo, hi = stack.pop()
        a, b = pts[lo, 0], pts[hi - 1, -1]
        arc = pts[lo:hi].reshape(-1, 2)
        eps = _segment_distance(arc, a, b).max() * (1.0 + 1e-9) + margin[lo:hi].max()
        turn = 0.0
        if hi - lo == 1:
            chord = b - a
            length = np.hypot(*chord)
            if length > 0.0:
                c = (tan[lo] @ chord) / (np.linalg.norm(tan[lo], axis=1) * length)
                turn = float(np.arccos(np.clip(c, -1.0, 1.0)).max() + dturn[lo].max()) + 1e-9
            else:
                turn = np.pi
        centre = 0.5 * (a + b)
        rad = 0.5 * np.hypot(*(b - a)) * (1.0 + 1e-12) + eps
        rows[k, :11] = (centre[0], centre[1], rad, lo, hi, eps, a[0], a[1], b[0], b[1], turn)
        rows[k, _KLO], rows[k, _KHI] = curvature[lo:hi, 0].min(), curvature[lo:hi, 1].max()
        used[k] = True
        if hi - lo > 1:
            mid = (lo + hi) // 2
            stack.append((2 * k + 1, lo, mid))
            stack.append((2 * k + 2, mid, hi))
    last = int(np.flatnonzero(used).max()) + 1
    rows = rows[:last]
    _tangent_cones(rows, used[:last])
    return rows


def _leaf_curvature(sp: np.ndarray, ang: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """(n, 2) signed curvature bounds [lo, hi] per leaf (unit frame): the mean curvature of
    each sample interval (its signed turn over its length; ang (n, S + 1) the sampled
    tangents' angles, seg (n, S) the intervals' lengths), widened by the largest change
    between neighbouring intervals (the curve between samples) and by 1e-9 of the largest
    |curvature|. Polygons (corners between leaves): (-inf, inf)."""
    n = len(seg)
    if int(sp[_KIND]) == POLYGON:
        return np.tile([-np.inf, np.inf], (n, 1))
    k = np.angle(np.exp(1j * np.diff(ang, axis=1))) / np.maximum(seg, 1e-300)  # (n, S)
    change = np.abs(np.diff(k, axis=1)).max(axis=1)
    pad = change + 1e-9 * np.abs(k).max(axis=1) + 1e-12
    return np.stack([k.min(axis=1) - pad, k.max(axis=1) + pad], axis=1)


def _tangent_cones(rows: np.ndarray, used: np.ndarray) -> None:
    """Fill each node's tangent cone [lo, hi] (``_ALO``, ``_AHI``): a leaf's chord angle +- its
    turn, a node's the union of its children's (children after parents in heap order)."""
    for k in range(len(rows) - 1, -1, -1):
        if not used[k]:
            continue
        r = rows[k]
        if r[_HI] - r[_LO] == 1:
            a = np.arctan2(r[_Y1] - r[_Y0], r[_X1] - r[_X0])
            t = r[_TURN]
            cone = (a - t, a + t) if 2.0 * t < 0.5 * np.pi else (-np.inf, np.inf)
        else:
            left, right = rows[2 * k + 1], rows[2 * k + 2]
            cone = tangent_cone_union(left[_ALO], left[_AHI], right[_ALO], right[_AHI])
        r[_ALO], r[_AHI] = cone
