"""Checkpoint files: a Simulation's configuration and DynamicState in one .npz file.

``Simulation.save_checkpoint`` / ``load_checkpoint`` decide what goes in (every
array a step reads, so a restarted run continues bit-for-bit; not the resolver
and not callbacks); this module only writes and reads the file: a JSON metadata
string and named arrays, written to a temporary file and renamed into place.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError

FORMAT = "mldem-checkpoint-1"
#: metadata key of each DynamicState counter (the names of the first format version)
COUNTER_KEYS = {
    "n_active": "n_act",
    "n_wall_rows": "n_w",
    "step_count": "step_count",
    "skin_used": "skin_used",
    "rebuilds": "rebuilds",
}


def write(path: Path, meta: dict, arrays: dict[str, np.ndarray]) -> None:
    """Write ``meta`` (JSON-able, "format" added) and ``arrays`` to ``path`` atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, meta=np.array(json.dumps({"format": FORMAT, **meta})), **arrays)
    tmp.replace(path)


def read(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, arrays) of a checkpoint file; InputError if it cannot be read."""
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise InputError(f"checkpoint {str(path)!r} cannot be read: {exc}") from None
    with data:
        meta = json.loads(str(data["meta"]))
        if meta.get("format") != FORMAT:
            raise InputError(f"checkpoint format must be {FORMAT!r}, got {meta.get('format')!r}")
        arrays = {k: data[k] for k in data.files if k != "meta"}
    return meta, arrays


def read_meta(path: Path) -> dict:
    """The metadata of a checkpoint file only (engine entries and ``meta_extra``)."""
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise InputError(f"checkpoint {str(path)!r} cannot be read: {exc}") from None
    with data:
        return json.loads(str(data["meta"]))
