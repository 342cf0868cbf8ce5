"""Engine speed on dense packings of ellipses (aspect 0.5, sizes 0.04-0.06 m).

Setup (documented, reproducible with seed 0): particles on a staggered grid
of pitch 0.086 m x 0.044 m (major axes horizontal, rotations +-0.1 rad),
sizes uniform in [0.04, 0.06] m, so neighbours nearly touch; a box of four
segment walls; gravity, kn = kt = 1e7, friction 0.2, LocalDamping(0.7),
dt = 1e-4 s; a short settle, then timed steps. Phases: broad (Verlet check
and rebuilds), narrow (candidate gathering + resolver calls), contact law
(pair law, wall contacts, tethers, gravity, damping, second half kick),
integration (first half kick and drift). Writes benchmarks/results/engine.json.

    python benchmarks/engine.py            # N = 500, 5000, 50000
    python benchmarks/engine.py --quick    # N = 500, 2000, few steps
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

import mldem
from mldem.engine import _kernels
from mldem.engine.walls import move_walls


def dense_packing(n: int, seed: int = 0) -> mldem.Simulation:
    rng = np.random.default_rng(seed)
    shape = mldem.Ellipse(0.5)
    cols = int(np.ceil(np.sqrt(n * 0.044 / 0.086) * 1.0))
    rows = int(np.ceil(n / cols))
    ix, iy = np.meshgrid(np.arange(cols), np.arange(rows))
    x = (ix + 0.5 * (iy % 2) + 0.5) * 0.086
    y = (iy + 0.5) * 0.044
    xy = np.column_stack([x.ravel(), y.ravel()])[:n]
    sim = mldem.Simulation(
        mldem.GeometricResolver(shape),
        dt=1e-4,
        contact=mldem.LinearSpring(1e7, 1e7, friction=0.2),
        damping=mldem.LocalDamping(0.7),
    )
    sim.add_particles(shape, rng.uniform(0.04, 0.06, n), xy, rng.uniform(-0.1, 0.1, n))
    w, h = (cols + 1) * 0.086, (rows + 1) * 0.044
    for a, b in [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]:
        sim.add_wall(mldem.Wall.segment(a, b))
    return sim


def timed_steps(sim: mldem.Simulation, steps: int) -> dict:
    """The body of Simulation.step with a clock around each phase."""
    t = dict(broad=0.0, narrow=0.0, contact_law=0.0, integration=0.0)
    clock = time.perf_counter
    for _ in range(steps):
        c0 = clock()
        disp = _kernels.predict(sim.state, sim.dt)
        if sim._walls_move:
            move_walls(sim._walls, sim.dt)
        c1 = clock()
        if 2.0 * disp > sim._skin_used:
            sim._rebuild()
        c2 = clock()
        sim._narrow_phase()
        c3 = clock()
        sim._forces(increment=True, correct=True)
        c4 = clock()
        sim.step_count += 1
        t["integration"] += c1 - c0
        t["broad"] += c2 - c1
        t["narrow"] += c3 - c2
        t["contact_law"] += c4 - c3
    return t


def bench(n: int, settle: int, steps: int) -> dict:
    sim = dense_packing(n)
    t0 = time.perf_counter()
    sim.run(settle * sim.dt)  # includes the first build and numba compilation
    setup = time.perf_counter() - t0
    rebuilds0 = sim.rebuilds
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    wall = time.perf_counter() - t0
    phases = timed_steps(sim, steps)
    total = sum(phases.values())
    return {
        "n_particles": n,
        "steps_timed": steps,
        "settle_steps": settle,
        "seconds_per_step": wall / steps,
        "particle_steps_per_second": n * steps / wall,
        "microseconds_per_particle_step": 1e6 * wall / (n * steps),
        "phase_share": {k: v / total for k, v in phases.items()},
        "phase_seconds_per_step": {k: v / steps for k, v in phases.items()},
        "active_pairs": int(sim._n_act),
        "candidate_pairs": int(len(sim._pairs)),
        "touching_contacts": int(len(sim.contacts())),
        "rebuilds_while_timed": int(sim.rebuilds - rebuilds0),
        "setup_seconds_incl_compile": setup,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, few steps")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "engine.json"))
    args = ap.parse_args()
    plan = [(500, 20, 40), (2000, 10, 10)] if args.quick else [
        (500, 100, 200), (5000, 20, 30), (50000, 3, 4)]  # fmt: skip
    results = []
    for n, settle, steps in plan:
        r = bench(n, settle, steps)
        results.append(r)
        print(
            f"N={n:6d}: {r['particle_steps_per_second']:12,.0f} particle-steps/s, "
            f"{1e6 * r['seconds_per_step']:10.0f} us/step, shares "
            + ", ".join(f"{k} {v:.0%}" for k, v in r["phase_share"].items()),
            flush=True,
        )
    base = results[0]["microseconds_per_particle_step"]
    out = {
        "benchmark": "engine",
        "quick": args.quick,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "numba_threads": numba.get_num_threads(),
            "load_average_1min": os.getloadavg()[0],
        },
        "results": results,
        "cost_ratio_largest_vs_smallest": results[-1]["microseconds_per_particle_step"] / base,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
