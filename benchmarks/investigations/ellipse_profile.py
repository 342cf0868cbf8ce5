"""Exact ellipse-ellipse kernel speed on one thread: sampling region vs dense packing.

Two sets of pairs:

- ``sampling``: candidate pairs of the paper's sampling region
  (``mldem.geometry.sampling_region``, two Ellipse(0.5), seed 0);
- ``packing``: the bounding-circle candidate pairs the engine gathers on the
  cached settled packing of N = 500 ellipses (``benchmarks/engine.py``),
  collected over a few steps after the re-settle.

Each set is run through ``_ellipse_kernels.ellipse_ellipse`` ``repeats`` times
(compile excluded, numba pinned to one thread); the best wall clock
(time.perf_counter) and best process CPU time (time.process_time) are reported
as pairs/s and ns per pair, with the touching fraction (also to
benchmarks/results/ellipse_profile.json). ``--save`` writes the
cases and output rows to an .npz; ``--cases`` reruns on the cases of such a
file, so that two kernel versions can be compared on identical pairs (the
engine's trajectory, hence the gathered pairs, depends on the kernel's last bits).

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/investigations/ellipse_profile.py [--n 200000]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numba
import numpy as np

from mldem import Ellipse
from mldem.geometry import _ellipse_kernels as k
from mldem.geometry.records import FEATURE_WIDTH
from mldem.geometry.sampling_region import sample_pair_cases

BENCHMARKS = Path(__file__).resolve().parents[1]  # benchmarks/ (engine.py, results/)


def sampling_pairs(n: int) -> tuple:
    e = Ellipse(0.5)
    s1, p1, s2, p2 = sample_pair_cases(e, e, n, np.random.default_rng(0))
    return tuple(np.ascontiguousarray(a, dtype=float) for a in (s1, p1, s2, p2))


def packing_pairs(steps: int) -> tuple:
    """Candidate pairs gathered by the engine over ``steps`` steps of the N = 500 packing."""
    sys.path.insert(0, str(BENCHMARKS))
    import engine  # benchmarks/engine.py

    sim, _ = engine.packing(500)
    parts = []
    for _ in range(steps):
        sim.step()
        pb, n = sim.dynamic.pairs, sim.dynamic.n_active
        parts.append((pb.size1[:n].copy(), pb.pose1[:n].copy(), pb.size2[:n].copy(),
                      pb.pose2[:n].copy()))  # fmt: skip
    return tuple(np.ascontiguousarray(np.concatenate([p[j] for p in parts])) for j in range(4))


def time_kernel(cases: tuple, repeats: int) -> tuple[dict, np.ndarray]:
    semi = np.array([Ellipse(0.5).a, Ellipse(0.5).b])
    n = len(cases[0])
    out = np.zeros((n, FEATURE_WIDTH))
    k.ellipse_ellipse(semi, semi, *(a[:4] for a in cases), out[:4])  # compile / load
    wall, cpu = np.inf, np.inf
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        k.ellipse_ellipse(semi, semi, *cases, out)
        wall = min(wall, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
    row = {
        "pairs": n,
        "touching_fraction": float(out[:, 0].mean()),
        "pairs_per_s_cpu": n / cpu,
        "pairs_per_s_wall": n / wall,
        "ns_per_pair_cpu": 1e9 * cpu / n,
        "ns_per_pair_wall": 1e9 * wall / n,
    }
    return row, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200_000, help="sampling-region pairs")
    ap.add_argument("--steps", type=int, default=50, help="packing steps to gather pairs from")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--save", help="write the cases and output rows of both sets to this .npz")
    ap.add_argument("--cases", help="take the cases from an earlier --save file")
    ap.add_argument("--out", default=str(BENCHMARKS / "results" / "ellipse_profile.json"))
    args = ap.parse_args()
    numba.set_num_threads(1)
    if args.cases:
        with np.load(args.cases) as d:
            sets = {n: tuple(d[f"{n}_case{j}"] for j in range(4)) for n in ("sampling", "packing")}
    else:
        sets = {"sampling": sampling_pairs(args.n), "packing": packing_pairs(args.steps)}
    outs, rows = {}, {}
    for name, cases in sets.items():
        row, outs[name] = time_kernel(cases, args.repeats)
        rows[name] = row
        print(
            f"{name:9s}: {row['pairs']:7d} pairs, touching {row['touching_fraction']:.1%}, "
            f"{row['pairs_per_s_cpu']:12,.0f} pairs/s cpu ({row['ns_per_pair_cpu']:6.1f} ns), "
            f"{row['pairs_per_s_wall']:12,.0f} wall ({row['ns_per_pair_wall']:6.1f} ns)",
            flush=True,
        )
    info = {"platform": platform.platform(), "cpus": os.cpu_count(),
            "numba": numba.__version__, "load_average_1min": os.getloadavg()[0]}  # fmt: skip
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"machine": info, "sets": rows}, indent=2))
    if args.save:
        np.savez(args.save, **outs, **{f"{n}_case{j}": c for n, cs in sets.items()
                                       for j, c in enumerate(cs)})  # fmt: skip


if __name__ == "__main__":
    main()
