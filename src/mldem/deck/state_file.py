"""Saved particle states and the ``packing_state`` deck generator.

A packing run saves its final particles (``save_state``); compression and
repose decks start from them with ``generator = "packing_state"``,
``file = "<path>.npz"``. A relative ``file`` is looked up in the working folder
first, then in the folder of the deck file (``load_deck`` passes it as
``parse_deck(raw, base=...)``), so a committed deck finds its state file whether
it is run from a checkout's root or from anywhere else, out of the installed
package data.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, PrivateAttr

from ..errors import InputError
from ..shapes import Shape
from .generators import GeneratorBase, Placement, register_generator

STATE_KEYS = ("sizes", "positions", "angles", "velocities", "omegas")


class StateParticles(GeneratorBase):
    """``generator = "packing_state"``: the particles of a state file written by
    :func:`save_state` (sizes m, positions m, angles rad, velocities m/s, omegas rad/s).

    ``file``: absolute, or relative to the working folder or else to ``deck_dir``
    (the deck file's folder, set by ``parse_deck(raw, base=...)``; see :meth:`path`)."""

    generator: str = "packing_state"
    file: str = Field(description="path of a state .npz written by a packing run")
    #: folder of the deck file this block came from (None: a deck given as a dict)
    _deck_dir: Path | None = PrivateAttr(default=None)

    def path(self) -> Path:
        """The state file: ``file`` if absolute or present relative to the working
        folder, else ``deck_dir / file`` if that exists, else ``file`` (load_state then
        says it is missing)."""
        p = Path(self.file)
        if p.is_absolute() or p.exists() or self._deck_dir is None:
            return p
        q = self._deck_dir / p
        return q if q.exists() else p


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
    path = spec.path()
    if not path.exists() and spec._deck_dir is not None and not path.is_absolute():
        raise InputError(
            f"file: packing state {spec.file!r} does not exist (in the working folder "
            f"{str(Path.cwd())!r} or the deck's folder {str(spec._deck_dir)!r}); run the packing"
        )
    a, _ = load_state(path)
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
