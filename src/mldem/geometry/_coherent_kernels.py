"""Near-node lists: the outline trees' descent kept from one step to the next, numba.

In a bed the same pairs touch step after step and move by a small fraction of a
leaf per step, yet the descent of ``_tree_kernels`` re-opens every node pair from
the roots at each call (about 70 % of a touching grain pair's cost). A candidate
pair's cache row instead keeps the frontier of that descent at a reference pose,
run with every test widened by a ``skin``: the node pairs of at most
``GROUP_LEAVES`` leaves each whose bounding circles and capsules come within the
skin of each other, reached by the descent's split rule, in its order. Each call
then runs the plain descent (``_tree_kernels.descend_from``) below each listed node
pair only. The rows are the engine's, one per Verlet candidate
(``PairBuffers.cache``), zero when new.

Why it is exact: a capsule contains its arc, so the arcs below a node pair left off
the list are farther apart than the skin at the reference pose (particle 2's unit
frame). Particle 1's outline enters that frame by q = T + S p with S a scaled
rotation; between the reference map (T0, S0) and the current one (T, S) a point
with |p| <= RB1 moves by at most

    |T - T0| + ||S - S0|| RB1,   ||S - S0|| = sqrt((S cos - S0 cos0)^2 + (S sin - S0 sin0)^2)

(the difference of two scaled rotations is a scaled rotation, whose norm is that
root; chord ends and circle centres are boundary points or their means, so
|p| <= RB1 holds for them too). While this bound stays below the skin, no node pair
left off the list can pass the plain tests, so every crossing the full descent finds
lies below a listed pair; the list is rebuilt at the current pose when the bound
reaches the skin, and the full descent runs where the list overflows.

The widened descent visits a superset of the plain descent's node pairs in the same
depth-first order (the same split rule and push order), so the listed subtrees give
the plain descent's leaf tests in its order: the same Newton crossings bit for bit.
A listed subtree that the plain descent prunes higher up (its arcs are apart) gives
no crossing; it may add a walk of a nearly parallel leaf, which finds only crossings
already found (dropped within ``_SAME_CROSSING``) unless a crossing lies within an
eighth of a leaf of a leaf's end on a nearly tangent pair: then its last bits may
differ. tests/test_geometry_coherent.py finds the features equal bit for bit on
every pair type, across rebuilds, on a settled bed and in an engine run.

Choice of ``GROUP_LEAVES`` = 16 and the skin (``GeometricResolver.COHERENCE_SKIN`` =
1e-3 of particle 2's size): measured on grain-1 (4096 leaves) in the settled bed and
under compression (docs/contact-geometry.md): leaf-level lists need a skin of 1e-4
to stay short, which the compressed bed leaves within a few steps (27 % of the
pairs rebuilt per step against 3 % at 1e-3).

Cache row layout (float64, ``CACHE_WIDTH``): [state, T0x, T0y, S0cos, S0sin, skin,
count, then count (node a, node b) pairs]; state 0 empty, 1 list, 2 overflowed at
the reference pose (the full descent runs until the pose leaves the skin).
"""

from __future__ import annotations

import numba
import numpy as np

from ._shape_layout import _HI, _LO, _NLEAF, _RB, _node_off
from ._tree_kernels import (
    _SAME_CROSSING,
    _walk_leaf,
    descend_from,
    nodes_within,
    push_split,
    tree_crossings,
)

_C_STATE, _C_T, _C_S, _C_SKIN, _C_COUNT, _C_LIST = 0, 1, 3, 5, 6, 7
_EMPTY, _LISTED, _OVERFLOW = 0.0, 1.0, 2.0
GROUP_LEAVES = 16.0  # leaves of a listed node, at most (measured: docs/contact-geometry.md)
MAX_NODE_PAIRS = 64
CACHE_WIDTH = _C_LIST + 2 * MAX_NODE_PAIRS


@numba.njit(cache=True, inline="always")
def _motion(s1, xf, row):
    """Upper bound of how far any point of outline 1 moved in particle 2's unit frame
    between the row's reference map and xf (module docstring)."""
    dtx, dty = xf[0] - row[_C_T], xf[1] - row[_C_T + 1]
    dsc, dss = xf[2] - row[_C_S], xf[3] - row[_C_S + 1]
    return np.sqrt(dtx * dtx + dty * dty) + np.sqrt(dsc * dsc + dss * dss) * s1[_RB]


@numba.njit(cache=True)
def near_node_pairs(s1, s2, xf, scale, skin, row, stack):
    """Build the row's list at the map xf: the node pairs of at most ``GROUP_LEAVES``
    leaves each whose bounding circles and capsules come within ``skin`` (particle 2's
    unit frame), reached by the descent's split rule, in its order.

    Returns the count, or -1 (row state ``_OVERFLOW``) when the list or the stack is full.
    """
    row[_C_T], row[_C_T + 1], row[_C_S], row[_C_S + 1] = xf[0], xf[1], xf[2], xf[3]
    row[_C_SKIN] = skin
    row[_C_COUNT] = 0.0
    count = 0
    stack[0, 0], stack[0, 1] = 0, 0
    top = 1
    while top > 0:
        top -= 1
        a, b = stack[top, 0], stack[top, 1]
        oa, ob = _node_off(s1, a), _node_off(s2, b)
        within, ha, hb = nodes_within(s1, s2, xf, scale, oa, ob, skin)
        if not within:
            continue
        wa = s1[oa + _HI] - s1[oa + _LO]
        wb = s2[ob + _HI] - s2[ob + _LO]
        if wa <= GROUP_LEAVES and wb <= GROUP_LEAVES:
            if count >= MAX_NODE_PAIRS:
                row[_C_STATE] = _OVERFLOW
                return -1
            row[_C_LIST + 2 * count], row[_C_LIST + 2 * count + 1] = a, b
            count += 1
            continue
        if top + 2 > stack.shape[0]:
            row[_C_STATE] = _OVERFLOW
            return -1
        # the descent's split rule and push order (_tree_kernels.descend_from)
        top = push_split(stack, top, a, b, wa == 1.0, wb == 1.0, ha, hb)
    row[_C_COUNT] = count
    row[_C_STATE] = _LISTED
    return count


@numba.njit(cache=True)
def _listed_crossings(s1, s2, xf, scale, row, cross, roots, stack, pending):
    """Crossings from the descents of the row's listed node pairs (``tree_crossings``'
    output and order); -1 on overflow."""
    n1 = int(s1[_NLEAF])
    ncross = 0
    npend = 0
    for k in range(int(row[_C_COUNT])):
        a, b = int(row[_C_LIST + 2 * k]), int(row[_C_LIST + 2 * k + 1])
        ncross, npend = descend_from(s1, s2, xf, scale, a, b, cross, ncross, stack, pending, npend)
        if npend < 0:
            return -1
    for k in range(npend):
        ncross = _walk_leaf(s1, s2, xf, scale, pending[k], n1, cross, ncross, roots, _SAME_CROSSING)
    return ncross


@numba.njit(cache=True)
def cached_crossings(s1, s2, xf, scale, skin, row, cross, roots, stack, pending):
    """``tree_crossings`` through the cache row: the listed node pairs while the motion
    since the row's reference map is below its skin, else a new list at xf (skin
    ``skin``, particle 2's unit frame) first; the full descent where the list overflows.
    Returns the crossing count, -1 where the descent overflowed (as tree_crossings)."""
    state = row[_C_STATE]
    if state == _EMPTY or _motion(s1, xf, row) * (1.0 + 1e-12) + 1e-15 >= row[_C_SKIN]:
        near_node_pairs(s1, s2, xf, scale, skin, row, stack)
        state = row[_C_STATE]
    if state == _LISTED:
        nc = _listed_crossings(s1, s2, xf, scale, row, cross, roots, stack, pending)
        if nc >= 0:
            return nc
    return tree_crossings(s1, s2, xf, scale, cross, roots, stack, pending)
