"""Validation of the engine's array inputs: one InputError naming the argument."""

from __future__ import annotations

import numpy as np

from ..errors import InputError, require_finite


def vec2(name: str, value) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (2,):
        raise InputError(f"{name} must be a pair (x, y), got {value!r}")
    require_finite(name, v)
    return v


def per_particle(name: str, value, n: int, width: int | None = None) -> np.ndarray:
    """Broadcast a scalar / (n,) / (n, width) input to n rows, as a contiguous float array."""
    shape = (n,) if width is None else (n, width)
    a = np.asarray(value, dtype=float)
    try:
        a = np.broadcast_to(a, shape)
    except ValueError:
        raise InputError(f"{name} must broadcast to shape {shape}, got shape {a.shape}") from None
    require_finite(name, a)
    return np.ascontiguousarray(a, dtype=float)
