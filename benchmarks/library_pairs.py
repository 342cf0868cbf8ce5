"""Issue 18: a library model of the gravel grains (``mldem train --shapes``) against GeoDEM on
the candidate pairs of a settled bed of 30 gravel shapes, by pair type.

Bed: ``examples/data/gravel_bed_state_geo.npz``, the state of ``examples/gravel.toml``
(150 grains of the 30 shipped ``examples/gravel_shapes``) at 1.5 s, just before the wall
is removed, run with GeoDEM (``mldem run`` of the deck with ``duration = 1.5``). Every
pair whose bounding circles overlap is a candidate. Each resolver is called per shape pair
as the engine calls it (``for_pair(a, b).particle_particle_into``), one thread, best of
alternating rounds; accuracy against GeoDEM on the same pairs: status mismatches, overlap
MAE against the median overlap, pairs sent to exact geometry. The library's build time
and size are recorded too.

Run: ``.venv/bin/python benchmarks/library_pairs.py``; writes
``benchmarks/results/library_pairs.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from mldem import GeometricResolver
from mldem.geometry.records import FEATURE_WIDTH
from mldem.ml.library import LibraryResolver, build_library, folder_shapes

sys.path.insert(0, str(Path(__file__).resolve().parent))
from netdem_rows import best_alternating  # noqa: E402

ROOT = Path(__file__).resolve().parents[1] / "src" / "mldem" / "examples"
BED = ROOT / "data" / "gravel_bed_state_geo.npz"
SHAPES = ROOT / "gravel_shapes"
RESULTS = Path(__file__).resolve().parent / "results" / "library_pairs.json"


def kind(shape) -> str:
    return "polygon" if shape.family == "polygon" else "fourier"


def bed_groups(shapes: dict, reps: int) -> dict:
    """{(hash1, hash2): (size1, pose1, size2, pose2)} of the bed's candidate pairs,
    each group's pairs repeated ``reps`` times (timing)."""
    state = np.load(BED)
    size, pos, angle = state["sizes"], state["positions"], state["angles"]
    ids, hashes = state["shape_ids"], [str(h) for h in state["shape_hashes"]]
    radius = np.array([shapes[hashes[k]].bounding_radius for k in ids])
    i, j = np.triu_indices(len(size), 1)
    keep = np.hypot(*(pos[i] - pos[j]).T) < radius[i] * size[i] + radius[j] * size[j]
    i, j = i[keep], j[keep]
    groups = {}
    for a, b in sorted({(hashes[ids[p]], hashes[ids[q]]) for p, q in zip(i, j, strict=True)}):
        sel = [
            (p, q) for p, q in zip(i, j, strict=True) if (hashes[ids[p]], hashes[ids[q]]) == (a, b)
        ]
        p, q = (np.tile(np.array(x), reps) for x in zip(*sel, strict=True))
        pose_p, pose_q = (np.column_stack([pos[k], angle[k]]) for k in (p, q))
        groups[(a, b)] = tuple(np.ascontiguousarray(x) for x in (size[p], pose_p, size[q], pose_q))
    return groups


def pair_type(shapes, key) -> str:
    return "-".join(sorted(kind(shapes[h]) for h in key))


def accuracy(library, shapes, groups) -> dict:
    """Per pair type and overall: candidates, touching, status mismatches, overlap MAE /
    median overlap, sent to exact geometry."""
    rows: dict[str, dict] = {}
    library.reset_counts()
    for key, cases in groups.items():
        a, b = shapes[key[0]], shapes[key[1]]
        got, want = np.empty((len(cases[0]), 6)), np.empty((len(cases[0]), 6))
        before = library.counts()["fallbacks"]
        library.for_pair(a, b).particle_particle_into(*cases, got)
        GeometricResolver((a, b)).particle_particle_into(*cases, want)
        size = np.minimum(cases[0], cases[2])
        for name in (pair_type(shapes, key), "all"):
            r = rows.setdefault(name, {"pairs": 0, "touching": 0, "mismatches": 0, "exact": 0,
                                       "ov": [], "err": []})  # fmt: skip
            t = want[:, 0] > 0
            r["pairs"] += len(size)
            r["touching"] += int(t.sum())
            r["mismatches"] += int((got[:, 0] != want[:, 0]).sum())
            r["exact"] += library.counts()["fallbacks"] - before
            r["ov"] += list(want[t, 1] / size[t])
            r["err"] += list(np.abs(got[t, 1] - want[t, 1]) / size[t])
    out = {}
    for name, r in rows.items():
        median = float(np.median(r["ov"]))
        out[name] = dict(
            candidate_pairs=r["pairs"], touching=r["touching"],
            status_mismatches=r["mismatches"],
            median_overlap_over_size=median,
            overlap_mae_over_median=float(np.mean(r["err"])) / median,
            sent_to_exact_percent=100.0 * r["exact"] / r["pairs"],
        )  # fmt: skip
    return out


def speed(library, shapes, groups, repeats: int) -> dict:
    """us per pair of each resolver over the bed's pairs, per pair type and overall."""
    geo = {key: GeometricResolver((shapes[key[0]], shapes[key[1]])) for key in groups}
    lib = {key: library.for_pair(shapes[key[0]], shapes[key[1]]) for key in groups}
    out = {}
    types = sorted({pair_type(shapes, k) for k in groups}) + ["all"]
    for name in types:
        keys = [k for k in groups if name == "all" or pair_type(shapes, k) == name]
        bufs = {k: np.empty((len(groups[k][0]), FEATURE_WIDTH)) for k in keys}
        n = sum(len(groups[k][0]) for k in keys)

        def run(table, keys=keys, bufs=bufs):
            for k in keys:
                table[k].particle_particle_into(*groups[k], bufs[k])

        t_geo, t_lib = best_alternating([lambda: run(geo), lambda: run(lib)], repeats)
        out[name] = dict(pairs=n, geodem_us_per_pair=1e6 * t_geo / n,
                         library_us_per_pair=1e6 * t_lib / n,
                         library_over_geodem_rate=t_geo / t_lib)  # fmt: skip
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=20, help="bed pairs repeated for timing")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    numba.set_num_threads(1)
    found = folder_shapes(SHAPES)
    shapes = {s.shape_hash(): s for _, s in found}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        path = build_library(found, Path(tmp) / "gravel", "gravel", "benchmark")
        build_s = time.perf_counter() - t0
        disk_mb = sum(f.stat().st_size for f in path.iterdir()) / 1e6
        library = LibraryResolver.load(path)
        groups = bed_groups(shapes, 1)
        result = dict(
            machine=dict(platform=platform.platform(), cpu_count=os.cpu_count(),
                         load_average=os.getloadavg()),
            threads=1, repeats=args.repeats, timing_reps=args.reps,
            library=dict(shapes=len(found), build_s=build_s, disk_mb=disk_mb,
                         smooth_shapes=sum(s.family != "polygon" for _, s in found)),
            bed_accuracy=accuracy(library, shapes, groups),
            speed_bed=speed(library, shapes, bed_groups(shapes, args.reps), args.repeats),
        )  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(json.dumps(result, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
