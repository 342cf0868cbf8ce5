"""NetDEM's exact rows through GeoDEM's near-node lists (geometry.protocol.CachedPairResolver
on LibraryPair and NetworkResolver): the pairs a learned or tabulated resolver sends to
exact geometry keep their lists from call to call; the features must be those of the same
resolver without a cache (bit for bit through the lists, to 1e-10 of a size where smooth
pairs are also tracked), on pairs moved by motions inside the skin (lists reused) and
beyond it (lists rebuilt), and the lists must be in use."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from reference.cases import random_walk, sample_pairs

from mldem import Ellipse, FourierShape, GeometricResolver, NetworkResolver
from mldem.geometry import _coherent_kernels as ck
from mldem.geometry import _tracked_kernels as tk
from mldem.geometry.protocol import CachedPairResolver
from mldem.ml.library import LibraryResolver, build_library, folder_shapes
from mldem.shapes import save_shape

GRAVEL = Path(__file__).resolve().parents[1] / "examples" / "gravel_shapes"
SKIN = GeometricResolver.COHERENCE_SKIN
GRAIN = FourierShape.template("grain-1")


def _cached_matches_plain(res, cases, seed: int) -> float:
    """Plain and cached features of ``res`` (a CachedPairResolver) over a walk of 4 calls
    inside the skin and 2 beyond it; the cache rows scattered in a larger cache (the
    engine's layout). Asserts the same rows: bit for bit through near-node lists alone,
    the same status and features within 1e-10 of the smaller size where smooth pairs are
    also tracked (``_tracked_kernels``); returns the fraction of rows listed."""
    assert isinstance(res, CachedPairResolver)
    assert res.pair_cache_width in (ck.CACHE_WIDTH, tk.TRACK_WIDTH)
    n = len(cases[0])
    rng = np.random.default_rng(seed)
    cache = np.zeros((2 * n, res.pair_cache_width))
    rows = rng.permutation(2 * n)[:n].astype(np.int64)
    plain, cached = np.empty((n, 6)), np.empty((n, 6))
    small = np.minimum(cases[0], cases[2])[:, None]
    walk = [*random_walk(cases, 4, SKIN / 10, rng), *random_walk(cases, 2, 5 * SKIN, rng)]
    for p1, p2 in walk:
        res.particle_particle_into(cases[0], p1, cases[2], p2, plain)
        res.particle_particle_cached_into(cases[0], p1, cases[2], p2, cached, cache, rows)
        if res.pair_cache_width == ck.CACHE_WIDTH:
            assert np.array_equal(plain, cached)
        else:
            assert np.array_equal(plain[:, 0], cached[:, 0])
            assert np.all(np.abs(plain - cached) <= 1e-10 * small)
    return float(np.mean(cache[rows, ck._C_STATE] == ck._LISTED))


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """A library of a gravel Fourier grain, a gravel polygon and an ellipse."""
    d = tmp_path_factory.mktemp("shapes")
    for name in ("0076", "0051"):
        shutil.copy(GRAVEL / f"{name}.json", d)
    save_shape(Ellipse(0.6), d / "ellipse.json")
    out = tmp_path_factory.mktemp("lib") / "lib"
    build_library(folder_shapes(d), out, "lib", "test")
    return LibraryResolver.load(out), [s for _, s in folder_shapes(d)]


@pytest.mark.parametrize("pick", [(0, 0), (0, 1), (1, 1), (2, 0)])
def test_library_pairs_through_the_cache(library, pick):
    """Fourier-Fourier (tables, pockets to exact), Fourier-polygon and polygon-polygon (all
    exact), ellipse-Fourier."""
    lib, shapes = library
    a, b = shapes[pick[0]], shapes[pick[1]]
    cases = sample_pairs(a, b, 800, np.random.default_rng(sum(pick)))
    lib.reset_counts()
    listed = _cached_matches_plain(lib.for_pair(a, b), cases, seed=7)
    assert lib.counts()["fallbacks"] > 0 and listed > 0.1


def test_library_offers_no_cache_for_two_ellipses(library):
    lib, shapes = library
    assert lib.for_pair(shapes[2], shapes[2]).pair_cache_width == 0


def test_support_model_fallbacks_through_the_cache(tmp_path):
    """A grain-1 support model: the pairs it cannot certify go to the cached exact rows."""
    from mldem.ml import export

    model = export.save_support_model(tmp_path / "g", GRAIN, "g", {"method": "support_table"})
    net = NetworkResolver.load(model)
    cases = sample_pairs(GRAIN, GRAIN, 800, np.random.default_rng(3))
    listed = _cached_matches_plain(net, cases, seed=8)
    assert net.counts()["fallbacks"] > 0 and listed > 0.1


def test_paper_nets_fallbacks_through_the_cache():
    """grain-1-paper's nets on pairs deeper than their trained range: exact rows, cached."""
    net = NetworkResolver.load("grain-1-paper")
    size1, pose1, size2, pose2 = sample_pairs(GRAIN, GRAIN, 600, np.random.default_rng(4))
    pose2 = pose2.copy()
    pose2[:, :2] = pose1[:, :2] + 0.5 * (pose2[:, :2] - pose1[:, :2])  # deep overlaps
    net.reset_counts()
    listed = _cached_matches_plain(net, (size1, pose1, size2, pose2), seed=9)
    assert net.counts()["fallbacks"] > 100 and listed > 0.1


def test_exact_band_rows_through_the_cache():
    """grain-1-gap+refine+exact-band: the pairs its classifier calls apart get exact rows,
    through the near-node lists (refine's seeded rows are unchanged)."""
    net = NetworkResolver.load("grain-1-gap+refine+exact-band")
    cases = sample_pairs(GRAIN, GRAIN, 800, np.random.default_rng(6))
    net.reset_counts()
    listed = _cached_matches_plain(net, cases, seed=10)
    assert net.counts()["refine_exact"] > 0 and listed > 0.01
