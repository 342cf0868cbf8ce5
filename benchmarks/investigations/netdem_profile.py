"""Where a NetDEM particle-particle call spends its time, per candidate pair.

Run: ``.venv/bin/python benchmarks/investigations/netdem_profile.py [--models M ...]``. Writes
benchmarks/results/netdem_profile.json. For each model, one block of
``inference.BLOCK_ROWS`` candidate pairs from ``geometry.sampling_region``
(seed 0) goes through the pieces of ``NetworkResolver.particle_particle_into``
one at a time, each timed as the best of ``repeats`` calls on one numba thread:

- prepare: the numba kernel that moves the pairs to the standardized frame and
  scales the inputs (with the centre-line gaps and rules for ``-gap`` models);
- classifier: the status net on the rows it has to decide;
- regressors: the stacked regressors on the touching rows;
- block: all the net work of a block (``_block_kernels._nets``: zeroing the
  output rows, classifier, touching rows, regressors);
- total: the whole call, including the frame change back to world;
- refine (models named with ``+refine``): the refinement of the pairs the nets
  call touching, from their predicted features (``geometry.kernels.refine_rows``).

Times are ns per candidate pair of the block. The 1-minute load average is
recorded: the machine may be shared.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numba
import numpy as np

from mldem.geometry import kernels as geometry_kernels
from mldem.geometry.records import FEATURE_WIDTH
from mldem.geometry.sampling_region import sample_pair_cases
from mldem.ml import NetworkResolver, _net_kernels
from mldem.ml._block_kernels import _nets
from mldem.ml.inference import BLOCK_ROWS

BENCHMARKS = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(BENCHMARKS))
from netdem_rows import best_alternating  # noqa: E402  (benchmarks/netdem_rows.py)

RESULTS = BENCHMARKS / "results" / "netdem_profile.json"


def _best(fn, repeats: int) -> float:
    """Best wall time (s) of ``repeats`` calls after a warm-up call."""
    return best_alternating([fn], repeats)[0]


def profile(name: str, repeats: int) -> dict:
    """ns per candidate pair of each piece for one model (module docstring)."""
    resolver = NetworkResolver.load(name)
    model = resolver.model
    nets = model.nets["pp"]
    n = BLOCK_ROWS
    s1, p1, s2, p2 = sample_pair_cases(model.shape, model.shape, n, np.random.default_rng(0))
    x = np.empty((n, model.n_inputs["pp"]), dtype=model.dtype)
    code = np.empty(n, dtype=np.int8)
    out = np.empty((n, FEATURE_WIDTH))

    frame, in_scaler, rules, status, regress, *_ = model.pp_nets  # _block_kernels.PairNets

    def prepare():
        _net_kernels.pp_prepare(s1, p1, s2, p2, frame, in_scaler, rules, x, code)

    prepare()
    evaluate = np.flatnonzero(code == _net_kernels.EVALUATE)
    args = (status, regress)
    rows, *_ = _nets(x, code.copy(), *args, out)  # _nets rewrites the EVALUATE codes
    times = {
        "prepare": _best(prepare, repeats),
        "classifier": _best(lambda: nets.touching(x, evaluate), repeats),
        "block": _best(lambda: _nets(x, code.copy(), *args, out), repeats),
        "regressors": _best(lambda: nets.regress(x, rows), repeats),
        "total": _best(lambda: resolver.particle_particle_into(s1, p1, s2, p2, out), repeats),
    }
    if resolver.refine:  # the refinement alone, from the plain resolver's seeds
        plain = NetworkResolver(model)
        seeds = np.empty_like(out)
        plain.particle_particle_into(s1, p1, s2, p2, seeds)
        refined = np.flatnonzero(seeds[:, 0] > 0)
        packed = resolver._geo.packed_shapes
        times["refine"] = _best(
            lambda: geometry_kernels.refine_rows(*packed, s1, p1, s2, p2, refined, seeds.copy()),
            repeats,
        )
    return {
        "model": name,
        "pairs": n,
        "classified": int(len(evaluate)),
        "touching_by_rule": int(np.sum(code == _net_kernels.TOUCHING)),
        "touching": int(len(rows)),
        "ns_per_pair": {k: 1e9 * v / n for k, v in times.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--models",
        nargs="+",
        default=["ellipse-0.5", "ellipse-0.5-gap", "grain-1", "grain-1-gap", "grain-1-gap+refine"],
    )
    parser.add_argument("--repeats", type=int, default=40)
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args()
    numba.set_num_threads(1)
    load_before = os.getloadavg()[0]
    rows = []
    for name in args.models:
        rows.append(profile(name, args.repeats))
        print(json.dumps(rows[-1]), flush=True)
    result = {
        "load_average_1min": [load_before, os.getloadavg()[0]],
        "numba_threads": 1,
        "repeats": args.repeats,
        "rows": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
