"""GeoDEM grain runs with and without the per-pair cache (near-node lists,
geometry/_coherent_kernels.py; tracks, geometry/_tracked_kernels.py).

Run: ``.venv/bin/python benchmarks/coherent.py [--steps N] [--packing]``; writes
benchmarks/results/coherent.json. Three variants of ``GeometricResolver(grain, ...)``
(``VARIANTS``): ``plain`` (coherent=False, the full descent), ``lists`` (tracking=False)
and ``tracked`` (the default).

- compression (default): ``examples/irregular_compression.toml`` (the settled bed
  of 500 grain-1 particles under a lid moving at 0.1 m/s), one simulation per variant
  built alike; ``--steps`` steps each, in 4 interleaved blocks, process CPU time (one
  numba thread unless NUMBA_NUM_THREADS says otherwise). Records ms per step of each
  block, the speed-ups, whether the lists' trajectory is the plain one bit for bit, the
  largest position difference of the tracked run, the lists' state at the end (rows
  listed, overflowed, mean list length, fraction of the narrow phase's pairs that
  rebuilt their list in one step) and the tracks' (tracked, apart, refused and why).
- ``--packing [--packing-variants V ...]``: the whole ``examples/irregular_packing.toml``
  (5 s, 50,000 steps) once per variant: wall and CPU seconds, the speed-ups, whether the
  lists' final state is the plain one (several minutes per variant).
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


#: the resolver variants compared: the full descent, near-node lists, lists + tracking
VARIANTS = {
    "plain": dict(coherent=False),
    "lists": dict(coherent=True, tracking=False),
    "tracked": dict(coherent=True, tracking=True),
}


def _simulation(deck: str, variant: str):
    sim, _ = build_simulation(
        load_deck(ROOT / "examples" / deck), GeometricResolver(GRAIN, **VARIANTS[variant])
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


def _track_stats(sim) -> dict | None:
    """States of the tracked rows (``_tracked_kernels``) and why the refused ones were."""
    from mldem.geometry import _tracked_kernels as tk

    cache = sim.dynamic.pairs.cache
    if cache.shape[1] < tk.TRACK_WIDTH:
        return None
    act = sim.dynamic.pairs.act[: sim.dynamic.n_active]
    tr = cache[act, ck.CACHE_WIDTH :]
    state = tr[:, 0]
    refused = state == tk._REFUSED
    why = {
        tk.WHY[int(k)]: int(v)
        for k, v in zip(*np.unique(tr[refused, tk._WHY], return_counts=True), strict=True)
    }
    return dict(
        narrow_phase_pairs=len(act),
        touching_tracked=int(np.sum(state == tk._TOUCHING)),
        apart_tracked=int(np.sum(state == tk._APART)),
        refused=int(refused.sum()),
        refused_why=why,
    )


def compression(steps: int, blocks: int = 4) -> dict:
    """ms per step of each variant (interleaved blocks) and their trajectories."""
    sims = {v: _simulation("irregular_compression.toml", v) for v in VARIANTS}
    for sim in sims.values():
        sim.step()  # compile, first lists
    cpu = {v: [] for v in VARIANTS}
    per = steps // blocks
    for _ in range(blocks):
        for variant, sim in sims.items():
            c = time.process_time()
            for _ in range(per):
                sim.step()
            cpu[variant].append((time.process_time() - c) / per * 1e3)
    # lists rebuilt in one more step of the listed run
    sim = sims["lists"]
    ref = sim.dynamic.pairs.cache[:, 1:5].copy()
    nb = sim.dynamic.rebuilds
    rebuilt = evaluated = 0
    sim.step()
    if sim.dynamic.rebuilds == nb:  # same Verlet list: rows comparable
        act = sim.dynamic.pairs.act[: sim.dynamic.n_active]
        rebuilt = int(np.sum(np.any(sim.dynamic.pairs.cache[act, 1:5] != ref[act], axis=1)))
        evaluated = len(act)
    for variant in ("plain", "tracked"):
        sims[variant].step()
    ms = {v: np.array(c) for v, c in cpu.items()}
    return dict(
        deck="examples/irregular_compression.toml",
        steps_each=per * blocks + 2,
        ms_per_step={v: m.round(3).tolist() for v, m in ms.items()},
        speedup_lists=float(ms["plain"].sum() / ms["lists"].sum()),
        speedup_tracked=float(ms["plain"].sum() / ms["tracked"].sum()),
        lists_identical_to_plain=_same_state(sims["plain"], sims["lists"]),
        tracked_largest_position_difference=_largest_difference(sims["plain"], sims["tracked"]),
        rebuilt_fraction_one_step=rebuilt / evaluated if evaluated else None,
        cache=_cache_stats(sims["lists"]),
        tracks=_track_stats(sims["tracked"]),
    )


def _largest_difference(a, b) -> float:
    """Largest |position difference| between two runs (m)."""
    return float(np.max(np.abs(a.dynamic.particles.pos - b.dynamic.particles.pos)))


def packing(variants: list[str]) -> dict:
    """The whole irregular packing once per variant: wall and CPU seconds, final states."""
    out, sims = {}, {}
    for variant in variants:
        sim = _simulation("irregular_packing.toml", variant)
        deck = load_deck(ROOT / "examples" / "irregular_packing.toml")
        n = round(deck.run.duration / deck.run.dt)
        t, c = time.perf_counter(), time.process_time()
        for k in range(n):
            sim.step()
            if k % 10_000 == 0:
                print(f"{variant} step {k} {time.perf_counter() - t:.0f} s", flush=True)
        out[variant] = dict(wall_s=time.perf_counter() - t, cpu_s=time.process_time() - c, steps=n)
        sims[variant] = sim
    for variant in variants:
        if variant != "plain" and "plain" in out:
            out[f"speedup_cpu_{variant}"] = out["plain"]["cpu_s"] / out[variant]["cpu_s"]
    if "plain" in sims and "lists" in sims:
        out["lists_identical_final_state"] = _same_state(sims["plain"], sims["lists"])
    if "tracked" in sims:
        out["tracks"] = _track_stats(sims["tracked"])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=400, help="compression steps per run")
    parser.add_argument("--packing", action="store_true", help="also the whole 5 s packing")
    parser.add_argument(
        "--packing-variants",
        nargs="+",
        default=list(VARIANTS),
        choices=list(VARIANTS),
        help="the variants of the packing run",
    )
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
        result["packing"] = packing(args.packing_variants)
    elif args.out.exists():  # keep a recorded packing run
        old = json.loads(args.out.read_text())
        if "packing" in old:
            result["packing"] = old["packing"]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
