"""GeoDEM grain runs with and without the near-node cache (geometry/_coherent_kernels.py).

Run: ``.venv/bin/python benchmarks/coherent.py [--steps N] [--packing]``. Writes
benchmarks/results/coherent.json.

- compression (default): ``examples/irregular_compression.toml`` (the settled bed
  of 500 grain-1 particles under a lid moving at 0.1 m/s), two simulations built
  alike, one on ``GeometricResolver(grain, coherent=False)``; ``--steps`` steps each,
  in 4 interleaved blocks, process CPU time (one numba thread unless NUMBA_NUM_THREADS
  says otherwise). Records ms per step of each block, their ratio, whether the two
  trajectories are bit-identical, and the cache's state at the end (rows listed,
  overflowed, mean list length, fraction of the narrow phase's pairs that rebuilt
  their list in the last block).
- ``--packing``: the whole ``examples/irregular_packing.toml`` (5 s, 50,000 steps) once
  with and once without the cache: wall and CPU seconds and whether the final states
  are bit-identical (about 10 minutes).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np

from mldem import FourierShape, GeometricResolver
from mldem.deck import build_simulation, load_deck
from mldem.geometry import _coherent_kernels as ck

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results" / "coherent.json"
GRAIN = FourierShape.template("grain-1")


def _simulation(deck: str, coherent: bool):
    sim, _ = build_simulation(
        load_deck(ROOT / "examples" / deck), GeometricResolver(GRAIN, coherent=coherent)
    )
    return sim


def _same_state(a, b) -> bool:
    pa, pb = a.dynamic.particles, b.dynamic.particles
    return bool(np.array_equal(pa.pos, pb.pos) and np.array_equal(pa.angle, pb.angle))


def _cache_stats(sim) -> dict:
    cache = sim.dynamic.pairs.cache
    state = cache[:, ck._C_STATE]
    listed = state == ck._LISTED
    return dict(
        candidates=len(cache),
        listed=int(listed.sum()),
        overflowed=int((state == ck._OVERFLOW).sum()),
        mean_list=float(cache[listed, ck._C_COUNT].mean()) if listed.any() else 0.0,
    )


def compression(steps: int, blocks: int = 4) -> dict:
    sims = {c: _simulation("irregular_compression.toml", c) for c in (False, True)}
    for sim in sims.values():
        sim.step()  # compile, first lists
    cpu = {False: [], True: []}
    per = steps // blocks
    rebuilt = evaluated = 0
    for _ in range(blocks):
        for coherent, sim in sims.items():
            c = time.process_time()
            for _ in range(per):
                sim.step()
            cpu[coherent].append((time.process_time() - c) / per * 1e3)
    # lists rebuilt in one more step of the cached run
    sim = sims[True]
    ref = sim.dynamic.pairs.cache[:, 1:5].copy()
    nb = sim.dynamic.rebuilds
    sim.step()
    if sim.dynamic.rebuilds == nb:  # same Verlet list: rows comparable
        act = sim.dynamic.pairs.act[: sim.dynamic.n_active]
        rebuilt = int(np.sum(np.any(sim.dynamic.pairs.cache[act, 1:5] != ref[act], axis=1)))
        evaluated = len(act)
    sims[False].step()
    plain, cached = np.array(cpu[False]), np.array(cpu[True])
    return dict(
        deck="examples/irregular_compression.toml",
        steps_each=per * blocks + 2,
        plain_ms_per_step=plain.round(3).tolist(),
        cached_ms_per_step=cached.round(3).tolist(),
        speedup=float(plain.sum() / cached.sum()),
        identical_trajectories=_same_state(sims[False], sims[True]),
        rebuilt_fraction_one_step=rebuilt / evaluated if evaluated else None,
        cache=_cache_stats(sims[True]),
    )


def packing() -> dict:
    out, sims = {}, {}
    for coherent in (True, False):
        sim = _simulation("irregular_packing.toml", coherent)
        deck = load_deck(ROOT / "examples" / "irregular_packing.toml")
        n = round(deck.run.duration / deck.run.dt)
        t, c = time.perf_counter(), time.process_time()
        for k in range(n):
            sim.step()
            if k % 10_000 == 0:
                print(f"coherent={coherent} step {k} {time.perf_counter() - t:.0f} s", flush=True)
        key = "cached" if coherent else "plain"
        out[key] = dict(wall_s=time.perf_counter() - t, cpu_s=time.process_time() - c, steps=n)
        sims[coherent] = sim
    out["speedup_cpu"] = out["plain"]["cpu_s"] / out["cached"]["cpu_s"]
    out["identical_final_state"] = _same_state(sims[False], sims[True])
    out["cache"] = _cache_stats(sims[True])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400, help="compression steps per run")
    parser.add_argument("--packing", action="store_true", help="also the whole 5 s packing")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    result = dict(
        machine=dict(
            platform=platform.platform(),
            cpu_count=os.cpu_count(),
            python=platform.python_version(),
            numba_threads=numba.get_num_threads(),
            load_average=os.getloadavg(),
        ),
        skin=GeometricResolver.COHERENCE_SKIN,
        group_leaves=ck.GROUP_LEAVES,
        compression=compression(args.steps),
    )
    print(json.dumps(result["compression"], indent=1), flush=True)
    if args.packing:
        result["packing"] = packing()
    elif args.out.exists():  # keep a recorded packing run
        old = json.loads(args.out.read_text())
        if "packing" in old:
            result["packing"] = old["packing"]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
