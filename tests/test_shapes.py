"""Shape templates against independent references (shoelace integrals of dense boundaries)."""

import numpy as np
import pytest

from mldem import Ellipse, FourierShape, Polygon
from mldem.errors import InputError
from mldem.shapes import shape_from_descriptor
from mldem.shapes.base import polygon_area_centroid_inertia

SHAPES = [
    Ellipse(0.5),
    Ellipse(1.0),
    Ellipse(0.2),
    FourierShape.template("grain-1"),
    FourierShape.from_morphology(0.2, 0.08, 0.02, seed=7),
    Polygon([[0, 0], [2, 0], [2, 1], [1, 0.4], [0, 1]]),
    Polygon.regular(5),
]


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_unit_area_centroid_and_inertia_match_dense_polygon(shape):
    area, cen, polar = polygon_area_centroid_inertia(shape.boundary(20000))
    assert area == pytest.approx(np.pi / 4, rel=2e-7)
    assert np.allclose(cen, 0.0, atol=1e-7)
    assert polar == pytest.approx(shape.inertia, rel=1e-6)


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_bounding_radius_and_support(shape):
    pts = shape.boundary(20000)
    r = np.hypot(pts[:, 0], pts[:, 1])
    assert r.max() <= shape.bounding_radius * (1 + 1e-12)
    assert r.max() >= shape.bounding_radius * (1 - 1e-6)
    d = np.array([[np.cos(t), np.sin(t)] for t in np.linspace(0, 6.2, 13)])
    h, p = shape.support(d)
    assert np.allclose(h, (pts @ d.T).max(axis=0), atol=1e-6)
    assert np.allclose(np.sum(p * d, axis=1), h)


@pytest.mark.parametrize("shape", [s for s in SHAPES if s.is_star_shaped], ids=repr)
def test_radial_function_lies_on_boundary(shape):
    theta = np.linspace(-np.pi, np.pi, 37)
    r = shape.radial(theta)
    pts = np.column_stack([r * np.cos(theta), r * np.sin(theta)])
    dense = shape.boundary(50000)
    dist = np.min(np.hypot(*(pts[:, None, :] - dense[None]).transpose(2, 0, 1)), axis=1)
    assert dist.max() < 1e-4


def test_ellipse_closed_forms():
    e = Ellipse(0.5)
    assert e.a * e.b == pytest.approx(0.25)
    assert e.b / e.a == pytest.approx(0.5)
    assert e.radial(0.0) == pytest.approx(e.a)
    assert e.radial(np.pi / 2) == pytest.approx(e.b)


def test_polygon_orientation_and_star_shape():
    clockwise = Polygon([[0, 0], [0, 1], [1, 1], [1, 0]])
    area, _, _ = polygon_area_centroid_inertia(clockwise.vertices)
    assert area > 0
    assert clockwise.is_convex and clockwise.is_star_shaped
    # a U shape whose centroid cannot see the inside of the notch
    u = Polygon([[0, 0], [3, 0], [3, 3], [2, 3], [2, 0.5], [1, 0.5], [1, 3], [0, 3]])
    assert not u.is_star_shaped and not u.is_convex


def test_descriptor_round_trip_and_hash():
    for s in SHAPES:
        assert shape_from_descriptor(s.descriptor()) == s
    assert Ellipse(0.5).shape_hash() != Ellipse(0.6).shape_hash()


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Ellipse(0.0), "aspect"),
        (lambda: Ellipse(1.5), "aspect"),
        (lambda: Ellipse(float("nan")), "aspect"),
        (lambda: Polygon([[0, 0], [1, 1], [1, 0], [0, 1]]), "self-intersecting"),
        (lambda: Polygon([[0, 0], [1, 0]]), "n >= 3"),
        (lambda: Polygon([[0, 0], [1, 0], [2, 0]]), "zero area"),
        (lambda: FourierShape([[1.0, 0.0], [0.0, 0.0], [1.5, 0.0]]), "positive"),
        (lambda: FourierShape.template("no-such-grain"), "no shipped"),
    ],
)
def test_invalid_shapes_raise_with_reason(make, match):
    with pytest.raises(InputError, match=match):
        make()
