"""Saved particle states and the ``packing_state`` deck generator.

A packing run saves its final particles (``save_state``); compression and
repose decks start from them with ``generator = "packing_state"``,
``file = "<path>.npz"``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field

from ..errors import InputError
from ..shapes import Shape
from .generators import GeneratorBase, Placement, register_generator

STATE_KEYS = ("sizes", "positions", "angles", "velocities", "omegas")


class StateParticles(GeneratorBase):
    """``generator = "packing_state"``: the particles of a state file written by
    :func:`save_state` (sizes m, positions m, angles rad, velocities m/s, omegas rad/s)."""

    generator: str = "packing_state"
    file: str = Field(description="path of a state .npz written by a packing run")


def load_state(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(arrays, metadata) of a state file; InputError naming the file if it is unusable."""
    path = Path(path)
    try:
        with np.load(path) as z:
            arrays = {k: np.asarray(z[k]) for k in STATE_KEYS}
            meta = json.loads(str(z["meta"]))
    except FileNotFoundError:
        raise InputError(
            f"file: packing state {str(path)!r} does not exist; run the packing"
        ) from None
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"file: {str(path)!r} is not a packing state ({exc})") from None
    return arrays, meta


def _place_state(spec: StateParticles, shape: Shape, rng: np.random.Generator) -> Placement:
    a, _ = load_state(spec.file)
    return Placement(a["sizes"], a["positions"], a["angles"], a["velocities"], a["omegas"])


register_generator("packing_state", StateParticles, _place_state)


def save_state(sim, path: str | Path, meta: dict[str, Any]) -> Path:
    """Write the particles of ``sim`` now (arrays of STATE_KEYS) and ``meta`` to ``path``."""
    st = sim.state
    path = Path(path)
    np.savez(
        path,
        sizes=st.size,
        positions=st.pos,
        angles=st.angle,
        velocities=st.vel,
        omegas=st.omega,
        meta=json.dumps(meta, sort_keys=True),
    )
    return path
