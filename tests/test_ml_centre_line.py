"""The centre-line gaps (features.centre_line_gaps): table accuracy and the two contact rules."""

import numpy as np
import pytest

from mldem import Ellipse, FourierShape, GeometricResolver, Polygon
from mldem.errors import InputError
from mldem.geometry.frame import to_standard_pair
from mldem.geometry.sampling_region import sample_pair_cases
from mldem.ml import features

SHAPES = [Ellipse(0.5), FourierShape.template("grain-1"), Polygon.regular(5)]


def _interpolation_bound(table, smooth: bool) -> float:
    """Classical bound of linear interpolation with step h, from the table itself:
    max|f''| h^2 / 8 for a smooth f, max|f'| h / 2 for one with kinks."""
    h = 2 * np.pi / (len(table) - 1)
    if smooth:
        return np.abs(np.diff(table, 2)).max() / h**2 * h**2 / 8
    return np.abs(np.diff(table)).max() / h * h / 2


def _exact(shape, row, phi):
    if row == 0:
        return shape.radial(phi)
    return shape.support(np.column_stack([np.cos(phi), np.sin(phi)]))[0]


@pytest.mark.parametrize("row", [0, 1], ids=["radial", "support"])
@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_tables_interpolate_the_exact_functions(shape, row):
    """Periodic linear interpolation of the 4096-sample r and h tables against
    shape.radial / shape.support at random angles (several turns, negative too) stays
    within the interpolation bound. r is smooth except at a polygon's corners; h is
    smooth for the ellipse only (a polygon's has kinks at the edge normals, the rough
    grain's where its convex hull bridges a concavity)."""
    tables = features.centre_line_tables(shape)
    assert tables.shape == (2, features.CENTRE_LINE_TABLE_SIZE + 1)
    np.testing.assert_array_equal(tables[:, 0], tables[:, -1])
    # support >= radial distance; a Fourier template's support is a max over 8192 boundary
    # samples, up to ~1e-8 below the exact value
    assert np.all(tables[1] >= tables[0] - 1e-8)
    phi = np.random.default_rng(0).uniform(-4 * np.pi, 4 * np.pi, 4000)
    err = np.abs(features.periodic_lookup(tables[row], phi) - _exact(shape, row, phi))
    smooth = isinstance(shape, Ellipse) or (row == 0 and not isinstance(shape, Polygon))
    assert err.max() <= 1.01 * _interpolation_bound(tables[row], smooth)
    assert err.max() < (2e-6 if smooth else 4e-4)


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_gaps_decide_touching_and_apart_like_exact_geometry(shape):
    """Beyond the tables' error for both particles (size ratio <= 2): a negative radial
    gap (outlines crossing on the line of centres) is touching, a positive hull gap
    (projections on that line disjoint) apart, by the GeometricResolver; in the band
    between, some pairs touch and some do not."""
    rng = np.random.default_rng(3)
    s1, p1, s2, p2 = sample_pair_cases(shape, shape, 20000, rng)
    rel, cue, _, _ = to_standard_pair(s1, p1, s2, p2)
    tables = features.centre_line_tables(shape)
    gaps = features.centre_line_gaps(tables, rel, cue[:, 0], cue[:, 1], cue[:, 2])
    assert np.all(gaps[:, 1] <= gaps[:, 0] + 1e-9)
    touching = GeometricResolver(shape).particle_particle(s1, p1, s2, p2).touching
    smooth = [not isinstance(shape, Polygon), isinstance(shape, Ellipse)]
    margin = [3.0 * _interpolation_bound(t, ok) for t, ok in zip(tables, smooth, strict=True)]
    inside, outside = gaps[:, 0] < -margin[0], gaps[:, 1] > margin[1]
    assert inside.sum() > 1000 and outside.sum() > 1000
    assert np.all(touching[inside])
    assert not np.any(touching[outside])
    band = (gaps[:, 0] > margin[0]) & (gaps[:, 1] < -margin[1])
    assert 0.02 < touching[band].mean() < 0.98


def test_centre_line_inputs_refuse_templates_that_are_not_star_shaped():
    notch = Polygon([(0, 0), (4, 0), (4, 1), (1, 1), (1, 3), (4, 3), (4, 4), (0, 4)])  # a "C"
    assert not notch.is_star_shaped
    with pytest.raises(InputError, match="star-shaped"):
        features.centre_line_tables(notch)
