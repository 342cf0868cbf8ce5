"""Numba forward pass of a group of small tanh MLPs, one sample per loop iteration.

Nets are packed into flat arrays (see ``pack_nets``): ``params`` holds every
net's (W_0, b_0, W_1, b_1, ...) row-major, ``net_offset[k]`` where net k
starts, ``layer_widths[k, :depth[k] + 1]`` its widths and ``out_col[k]`` the
first output column it writes. Hidden layers are tanh, the last is linear.
"""

from __future__ import annotations

import numba
import numpy as np

_MAX_WIDTH = 64
_BLOCK = 256  # samples per parallel task


@numba.njit(cache=True, inline="always")
def _one_sample(x, s, params, net_offset, layer_widths, depth, out_col, out, a, h):
    """All nets on sample s; a, h are scratch vectors of length _MAX_WIDTH."""
    for k in range(len(net_offset)):
        n_in = layer_widths[k, 0]
        for i in range(n_in):
            a[i] = x[s, i]
        p = net_offset[k]
        for layer in range(depth[k]):
            w_in = layer_widths[k, layer]
            w_out = layer_widths[k, layer + 1]
            b0 = p + w_out * w_in
            last = layer == depth[k] - 1
            for j in range(w_out):
                acc = params[b0 + j]
                row = p + j * w_in
                for i in range(w_in):
                    acc += params[row + i] * a[i]
                if last:
                    out[s, out_col[k] + j] = acc
                else:
                    h[j] = np.tanh(acc)
            if not last:
                for j in range(w_out):
                    a[j] = h[j]
            p = b0 + w_out


@numba.njit(cache=True, parallel=True)
def _forward(x, params, net_offset, layer_widths, depth, out_col, out):
    n = x.shape[0]
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    for blk in numba.prange(n_blocks):
        a = np.empty(_MAX_WIDTH, dtype=params.dtype)  # scratch, once per block
        h = np.empty(_MAX_WIDTH, dtype=params.dtype)
        for s in range(blk * _BLOCK, min(n, (blk + 1) * _BLOCK)):
            _one_sample(x, s, params, net_offset, layer_widths, depth, out_col, out, a, h)
    return out


class PackedNets:
    """Several MLPs sharing one input, packed for ``_forward``; outputs side by side."""

    def __init__(self, nets: list[list[tuple[np.ndarray, np.ndarray]]], dtype=np.float32):
        self.dtype = np.dtype(dtype)
        depth = np.array([len(layers) for layers in nets], dtype=np.int64)
        widths = np.zeros((len(nets), depth.max() + 1), dtype=np.int64)
        offsets, cols, chunks = [], [], []
        pos = col = 0
        for k, layers in enumerate(nets):
            widths[k, 0] = layers[0][0].shape[1]
            offsets.append(pos)
            cols.append(col)
            for i, (W, b) in enumerate(layers):
                widths[k, i + 1] = W.shape[0]
                chunks += [np.ravel(W), np.ravel(b)]
                pos += W.size + b.size
            col += layers[-1][0].shape[0]
        if widths.max() > _MAX_WIDTH:
            raise ValueError(f"layer widths above {_MAX_WIDTH} are not supported by the kernel")
        self.params = np.concatenate(chunks).astype(self.dtype)
        self.net_offset = np.array(offsets, dtype=np.int64)
        self.layer_widths = widths
        self.depth = depth
        self.out_col = np.array(cols, dtype=np.int64)
        self.n_out = col

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Outputs (n, total outputs) of all nets for scaled inputs x (n, n_in)."""
        x = np.ascontiguousarray(x, dtype=self.dtype)
        out = np.empty((len(x), self.n_out), dtype=self.dtype)
        if len(x) == 0:
            return out
        return _forward(
            x, self.params, self.net_offset, self.layer_widths, self.depth, self.out_col, out
        )
