"""``_mlp_kernels.forward_rows`` against a plain numpy forward pass of random tanh MLPs."""

import numpy as np
import pytest

from mldem.ml import _mlp_kernels
from mldem.ml.export import LoadedNet


def _net(rng, widths, scale=1.5):
    layers = [
        (rng.normal(0, scale, (widths[i + 1], widths[i])), rng.normal(0, 0.5, widths[i + 1]))
        for i in range(len(widths) - 1)
    ]
    return LoadedNet("n", layers, "linear", None, None)


def _numpy_forward(net, x):
    h = x
    for i, (W, b) in enumerate(net.layers):
        h = h @ W.T + b
        if i < len(net.layers) - 1:
            h = np.tanh(h)
    return h


@pytest.mark.parametrize("widths", [(5, 15, 15, 15, 2), (7, 20, 9, 3), (3, 4), (4, 30, 1)])
@pytest.mark.parametrize("dtype, tol", [(np.float64, 1e-12), (np.float32, 3e-5)])
def test_stacked_nets_match_numpy_on_chosen_rows(widths, dtype, tol):
    rng = np.random.default_rng(len(widths))
    nets = [_net(rng, widths) for _ in range(3)]
    n_out = widths[-1]
    x = rng.uniform(-1, 1, (1000, widths[0]))
    rows = np.sort(rng.choice(1000, 333, replace=False))  # not a multiple of the chunk
    columns = rng.permutation(3 * n_out)
    W, b, w = _mlp_kernels.pack_nets(nets, dtype)
    y = np.full((len(rows), 3 * n_out), np.nan, dtype=dtype)
    assert w.shape == (3, len(widths))
    _mlp_kernels.forward_rows(x.astype(dtype), rows, W, b, w, columns, y)
    want = np.concatenate([_numpy_forward(n, x[rows]) for n in nets], axis=1)
    got = np.empty_like(want)
    got[:, :] = y[:, columns]
    assert np.abs(got - want).max() <= tol * np.abs(want).max()


def test_no_rows_writes_nothing():
    rng = np.random.default_rng(0)
    W, b, w = _mlp_kernels.pack_nets([_net(rng, (5, 15, 2))], np.float32)
    y = np.empty((0, 2), np.float32)
    x = np.zeros((4, 5), np.float32)
    _mlp_kernels.forward_rows(x, np.empty(0, np.int64), W, b, w, np.arange(2), y)


def test_nets_of_different_widths_share_a_stack():
    """A per-feature regressor layout: hidden widths and outputs differ, depth is shared."""
    rng = np.random.default_rng(5)
    nets = [_net(rng, (6, 15, 15, 2)), _net(rng, (6, 9, 20, 1)), _net(rng, (6, 15, 3, 3))]
    x = rng.uniform(-1, 1, (300, 6))
    rows = np.arange(0, 300, 2)
    W, b, w = _mlp_kernels.pack_nets(nets, np.float64)
    y = np.empty((len(rows), 6))
    _mlp_kernels.forward_rows(x, rows, W, b, w, np.arange(6), y)
    want = np.concatenate([_numpy_forward(n, x[rows]) for n in nets], axis=1)
    assert np.abs(y - want).max() <= 1e-12 * np.abs(want).max()


def test_nets_of_different_depths_are_refused():
    rng = np.random.default_rng(6)
    with pytest.raises(ValueError, match="one depth"):
        _mlp_kernels.pack_nets([_net(rng, (4, 5, 1)), _net(rng, (4, 5, 5, 1))], np.float32)
