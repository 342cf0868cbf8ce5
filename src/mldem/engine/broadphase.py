"""Broad phase on bounding circles: a cell list with a Verlet skin, O(N).

Candidates are the pairs whose bounding circles are closer than ``skin``;
the list stays valid until some particle has moved more than skin / 2 since
the last build (then two particles may have closed the gap by at most skin).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from . import _broad_kernels


def candidate_pairs(pos: np.ndarray, radius: np.ndarray, skin: float) -> np.ndarray:
    """All pairs i < j with |x_i - x_j| < r_i + r_j + skin, as (M, 2) int64, rows sorted.

    pos (N, 2) m, radius (N,) bounding radii m, skin >= 0 m.
    """
    if not (math.isfinite(skin) and skin >= 0.0):
        raise InputError(f"broad-phase skin must be a finite length >= 0 m, got {skin!r}")
    pos = np.ascontiguousarray(pos, dtype=float)
    radius = np.ascontiguousarray(radius, dtype=float)
    n = len(radius)
    if n < 2:
        return np.zeros((0, 2), dtype=np.int64)
    if not np.all(np.isfinite(pos)):
        raise InputError("particle positions must be finite (a particle has flown off to NaN/inf)")
    lo = pos.min(axis=0)
    hi = pos.max(axis=0)
    cell = 2.0 * float(radius.max()) + skin
    # keep the grid at most ~4 cells per particle (sparse scenes); larger cells stay exact
    extent = np.maximum(hi - lo, cell)
    while (extent[0] / cell + 1) * (extent[1] / cell + 1) > 4 * n + 16:
        cell *= 2.0
    nx = int(extent[0] / cell) + 1
    ny = int(extent[1] / cell) + 1
    pairs = _broad_kernels.build_pairs(pos, radius, float(skin), cell, lo[0], lo[1], nx, ny)
    key = pairs[:, 0] * n + pairs[:, 1]
    return pairs[np.argsort(key, kind="stable")]
