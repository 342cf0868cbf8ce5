"""Issue 16 for ellipses: the support-function model (ellipse-0.5) against GeoDEM and the
paper-design nets (ellipse-0.5-paper), speed and accuracy on the same pairs.

Pair sets: every candidate pair (bounding circles overlapping) of the committed settled
ellipse bed (``examples/data/packing_state_geo.npz``, 500 particles after the packing
experiment), repeated to ``--n`` pairs for timing; and ``--n`` pairs of the training
sampling region (``sample_pair_cases``: deep overlaps included). Speed: the engine's
call (``particle_particle_into``), one thread, best of alternating rounds, as a ratio
to GeoDEM on the same pairs in the same run. Accuracy (bed, unique pairs): missed and
false contacts, overlap MAE against the median overlap, point and normal MAE, pairs
sent to exact geometry (fallbacks, counted by the resolver).

Run: ``.venv/bin/python benchmarks/support_pairs.py [--n 200000]``; writes
``benchmarks/results/support_pairs.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

import numba
import numpy as np

from mldem import Ellipse, GeometricResolver, NetworkResolver
from mldem.geometry.records import FEATURE_WIDTH

sys.path.insert(0, str(Path(__file__).resolve().parent))
from contacts import BED_STATES, BEDS, bed_cases, pair_cases  # noqa: E402  (contacts.py)
from netdem_rows import best_alternating  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "support_pairs.json"
MODELS = ("ellipse-0.5", "ellipse-0.5-paper")


def n_candidates(shape) -> int:
    """The number of candidate pairs (bounding circles overlapping) of the ellipse bed."""
    state = np.load(BEDS / BED_STATES["ellipse-bed"])
    size, pos = state["sizes"], state["positions"]
    i, j = np.triu_indices(len(size), 1)
    reach = shape.bounding_radius * (size[i] + size[j])
    return int((np.hypot(*(pos[i] - pos[j]).T) < reach).sum())


def bed_accuracy(resolver, geo, cases) -> dict:
    """Status and feature errors of ``resolver`` against ``geo`` on ``cases`` (lengths in
    units of the smaller size), and the pairs it sent to exact geometry."""
    size = np.minimum(cases[0], cases[2])
    resolver.reset_counts()
    got, want = resolver.particle_particle(*cases), geo.particle_particle(*cases)
    t, both = want.touching, want.touching & got.touching
    median = float(np.median(want.overlap[t] / size[t]))
    mae = float(np.mean(np.abs(got.overlap[both] - want.overlap[both]) / size[both]))
    return dict(
        candidate_pairs=len(size),
        touching=int(t.sum()),
        missed_contacts=int((t & ~got.touching).sum()),
        false_contacts=int((~t & got.touching).sum()),
        missed_percent_of_touching=100.0 * float((t & ~got.touching).sum()) / max(1, t.sum()),
        median_overlap_over_size=median,
        overlap_mae_over_size=mae,
        overlap_mae_over_median=mae / median,
        point_mae_over_size=float(
            np.mean(np.hypot(*(got.point[both] - want.point[both]).T) / size[both])
        ),
        normal_mae=float(np.mean(np.hypot(*(got.normal[both] - want.normal[both]).T))),
        sent_to_exact=resolver.counts()["fallbacks"],
        sent_to_exact_percent=100.0 * resolver.counts()["fallbacks"] / len(size),
    )


def speed(resolvers: dict, cases, repeats: int) -> dict:
    """Pairs per second of each resolver's engine call on ``cases``, one thread."""
    s1, p1, s2, p2 = cases
    out = np.empty((len(s1), FEATURE_WIDTH))
    calls = [
        (lambda r=r: r.particle_particle_into(s1, p1, s2, p2, out)) for r in resolvers.values()
    ]
    best = best_alternating(calls, repeats)
    rate = {name: len(s1) / t for name, t in zip(resolvers, best, strict=True)}
    return dict(
        n_pairs=len(s1),
        pairs_per_s=rate,
        over_geodem={name: rate[name] / rate["geodem"] for name in rate},
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=200_000, help="pairs per timed set")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    numba.set_num_threads(1)
    shape = Ellipse(0.5)
    geo = GeometricResolver(shape)
    resolvers = {"geodem": geo, **{m: NetworkResolver.load(m) for m in MODELS}}
    bed = bed_cases("ellipse-bed", shape.bounding_radius, n_candidates(shape))
    region = pair_cases(shape, shape, args.n, 16)
    result = dict(
        machine=dict(
            platform=platform.platform(),
            cpu_count=os.cpu_count(),
            load_average=os.getloadavg(),
        ),
        threads=1,
        repeats=args.repeats,
        bed_accuracy={m: bed_accuracy(resolvers[m], geo, bed) for m in MODELS},
        speed_bed=speed(resolvers, bed_cases("ellipse-bed", shape.bounding_radius, args.n),
                        args.repeats),
        speed_sampling_region=speed(
            resolvers, region, args.repeats
        ),
    )  # fmt: skip
    for m in MODELS:  # the region's deep pairs go to exact geometry: how many
        r = resolvers[m]
        r.reset_counts()
        r.particle_particle(*region)
        result["speed_sampling_region"].setdefault("sent_to_exact_percent", {})[m] = (
            100.0 * r.counts()["fallbacks"] / args.n
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(json.dumps(result, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
