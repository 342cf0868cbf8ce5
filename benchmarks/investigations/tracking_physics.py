"""Does tracking change the physics? The irregular packing and compression (``mldem
experiment irregular``'s decks) on N placement seeds, GeoDEM with tracks (the default)
and with the near-node lists alone (``tracking=False``, bit-identical to the plain
descent), as realizations (``experiments/realizations.py``): mean +- std per variant of
the packing fraction, coordination, peak and final stresses and energies, and the
difference of the means against their standard error.

Run: ``.venv/bin/python benchmarks/investigations/tracking_physics.py [--seeds N]
[--workers W] [--quick] [--out DIR]``; writes
benchmarks/results/tracking_physics.json (the runs under DIR, default
/tmp/mldem-tracking-physics). A tracked run is a different realization of the same
placement (round-off, amplified by the granular chaos), so only distributions compare.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

from mldem.experiments import realizations as rz
from mldem.experiments.sweep import Task, run_id, run_tasks

RESULTS = Path(__file__).resolve().parents[1] / "results" / "tracking_physics.json"
VARIANTS = {"GeoDEM tracked": {"tracking": True}, "GeoDEM lists": {"tracking": False}}


def tasks(n: int, quick: bool, out: Path) -> list[Task]:
    """A realization task per variant and seed (the irregular chain)."""
    stages = rz.STAGES["irregular"]
    found = []
    for label, options in VARIANTS.items():
        for seed in rz.seeds_of(stages, n):
            payload = {"stages": list(stages), "resolver": "geo", "seed": seed, "quick": quick,
                       "model": None, "geo_options": options}  # fmt: skip
            found.append(Task(run_id(payload), {"resolver": label, "seed": seed},
                              rz.realization, payload, str(out)))  # fmt: skip
    return found


def compare(summary: dict) -> dict:
    """Per metric: (mean tracked - mean lists) / its standard error (sqrt(s1^2/n1 +
    s2^2/n2)); |z| below about 2 is within run-to-run noise."""
    a, b = (summary["irregular"][k] for k in VARIANTS)
    out = {}
    for metric, sa in a.items():
        sb = b.get(metric)
        if not isinstance(sa, dict) or not sb or not sa.get("n") or not sb.get("n"):
            continue
        se = math.sqrt(sa["std"] ** 2 / sa["n"] + sb["std"] ** 2 / sb["n"])
        diff = sa["mean"] - sb["mean"]
        out[metric] = dict(difference=diff, relative=diff / sb["mean"] if sb["mean"] else None,
                           z=diff / se if se > 0 else None)  # fmt: skip
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", type=Path, default=Path("/tmp/mldem-tracking-physics"))
    args = parser.parse_args()
    t = time.perf_counter()
    result = run_tasks(tasks(args.seeds, args.quick, args.out), args.out, args.workers,
                       label="realizations")  # fmt: skip
    summary = rz.summarize(result.rows)
    doc = dict(
        seeds=args.seeds, quick=args.quick, failed=result.failed, wall_s=time.perf_counter() - t,
        machine=dict(platform=platform.platform(), python=platform.python_version()),
        by_variant=summary["irregular"], tracked_minus_lists=compare(summary),
    )  # fmt: skip
    RESULTS.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    print(json.dumps(doc["tracked_minus_lists"], indent=1))
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
