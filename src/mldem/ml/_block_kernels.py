"""A whole NetDEM call in numba, block by block on numba's threads.

``pp_blocks`` / ``pw_blocks`` run the blocks ``bounds[b]:bounds[b + 1]`` of n
cases in a prange, each through ``_pp_block`` / ``_pw_block``: the frame
change (``_net_kernels.pp_prepare`` / ``pw_prepare``), the classifier on the
rows to evaluate (``_mlp_kernels.forward_rows``; its decision is written into
the codes: TOUCHING or CLASSIFIED_APART), the regressors on the touching rows,
the way back to world records (``pp_finish`` / ``pw_finish``) and, for
particle pairs, the optional exact refinement (``geometry._seeded_kernels``).
Running on numba's own pool matters beyond the Python overhead it saves: the
engine's and GeoDEM's prange kernels leave that pool's threads spinning for a
while after each call, and a second pool of NetDEM threads competed with them
(200000 grain-1 pairs, 2 threads, right after a GeoDEM call: 190 ns per pair
with a Python thread pool, 133 ns without the GeoDEM call before it).

A net stack is the tuple (W, b, widths, columns) of ``forward_rows``. Each
block writes (cases evaluated, rows refined, refined rows that needed the
exact kernel) into its row of ``counts``. FALLBACK rows are left zero for the
caller.
"""

from __future__ import annotations

import numba
import numpy as np

from ..geometry import _seeded_kernels
from . import _net_kernels as nk
from ._mlp_kernels import forward_rows

CLASSIFIED_APART = 4  # an EVALUATE row the classifier calls apart


@numba.njit(cache=True, nogil=True)
def _nets(x, code, status, regress, out):
    """Zero ``out``, classify the EVALUATE rows (codes become TOUCHING or CLASSIFIED_APART)
    and run the regressors on the touching rows: (touching rows, their scaled outputs,
    number of rows the nets evaluated)."""
    out[:, :] = 0.0
    n_by_rule = np.count_nonzero(code == nk.TOUCHING)
    evaluate = np.flatnonzero(code == nk.EVALUATE)
    z = np.empty((len(evaluate), 2), dtype=x.dtype)
    forward_rows(x, evaluate, status[0], status[1], status[2], status[3], z)
    for j in range(len(evaluate)):
        code[evaluate[j]] = nk.TOUCHING if z[j, 1] > z[j, 0] else CLASSIFIED_APART
    rows = np.flatnonzero(code == nk.TOUCHING)
    y = np.empty((len(rows), len(regress[3])), dtype=x.dtype)
    forward_rows(x, rows, regress[0], regress[1], regress[2], regress[3], y)
    return rows, y, len(evaluate) + n_by_rule


@numba.njit(cache=True, nogil=True)
def _pp_block(
    lo, hi, s1, p1, s2, p2, settings, status, regress, out_lo, out_half_span, chord_rule,
    refine, exact_band, packed, x, code, out,
):  # fmt: skip
    """One block of pp_blocks: (cases evaluated, rows refined, rows sent to the exact kernel)."""
    a1, b1, a2, b2 = s1[lo:hi], p1[lo:hi], s2[lo:hi], p2[lo:hi]
    xb, cb, ob = x[lo:hi], code[lo:hi], out[lo:hi]
    nk.pp_prepare(a1, b1, a2, b2, *settings, xb, cb)
    rows, y, evaluated = _nets(xb, cb, status, regress, ob)
    nk.pp_finish(a1, b1, a2, b2, rows, y, out_lo, out_half_span, chord_rule, ob)
    refined = exact = 0
    if refine:
        refined = len(rows)
        exact = _seeded_kernels.refine_rows(packed[0], packed[1], a1, b1, a2, b2, rows, ob)
    if exact_band:
        band_apart = np.flatnonzero(cb == CLASSIFIED_APART)
        _seeded_kernels.exact_rows(packed[0], packed[1], a1, b1, a2, b2, band_apart, ob)
        refined += len(band_apart)
        exact += len(band_apart)
    return evaluated, refined, exact


@numba.njit(cache=True, parallel=True)
def pp_blocks(
    bounds, s1, p1, s2, p2, settings, status, regress, out_lo, out_half_span, chord_rule,
    refine, exact_band, packed, x, code, out, counts,
):  # fmt: skip
    """Particle-particle records of n world pairs into out (n, 6).

    s1, p1, s2, p2 the pairs (records.py layout); settings the model's
    pp_prepare arguments between the pairs and x; status, regress net stacks;
    out_lo, out_half_span the regressors' output scalers; chord_rule as
    pp_finish; refine, exact_band as NetworkResolver; packed the two shapes
    for the refinement kernels; x (n, n_in), code (n,) int8 work arrays.
    """
    for b in numba.prange(len(bounds) - 1):
        counts[b, 0], counts[b, 1], counts[b, 2] = _pp_block(
            bounds[b], bounds[b + 1], s1, p1, s2, p2, settings, status, regress, out_lo,
            out_half_span, chord_rule, refine, exact_band, packed, x, code, out,
        )  # fmt: skip


@numba.njit(cache=True, parallel=True)
def pw_blocks(
    bounds, s, p, wall, d_lower, d_upper, in_lo, in_gain, tol, status, regress, out_lo,
    out_half_span, x, code, out, counts,
):  # fmt: skip
    """Particle-wall records of n cases (walls (n, 2) = [alpha, d_o]) into out (n, 6),
    with the nets; arguments as pp_blocks and pw_prepare. Refinement is for pairs only."""
    for b in numba.prange(len(bounds) - 1):
        lo, hi = bounds[b], bounds[b + 1]
        sb, pb, wb = s[lo:hi], p[lo:hi], wall[lo:hi]
        xb, cb, ob = x[lo:hi], code[lo:hi], out[lo:hi]
        nk.pw_prepare(sb, pb, wb, d_lower, d_upper, in_lo, in_gain, tol, xb, cb)
        rows, y, evaluated = _nets(xb, cb, status, regress, ob)
        nk.pw_finish(sb, pb, wb, rows, y, out_lo, out_half_span, ob)
        counts[b, 0] = evaluated


@numba.njit(cache=True, parallel=True)
def pw_table_blocks(bounds, s, p, wall, table, out):
    """``_net_kernels.pw_table_contacts`` (walls from a support table, no nets) on the blocks
    ``bounds`` in a prange."""
    for b in numba.prange(len(bounds) - 1):
        lo, hi = bounds[b], bounds[b + 1]
        nk.pw_table_contacts(s[lo:hi], p[lo:hi], wall[lo:hi], table, out[lo:hi])
