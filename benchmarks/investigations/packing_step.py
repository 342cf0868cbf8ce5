"""Where a step of the irregular packing goes: its GeoDEM pair call, row by row.

Runs ``examples/irregular_packing.toml`` (GeoDEM, tracks on) to each of the given times,
keeps the pair call's inputs and cache rows of three consecutive steps there, and
replays each call with the cache rows restored. Each row is classed by what the call did
with its track (``geometry/_tracked_kernels.py``): served touching, served apart,
renewed (a stale track certified afresh; touching or apart), dropped, or without a track
(refused or untrackable: the near-node list path); each class is then timed alone (best
of ``--repeats``, one thread, process CPU time), and the whole call once from cold
caches. Also the reasons (``WHY``) of the rows left without a track.

Run: ``.venv/bin/python benchmarks/investigations/packing_step.py [--times 1 2 3 4 4.9]
[--repeats 7]``; writes benchmarks/results/packing_step.json (a few minutes: the packing
is run once up to the last time).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections import Counter
from pathlib import Path

import numba
import numpy as np

from mldem import FourierShape, GeometricResolver
from mldem.deck import build_simulation, load_deck
from mldem.geometry import _generic_kernels as gk
from mldem.geometry import _tracked_kernels as tk
from mldem.geometry._coherent_kernels import CACHE_WIDTH

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results" / "packing_step.json"
CLASSES = (
    "served touching",
    "served apart",
    "renewed touching",
    "renewed apart",
    "dropped",
    "no track",
)


def capture(times: list[float]) -> list[dict]:
    """The pair call's inputs and cache rows (before the call) at three consecutive steps
    from each time (s) of the packing."""
    sim, _ = build_simulation(load_deck(ROOT / "examples" / "irregular_packing.toml"))
    sim.step()
    resolver = sim._group_resolvers[0]
    dt = sim.dt
    wanted = {int(round(t / dt)) + k for t in times for k in range(3)}
    calls = []
    call = resolver.particle_particle_cached_into

    def keep(size1, pose1, size2, pose2, out, cache, rows):
        if sim.step_count in wanted:
            calls.append(
                dict(
                    step=sim.step_count,
                    size1=size1.copy(),
                    pose1=pose1.copy(),
                    size2=size2.copy(),
                    pose2=pose2.copy(),
                    rows=rows.copy(),
                    cache=cache.copy(),
                )  # fmt: skip
            )
        return call(size1, pose1, size2, pose2, out, cache, rows)

    resolver.particle_particle_cached_into = keep
    last = max(wanted)
    while sim.step_count <= last:
        sim.step()
    return calls


def _classes(c: dict, cache_after: np.ndarray) -> np.ndarray:
    """Each row's class (index into CLASSES) from its track slots before and after."""
    rows = c["rows"]
    before, after = c["cache"][rows, CACHE_WIDTH:], cache_after[rows, CACHE_WIDTH:]

    def tracked(state):
        return (state == tk.TOUCHING) | (state == tk.APART)

    held, kept = tracked(before[:, 0]), tracked(after[:, 0])
    same_ref = np.all(before[:, 1:5] == after[:, 1:5], axis=1)
    apart = before[:, tk._NLENS] == 0
    cls = np.full(len(rows), 5)
    cls[held & kept & same_ref & ~apart] = 0
    cls[held & kept & same_ref & apart] = 1
    cls[held & kept & ~same_ref & ~apart] = 2
    cls[held & kept & ~same_ref & apart] = 3
    cls[held & ~kept] = 4
    return cls


def replay(calls: list[dict], repeats: int) -> dict:
    """Per captured step: rows and CPU time per class, the whole call from cold caches,
    and why the rows without a track have none."""
    resolver = GeometricResolver(FourierShape.template("grain-1"))
    a, b = resolver.packed_shapes
    flush = np.ones(16_000_000)  # 128 MB: more than the last-level cache

    def run(c, idx, cache):
        out = np.zeros((len(idx), 6))
        gk.pair(a, b, c["size1"][idx], c["pose1"][idx], c["size2"][idx], c["pose2"][idx],
                out, cache, c["rows"][idx], resolver.COHERENCE_SKIN)  # fmt: skip

    steps = []
    for c in calls:
        everything = np.arange(len(c["rows"]))
        after = c["cache"].copy()
        run(c, everything, after)
        cls = _classes(c, after)
        per_class = {}
        for k, name in enumerate(CLASSES):
            idx = np.flatnonzero(cls == k)
            if not len(idx):
                continue
            best = np.inf
            for _ in range(repeats):
                cache = c["cache"].copy()
                t = time.process_time()
                run(c, idx, cache)
                best = min(best, time.process_time() - t)
            per_class[name] = dict(rows=len(idx), ms=1e3 * best, us_per_row=1e6 * best / len(idx))
        cold = np.inf
        for _ in range(repeats):
            cache = c["cache"].copy()
            flush += 1.0
            t = time.process_time()
            run(c, everything, cache)
            cold = min(cold, time.process_time() - t)
        tr = after[c["rows"], CACHE_WIDTH:]
        none = (tr[:, 0] != tk.TOUCHING) & (tr[:, 0] != tk.APART)
        why = Counter(tk.WHY[int(w)] or "never tracked" for w in tr[none, tk._WHY])
        steps.append(dict(step=c["step"], rows=len(cls), classes=per_class,
                          whole_call_cold_ms=1e3 * cold, classes_sum_ms=sum(
                              v["ms"] for v in per_class.values()),
                          why_no_track=dict(why)))  # fmt: skip
        print(f"step {c['step']}: " + ", ".join(
            f"{n} {v['rows']} x {v['us_per_row']:.2f} us" for n, v in per_class.items()
        ) + f"; whole call cold {1e3 * cold:.2f} ms", flush=True)  # fmt: skip
    return dict(steps=steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--times", type=float, nargs="+", default=[1.0, 2.0, 3.0, 4.0, 4.9])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    numba.set_num_threads(1)
    t0 = time.time()
    calls = capture(args.times)
    result = dict(
        command="benchmarks/investigations/packing_step.py " + " ".join(
            ["--times", *map(str, args.times), "--repeats", str(args.repeats)]),
        machine=dict(python=platform.python_version(), processor=platform.processor(),
                     cpus=os.cpu_count()),
        **replay(calls, args.repeats),
        wall_s=time.time() - t0,
    )  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
