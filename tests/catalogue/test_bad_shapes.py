"""Issue 14 catalogue: bad shapes are one InputError saying why; big polygons are fast."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from mldem.errors import InputError
from mldem.shapes import FourierShape, Polygon
from mldem.shapes.base import UNIT_AREA, polygon_area_centroid_inertia

MORPH = {"elongation": 0.1, "irregularity": 0.05, "roughness": 0.01, "seed": 1}


def _star(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0.0, 2.0 * np.pi, n))
    r = rng.uniform(0.6, 1.0, n)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (
            lambda: Polygon([[0, 0], [1, 1], [1, 0], [0, 1]]),
            "Polygon is self-intersecting: edges 0, 2 cross or touch at (0.5, 0.5)",
        ),
        (
            lambda: Polygon([[0, 0], [2, 0], [2, 2], [1, 0], [0, 2]]),
            "Polygon is self-intersecting: edges 0, 2, 3 cross or touch at (1, 0)",
        ),
        (
            lambda: Polygon([[0, 0], [2, 0], [1, 0], [1, 1]]),
            "Polygon is self-intersecting: edges 0, 1 cross or touch at (2, 0)",
        ),
        (
            lambda: Polygon([[0, 0], [2, 0], [1, 1], [2, 2], [0, 2], [1, 1]]),
            "Polygon is self-intersecting: vertex 5 repeats vertex 2",
        ),
        (
            lambda: Polygon([[0, 0], [1, 0], [1, 0], [0, 1]]),
            "Polygon has repeated consecutive vertices (zero-length edge 1)",
        ),
        (
            lambda: Polygon([[0, 0], [1, 0], [0, 1], [0, 0]]),
            "Polygon has repeated consecutive vertices (zero-length edge 3)",
        ),
        (
            lambda: Polygon([[0, 0], [1, 0], [2, 0]]),
            "Polygon has zero area (all vertices on one line)",
        ),
        (
            lambda: Polygon([[0, 0], [1, 0], [2, 0], [3, 0]]),
            "Polygon has zero area (all vertices on one line)",
        ),
        (lambda: Polygon([[0, 0], [1, 0], [0, 1e-15]]), "Polygon has zero area"),
        (
            lambda: Polygon([[0, 0], [1, 0]]),
            "Polygon vertices must have shape (n >= 3, 2), got (2, 2)",
        ),
        (
            lambda: Polygon([[0, 0], [1, math.nan], [0, 1]]),
            "Polygon vertices must be finite, vertex 1 is [1.0, nan]",
        ),
        (lambda: Polygon("abc"), "Polygon vertices must be (n, 2) numbers, got 'abc'"),
        (
            lambda: Polygon([[0, 0], [1e200, 0], [0, 1e200]]),
            "Polygon extent must be in [1e-150, 1e+150], got 1e+200",
        ),
        (lambda: Polygon(np.zeros((100_001, 2))), "Polygon has 100001 vertices; at most 100000"),
        (
            lambda: Polygon.regular(10**9),
            "regular polygon needs an integer n_sides in [3, 100000], got 1000000000",
        ),
        (lambda: Polygon.regular(2.5), "regular polygon needs an integer n_sides"),
        (
            lambda: FourierShape.from_morphology(**{**MORPH, "seed": -1}),
            "FourierShape seed must be an integer >= 0, got -1",
        ),
        (
            lambda: FourierShape.from_morphology(**{**MORPH, "seed": 1.5}),
            "FourierShape seed must be an integer >= 0, got 1.5",
        ),
        (
            lambda: FourierShape.from_morphology(**MORPH, n_harmonics=10**9),
            "FourierShape n_harmonics must be an integer in [8, 2047], got 1000000000",
        ),
        (
            lambda: FourierShape.from_morphology(**{**MORPH, "elongation": "0.1"}),
            "FourierShape elongation must be in [0, 0.5), got '0.1'",
        ),
        (
            lambda: FourierShape.template("../data/grain-1"),
            "grain template must be a shipped template name (one of ['grain-1']), "
            "got '../data/grain-1'",
        ),
        (lambda: FourierShape.template("/etc/passwd"), "grain template must be a shipped"),
        (lambda: FourierShape.template("a\\b"), "grain template must be a shipped"),
        (lambda: FourierShape.template(".grain-1"), "grain template must be a shipped"),
        (
            lambda: FourierShape.template("grain-2"),
            "no shipped grain template named 'grain-2'; shipped: ['grain-1']",
        ),
        (lambda: FourierShape("coeffs"), "FourierShape coeffs must be"),
    ],
    ids=lambda v: None if callable(v) else v[:40],
)
def test_bad_shape_says_why(make, message):
    with pytest.raises(InputError) as info:
        make()
    assert str(info.value).startswith(message), str(info.value)


def test_regular_20000_gon_constructs_fast_with_the_closed_form_area():
    n = 20_000
    start = time.perf_counter()
    p = Polygon.regular(n)
    assert time.perf_counter() - start < 2.0
    area, centroid, _ = polygon_area_centroid_inertia(p.vertices)
    assert area == pytest.approx(UNIT_AREA, rel=1e-12)
    np.testing.assert_allclose(centroid, 0.0, atol=1e-12)
    original = n / 2 * math.sin(2 * math.pi / n)  # unit circumradius, before rescaling
    radius = np.hypot(p.vertices[:, 0], p.vertices[:, 1])
    np.testing.assert_allclose(radius, math.sqrt(UNIT_AREA / original), rtol=1e-12)
    assert p.is_convex and p.is_star_shaped


@pytest.mark.parametrize("n", [2_000, 20_000])
def test_random_star_polygons_construct_fast(n):
    start = time.perf_counter()
    p = Polygon(_star(n))
    assert time.perf_counter() - start < 2.0
    assert len(p.vertices) == n and len(p.boundary(8192)) == max(n, 8192)


def test_a_crossing_far_into_a_big_polygon_is_found():
    v = Polygon.regular(5000).vertices.copy()
    v[[1000, 3000]] = v[[3000, 1000]]  # two far vertices swapped: their edges cross
    with pytest.raises(InputError, match="^Polygon is self-intersecting: edges "):
        Polygon(v)
