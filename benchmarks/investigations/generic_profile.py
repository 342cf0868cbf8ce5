"""Where the generic contact kernel spends its time, per class of candidate pair.

Run: ``.venv/bin/python benchmarks/investigations/generic_profile.py [--n N]
[--type fourier-fourier]``.
One numba thread; process CPU time (best of 3, compile excluded), so the
numbers are not disturbed by other processes on a shared machine. Classes of
the sampling region's candidates: rejected by the bounding circles, rejected
by the centre-line separating axis, walked but apart, touching. For the
touching class the cost of the first boundary walk alone is timed as well
(the rest: second walk where it runs, farthest pair, the two line searches).
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from mldem import Ellipse, FourierShape, Polygon
from mldem.geometry import _generic_kernels as g
from mldem.geometry import _shape_layout, _support, _walk
from mldem.geometry.sampling_region import sample_pair_cases

SHAPES = {
    "grain": FourierShape.template("grain-1"),
    "ellipse": Ellipse(0.5),
    "polygon": Polygon([[0.0, 0.0], [2.0, 0.0], [2.5, 1.0], [1.0, 1.8], [-0.3, 1.0]]),
}
TYPES = {
    "fourier-fourier": ("grain", "grain"),
    "ellipse-fourier": ("ellipse", "grain"),
    "ellipse-polygon": ("ellipse", "polygon"),
    "fourier-polygon": ("grain", "polygon"),
}


@numba.njit(cache=True)
def _first_walks(s1, s2, size1, pose1, size2, pose2):
    """Walk 1 of every pair as in _pair_one; returns the total number of crossings."""
    roots, _, known = g._pair_scratch()
    total = 0
    for i in range(len(size1)):
        x2, y2 = pose2[i, 0] - pose1[i, 0], pose2[i, 1] - pose1[i, 1]
        c1, n1 = np.cos(pose1[i, 2]), np.sin(pose1[i, 2])
        c2, n2 = np.cos(pose2[i, 2]), np.sin(pose2[i, 2])
        s12 = size1[i] / size2[i]
        xf = np.empty(4)
        xf[0], xf[1] = _shape_layout._to_unit(0.0, 0.0, x2, y2, c2, n2, size2[i])
        xf[2], xf[3] = s12 * (c2 * c1 + n2 * n1), s12 * (c2 * n1 - n2 * c1)
        total += _walk._walk_boundary(s1, s2, xf, s12, known, 0, roots, known)
    return total


def _cpu(fn, repeats: int = 3) -> float:
    best = np.inf
    for _ in range(repeats):
        t = time.process_time()
        fn()
        best = min(best, time.process_time() - t)
    return best


def _subset(cases, mask):
    idx = np.flatnonzero(mask)
    return [np.ascontiguousarray(c[idx]) for c in cases]


def profile(name: str, n: int, seed: int = 7) -> None:
    a, b = (SHAPES[k] for k in TYPES[name])
    cases = sample_pair_cases(a, b, n, np.random.default_rng(seed))
    s1, p1, s2, p2 = cases
    pa, pb = g.pack_shape(a), g.pack_shape(b)
    out = np.zeros((n, 6))
    g.pair(pa, pb, *cases, out)  # compile / load
    full = _cpu(lambda: g.pair(pa, pb, *cases, out))
    touching = out[:, 0] > 0.5
    d = np.hypot(*(p2[:, :2] - p1[:, :2]).T)
    circle = d >= s1 * pa[_shape_layout._RB] + s2 * pb[_shape_layout._RB]
    sat = np.zeros(n, bool)
    for i in np.flatnonzero(~circle):
        u = (p2[i, :2] - p1[i, :2]) / d[i]
        c1, n1, c2, n2 = np.cos(p1[i, 2]), np.sin(p1[i, 2]), np.cos(p2[i, 2]), np.sin(p2[i, 2])
        h1 = _support._support_bound(pa, c1 * u[0] + n1 * u[1], -n1 * u[0] + c1 * u[1])
        h2 = _support._support_bound(pb, -(c2 * u[0] + n2 * u[1]), -(-n2 * u[0] + c2 * u[1]))
        sat[i] = s1[i] * h1 + s2[i] * h2 < d[i]
    apart = ~circle & ~sat & ~touching
    print(f"{name}: n={n} touching={touching.mean():.3f} pairs per CPU-s {n / full:.3g}")
    for label, mask in (
        ("bounding circles", circle),
        ("centre-line axis", sat),
        ("walked, apart", apart),
        ("touching", touching),
    ):
        if not mask.any():
            continue
        sub = _subset(cases, mask)
        o = np.zeros((len(sub[0]), 6))
        g.pair(pa, pb, *sub, o)
        us = _cpu(lambda sub=sub, o=o: g.pair(pa, pb, *sub, o)) / mask.sum() * 1e6
        share = us * mask.sum() * 1e-6 / full
        print(f"  {label:17s} fraction {mask.mean():.3f}  {us:6.2f} us/pair  share {share:.2f}")
    if touching.any() and not (a.family == b.family == "polygon"):
        sub = _subset(cases, touching)
        _first_walks(pa, pb, *[np.ascontiguousarray(c[:4]) for c in sub])
        ncross = _first_walks(pa, pb, *sub)
        walk = _cpu(lambda: _first_walks(pa, pb, *sub)) / touching.sum() * 1e6
        print(
            f"  touching: walk 1 {walk:.2f} us/pair ({ncross / touching.sum():.2f} crossings); "
            "rest = walk 2 where run, farthest pair, line searches"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=40_000)
    parser.add_argument("--type", choices=list(TYPES), action="append")
    args = parser.parse_args()
    numba.set_num_threads(1)
    for name in args.type or list(TYPES):
        profile(name, args.n)


if __name__ == "__main__":
    main()
