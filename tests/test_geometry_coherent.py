"""Near-node lists (geometry/_coherent_kernels.py): the cached path against the full descent.

The cache is a speed-up only (geometry.protocol.CachedPairResolver): through it the
features must be those of the plain kernel at the same poses, on random pairs of every
pair type moved step by step by motions both inside and beyond the skin (so lists are
reused and rebuilt), on the contacts of a settled grain bed, and in the engine, where a
run with the cache must follow the run without it bit for bit. The motion bound the
certificate rests on is checked against the motion of points directly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from reference.beds import bed_pairs
from reference.cases import random_walk, sample_pairs

from mldem import FourierShape, GeometricResolver
from mldem.geometry import _coherent_kernels as ck
from mldem.geometry import _generic_kernels as g
from mldem.geometry.protocol import CachedPairResolver
from mldem.shapes import Ellipse, Polygon

GRAIN = FourierShape.template("grain-1")
PENTAGON = Polygon([[0.0, 0.0], [2.0, 0.0], [2.5, 1.0], [1.0, 1.8], [-0.3, 1.0]])
NOTCHED = Polygon([(0, 0), (2, 0), (2, 2), (1, 0.7), (0, 2)])
ELLIPSE = Ellipse(0.5)
SKIN = GeometricResolver.COHERENCE_SKIN

PAIRS = {
    "fourier-fourier": (GRAIN, GRAIN),
    "ellipse-fourier": (ELLIPSE, GRAIN),
    "fourier-polygon": (GRAIN, PENTAGON),
    "polygon-nonconvex": (PENTAGON, NOTCHED),
}


def _follow(shape1, shape2, cases, steps, scale, seed=3):
    """Plain and cached features over a walk: (largest |difference| / smaller size,
    status mismatches, fraction of calls that reused a list, touching fraction)."""
    a, b = g.pack_shape(shape1), g.pack_shape(shape2)
    size1, _, size2, _ = cases
    n = len(size1)
    cache, rows = np.zeros((n, ck.CACHE_WIDTH)), np.arange(n)
    plain, cached = np.zeros((n, 6)), np.zeros((n, 6))
    worst, mismatches, reused, calls, touching = 0.0, 0, 0, 0, 0
    small = np.minimum(size1, size2)
    for k, (p1, p2) in enumerate(random_walk(cases, steps, scale, np.random.default_rng(seed))):
        g.pair(a, b, size1, p1, size2, p2, plain)
        before = cache[:, ck._C_T : ck._C_S + 2].copy()
        g.pair(a, b, size1, p1, size2, p2, cached, cache, rows, SKIN)
        listed = cache[:, ck._C_STATE] == ck._LISTED
        if k:
            same = np.all(cache[:, ck._C_T : ck._C_S + 2] == before, axis=1)
            reused += int(np.sum(same & listed))
            calls += int(np.sum(cache[:, ck._C_STATE] != ck._EMPTY))
        mismatches += int(np.sum((plain[:, 0] > 0.5) != (cached[:, 0] > 0.5)))
        worst = max(worst, float(np.max(np.abs(plain - cached).max(axis=1) / small)))
        touching += int(np.sum(plain[:, 0] > 0.5))
    return worst, mismatches, reused / max(calls, 1), touching / (n * steps)


@pytest.mark.parametrize("name", list(PAIRS))
def test_cached_path_gives_the_full_descents_features(name):
    shape1, shape2 = PAIRS[name]
    cases = sample_pairs(shape1, shape2, 1500, np.random.default_rng(11))
    # motions of 1e-4 of a size per call stay inside the skin for several calls
    worst, mismatches, reused, touching = _follow(shape1, shape2, cases, 6, SKIN / 10)
    assert mismatches == 0
    assert worst == 0.0, f"{name}: cached features differ by {worst:.3g} of a size"
    assert reused > 0.3, f"{name}: only {reused:.0%} of the calls reused a list"
    assert touching > 0.15  # the cases are not all apart


@pytest.mark.parametrize("name", ["fourier-fourier", "fourier-polygon"])
def test_cached_path_across_rebuilds(name):
    """Motions of several skins per call: every call rebuilds; the features stay the
    plain kernel's."""
    shape1, shape2 = PAIRS[name]
    cases = sample_pairs(shape1, shape2, 1000, np.random.default_rng(5))
    worst, mismatches, reused, _ = _follow(shape1, shape2, cases, 4, 5 * SKIN)
    assert mismatches == 0
    assert worst == 0.0
    assert reused < 0.2


def test_settled_grain_bed():
    """The contacts of a settled grain bed, moved by 1e-6 of a size per call (a bed at
    rest): lists reused at almost every call, the plain features bit for bit."""
    cases = bed_pairs("irregular_packing_state_geo.npz", GRAIN.bounding_radius)
    worst, mismatches, reused, touching = _follow(GRAIN, GRAIN, cases, 5, 1e-6)
    assert mismatches == 0 and worst == 0.0
    assert reused > 0.8
    assert touching > 0.4


def test_motion_bound_holds():
    """_motion bounds how far points of outline 1 (|p| <= RB1) move between two maps
    q = T + S p, measured directly on the outline's table points."""
    sp = g.pack_shape(GRAIN)
    rng = np.random.default_rng(2)
    pts = GRAIN.boundary(400)  # unit frame
    pts = pts / np.max(np.hypot(*pts.T)) * sp[g._RB]  # the farthest points at RB1
    for _ in range(200):
        row = np.zeros(ck.CACHE_WIDTH)
        x0 = rng.normal(0.0, 1.0, 4)
        row[ck._C_T : ck._C_S + 2] = x0
        x1 = x0 + rng.normal(0.0, 10.0 ** rng.uniform(-8, -1), 4)

        def image(xf):
            sx = xf[2] * pts[:, 0] - xf[3] * pts[:, 1]
            sy = xf[3] * pts[:, 0] + xf[2] * pts[:, 1]
            return np.column_stack([xf[0] + sx, xf[1] + sy])

        moved = np.max(np.hypot(*(image(x1) - image(x0)).T))
        assert moved <= ck._motion(sp, x1, row) * (1.0 + 1e-12)


def test_resolver_offers_the_cache():
    res = GeometricResolver(GRAIN, tracking=False)
    assert isinstance(res, CachedPairResolver)
    assert res.pair_cache_width == ck.CACHE_WIDTH
    assert res.for_pair(ELLIPSE, ELLIPSE).pair_cache_width == 0  # closed forms
    off = GeometricResolver(GRAIN, coherent=False)
    assert off.pair_cache_width == 0 and off.for_pair(GRAIN, PENTAGON).pair_cache_width == 0


def test_engine_runs_bit_for_bit_with_and_without_the_cache():
    """60 steps of the grain compression (the settled bed under a moving lid): the same
    trajectory with the near-node lists as without them, and the lists in use (the tracked
    run: tests/test_geometry_tracked.py)."""
    from mldem.deck import build_simulation, load_deck

    deck = load_deck(Path(__file__).parents[1] / "examples" / "irregular_compression.toml")
    sims = []
    for coherent in (False, True):
        resolver = GeometricResolver(GRAIN, coherent=coherent, tracking=False)
        sim, _ = build_simulation(deck, resolver)
        for _ in range(60):
            sim.step()
        sims.append(sim)
    a, b = (s.dynamic.particles for s in sims)
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.angle, b.angle)
    assert np.array_equal(a.vel, b.vel)
    assert sims[0].dynamic.pairs.cache.shape[1] == 0
    cache = sims[1].dynamic.pairs.cache
    assert np.mean(cache[:, ck._C_STATE] == ck._LISTED) > 0.5
