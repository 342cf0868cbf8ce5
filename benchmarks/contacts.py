"""Contact kernel throughput (pairs/s) on candidate pairs from the sampling region.

Run: ``.venv/bin/python benchmarks/contacts.py [--quick] [--n N] [--only TYPE ...]``. Writes
benchmarks/results/contacts.json: machine info, numba version, and for every
pair type and thread count the number of pairs, touching fraction and pairs/s
(best of ``repeats`` kernel calls, compile excluded; wall-clock and process
CPU time). Generic (Fourier, polygon, mixed) kernels are timed when
mldem.geometry._generic_kernels exists. ``time_resolver(resolver, kind, cases)``
times any object with the Resolver methods on the same cases through the public
API; its rows go to "resolvers" (GeometricResolver now, NetworkResolver later).
``fourier-bed-steady``: the settled grain bed's pairs through GeoDEM's per-pair cache as
the engine keeps it (near-node lists and tracks, ``time_steady``), as the engine resolves
them step after step; ``fourier-bed-lists``: the same through the near-node lists alone
(``GeometricResolver(tracking=False)``). Needs no shapely.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np

from mldem import Ellipse, FourierShape, GeometricResolver, Polygon
from mldem.geometry.records import FEATURE_WIDTH
from mldem.geometry.sampling_region import sample_pair_cases, sample_wall_cases

RESULTS = Path(__file__).resolve().parent / "results" / "contacts.json"
# settled beds (500 particles after the packing experiment; committed decks' packing states)
BEDS = Path(__file__).resolve().parents[1] / "src" / "mldem" / "examples" / "data"
BED_STATES = {
    "ellipse-bed": "packing_state_geo.npz",
    "fourier-bed": "irregular_packing_state_geo.npz",
}


def bed_cases(name: str, bounding_radius: float, n: int):
    """(size1, pose1, size2, pose2): the pairs of a settled bed whose bounding circles
    overlap (every candidate the engine would resolve), repeated to n pairs."""
    state = np.load(BEDS / BED_STATES[name])
    size, pos, angle = state["sizes"], state["positions"], state["angles"]
    i, j = np.triu_indices(len(size), 1)
    keep = np.hypot(*(pos[i] - pos[j]).T) < bounding_radius * (size[i] + size[j])
    i, j = i[keep], j[keep]
    reps = max(1, -(-n // len(i)))
    i, j = np.tile(i, reps)[:n], np.tile(j, reps)[:n]

    def pose(k):
        return np.ascontiguousarray(np.column_stack([pos[k], angle[k]]))

    return (np.ascontiguousarray(size[i]), pose(i), np.ascontiguousarray(size[j]), pose(j))


def wavy_outline(n_vertices: int) -> Polygon:
    """A star-shaped wavy outline of n vertices (an outline digitized from an image)."""
    th = np.linspace(0.0, 2.0 * np.pi, n_vertices, endpoint=False)
    r = 1.0 + 0.15 * np.cos(3 * th) + 0.05 * np.sin(7 * th + 1.0)
    return Polygon(np.column_stack([r * np.cos(th), r * np.sin(th)]))


def _best_time(fn, repeats: int) -> tuple[float, float]:
    """Best wall-clock and best process CPU time (s) of ``repeats`` calls.

    CPU time is reported too because the machine may be shared: with one thread
    it is the compute time undisturbed by other processes' load.
    """
    wall, cpu = np.inf, np.inf
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
    return wall, cpu


def _warm(fn_small) -> None:
    """Compile (or load from cache) on a tiny batch before timing."""
    fn_small()


def pair_cases(shape1, shape2, n: int, seed: int):
    return sample_pair_cases(shape1, shape2, n, np.random.default_rng(seed))


def wall_cases(shape, n: int, seed: int):
    size, pose, alpha, d_o = sample_wall_cases(shape, n, np.random.default_rng(seed))
    return size, pose, np.ascontiguousarray(np.column_stack([alpha, d_o]))


def kernel_call(kind: str, shapes, cases):
    """A zero-argument callable running the exact kernel on ``cases``, and its output array."""
    n = len(cases[0])
    out = np.zeros((n, FEATURE_WIDTH))
    ellipses = all(isinstance(s, Ellipse) for s in shapes)
    if ellipses:
        from mldem.geometry import _ellipse_kernels as k

        semi = [np.array([s.a, s.b]) for s in shapes]
        if kind == "pair":
            return (lambda: k.ellipse_ellipse(semi[0], semi[1], *cases, out)), out
        return (lambda: k.ellipse_wall(semi[0], *cases, out)), out
    from mldem.geometry import _generic_kernels as g

    packed = [g.pack_shape(s) for s in shapes]
    if kind == "pair":
        return (lambda: g.pair(packed[0], packed[1], *cases, out)), out
    return (lambda: g.wall(packed[0], *cases, out)), out


def time_kernel(kind: str, shapes, cases, threads: int, repeats: int) -> dict:
    """pairs/s of the exact kernel with ``threads`` numba threads."""
    small = tuple(np.ascontiguousarray(c[:64]) for c in cases)
    warm, _ = kernel_call(kind, shapes, small)
    numba.set_num_threads(threads)
    warm()
    fn, out = kernel_call(kind, shapes, cases)
    dt, cpu = _best_time(fn, repeats)
    return _rate_row(threads, out, dt, cpu)


def _rate_row(threads: int, out: np.ndarray, wall: float, cpu: float, **extra) -> dict:
    """A timing row: n pairs (rows of out) in ``wall`` and ``cpu`` seconds."""
    n = len(out)
    return dict(
        threads=threads,
        n_pairs=n,
        touching_fraction=float(np.mean(out[:, 0] > 0.5)),
        seconds=wall,
        pairs_per_s=n / wall,
        cpu_seconds=cpu,
        pairs_per_cpu_s=n / cpu,
        **extra,
    )


def time_steady(
    shapes, cases, threads: int, repeats: int, drift: float = 1e-6, tracking: bool = True
) -> dict:
    """pairs/s of the exact kernel through its per-pair cache (the engine's path in a bed).

    One untimed call builds every pair's list (and track, with ``tracking``); each timed
    call then sees both particles of every pair moved by a random ~``drift`` of their size
    and ~``drift`` rad (a bed at rest moves about 1e-7 of a size per step; the lists stay
    valid for about skin / drift calls). ``rebuilt_fraction``: the timed calls' pairs that
    rebuilt their list; ``tracked``: the rows held by a track after the last call.
    """
    from mldem.geometry import _generic_kernels as g
    from mldem.geometry import _tracked_kernels as tk

    packed = [g.pack_shape(s) for s in shapes]
    size1, pose1, size2, pose2 = cases
    n = len(size1)
    rng = np.random.default_rng(0)
    poses = [(pose1, pose2)]
    for _ in range(repeats):
        moved = []
        for p, size in ((poses[-1][0], size1), (poses[-1][1], size2)):
            q = p.copy()
            q[:, :2] += rng.normal(0.0, drift, (n, 2)) * size[:, None]
            q[:, 2] += rng.normal(0.0, drift, n)
            moved.append(q)
        poses.append(tuple(moved))
    width = GeometricResolver(shapes, tracking=tracking).pair_cache_width
    cache, rows, out = np.zeros((n, width)), np.arange(n), np.zeros((n, FEATURE_WIDTH))
    skin = GeometricResolver.COHERENCE_SKIN
    numba.set_num_threads(threads)
    g.pair(*packed, size1, pose1, size2, pose2, out, cache, rows, skin)
    wall, cpu, rebuilt = np.inf, np.inf, 0
    for p1, p2 in poses[1:]:
        ref = cache[:, 1:5].copy()
        t, c = time.perf_counter(), time.process_time()
        g.pair(*packed, size1, p1, size2, p2, out, cache, rows, skin)
        wall = min(wall, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
        rebuilt += int(np.sum(np.any(cache[:, 1:5] != ref, axis=1)))
    tracked = None
    if width == tk.TRACK_WIDTH:
        state = cache[:, tk.CACHE_WIDTH]
        tracked = dict(
            touching=float(np.mean(state == tk._TOUCHING)),
            apart=float(np.mean(state == tk._APART)),
            refused=float(np.mean(state == tk._REFUSED)),
        )
    return _rate_row(
        threads,
        out,
        wall,
        cpu,
        drift=drift,
        skin=skin,
        rebuilt_fraction=rebuilt / (n * repeats),
        tracked=tracked,
    )


def time_resolver(resolver, kind: str, cases, repeats: int = 3) -> dict:
    """pairs/s of ``resolver.particle_particle`` / ``particle_wall`` (public API, any resolver).

    ``cases``: (size1, pose1, size2, pose2) for pairs, (size, pose, wall (n, 2)) for walls.
    """
    if kind == "pair":

        def fn():
            return resolver.particle_particle(*cases)
    else:
        size, pose, wall = cases

        def fn():
            return resolver.particle_wall(size, pose, wall[:, 0], wall[:, 1])

    batch = fn()
    dt, cpu = _best_time(fn, repeats)
    n = len(cases[0])
    return dict(
        resolver=repr(resolver),
        cpu_seconds=cpu,
        threads=numba.get_num_threads(),
        n_pairs=n,
        touching_fraction=float(np.mean(batch.touching)),
        seconds=dt,
        pairs_per_s=n / dt,
    )


def benchmark_types(n_ellipse: int, n_generic: int):
    """(name, kind, shapes, n) of every benchmarked pair type."""
    ell = Ellipse(0.5)
    types = [
        ("ellipse-wall", "wall", (ell,), n_ellipse),
        ("ellipse-ellipse", "pair", (ell, ell), n_ellipse),
        ("ellipse-bed", "bed", (ell, ell), n_ellipse // 5),
    ]
    if importlib.util.find_spec("mldem.geometry._generic_kernels") is not None:
        grain = FourierShape.template("grain-1")
        poly = Polygon([[0.0, 0.0], [2.0, 0.0], [2.5, 1.0], [1.0, 1.8], [-0.3, 1.0]])
        types += [
            ("fourier-wall", "wall", (grain,), n_generic),
            ("fourier-fourier", "pair", (grain, grain), n_generic),
            ("polygon-polygon", "pair", (poly, poly), n_generic),
            ("ellipse-polygon", "pair", (ell, poly), n_generic),
            ("fourier-bed", "bed", (grain, grain), n_generic),
            ("fourier-bed-steady", "steady", (grain, grain), n_generic),
            ("fourier-bed-lists", "lists", (grain, grain), n_generic),
        ]
        for nv in (16, 256, 4096):
            outline = wavy_outline(nv)
            types.append(
                (f"polygon-{nv}", "pair", (outline, outline), n_generic // (1 + nv // 256))
            )
    return types


def _ratios(rows: list[dict]) -> dict:
    """The exact-grains issue's targets as ratios of rates measured in this run (one thread)."""
    rate = {r["pair_type"]: r["pairs_per_cpu_s"] for r in rows if r["threads"] == 1}

    def ratio(a, b):
        return rate[a] / rate[b] if a in rate and b in rate else None

    return dict(
        note="one thread, pairs per CPU-second, measured in this run",
        fourier_bed_over_ellipse_bed=ratio("fourier-bed", "ellipse-bed"),
        fourier_bed_steady_over_ellipse_bed=ratio("fourier-bed-steady", "ellipse-bed"),
        fourier_bed_steady_over_fourier_bed=ratio("fourier-bed-steady", "fourier-bed"),
        fourier_bed_steady_over_fourier_bed_lists=ratio("fourier-bed-steady", "fourier-bed-lists"),
        fourier_fourier_over_ellipse_ellipse=ratio("fourier-fourier", "ellipse-ellipse"),
        fourier_fourier_pairs_per_s=rate.get("fourier-fourier"),
        fourier_wall_pairs_per_s=rate.get("fourier-wall"),
        polygon_4096_over_polygon_16=ratio("polygon-4096", "polygon-16"),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small batches, one repeat")
    parser.add_argument("--n", type=int, default=None, help="pairs per ellipse type")
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument(
        "--only",
        nargs="+",
        metavar="TYPE",
        help="time only these pair types (e.g. fourier-fourier)",
    )
    parser.add_argument(
        "--models",
        nargs="*",
        default=[
            "ellipse-0.5",
            "ellipse-0.5-gap",
            "ellipse-0.5-gap+refine",
            "grain-1",
            "grain-1-gap",
            "grain-1+refine",
            "grain-1-gap+refine",
            "grain-1-gap+refine+exact-band",
        ],
        help="NetDEM models to time against GeoDEM on the same pairs (none: skip)",
    )
    args = parser.parse_args()
    n_ell = args.n or (50_000 if args.quick else 1_000_000)
    n_gen = max(n_ell // 5, 1000)
    repeats = 1 if args.quick else 3
    all_threads = numba.config.NUMBA_NUM_THREADS
    thread_counts = sorted({1, all_threads})
    rows = []
    for seed, (name, kind, shapes, n) in enumerate(benchmark_types(n_ell, n_gen)):
        if args.only and name not in args.only:
            continue
        t = time.perf_counter()
        if kind in ("bed", "steady", "lists"):
            bed = "fourier-bed" if kind in ("steady", "lists") else name
            cases = bed_cases(bed, shapes[0].bounding_radius, n)
            kind = "pair" if kind == "bed" else kind
        elif kind == "pair":
            cases = pair_cases(shapes[0], shapes[-1], n, seed)
        else:
            cases = wall_cases(shapes[0], n, seed)
        sampling = time.perf_counter() - t
        for threads in thread_counts:
            row = dict(pair_type=name, shapes=[repr(s) for s in shapes])
            if kind in ("steady", "lists"):
                row.update(time_steady(shapes, cases, threads, repeats, tracking=kind == "steady"))
            else:
                row.update(time_kernel(kind, shapes, cases, threads, repeats))
            row["sampling_seconds"] = sampling
            rows.append(row)
            print(
                f"{name:16s} threads={threads} n={row['n_pairs']:8d} "
                f"touching={row['touching_fraction']:.3f} pairs/s={row['pairs_per_s']:.3g} "
                f"pairs/cpu-s={row['pairs_per_cpu_s']:.3g}",
                flush=True,
            )
    numba.set_num_threads(all_threads)
    geo = GeometricResolver(Ellipse(0.5))
    small = pair_cases(Ellipse(0.5), Ellipse(0.5), min(n_ell, 200_000), 99)
    resolvers = [dict(pair_type="ellipse-ellipse", **time_resolver(geo, "pair", small, repeats))]
    netdem = []
    if args.models:
        from netdem_rows import benchmark_rows  # benchmarks/netdem_rows.py, beside this script

        netdem = benchmark_rows(tuple(args.models), n_pairs=n_gen, repeats=3 * repeats)
        for row in netdem:
            print(row, flush=True)
    result = dict(
        ratios={},
        machine=dict(
            platform=platform.platform(),
            processor=platform.processor() or platform.machine(),
            cpu_count=os.cpu_count(),
            python=platform.python_version(),
            load_average=os.getloadavg(),
        ),
        numba_version=numba.__version__,
        numpy_version=np.__version__,
        quick=args.quick,
        repeats=repeats,
        results=rows,
        resolvers=resolvers,
        netdem=netdem,  # NetworkResolver vs GeometricResolver on the same pairs
    )
    if args.only and args.out.exists():  # a filtered run updates its rows, keeps the others
        old = json.loads(args.out.read_text())
        kept = [r for r in old.get("results", []) if r.get("pair_type") not in args.only]
        result["results"] = kept + rows
        if not args.models:  # NetDEM rows not rerun: keep the recorded ones
            result["netdem"] = old.get("netdem", [])
    result["ratios"] = _ratios(result["results"])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
