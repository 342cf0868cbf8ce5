"""Seeded exact features (NetDEM's refinement, ``geometry._seeded_kernels``) against the
exact kernels: the closed-form ellipse kernel (an independent implementation) and the
generic kernel's full boundary walk, from exact and from perturbed seed points."""

from __future__ import annotations

import numpy as np
import pytest

from mldem import GeometricResolver
from mldem.geometry import _packing, _seeded_kernels
from mldem.geometry.records import FEATURE_WIDTH
from mldem.geometry.sampling_region import sample_pair_cases
from mldem.shapes import Ellipse, FourierShape, Polygon

GRAIN = FourierShape.template("grain-1")
ELLIPSE = Ellipse(0.5)


def _cases(shape, n, seed):
    return sample_pair_cases(shape, shape, n, np.random.default_rng(seed))


def _exact(shape, cases):
    out = np.zeros((len(cases[0]), FEATURE_WIDTH))
    GeometricResolver(shape).particle_particle_into(*cases, out)
    return out


def _refined(shape, cases, seeds):
    """Refine the touching rows of ``seeds`` (a copy); (rows, n exact)."""
    out = seeds.copy()
    rows = np.flatnonzero(out[:, 0] > 0)
    packed = [_packing.pack_shape(shape)] * 2
    n_exact = _seeded_kernels.refine_rows(*packed, *cases, rows, out)
    return out, n_exact


def _worst(a, b, size):
    """Largest feature difference per row, lengths relative to ``size``."""
    d_len = np.abs(a[:, 1:4] - b[:, 1:4]) / size[:, None]
    return np.maximum(d_len.max(axis=1), np.abs(a[:, 4:6] - b[:, 4:6]).max(axis=1))


def _perturb(out, size, sigma, seed):
    """Seeds with the contact point moved by N(0, sigma * size) per coordinate."""
    rng = np.random.default_rng(seed)
    seeds = out.copy()
    seeds[:, 2:4] += rng.normal(0.0, sigma, (len(out), 2)) * size[:, None]
    return seeds


def test_ellipse_seeded_features_match_the_closed_form_kernel():
    """From seeds 2 % of a size off, every touching ellipse pair gets the closed-form
    kernel's features to 1e-9 (the generic search runs on the ellipse's parameter angle)."""
    cases = _cases(ELLIPSE, 4000, 1)
    size = np.minimum(cases[0], cases[2])
    exact = _exact(ELLIPSE, cases)
    touching = exact[:, 0] > 0
    assert 800 < touching.sum()
    got, n_exact = _refined(ELLIPSE, cases, _perturb(exact, size, 0.02, 2))
    assert np.array_equal(got[:, 0] > 0, touching)
    assert np.all(_worst(got[touching], exact[touching], size[touching]) < 1e-9)
    assert n_exact < 0.01 * touching.sum()


@pytest.mark.parametrize("sigma", [0.0, 0.02])
def test_grain_seeded_features_match_the_full_walk(sigma):
    """Rough grain pairs: exact seeds, or seeds off by 2 % of a size (the nets' point
    error is about 1.7 %): the local search agrees with the full walk to 1e-9 on at least
    99.5 % of the touching pairs, and never calls a pair touching that is not."""
    cases = _cases(GRAIN, 4000, 3)
    size = np.minimum(cases[0], cases[2])
    exact = _exact(GRAIN, cases)
    touching = exact[:, 0] > 0
    got, n_exact = _refined(GRAIN, cases, _perturb(exact, size, sigma, 4))
    assert np.array_equal(got[:, 0] > 0, touching)
    agree = _worst(got[touching], exact[touching], size[touching]) < 1e-9
    assert agree.mean() >= 0.995
    # seeds outside particle 2, and arcs with another crossing within reach of their ends,
    # go to the exact kernel: few from exact seeds (2.9 % here), more from perturbed ones
    assert n_exact < (0.05 if sigma == 0.0 else 0.15) * touching.sum()


def test_seeds_of_apart_pairs_come_out_apart():
    """A pair wrongly seeded as touching (a net's false positive) gets the exact answer."""
    cases = _cases(GRAIN, 3000, 5)
    exact = _exact(GRAIN, cases)
    apart = np.flatnonzero(exact[:, 0] == 0)
    sub = tuple(np.ascontiguousarray(c[apart]) for c in cases)
    seeds = np.zeros((len(apart), FEATURE_WIDTH))
    seeds[:, 0] = 1.0
    seeds[:, 2:4] = 0.5 * (sub[1][:, :2] + sub[3][:, :2])  # midpoint of the centroids
    got, n_exact = _refined(GRAIN, sub, seeds)
    assert np.all(got[:, 0] == 0)
    assert n_exact == len(apart)


def test_polygons_go_to_the_exact_kernel():
    shape = Polygon.regular(5)
    cases = _cases(shape, 1000, 6)
    exact = _exact(shape, cases)
    got, n_exact = _refined(shape, cases, exact)
    assert n_exact == int((exact[:, 0] > 0).sum())
    np.testing.assert_array_equal(got, exact)
