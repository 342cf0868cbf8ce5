"""JSON encoder fallbacks for numpy values and paths (``json.dumps(..., default=...)``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def to_json(obj):
    """numpy arrays -> lists, numpy scalars -> Python numbers, paths -> str; TypeError else."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {obj!r}")


def to_json_or_repr(obj):
    """As :func:`to_json`, but any other object becomes its repr (run configurations)."""
    try:
        return to_json(obj)
    except TypeError:
        return repr(obj)
