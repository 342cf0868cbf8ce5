"""numba forward passes of NetDEM's small tanh MLPs, and their float32 tanh.

``forward_rows`` evaluates a stack of nets of equal layer widths on chosen rows
of an input array. Rows go through in chunks of ``CHUNK``, copied to a
feature-major tile so that every layer is a loop over the chunk's rows that
LLVM vectorizes (8 float32 lanes with AVX2), taking five inputs per pass
(``_dense``); the tanh is applied while the layer's outputs are still in L1. Every
tile runs whole (CHUNK rows, the last one padded with finite stale rows): under
fastmath LLVM's vector body and its remainder loop round differently, so with
short tiles a row's outputs depended on where it fell in a batch (on AVX-512, 3 of
20000 rows differed in the last float32 bits between 1 and 2 threads). The padding
costs at most one tile of work per call.
For the 15-unit nets of Table 1 this is 1.6x (classifier) to 1.75x (stacked
regressors) faster than numpy's BLAS matmul, bias add and tanh pass per layer
(``benchmarks/investigations/netdem_profile.py``, AMD EPYC without AVX-512), and it needs no
gathered copies of the rows.

float32 nets use ``tanh_rational``, a rational fit (``scripts/fit_tanh.py``,
3.1e-7 from tanh) that vectorizes, unlike numpy's tanh on hosts without
AVX-512 (2.9 ns per element there against 0.6 ns); float64 nets use math.tanh.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
from numba.extending import overload

CHUNK = 128  # rows per tile: the widest layer's tile (15 x 128 float32) stays in L1
UNROLL = 5  # inputs per pass over a tile (_dense)

# float32 tanh (scripts/fit_tanh.py): x P(x^2) / Q(x^2) on |x| <= 9, largest error
# 2e-8 in exact arithmetic, 3.1e-7 in float32
_TANH_CLAMP = np.float32(9.0)
_TANH_P = (
    0.9999999062608544,
    0.1337322355381508,
    0.0034866130876737454,
    2.0472360962442624e-05,
    1.3184982630637817e-08,
)  # x^1 .. x^9
_TANH_Q = (0.46706520389927053, 0.02584209664720014, 0.0003271437175011905, 7.70296958680651e-07)
_TP0, _TP1, _TP2, _TP3, _TP4 = (np.float32(c) for c in _TANH_P)
_TQ1, _TQ2, _TQ3, _TQ4 = (np.float32(c) for c in _TANH_Q)  # x^2 .. x^8 (constant term 1)
_FLAGS = dict(cache=True, nogil=True, fastmath=True, error_model="numpy")
# numpy's error model: Python's zero-division check keeps LLVM from vectorizing a division


@numba.njit(inline="always", **_FLAGS)
def tanh_rational(v):
    """float32 tanh of one float32, to 3.1e-7, clamped to [-1, 1]."""
    x = min(max(v, -_TANH_CLAMP), _TANH_CLAMP)
    x2 = x * x
    p = x * (_TP0 + x2 * (_TP1 + x2 * (_TP2 + x2 * (_TP3 + x2 * _TP4))))
    q = np.float32(1.0) + x2 * (_TQ1 + x2 * (_TQ2 + x2 * (_TQ3 + x2 * _TQ4)))
    return min(max(p / q, np.float32(-1.0)), np.float32(1.0))


def _activation(v):
    """tanh of one value: ``tanh_rational`` for float32, math.tanh otherwise (numba only)."""
    raise NotImplementedError("called from numba kernels only")


@overload(_activation, inline="always")
def _activation_impl(v):
    if isinstance(v, types.Float) and v.bitwidth == 32:
        return lambda v: tanh_rational(v)
    return lambda v: math.tanh(v)


@numba.njit(**_FLAGS)
def tanh_f32(a):
    """``tanh_rational`` of a C-contiguous float32 array, in place."""
    flat = a.reshape(-1)
    for i in range(flat.size):
        flat[i] = tanh_rational(flat[i])


@numba.njit(inline="always", **_FLAGS)
def _dense(h_in, W, b, n_in, n_out, h_out, hidden, tile_rows):
    """h_out[j, :tile_rows] = (tanh if hidden) (b[j] + sum_k W[k, j] h_in[k, :tile_rows]) for
    j < n_out.

    Inputs are taken ``UNROLL`` at a time (W and h_in are zero-padded to a
    multiple): one load and store of h_out per UNROLL multiply-adds, the bias
    added in the first pass and the tanh applied in the last (the tile loop is
    load/store bound, not arithmetic bound)."""
    n_blocks = (n_in + UNROLL - 1) // UNROLL
    for j in range(n_out):
        bj = b[j]
        for block in range(n_blocks):
            k = block * UNROLL
            w0, w1, w2, w3, w4 = W[k, j], W[k + 1, j], W[k + 2, j], W[k + 3, j], W[k + 4, j]
            if block == 0:
                for r in range(tile_rows):
                    h_out[j, r] = bj + _taps(h_in, k, r, w0, w1, w2, w3, w4)
            else:
                for r in range(tile_rows):
                    h_out[j, r] += _taps(h_in, k, r, w0, w1, w2, w3, w4)
        if hidden:
            for r in range(tile_rows):
                h_out[j, r] = _activation(h_out[j, r])


@numba.njit(inline="always", **_FLAGS)
def _taps(h, k, r, w0, w1, w2, w3, w4):
    """sum over i < 5 of w_i h[k + i, r]."""
    pair_01 = w0 * h[k, r] + w1 * h[k + 1, r]
    pair_23 = w2 * h[k + 2, r] + w3 * h[k + 3, r]
    return (pair_01 + pair_23) + w4 * h[k + 4, r]


@numba.njit(**_FLAGS)
def forward_rows(x, rows, W, b, widths, columns, y):
    """Outputs of g nets on rows ``rows`` (m,) of x (n, n_in) into y (m, n_cols).

    W (g, L, K, K) and b (g, L, K) are the L layers of each net, as (inputs,
    outputs) matrices zero-padded to K, a multiple of UNROLL; widths (g, L + 1)
    the true widths of each net, widths[:, 0] = n_in for all; tanh on all but
    the last layer. Output c of net q goes to y[:, columns[widths[:q, L].sum() + c]].
    x must be finite: the padding relies on 0 * (a stale finite activation) = 0.
    """
    g, n_layers, wide = W.shape[0], W.shape[1], W.shape[2]
    n_in = widths[0, 0]
    tile = np.zeros((wide, CHUNK), dtype=x.dtype)  # zeros: rows past a layer's width
    h_a = np.zeros((wide, CHUNK), dtype=x.dtype)  # meet zero weights (_dense)
    h_b = np.zeros((wide, CHUNK), dtype=x.dtype)
    for start in range(0, len(rows), CHUNK):
        count = min(CHUNK, len(rows) - start)
        tile_rows = CHUNK  # whole tiles: every row through the vector body (see module doc)
        for r in range(count):
            for k in range(n_in):
                tile[k, r] = x[rows[start + r], k]
        first_column = 0
        for q in range(g):
            h_in = tile
            for layer in range(n_layers):
                h_out = h_a if layer % 2 == 0 else h_b
                hidden = layer < n_layers - 1
                _dense(
                    h_in, W[q, layer], b[q, layer], widths[q, layer], widths[q, layer + 1],
                    h_out, hidden, tile_rows,
                )  # fmt: skip
                h_in = h_out
            n_out = widths[q, n_layers]
            for r in range(count):
                for c in range(n_out):
                    y[start + r, columns[first_column + c]] = h_in[c, r]
            first_column += n_out


def pack_nets(nets, dtype) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(W, b, widths) of ``forward_rows`` for nets with the same inputs and depth
    (export.LoadedNet); their widths may differ."""
    depths = {len(net.layers) for net in nets}
    inputs = {net.layers[0][0].shape[1] for net in nets}
    if len(depths) != 1 or len(inputs) != 1:
        raise ValueError(f"nets of one stack need one depth and one input width, got "
                         f"depths {sorted(depths)} and inputs {sorted(inputs)}")  # fmt: skip
    widths = np.array(
        [[net.layers[0][0].shape[1], *(W.shape[0] for W, _ in net.layers)] for net in nets],
        dtype=np.int64,
    )
    wide = -(-int(widths.max()) // UNROLL) * UNROLL
    W = np.zeros((len(nets), widths.shape[1] - 1, wide, wide), dtype=dtype)
    b = np.zeros((len(nets), widths.shape[1] - 1, wide), dtype=dtype)
    for q, net in enumerate(nets):
        for layer, (w, bias) in enumerate(net.layers):
            W[q, layer, : w.shape[1], : w.shape[0]] = w.T
            b[q, layer, : len(bias)] = bias
    return W, b, widths
