"""Digests of recorded runs, to check that a refactor leaves results bit-identical.

Runs a fixed set of committed decks (shortened) on GeoDEM and NetDEM, plus one
checkpoint-and-resume, and prints one SHA-256 per run over every array of its
Record (time, positions, angles, velocities, spins, energies, contacts, walls,
wall forces). Compare the output before and after a change::

    python scripts/record_digest.py > before.txt   # on the old commit
    python scripts/record_digest.py > after.txt    # on the new one
    diff before.txt after.txt                      # empty: bit-identical

Runs on one numba thread so the sums are in a fixed order.
"""

from __future__ import annotations

import hashlib
import sys
import tempfile
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from mldem.deck import build_simulation, load_deck  # noqa: E402

#: (label, deck, duration s, NetDEM model or None)
RUNS = [
    ("box_settle", "box_settle", 0.3, None),
    ("hopper_drop", "hopper_drop", 0.6, None),
    ("pendulum_a", "pendulum_a", 0.5, None),
    ("rockfall", "rockfall", 0.3, None),
    ("packing", "packing", 0.15, None),
    ("compression", "compression", 0.05, None),
    ("irregular_compression", "irregular_compression", 0.02, None),
    ("packing-net", "packing", 0.15, "ellipse-0.5"),
    ("compression-net", "compression", 0.05, "ellipse-0.5-gap+refine"),
    ("irregular_compression-net", "irregular_compression", 0.02, "grain-1"),
    (
        "irregular_compression-net-refine",
        "irregular_compression",
        0.02,
        "grain-1-gap+refine+exact-band",
    ),
]


def digest_record(record) -> str:
    h = hashlib.sha256()
    for a in (record.time, record.position, record.angle, record.velocity, record.omega):
        h.update(np.ascontiguousarray(a).tobytes())
    for k in sorted(record.energy):
        h.update(k.encode())
        h.update(np.ascontiguousarray(record.energy[k]).tobytes())
    for snap in record.contacts:
        for a in (snap.pairs, snap.point, snap.normal, snap.normal_force, snap.shear_force):
            h.update(np.ascontiguousarray(a).tobytes())
    for w in record.walls:
        h.update(np.ascontiguousarray(w).tobytes())
    if record.wall_force is not None:
        h.update(np.ascontiguousarray(record.wall_force).tobytes())
    return h.hexdigest()[:20]


def build(deck_name: str, model: str | None):
    spec = load_deck(ROOT / "examples" / f"{deck_name}.toml")
    if model is not None:
        spec = spec.with_model(model)  # as `mldem run --model` does
    return build_simulation(spec)


def main() -> None:
    import os

    os.chdir(ROOT)  # decks name their data files relative to the repository root
    numba.set_num_threads(1)
    for label, deck_name, duration, model in RUNS:
        sim, kwargs = build(deck_name, model)
        rec = sim.run(duration=duration, record_every=kwargs.get("record_every"))
        print(f"{label:32s} {digest_record(rec)}  steps={sim.step_count}", flush=True)
    # checkpoint and resume: half, save, load, other half
    sim, kwargs = build("box_settle", None)
    sim.run(duration=0.15, record_every=0.02)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ck.npz"
        sim.save_checkpoint(path)
        resumed = type(sim).load_checkpoint(path, sim.resolver)
    rec = resumed.run(duration=0.15, record_every=0.02)
    print(f"{'box_settle-resumed':32s} {digest_record(rec)}  steps={resumed.step_count}")


if __name__ == "__main__":
    main()
