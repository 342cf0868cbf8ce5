"""A whole NetDEM call in numba, block by block on numba's threads.

``pp_blocks`` / ``pw_blocks`` split n cases into blocks and run them in a
prange, each through ``_pp_block`` / ``_pw_block``: the frame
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

A net stack is the tuple (W, b, widths, columns) of ``forward_rows``. A call
returns its totals (cases evaluated, rows refined, refined rows that needed
the exact kernel, fallback cases) and its FALLBACK rows, which it leaves zero
for the caller. Everything a call needs is allocated here, so that a small
call (the engine's single-particle experiments) costs little Python; a call
of one block runs ``pp_one_block`` / ``pw_one_block`` on the calling thread.
"""

from __future__ import annotations

import numba
import numpy as np

from ..geometry import kernels as geometry_kernels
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
        exact = geometry_kernels.refine_rows(packed[0], packed[1], a1, b1, a2, b2, rows, ob)
    if exact_band:
        band_apart = np.flatnonzero(cb == CLASSIFIED_APART)
        geometry_kernels.exact_rows(packed[0], packed[1], a1, b1, a2, b2, band_apart, ob)
        refined += len(band_apart)
        exact += len(band_apart)
    return evaluated, refined, exact


@numba.njit(cache=True)
def _work(n, n_blocks, regress):
    """Work arrays of a call: scaled inputs x (n, n_in), codes (n,), counts (n_blocks, 3)."""
    x = np.empty((n, regress[2][0, 0]), dtype=regress[0].dtype)
    return x, np.empty(n, dtype=np.int8), np.zeros((n_blocks, 3), dtype=np.int64)


@numba.njit(cache=True)
def _totals(counts, code):
    """(evaluated, refined, sent to the exact kernel, fallback) of a call, and its
    FALLBACK rows."""
    fallback = np.flatnonzero(code == nk.FALLBACK)
    totals = np.zeros(4, dtype=np.int64)
    for c in range(3):
        totals[c] = counts[:, c].sum()
    totals[3] = len(fallback)
    return totals, fallback


@numba.njit(cache=True, parallel=True)
def pp_blocks(
    rows, s1, p1, s2, p2, settings, status, regress, out_lo, out_half_span, chord_rule,
    refine, exact_band, packed, out,
):  # fmt: skip
    """Particle-particle records of n world pairs into out (n, 6), in blocks of ``rows``
    cases on numba's threads; returns ``_totals``.

    s1, p1, s2, p2 the pairs (records.py layout); settings the model's
    pp_prepare arguments between the pairs and x; status, regress net stacks;
    out_lo, out_half_span the regressors' output scalers; chord_rule as
    pp_finish; refine, exact_band as NetworkResolver; packed the two shapes
    for the refinement kernels. FALLBACK rows of out are left zero.
    """
    n = len(s1)
    n_blocks = -(-n // rows)
    x, code, counts = _work(n, n_blocks, regress)
    for b in numba.prange(n_blocks):
        counts[b, 0], counts[b, 1], counts[b, 2] = _pp_block(
            b * rows, min(n, (b + 1) * rows), s1, p1, s2, p2, settings, status, regress,
            out_lo, out_half_span, chord_rule, refine, exact_band, packed, x, code, out,
        )  # fmt: skip
    return _totals(counts, code)


@numba.njit(cache=True, nogil=True)
def pp_one_block(
    rows, s1, p1, s2, p2, settings, status, regress, out_lo, out_half_span, chord_rule,
    refine, exact_band, packed, out,
):  # fmt: skip
    """pp_blocks as a single block on the calling thread, for calls of at most ``rows``
    cases: a parallel function costs 20-30 us more per call even when it runs one block."""
    n = len(s1)
    x, code, counts = _work(n, 1, regress)
    counts[0, 0], counts[0, 1], counts[0, 2] = _pp_block(
        0, n, s1, p1, s2, p2, settings, status, regress, out_lo, out_half_span, chord_rule,
        refine, exact_band, packed, x, code, out,
    )  # fmt: skip
    return _totals(counts, code)


@numba.njit(cache=True, nogil=True)
def _pw_block(
    lo, hi, s, p, wall, d_lower, d_upper, in_lo, in_gain, tol, status, regress, out_lo,
    out_half_span, x, code, out,
):  # fmt: skip
    """One block of pw_blocks: the number of cases evaluated."""
    sb, pb, wb = s[lo:hi], p[lo:hi], wall[lo:hi]
    xb, cb, ob = x[lo:hi], code[lo:hi], out[lo:hi]
    nk.pw_prepare(sb, pb, wb, d_lower, d_upper, in_lo, in_gain, tol, xb, cb)
    rows, y, evaluated = _nets(xb, cb, status, regress, ob)
    nk.pw_finish(sb, pb, wb, rows, y, out_lo, out_half_span, ob)
    return evaluated


@numba.njit(cache=True, parallel=True)
def pw_blocks(
    rows, s, p, wall, d_lower, d_upper, in_lo, in_gain, tol, status, regress, out_lo,
    out_half_span, out,
):  # fmt: skip
    """Particle-wall records of n cases (walls (n, 2) = [alpha, d_o]) into out (n, 6),
    with the nets, in blocks of ``rows`` cases; arguments as pp_blocks and pw_prepare,
    returns ``_totals``. Refinement is for pairs only."""
    n = len(s)
    n_blocks = -(-n // rows)
    x, code, counts = _work(n, n_blocks, regress)
    for b in numba.prange(n_blocks):
        counts[b, 0] = _pw_block(
            b * rows, min(n, (b + 1) * rows), s, p, wall, d_lower, d_upper, in_lo, in_gain,
            tol, status, regress, out_lo, out_half_span, x, code, out,
        )  # fmt: skip
    return _totals(counts, code)


@numba.njit(cache=True, nogil=True)
def pw_one_block(
    rows, s, p, wall, d_lower, d_upper, in_lo, in_gain, tol, status, regress, out_lo,
    out_half_span, out,
):  # fmt: skip
    """pw_blocks as a single block on the calling thread (pp_one_block)."""
    x, code, counts = _work(len(s), 1, regress)
    counts[0, 0] = _pw_block(
        0, len(s), s, p, wall, d_lower, d_upper, in_lo, in_gain, tol, status, regress, out_lo,
        out_half_span, x, code, out,
    )  # fmt: skip
    return _totals(counts, code)


@numba.njit(cache=True, parallel=True)
def pw_table_blocks(rows, s, p, wall, table, out):
    """``_net_kernels.pw_table_contacts`` (walls from a support table, no nets) in blocks
    of ``rows`` cases on numba's threads."""
    n = len(s)
    for b in numba.prange(-(-n // rows)):
        lo, hi = b * rows, min(n, (b + 1) * rows)
        nk.pw_table_contacts(s[lo:hi], p[lo:hi], wall[lo:hi], table, out[lo:hi])
