"""Engine speed on settled, contact-rich packings of ellipses (aspect 0.5, sizes 0.04-0.06 m).

Packings (deterministic from seed 0, cached in benchmarks/data/packing-N.npz;
N = 50,000 is ten copies of the N = 5,000 packing side by side, see ``tiled``):
a loose staggered grid (pitch 0.088 m x 0.045 m, major axes horizontal,
rotations +-0.1 rad, no initial contact) of 16 rows (so every N settles in
about the same number of steps) in a box of four segment walls, settled
under gravity with kn = kt = 1e7, friction 0.2, LocalDamping(0.7),
dt = 1e-4 s until the rms speed is below 0.005 m/s (or 15,000 steps). The
cache holds positions, angles and sizes; loading re-settles 200 untimed steps
(the tangential history is not cached). Then ``steps`` steps are timed, wall
clock (time.perf_counter) and CPU (time.process_time, all threads of this
process), first through Simulation.step (in 8 equal blocks: the totals and the
fastest block, the one least disturbed by other jobs on a shared machine), then
through the engine's phases (``Simulation.phases()``, docs/engine.md) with a
clock around each:

- kick, drift: the first half kick and the position update;
- walls: prescribed wall motion;
- broad: the Verlet displacement check and list rebuilds;
- narrow: gathering the candidates whose bounding circles overlap, the
  resolver calls (particle-particle and particle-wall); for ellipses on the
  GeometricResolver this is one fused kernel;
- forces: the pair law and the assembly of forces, walls, gravity and
  local damping;
- kick2: the second half kick and the energy booking of the step.

(Simulation.step runs narrow, forces and kick2 of a serial ellipse run in one
kernel call; the phase clock calls them separately.) The 1-minute load
average is recorded before and after each timing: the machine is shared.

Reports coordination (2 x particle-particle contacts / N), contacts per
particle (all contacts incl. walls / N) and particle-steps/s to
benchmarks/results/engine.json, one entry per (N, thread count), and on more
than one thread a second entry with ``Simulation.parallel = True`` (narrow
phase and pair law on all threads whatever the size; default: the automatic
thresholds).

    python benchmarks/engine.py                   # N = 500, 5000, 50000, 1 and all threads
    python benchmarks/engine.py --quick           # N = 500 and 5000, fewer steps
    python benchmarks/engine.py --regenerate      # rebuild the cached packings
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

DATA = Path(__file__).parent / "data"
PITCH = (0.088, 0.045)
ROWS = 16
SETTLE_SPEED = 0.005  # rms m/s
SETTLE_CAP_STEPS = 15000


def _simulation(n: int, seed: int = 0):
    """The loose grid in its box (positions, sizes, angles from ``seed``)."""
    rng = np.random.default_rng(seed)
    shape = mldem.Ellipse(0.5)
    rows = ROWS
    cols = int(np.ceil(n / rows))
    ix, iy = np.meshgrid(np.arange(cols), np.arange(rows))
    x = (ix + 0.5 * (iy % 2) + 0.75) * PITCH[0]
    y = (iy + 0.75) * PITCH[1]
    xy = np.column_stack([x.ravel(), y.ravel()])[:n]
    sizes = rng.uniform(0.04, 0.06, n)
    angles = rng.uniform(-0.1, 0.1, n)
    sim = mldem.Simulation(
        mldem.GeometricResolver(shape),
        dt=1e-4,
        contact=mldem.LinearSpring(1e7, 1e7, friction=0.2),
        damping=mldem.LocalDamping(0.7),
    )
    tiles = n // 5000 if n > 5000 and n % 5000 == 0 else 1
    w = tiles * (int(np.ceil(n / tiles / rows)) + 1) * PITCH[0]
    h = (rows + 1.5) * PITCH[1]
    for a, b in [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]:
        sim.add_wall(mldem.Wall.segment(a, b))
    return sim, shape, sizes, xy, angles


def settle(n: int, seed: int = 0) -> dict:
    """Settle the grid under gravity; returns the arrays to cache and how it went."""
    sim, shape, sizes, xy, angles = _simulation(n, seed)
    sim.add_particles(shape, sizes, xy, angles)
    t0 = time.perf_counter()
    steps = 0
    vrms = np.inf
    while steps < SETTLE_CAP_STEPS:
        sim.run(500 * sim.dt)
        steps += 500
        vrms = float(np.sqrt(np.mean(np.sum(sim.state.vel**2, axis=1))))
        print(f"  settle N={n}: {steps} steps, rms speed {vrms:.3g} m/s", flush=True)
        if vrms < SETTLE_SPEED:
            break
    return {
        "pos": sim.state.pos.copy(),
        "angle": sim.state.angle.copy(),
        "size": sim.state.size.copy(),
        "settle_steps": np.array(steps),
        "settle_rms_speed": np.array(vrms),
        "settle_seconds": np.array(time.perf_counter() - t0),
    }


def tiled(n: int, regenerate: bool) -> dict:
    """n = k x 5000: k copies of the settled 5000 packing side by side (same 16-row layer
    in a k times wider box; settling 50,000 directly would take an hour on 2 shared cores)."""
    base = cached(5000, regenerate)
    k = n // 5000
    width = (int(np.ceil(5000 / ROWS)) + 1) * PITCH[0]
    shift = np.repeat(np.arange(k) * width, 5000)
    pos = np.tile(base["pos"], (k, 1))
    pos[:, 0] += shift
    return {
        **base,
        "pos": pos,
        "angle": np.tile(base["angle"], k),
        "size": np.tile(base["size"], k),
    }


def cached(n: int, regenerate: bool) -> dict:
    """Arrays of the settled packing of n (from benchmarks/data, else settled and cached)."""
    if n > 5000 and n % 5000 == 0:
        return tiled(n, regenerate)
    path = DATA / f"packing-{n}.npz"
    if regenerate or not path.exists():
        DATA.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **settle(n))
    with np.load(path) as d:
        return {k: d[k] for k in d.files}


def packing(n: int, regenerate: bool = False) -> tuple[mldem.Simulation, dict]:
    """The settled packing of n ellipses in its box, re-settled 200 steps."""
    data = cached(n, regenerate)
    sim, shape, _, _, _ = _simulation(n)
    sim.add_particles(shape, data["size"], data["pos"], data["angle"])
    sim.run(200 * sim.dt)
    info = {k: float(data[k]) for k in ("settle_steps", "settle_rms_speed", "settle_seconds")}
    info["tiled_from_5000"] = n > 5000
    return sim, info


def contact_counts(sim: mldem.Simulation) -> dict:
    c = sim.contacts()
    n = sim.state.n
    pp = int(np.sum(c.pairs[:, 1] >= 0))
    pw = int(np.sum(c.pairs[:, 1] < 0))
    return {
        "particle_contacts": pp,
        "wall_contacts": pw,
        "coordination_number": 2.0 * pp / n,
        "contacts_per_particle": (pp + pw) / n,
        "rattlers_fraction": float(
            np.mean(np.bincount(c.pairs[c.pairs[:, 1] >= 0].ravel(), minlength=n) == 0)
        ),
    }


def timed_steps(sim: mldem.Simulation, steps: int) -> dict:
    """Steps through ``Simulation.phases()`` (the engine's own phase calls, without the
    one-call fusion of narrow + forces + kick2 of a serial ellipse run), a wall clock
    around each; seconds per phase name."""
    clock = time.perf_counter
    phases = sim.phases()
    for _, call in phases:  # one untimed step: kernels the fused step never called load
        call()
    sim.dynamic.step_count += 1
    t = {name: 0.0 for name, _ in phases}
    for _ in range(steps):
        for name, call in phases:
            c0 = clock()
            call()
            t[name] += clock() - c0
        sim.dynamic.step_count += 1
    return t


def bench(sim: mldem.Simulation, steps: int) -> dict:
    rebuilds0 = sim.rebuilds
    load_before = os.getloadavg()[0]
    blocks = 8  # the best of 8 equal blocks: the least disturbed by other jobs
    per = max(steps // blocks, 1)
    best_wall = best_cpu = np.inf
    wall = cpu = 0.0
    for _ in range(blocks):
        w0, p0 = time.perf_counter(), time.process_time()
        for _ in range(per):
            sim.step()
        w, c = time.perf_counter() - w0, time.process_time() - p0
        wall, cpu = wall + w, cpu + c
        best_wall, best_cpu = min(best_wall, w / per), min(best_cpu, c / per)
    steps = blocks * per
    phases = timed_steps(sim, steps)
    total = sum(phases.values())
    n = sim.state.n
    return {
        "n_particles": n,
        "numba_threads": numba.get_num_threads(),
        "steps_timed": steps,
        "wall_seconds_per_step": wall / steps,
        "cpu_seconds_per_step": cpu / steps,
        "particle_steps_per_second_wall": n * steps / wall,
        "particle_steps_per_second_cpu": n * steps / cpu,
        "microseconds_per_particle_step_wall": 1e6 * wall / (n * steps),
        "microseconds_per_particle_step_cpu": 1e6 * cpu / (n * steps),
        "best_block_steps": per,
        "particle_steps_per_second_wall_best_block": n / best_wall,
        "particle_steps_per_second_cpu_best_block": n / best_cpu,
        "phase_share": {k: v / total for k, v in phases.items()},
        "phase_seconds_per_step": {k: v / steps for k, v in phases.items()},
        "active_pairs": int(sim.dynamic.n_active),
        "candidate_pairs": int(len(sim.dynamic.pairs.pairs)),
        "wall_candidates": int(sim.dynamic.n_wall_rows),
        **contact_counts(sim),
        "rebuilds_while_timed": int(sim.rebuilds - rebuilds0),
        "load_average_1min_before": load_before,
        "load_average_1min": os.getloadavg()[0],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 500 and 5000, fewer steps")
    ap.add_argument("--regenerate", action="store_true", help="settle the packings again")
    ap.add_argument("--threads", type=int, nargs="*", help="thread counts (default 1 and all)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "engine.json"))
    args = ap.parse_args()
    plan = [(500, 100), (5000, 20)] if args.quick else [(500, 400), (5000, 60), (50000, 8)]
    threads = args.threads or sorted({1, numba.config.NUMBA_NUM_THREADS})
    results = []
    for n, steps in plan:
        sim, info = packing(n, args.regenerate)
        for nt in threads:
            numba.set_num_threads(nt)
            for forced in (False, True) if nt > 1 else (False,):
                sim.parallel = True if forced else None
                sim.step()  # compile the thread-count dependent paths untimed
                r = bench(sim, steps)
                r["parallel_forced"] = forced
                r["packing"] = info
                results.append(r)
                print(
                    f"N={n:6d} threads={nt}{' parallel=True' if forced else ''}: "
                    f"Z={r['coordination_number']:.2f}, "
                    f"{r['particle_steps_per_second_wall']:11,.0f} particle-steps/s wall "
                    f"(best block {r['particle_steps_per_second_wall_best_block']:11,.0f}), "
                    f"{r['particle_steps_per_second_cpu']:11,.0f} cpu, shares "
                    + ", ".join(f"{k} {v:.0%}" for k, v in r["phase_share"].items()),
                    flush=True,
                )
            sim.parallel = None
    ratios = {}
    for nt in threads:
        rs = [r for r in results if r["numba_threads"] == nt and not r["parallel_forced"]]
        for clk in ("wall", "cpu"):
            key = f"microseconds_per_particle_step_{clk}"
            ratios[f"threads={nt},{clk}"] = rs[-1][key] / rs[0][key]
    out = {
        "benchmark": "engine",
        "quick": args.quick,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "numba_threads_max": numba.config.NUMBA_NUM_THREADS,
            "load_average_1min": os.getloadavg()[0],
        },
        "results": results,
        "cost_ratio_largest_vs_smallest": ratios,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
