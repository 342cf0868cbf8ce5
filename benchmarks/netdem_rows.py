"""NetDEM rows of ``benchmarks/contacts.py``: NetworkResolver vs GeometricResolver pairs/s.

Both resolvers are timed on the same candidate pairs
(``geometry.sampling_region``) through the path the engine takes
(``particle_particle_into`` / ``particle_wall_into``: validated arrays in, the
(n, 6) records.py rows out; the public methods add the same input validation
and ContactBatch construction to both), best of ``repeats`` rounds that call
the two in turn, after a warm-up round (numba compile excluded), with the
same number of numba threads (NetDEM runs its blocks on numba's threads too).
Status agreement and feature errors (``mldem.ml.evaluate.feature_errors``) are
measured through the public methods. A model name ending in "+refine" (and/or
"+exact-band") times the resolver with those options. No torch.

Imported by path (the benchmarks folder on ``sys.path``), not part of the package.
"""

from __future__ import annotations

import time

import numba
import numpy as np

from mldem.geometry import GeometricResolver
from mldem.geometry.records import FEATURE_WIDTH
from mldem.geometry.sampling_region import sample_pair_cases, sample_wall_cases
from mldem.ml import NetworkResolver
from mldem.ml.evaluate import feature_errors


def best_alternating(fns, repeats: int) -> list[float]:
    """Best wall time of each function over ``repeats`` rounds that call them in turn
    (after one warm-up round): on a shared machine, load changes hit both alike."""
    for fn in fns:
        fn()
    best = [np.inf] * len(fns)
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            t = time.perf_counter()
            fn()
            best[i] = min(best[i], time.perf_counter() - t)
    return best


def _pair_call(cases):
    """(public call, engine-path call) of a resolver on pair cases."""
    s1, p1, s2, p2 = cases
    out = np.empty((len(s1), FEATURE_WIDTH))
    return (
        lambda r: r.particle_particle(*cases),
        lambda r: r.particle_particle_into(s1, p1, s2, p2, out),
    )


def _wall_call(cases):
    """(public call, engine-path call) of a resolver on wall cases."""
    size, pose, alpha, d_o = cases
    wall = np.ascontiguousarray(np.column_stack([alpha, d_o]))
    out = np.empty((len(size), FEATURE_WIDTH))
    return (
        lambda r: r.particle_wall(*cases),
        lambda r: r.particle_wall_into(size, pose, wall, out),
    )


def benchmark_rows(
    models: tuple[str, ...] = ("ellipse-0.5", "grain-1"),
    n_pairs: int = 100_000,
    repeats: int = 3,
    seed: int = 0,
    threads: tuple[int, ...] | None = None,
) -> list[dict]:
    """One row per (model, pair kind, thread count): pairs/s of both resolvers, speed-up,
    status agreement. ``threads`` defaults to (1, all numba threads).

    ``models`` are model directories or shipped names; a model that cannot be
    loaded gives a row with an "error" field instead.
    """
    all_threads = numba.config.NUMBA_NUM_THREADS
    threads = threads or tuple(sorted({1, all_threads}))
    rows = []
    for name in models:
        try:
            net = NetworkResolver.load(name)
        except Exception as exc:  # noqa: BLE001 - report and go on
            rows.append({"model": name, "error": str(exc)})
            continue
        shape = net.model.shape
        geo = GeometricResolver(shape)
        rng = np.random.default_rng(seed)
        pairs = sample_pair_cases(shape, shape, n_pairs, rng)
        walls = sample_wall_cases(shape, n_pairs, rng)
        calls = {"pair": _pair_call(pairs), "wall": _wall_call(walls)}
        calls_sizes = {"pair": np.minimum(pairs[0], pairs[2]), "wall": walls[0]}
        for kind, (public, call) in calls.items():
            got, want = public(net), public(geo)
            agree = float(np.mean(got.touching == want.touching))
            accuracy = feature_errors(got, want, calls_sizes[kind])
            for n_threads in threads:
                numba.set_num_threads(n_threads)
                net.reset_counts()
                t_geo, t_net = best_alternating(
                    [lambda c=call, r=geo: c(r), lambda c=call, r=net: c(r)], repeats
                )
                fallbacks = net.fallback_count / ((repeats + 1) * n_pairs)
                refine_exact = net.refine_exact_count / max(net.refined_count, 1)
                rows.append(
                    {
                        "model": name,
                        "shape": repr(shape),
                        "kind": kind,
                        "threads": n_threads,
                        "n_pairs": n_pairs,
                        "geometric_pairs_per_s": n_pairs / t_geo,
                        "network_pairs_per_s": n_pairs / t_net,
                        "speedup": t_geo / t_net,
                        "status_agreement": agree,
                        "fallback_fraction": fallbacks,
                        **accuracy,
                        "refine": net.refine,
                        "exact_band": net.exact_band,
                        "refine_exact_fraction": (
                            refine_exact if net.refine or net.exact_band else None
                        ),
                        "dtype": str(net.model.dtype),
                    }
                )
    numba.set_num_threads(all_threads)
    return rows
