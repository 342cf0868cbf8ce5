"""NetDEM against GeoDEM on the candidate pairs of a packed bed (docs/experiments.md).

A bed's contacts are shallow (overlaps of about 1e-3 of a size), unlike the
sampling region that the models are trained and scored on. This script takes
a saved bed state (``state_net.npz`` / ``state_geo.npz`` of ``mldem experiment
irregular``), builds every pair whose bounding circles overlap, resolves them
with GeoDEM and with each NetDEM variant, and reports status agreement (missed
and false contacts), feature MAEs on the pairs touching in both (lengths in
units of the smaller size), the share of those within 1e-9 of GeoDEM, the
pairs that went to the exact kernel, and microseconds per pair (best of 5
alternating rounds, one thread).

Run: ``.venv/bin/python benchmarks/investigations/bed_contacts.py STATE.npz [MODEL ...]``
(default models: grain-1-gap, grain-1-gap+refine, grain-1-gap+refine+exact-band);
prints JSON.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numba
import numpy as np

from mldem import GeometricResolver, NetworkResolver
from mldem.geometry.records import FEATURE_WIDTH
from mldem.ml.evaluate import feature_errors

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from netdem_rows import best_alternating  # noqa: E402  (benchmarks/netdem_rows.py)

DEFAULT_MODELS = ["grain-1-gap", "grain-1-gap+refine", "grain-1-gap+refine+exact-band"]


def candidate_pairs(state: dict, bounding_radius: float):
    """(size1, pose1, size2, pose2) of the pairs whose bounding circles overlap."""
    size, pos, angle = state["sizes"], state["positions"], state["angles"]
    i, j = np.triu_indices(len(size), 1)
    reach = bounding_radius * (size[i] + size[j])
    keep = np.hypot(*(pos[i] - pos[j]).T) < reach
    i, j = i[keep], j[keep]

    def pose(k):
        return np.ascontiguousarray(np.column_stack([pos[k], angle[k]]))

    return (np.ascontiguousarray(size[i]), pose(i), np.ascontiguousarray(size[j]), pose(j))


def main(path: str, models: list[str]) -> dict:
    numba.set_num_threads(1)
    state = dict(np.load(path))
    nets = [NetworkResolver.load(m) for m in models]
    shape = nets[0].model.shape
    geo = GeometricResolver(shape)
    cases = candidate_pairs(state, shape.bounding_radius)
    size = np.minimum(cases[0], cases[2])
    want = geo.particle_particle(*cases)
    out = np.empty((len(size), FEATURE_WIDTH))
    resolvers = [geo, *nets]
    calls = [lambda r=r: r.particle_particle_into(*cases, out) for r in resolvers]
    times = best_alternating(calls, 5)
    report = {
        "state": path,
        "candidate_pairs": len(size),
        "touching": int(want.touching.sum()),
        "median_overlap_over_size": float(
            np.median(want.overlap[want.touching] / size[want.touching])
        ),
        "geodem_us_per_pair": 1e6 * times[0] / len(size),
        "models": [],
    }
    for name, net, t in zip(models, nets, times[1:], strict=True):
        net.reset_counts()
        got = net.particle_particle(*cases)
        report["models"].append(
            {
                "model": name,
                "us_per_pair": 1e6 * t / len(size),
                "speedup_over_geodem": times[0] / t,
                "status_agreement": float(np.mean(got.touching == want.touching)),
                "missed_contacts": int(np.sum(want.touching & ~got.touching)),
                "false_contacts": int(np.sum(got.touching & ~want.touching)),
                **feature_errors(got, want, size),
                "refined": net.refined_count,
                "refine_exact": net.refine_exact_count,
            }
        )
    return report


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    print(json.dumps(main(sys.argv[1], sys.argv[2:] or DEFAULT_MODELS), indent=1))
