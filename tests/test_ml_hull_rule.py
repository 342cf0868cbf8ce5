"""The hull rule (ml.hull_rule): GJK on support tables and outline probes, against
shapely hulls, closed-form support functions and the GeometricResolver."""

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon as ShapelyPolygon

from mldem import Ellipse, FourierShape, GeometricResolver, Polygon
from mldem.geometry.frame import to_standard_pair
from mldem.geometry.sampling_region import sample_pair_cases
from mldem.ml import _net_kernels, features, wall_table
from mldem.ml.hull_rule import HullRule

NOTCHED = Polygon([(0, 0), (2, 0), (2, 2), (1, 0.7), (0, 2)])  # neither convex nor star-shaped
GRAIN = FourierShape.template("grain-1")


def _standard_pairs(shape, n, seed):
    """(rel, cue (n, 3), exact touching (n,)) of n sampling-region pairs."""
    s1, p1, s2, p2 = sample_pair_cases(shape, shape, n, np.random.default_rng(seed))[:4]
    rel, cue, _, _ = to_standard_pair(s1, p1, s2, p2)
    touching = GeometricResolver(shape).particle_particle(s1, p1, s2, p2).touching
    return rel, cue, touching


def _shapely_hulls(shape, rel, cue):
    """(object hull, cue hulls (n,)) as shapely polygons, from 4096-point outlines."""
    hull = np.asarray(ShapelyPolygon(shape.boundary(4096)).convex_hull.exterior.coords)[:-1]
    cues = []
    for r, (x, y, th) in zip(rel, cue, strict=True):
        c, s = np.cos(th), np.sin(th)
        cues.append(ShapelyPolygon(r * hull @ np.array([[c, s], [-s, c]]) + (x, y)))
    return ShapelyPolygon(hull), np.array(cues, dtype=object)


@pytest.mark.parametrize("shape", [Ellipse(0.5), GRAIN, Polygon.regular(5), NOTCHED], ids=repr)
def test_gjk_on_the_support_table_agrees_with_shapely_hulls(shape):
    """Every decided pair is decided as shapely's hulls say; undecided pairs are rare and
    within 1e-4 sizes of touching hulls (the pentagon's support point jumps at its sides)."""
    rel, cue, _ = _standard_pairs(shape, 3000, 1)
    table = wall_table.support_table(shape)
    out = np.empty(len(rel), dtype=np.int8)
    x, y, th = (np.ascontiguousarray(c) for c in cue.T)
    _net_kernels.hull_tests(table, rel, x, y, th, wall_table.hull_tolerance(table), out)
    obj, cues = _shapely_hulls(shape, rel, cue)
    meet = shapely.intersects(obj, cues)
    assert np.all(meet[out == _net_kernels.HULLS_OVERLAP])
    assert not np.any(meet[out == _net_kernels.HULLS_APART])
    undecided = out == _net_kernels.HULLS_UNDECIDED
    assert undecided.mean() < 0.005
    assert np.all(shapely.distance(obj, cues[undecided]) < 1e-4)
    assert 0.2 < np.mean(out == _net_kernels.HULLS_APART) < 0.8


def test_hull_tolerance_bounds_the_interpolated_support_function():
    """h read from the table by linear interpolation plus hull_tolerance is never below the
    ellipse's closed-form support function (the sublinearity bound), at random angles."""
    shape = Ellipse(0.5)
    table = wall_table.support_table(shape, 512)  # coarse: the bound is visible
    tol = wall_table.hull_tolerance(table, sample_error=0.0)
    psi = np.random.default_rng(2).uniform(-10, 10, 200000)
    exact = shape.support(np.column_stack([np.cos(psi), np.sin(psi)]))[0]
    shortfall = exact - features.periodic_lookup(table[0], psi)
    assert shortfall.max() <= tol + 1e-15
    assert shortfall.max() > 0.2 * tol  # the bound is not vacuous


def test_outline_probes_certify_only_touching_pairs():
    """For the rough grain a probe inside the other particle always means the exact resolver
    says touching, and the probes certify most touching pairs the gaps leave open."""
    rel, cue, touching = _standard_pairs(GRAIN, 20000, 3)
    tables = features.centre_line_tables(GRAIN)
    gaps = features.centre_line_gaps(tables, rel, *cue.T)
    band = (gaps[:, 0] >= 0) & (gaps[:, 1] <= 0)
    crossed = np.empty(int(band.sum()), dtype=np.bool_)
    x, y, th = (np.ascontiguousarray(c[band]) for c in cue.T)
    _net_kernels.outlines_cross_all(
        tables, rel[band], x, y, th, _net_kernels.PROBES, features.radial_tolerance(tables), crossed
    )
    assert np.all(touching[band][crossed])
    assert crossed.sum() > 0.7 * touching[band].sum()


@pytest.mark.parametrize("shape", [Ellipse(0.5), GRAIN], ids=repr)
def test_rules_with_the_hull_rule_are_exact(shape):
    """features.centre_line_rules with the hull rule: every pair it decides is decided as
    the exact resolver says; for the convex ellipse it decides all but a handful."""
    rel, cue, touching = _standard_pairs(shape, 20000, 4)
    k = features.symmetry_order(shape)
    tables = features.centre_line_tables(shape)
    inputs = features.pp_model_inputs(np.column_stack([rel, cue]), k, tables)
    ruled_touching, ruled_apart = features.centre_line_rules(inputs, HullRule.for_shape(shape, k))
    assert np.all(touching[ruled_touching]) and not np.any(touching[ruled_apart])
    decided = np.mean(ruled_touching | ruled_apart)
    assert decided > (0.9995 if shape.is_convex else 0.97)
    plain_touching, plain_apart = features.centre_line_rules(inputs)
    assert decided > np.mean(plain_touching | plain_apart) + 0.05


def test_convexity_of_the_templates():
    assert Ellipse(0.5).is_convex and Polygon.regular(5).is_convex
    assert not GRAIN.is_convex and not NOTCHED.is_convex
    assert FourierShape(np.array([[1.0, 0.0], [0.0, 0.0], [0.05, 0.0]])).is_convex
