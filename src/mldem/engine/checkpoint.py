"""Checkpoints: the complete dynamic state of a Simulation in one .npz file.

Everything a step reads is saved (particle arrays, forces, Verlet list with
its reference positions and contact history, wall rows, per-step contact
buffers, energy accumulators, step counter), so a restarted run continues
bit-for-bit. The resolver is not saved (pass it to load); callbacks neither.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..shapes import shape_from_descriptor
from .buffers import ACC_WIDTH, PairBuffers, WallBuffers
from .contact_law import LinearSpring, LocalDamping
from .state import ParticleState
from .walls import Wall

FORMAT = "mldem-checkpoint-1"


def save(sim, path: Path) -> None:
    """Write ``sim`` to ``path`` (numpy .npz; a metadata JSON string inside)."""
    arrays: dict[str, np.ndarray] = {}
    for k, v in sim.state._asdict().items():
        arrays[f"state.{k}"] = v
    arrays["walls"] = sim._walls
    arrays["wall_hist"] = sim._wall_hist
    arrays["tethers"] = sim._tethers
    arrays["acc"] = sim._acc
    if sim._ready:
        for k, v in sim._pb._asdict().items():
            arrays[f"pb.{k}"] = v
        for k, v in sim._wb._asdict().items():
            if k not in ("walls", "hist"):
                arrays[f"wb.{k}"] = v
    meta = {
        "format": FORMAT,
        "dt": sim.dt,
        "gravity": [float(g) for g in sim.gravity],
        "contact": {k: v for k, v in sim.contact.config().items() if k != "type"},
        "damping": None if sim.damping is None else sim.damping.alpha,
        "skin": sim.skin,
        "parallel": sim.parallel,
        "dt_safety": sim.dt_safety,
        "shapes": [s.descriptor() for s in sim.shapes],
        "walls": [[list(w.p0), list(w.p1), w.infinite] for w in sim.walls],
        "step_count": int(sim.step_count),
        "skin_used": sim._skin_used,
        "ready": bool(sim._ready),
        "n_act": int(sim._n_act),
        "n_w": int(sim._n_w),
        "rebuilds": int(sim.rebuilds),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays)
    tmp.replace(path)


def load(cls, path: Path, resolver):
    """Rebuild a ``cls`` (Simulation) from a checkpoint written by :func:`save`."""
    try:
        data = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise InputError(f"checkpoint {str(path)!r} cannot be read: {exc}") from None
    with data:
        meta = json.loads(str(data["meta"]))
        if meta.get("format") != FORMAT:
            raise InputError(f"checkpoint format must be {FORMAT!r}, got {meta.get('format')!r}")
        arrays = {k: data[k] for k in data.files if k != "meta"}
    sim = cls(
        resolver,
        meta["dt"],
        meta["gravity"],
        LinearSpring(**meta["contact"]),
        None if meta["damping"] is None else LocalDamping(meta["damping"]),
        skin=meta["skin"],
        parallel=meta["parallel"],
        dt_safety=meta["dt_safety"],
    )
    sim.shapes = [shape_from_descriptor(d) for d in meta["shapes"]]
    n = len(arrays["state.mass"])
    # checkpoints from before the nc field / tangential strain accumulator: zeros
    arrays.setdefault("state.nc", np.zeros((n, 6)))
    acc = arrays["acc"]
    arrays["acc"] = np.concatenate([acc, np.zeros(ACC_WIDTH - len(acc))])
    sim.state = ParticleState(
        **{k: np.ascontiguousarray(arrays[f"state.{k}"]) for k in ParticleState._fields}
    )
    sim.walls = [Wall(tuple(p0), tuple(p1), bool(inf)) for p0, p1, inf in meta["walls"]]
    sim._walls = np.ascontiguousarray(arrays["walls"]).reshape(-1, arrays["walls"].shape[-1])
    sim._wall_hist = np.ascontiguousarray(arrays["wall_hist"]).reshape(sim.state.n, len(sim.walls))
    sim._tethers = np.ascontiguousarray(arrays["tethers"]).reshape(-1, 5)
    sim._acc = np.ascontiguousarray(arrays["acc"])
    sim.step_count = meta["step_count"]
    sim._skin_used = meta["skin_used"]
    sim.rebuilds = meta["rebuilds"]
    if meta["ready"]:
        sim._pb = PairBuffers(
            *(np.ascontiguousarray(arrays[f"pb.{k}"]) for k in PairBuffers._fields)
        )
        sim._pairs = sim._pb.pairs
        sim._pair_hist = sim._pb.hist
        sim._group_off = sim._pb.group_off
        n_shapes = max(len(sim.shapes), 1)
        sim._group_resolvers = [
            resolver.for_pair(sim.shapes[g // n_shapes], sim.shapes[g % n_shapes])
            for g in range(n_shapes * n_shapes)
        ]
        sim._prepare_walls()
        fields = {k: np.ascontiguousarray(arrays[f"wb.{k}"]) for k in WallBuffers._fields[2:]}
        sim._wb = WallBuffers(sim._walls, sim._wall_hist, **fields)
        sim._n_act = meta["n_act"]
        sim._n_w = meta["n_w"]
        sim._ready = True
    return sim
