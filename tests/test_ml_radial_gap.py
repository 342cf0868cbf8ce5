"""The centre-line radial gap (features.radial_gap): table accuracy and the contact rule."""

import numpy as np
import pytest

from mldem import Ellipse, FourierShape, GeometricResolver, Polygon
from mldem.errors import InputError
from mldem.geometry.frame import to_standard_pair
from mldem.geometry.sampling_region import sample_pair_cases
from mldem.ml import features

SHAPES = [Ellipse(0.5), FourierShape.template("grain-1"), Polygon.regular(5)]


def _interpolation_bound(shape, table):
    """Classical bound of linear interpolation with step h: max|r''| h^2 / 8 for smooth
    templates, max|r'| h / 2 for polygons (kinks at the corners), from the table."""
    h = 2 * np.pi / (len(table) - 1)
    if isinstance(shape, Polygon):
        return np.abs(np.diff(table)).max() / h * h / 2
    return np.abs(np.diff(table, 2)).max() / h**2 * h**2 / 8


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_table_interpolates_the_exact_radial_function(shape):
    """Periodic linear interpolation of the 4096-sample table against shape.radial at
    random angles (several turns, negative too) stays within the interpolation bound."""
    table = features.radial_table(shape)
    assert len(table) == features.RADIAL_TABLE_SIZE + 1 and table[0] == table[-1]
    phi = np.random.default_rng(0).uniform(-4 * np.pi, 4 * np.pi, 20000)
    err = np.abs(features.radial_lookup(table, phi) - shape.radial(phi))
    assert err.max() <= 1.01 * _interpolation_bound(shape, table)
    assert err.max() < (4e-4 if isinstance(shape, Polygon) else 2e-6)


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_negative_gap_means_touching_by_exact_geometry(shape):
    """Where the boundaries cross on the line of centres (gap below minus the table's
    error for both particles, size ratio <= 2), the GeometricResolver finds the pair
    touching; where the gap is positive some pairs touch and some do not (the rule
    decides only one side)."""
    rng = np.random.default_rng(3)
    s1, p1, s2, p2 = sample_pair_cases(shape, shape, 20000, rng)
    rel, cue, _, _ = to_standard_pair(s1, p1, s2, p2)
    table = features.radial_table(shape)
    gap = features.radial_gap(table, rel, cue[:, 0], cue[:, 1], cue[:, 2])
    touching = GeometricResolver(shape).particle_particle(s1, p1, s2, p2).touching
    margin = 3.0 * _interpolation_bound(shape, table)
    inside = gap < -margin
    assert inside.sum() > 1000
    assert np.all(touching[inside])
    open_rows = gap > margin
    assert 0.02 < touching[open_rows].mean() < 0.98


def test_radial_gap_refuses_templates_that_are_not_star_shaped():
    notch = Polygon([(0, 0), (4, 0), (4, 1), (1, 1), (1, 3), (4, 3), (4, 4), (0, 4)])  # a "C"
    assert not notch.is_star_shaped
    with pytest.raises(InputError, match="star-shaped"):
        features.radial_table(notch)
