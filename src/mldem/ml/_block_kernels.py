"""A whole NetDEM call in numba, block by block on numba's threads.

``pp_blocks`` / ``pw_blocks`` split n cases into blocks and run them in a
prange, each through ``_pp_block`` / ``_pw_block``: the frame
change (``_net_kernels.pp_prepare`` / ``pw_prepare``), the classifier on the
rows to evaluate (``_mlp_kernels.forward_rows``; its decision is written into
the codes: TOUCHING or CLASSIFIED_APART), the regressors on the touching rows,
the way back to world records (``pp_finish`` / ``pw_finish``) and, for
particle pairs, the optional exact refinement (``geometry.kernels.refine_rows``).
Running on numba's own pool matters beyond the Python overhead it saves: the
engine's and GeoDEM's prange kernels leave that pool's threads spinning for a
while after each call, and a second pool of NetDEM threads competed with them
(200000 grain-1 pairs, 2 threads, right after a GeoDEM call: 190 ns per pair
with a Python thread pool, 133 ns without the GeoDEM call before it).

A model's nets and settings travel in groups laid out by NamedTuples:
:class:`NetStack` (the arrays of ``forward_rows``), :class:`PairNets` /
:class:`WallNets` (everything of one kind: frame, scalers, rules, stacks; the
entry points take their fields, see ``pp_blocks``) and :class:`Refinement`;
cases as the tuple (s1, p1, s2, p2) of records.py arrays, or (s, p, wall). The
kernels unpack the groups by position, and the callers pass them as plain
tuples (:func:`plain`): numba's dispatcher types a NamedTuple argument in
Python, about 1.2 us per NamedTuple per call (numba 0.68), which made a NetDEM
call of 64 pairs 8-10 us (30 %) slower with the seven groups as NamedTuples
(26-28 us per call before, 34-37 us); plain tuples are typed in C. A call
returns its totals (cases evaluated, rows refined, refined rows that needed
the exact kernel, fallback cases, cases whose net outputs were NaN or infinite)
and its FALLBACK and INVALID rows, which it leaves zero for the caller.
Everything a call needs is allocated here, so that a small call (the engine's
single-particle experiments) costs little Python; a call of one block runs
``pp_one_block`` / ``pw_one_block`` on the calling thread.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..geometry import kernels as geometry_kernels
from . import _net_kernels as nk
from ._mlp_kernels import forward_rows

CLASSIFIED_APART = 4  # an EVALUATE row the classifier calls apart


class NetStack(NamedTuple):
    """Nets with the same inputs and depth (``_mlp_kernels.pack_nets``): W (g, L, K, K),
    b (g, L, K), widths (g, L + 1) and the feature column of each output in turn."""

    W: np.ndarray
    b: np.ndarray
    widths: np.ndarray
    columns: np.ndarray


class PairNets(NamedTuple):
    """Everything a pp call needs of a model (``NetworkModel.pp_nets``)."""

    frame: nk.PairFrame
    in_scaler: nk.InputScaler
    rules: nk.CentreLineRules
    status: NetStack  # the classifier
    regress: NetStack  # all regressors
    out_scaler: nk.OutputScaler
    chord_rule: bool  # legacy "chord" normals (pp_finish)


class WallNets(NamedTuple):
    """Everything a pw call with nets needs of a model (``NetworkModel.pw_nets``)."""

    frame: nk.WallFrame
    in_scaler: nk.InputScaler
    status: NetStack
    regress: NetStack
    out_scaler: nk.OutputScaler


class Refinement(NamedTuple):
    """The NetworkResolver's options ``refine`` and ``exact_band``, and its two shapes
    packed for the exact kernels (GeometricResolver.packed_shapes)."""

    refine: bool
    exact_band: bool
    shape1: np.ndarray
    shape2: np.ndarray


def plain(group: tuple) -> tuple:
    """A NamedTuple group as the plain tuple the kernels take, nested groups too."""
    return tuple(plain(v) if isinstance(v, tuple) else v for v in group)


@numba.njit(cache=True, nogil=True)
def _nets(x, code, status, regress, out):
    """Zero ``out``, classify the EVALUATE rows (codes become TOUCHING or CLASSIFIED_APART,
    INVALID where the classifier's outputs are NaN) and run the regressors on the
    touching rows: (touching rows, their scaled outputs, number of rows the nets
    evaluated)."""
    out[:, :] = 0.0
    n_by_rule = np.count_nonzero(code == nk.TOUCHING)
    evaluate = np.flatnonzero(code == nk.EVALUATE)
    z = np.empty((len(evaluate), 2), dtype=x.dtype)
    W, b, widths, columns = status
    forward_rows(x, evaluate, W, b, widths, columns, z)
    for j in range(len(evaluate)):  # not fastmath: a NaN output fails both tests
        if z[j, 1] > z[j, 0]:
            code[evaluate[j]] = nk.TOUCHING
        elif z[j, 1] <= z[j, 0]:
            code[evaluate[j]] = CLASSIFIED_APART
        else:
            code[evaluate[j]] = nk.INVALID
    rows = np.flatnonzero(code == nk.TOUCHING)
    y = np.empty((len(rows), len(regress[3])), dtype=x.dtype)
    W, b, widths, columns = regress
    forward_rows(x, rows, W, b, widths, columns, y)
    return rows, y, len(evaluate) + n_by_rule


@numba.njit(cache=True, nogil=True)
def _pp_block(lo, hi, pairs, nets, refinement, x, code, out, cache=None, crows=None, skin=0.0):
    """Cases lo:hi of pp_blocks: (cases evaluated, rows refined, rows sent to the exact
    kernel). cache, crows, skin: the exact band's rows through GeoDEM's near-node lists
    (``geometry.kernels.exact_rows``), None for the full descent."""
    s1, p1, s2, p2 = pairs
    a1, b1, a2, b2 = s1[lo:hi], p1[lo:hi], s2[lo:hi], p2[lo:hi]
    xb, cb, ob = x[lo:hi], code[lo:hi], out[lo:hi]
    frame, in_scaler, rules, status, regress, out_scaler, chord_rule = nets
    refine, exact_band, shape1, shape2 = refinement
    nk.pp_prepare(a1, b1, a2, b2, frame, in_scaler, rules, xb, cb)
    rows, y, evaluated = _nets(xb, cb, status, regress, ob)
    if nk.pp_finish(a1, b1, a2, b2, rows, y, out_scaler, chord_rule, cb, ob):
        rows = rows[cb[rows] == nk.TOUCHING]  # INVALID rows go to exact geometry
    refined = exact = 0
    if refine:
        refined = len(rows)
        exact = geometry_kernels.refine_rows(shape1, shape2, a1, b1, a2, b2, rows, ob)
    if exact_band:
        band_apart = np.flatnonzero(cb == CLASSIFIED_APART)
        geometry_kernels.exact_rows(
            shape1, shape2, s1, p1, s2, p2, band_apart + lo, out, cache, crows, skin
        )
        refined += len(band_apart)
        exact += len(band_apart)
    return evaluated, refined, exact


@numba.njit(cache=True)
def _work(n, n_blocks, regress):
    """Work arrays of a call: scaled inputs x (n, n_in), codes (n,), counts (n_blocks, 3)."""
    x = np.empty((n, regress[2][0, 0]), dtype=regress[0].dtype)  # NetStack W, widths
    return x, np.empty(n, dtype=np.int8), np.zeros((n_blocks, 3), dtype=np.int64)


@numba.njit(cache=True)
def _totals(counts, code):
    """(evaluated, refined, sent to the exact kernel, fallback, invalid) of a call, and
    its FALLBACK and INVALID rows (for the exact geometry)."""
    exact_rows = np.flatnonzero((code == nk.FALLBACK) | (code == nk.INVALID))
    totals = np.zeros(5, dtype=np.int64)
    for c in range(3):
        totals[c] = counts[:, c].sum()
    totals[4] = np.count_nonzero(code == nk.INVALID)
    totals[3] = len(exact_rows) - totals[4]
    return totals, exact_rows


@numba.njit(cache=True, parallel=True)
def pp_blocks(
    rows, pairs, frame, in_scaler, rules, status, regress, out_scaler, chord_rule, refinement,
    out, cache=None, crows=None, skin=0.0,
):  # fmt: skip
    """Particle-particle records of n world pairs into out (n, 6), in blocks of ``rows``
    cases on numba's threads; returns ``_totals``.

    pairs (s1, p1, s2, p2) (records.py layout); frame ... chord_rule the fields of a
    :class:`PairNets` (``kernel(rows, pairs, *pp_nets, refinement, out)``); refinement a
    :class:`Refinement`. FALLBACK rows of out are left zero. cache, crows, skin: the
    exact band's near-node lists (pair i in cache[crows[i]]; ``_pp_block``).
    """
    # The PairNets travels as its fields: a prange body takes tuples of arrays one level
    # deep only (numba 0.68's gufunc arguments: a PairNets argument fails with "scalar
    # type PairFrame given for non scalar argument"), so the body rebuilds it.
    n = len(pairs[0])
    n_blocks = -(-n // rows)
    x, code, counts = _work(n, n_blocks, regress)
    for b in numba.prange(n_blocks):
        nets = (frame, in_scaler, rules, status, regress, out_scaler, chord_rule)  # PairNets
        counts[b, 0], counts[b, 1], counts[b, 2] = _pp_block(
            b * rows, min(n, (b + 1) * rows), pairs, nets, refinement, x, code, out,
            cache, crows, skin,
        )  # fmt: skip
    return _totals(counts, code)


@numba.njit(cache=True, nogil=True)
def pp_one_block(
    rows, pairs, frame, in_scaler, rules, status, regress, out_scaler, chord_rule, refinement,
    out, cache=None, crows=None, skin=0.0,
):  # fmt: skip
    """pp_blocks as a single block on the calling thread, for calls of at most ``rows``
    cases: a parallel function costs 20-30 us more per call even when it runs one block."""
    n = len(pairs[0])
    x, code, counts = _work(n, 1, regress)
    nets = (frame, in_scaler, rules, status, regress, out_scaler, chord_rule)  # PairNets
    counts[0, 0], counts[0, 1], counts[0, 2] = _pp_block(
        0, n, pairs, nets, refinement, x, code, out, cache, crows, skin
    )
    return _totals(counts, code)


@numba.njit(cache=True, nogil=True)
def _pw_block(lo, hi, cases, nets, x, code, out):
    """Cases lo:hi of pw_blocks: the number of cases evaluated."""
    s, p, wall = cases
    sb, pb, wb = s[lo:hi], p[lo:hi], wall[lo:hi]
    xb, cb, ob = x[lo:hi], code[lo:hi], out[lo:hi]
    frame, in_scaler, status, regress, out_scaler = nets
    nk.pw_prepare(sb, pb, wb, frame, in_scaler, xb, cb)
    rows, y, evaluated = _nets(xb, cb, status, regress, ob)
    nk.pw_finish(sb, pb, wb, rows, y, out_scaler, cb, ob)
    return evaluated


@numba.njit(cache=True, parallel=True)
def pw_blocks(rows, cases, frame, in_scaler, status, regress, out_scaler, out):
    """Particle-wall records of n cases (s, p, wall (n, 2) = [alpha, d_o]) into out (n, 6),
    with the nets (frame ... out_scaler the fields of a :class:`WallNets`, as pp_blocks),
    in blocks of ``rows`` cases; returns ``_totals``. Refinement is for pairs only."""
    n = len(cases[0])
    n_blocks = -(-n // rows)
    x, code, counts = _work(n, n_blocks, regress)
    for b in numba.prange(n_blocks):
        nets = (frame, in_scaler, status, regress, out_scaler)  # WallNets
        counts[b, 0] = _pw_block(b * rows, min(n, (b + 1) * rows), cases, nets, x, code, out)
    return _totals(counts, code)


@numba.njit(cache=True, nogil=True)
def pw_one_block(rows, cases, frame, in_scaler, status, regress, out_scaler, out):
    """pw_blocks as a single block on the calling thread (pp_one_block)."""
    n = len(cases[0])
    x, code, counts = _work(n, 1, regress)
    nets = (frame, in_scaler, status, regress, out_scaler)  # WallNets
    counts[0, 0] = _pw_block(0, n, cases, nets, x, code, out)
    return _totals(counts, code)


@numba.njit(cache=True, parallel=True)
def pw_table_blocks(rows, s, p, wall, table, out):
    """``_net_kernels.pw_table_contacts`` (walls from a support table, no nets) in blocks
    of ``rows`` cases on numba's threads."""
    n = len(s)
    for b in numba.prange(-(-n // rows)):
        lo, hi = b * rows, min(n, (b + 1) * rows)
        nk.pw_table_contacts(s[lo:hi], p[lo:hi], wall[lo:hi], table, out[lo:hi])
