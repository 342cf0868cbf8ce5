"""The irregular packing's steps with GeoDEM and with a NetDEM model, from the same states.

Runs ``examples/irregular_packing.toml`` with GeoDEM to each of the given times and saves
a checkpoint there; then, alternating the resolvers ``--rounds`` times, loads each
checkpoint with each resolver, runs ``--warm`` steps (the pair caches fill, tracks are
certified) and times the next ``--steps`` steps (process CPU time, one numba thread):
the whole step and the particle-pair calls alone. Also the share of the pair rows each
model sent to exact geometry, and the ellipse packing (``examples/packing.toml``, GeoDEM,
its own states at the same times) in the same rounds: issue 16's speed target is the
irregular packing at 1.5x the ellipse packing's time (whose pairs the engine resolves in
its fused closed-form path, so its pair-call time reads 0). Same process, same states,
so the ratios are paired; whole runs on this machine vary by 66-97 s for one code
(docs/contact-geometry.md).

Run: ``.venv/bin/python benchmarks/investigations/tangency_engine.py [--model grain-1]
[--times 1 2.5 4.5] [--steps 1000] [--rounds 3]``; writes
benchmarks/results/tangency_engine.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from mldem import GeometricResolver, NetworkResolver
from mldem.deck import build_simulation, load_deck
from mldem.deck.build import make_resolver
from mldem.engine.simulation import Simulation

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results" / "tangency_engine.json"


def checkpoints(times: list[float], folder: Path, deck: str = "irregular_packing") -> list[Path]:
    """GeoDEM checkpoints of ``examples/<deck>.toml`` at ``times`` (s)."""
    sim, _ = build_simulation(load_deck(ROOT / "examples" / f"{deck}.toml"))
    paths = []
    for t in sorted(times):
        while sim.time < t - 0.5 * sim.dt:
            sim.step()
        paths.append(folder / f"{deck}_{t:g}.npz")
        sim.save_checkpoint(paths[-1])
    return paths


class _PairTimer:
    """Wraps a resolver's cached pair call to add up its CPU time and rows."""

    def __init__(self, resolver):
        self.inner = resolver.particle_particle_cached_into
        self.seconds = 0.0
        self.rows = 0
        resolver.particle_particle_cached_into = self

    def __call__(self, *args):
        t0 = time.process_time()
        self.inner(*args)
        self.seconds += time.process_time() - t0
        self.rows += len(args[0])


def segment(path: Path, resolver, warm: int, steps: int) -> dict:
    """CPU seconds per step (whole step, pair calls) of ``steps`` steps after ``warm``."""
    sim = Simulation.load_checkpoint(path, resolver)
    for _ in range(warm):
        sim.step()
    timer = _PairTimer(resolver)
    counts0 = resolver.counts()
    t0 = time.process_time()
    for _ in range(steps):
        sim.step()
    total = time.process_time() - t0
    del resolver.particle_particle_cached_into
    counts = resolver.counts()
    exact = counts.get("fallbacks", 0) - counts0.get("fallbacks", 0)
    return {
        "step_ms": 1e3 * total / steps,
        "pair_call_ms": 1e3 * timer.seconds / steps,
        "pair_rows_per_step": timer.rows / steps,
        "exact_rows_share": exact / timer.rows if counts else 1.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="grain-1")
    ap.add_argument("--times", type=float, nargs="+", default=[1.0, 2.5, 4.5])
    ap.add_argument("--warm", type=int, default=100)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    numba.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        paths = checkpoints(args.times, Path(tmp))
        ellipse = checkpoints(args.times, Path(tmp), "packing")
        ellipse_deck = load_deck(ROOT / "examples" / "packing.toml")
        rows = []
        for t, path, e_path in zip(args.times, paths, ellipse, strict=True):
            runs = {"geo": [], "net": [], "ellipse": []}
            for _ in range(args.rounds):
                geo = GeometricResolver(NetworkResolver.load(args.model).model.shape)
                runs["geo"].append(segment(path, geo, args.warm, args.steps))
                runs["net"].append(
                    segment(path, NetworkResolver.load(args.model), args.warm, args.steps)
                )
                e_geo = make_resolver(ellipse_deck)  # GeoDEM, the engine's fused ellipse path
                runs["ellipse"].append(segment(e_path, e_geo, args.warm, args.steps))
            row = {"time_s": t}
            for name, rs in runs.items():
                for key in rs[0]:
                    vals = np.array([r[key] for r in rs])
                    row[f"{name}_{key}"] = {
                        "min": vals.min(),
                        "mean": vals.mean(),
                        "max": vals.max(),
                    }
            row["step_ratio_net_over_geo"] = row["net_step_ms"]["min"] / row["geo_step_ms"]["min"]
            for name in ("net", "geo"):
                row[f"step_ratio_{name}_over_ellipse"] = (
                    row[f"{name}_step_ms"]["min"] / row["ellipse_step_ms"]["min"]
                )
            row["pair_ratio_net_over_geo"] = (
                row["net_pair_call_ms"]["min"] / row["geo_pair_call_ms"]["min"]
            )
            rows.append(row)
            print(json.dumps(row), flush=True)
    result = {
        "benchmark": "irregular packing steps, GeoDEM against a NetDEM model, same states",
        "model": args.model,
        "deck": "examples/irregular_packing.toml",
        "warm_steps": args.warm,
        "timed_steps": args.steps,
        "rounds": args.rounds,
        "threads": 1,
        "timing": "process CPU time; min / mean / max over the rounds; ratios of the minima",
        "machine": platform.processor() or platform.machine(),
        "rows": rows,
    }
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
