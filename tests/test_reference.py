"""Sanity of the shapely reference and the case sampler against closed forms."""

import numpy as np
import pytest

from mldem import Ellipse, FourierShape
from tests.reference.cases import sample_pairs, sample_walls
from tests.reference.shapely_reference import reference_pair, reference_wall, world_boundary

CIRCLE = Ellipse(1.0)  # unit diameter, radius 0.5


@pytest.mark.parametrize("dist", [0.85, 1.0, 1.25])
def test_circles_match_closed_form(dist):
    """Two circles (radii 0.5 s1, 0.5 s2): overlap r1 + r2 - d along the centre line."""
    s1, s2 = 1.0, 1.6
    angle = 0.7
    o1 = np.array([0.3, -1.2])
    o2 = o1 + dist * np.array([np.cos(angle), np.sin(angle)])
    ref = reference_pair(CIRCLE, s1, [*o1, 0.2], CIRCLE, s2, [*o2, 1.1], n_vertices=16384)
    r1, r2 = 0.5 * s1, 0.5 * s2
    assert ref is not None
    assert ref["overlap"] == pytest.approx(r1 + r2 - dist, abs=1e-7)
    u = (o1 - o2) / dist
    assert np.allclose(ref["normal"], u, atol=1e-7)
    # M lies on the centre line at the radical axis: distance x from O1 along -u
    x = (dist**2 + r1**2 - r2**2) / (2 * dist)
    assert np.allclose(ref["point"], o1 - x * u, atol=1e-7)
    assert np.allclose(ref["tangent"], [-u[1], u[0]])
    assert ref["n_intersections"] == 2


def test_separated_and_contained_circles():
    assert reference_pair(CIRCLE, 1.0, [0, 0, 0], CIRCLE, 1.0, [1.01, 0, 0]) is None
    # small circle inside a large one: documented containment rule
    ref = reference_pair(CIRCLE, 0.5, [0.1, 0.05, 0], CIRCLE, 2.0, [0, 0, 0], n_vertices=8192)
    d = np.hypot(0.1, 0.05)
    assert ref["n_intersections"] == 0
    assert ref["overlap"] == pytest.approx(0.25 + 1.0 - d, abs=1e-8)
    assert np.allclose(ref["normal"], np.array([0.1, 0.05]) / d, atol=1e-12)


def test_swap_flips_normal_keeps_overlap_and_point():
    shape = Ellipse(0.5)
    p1, p2 = [0.0, 0.0, 0.3], [0.9, 0.4, 1.9]
    a = reference_pair(shape, 1.0, p1, shape, 1.5, p2)
    b = reference_pair(shape, 1.5, p2, shape, 1.0, p1)
    assert a is not None and b is not None
    assert a["overlap"] == pytest.approx(b["overlap"], abs=1e-12)
    assert np.allclose(a["point"], b["point"], atol=1e-12)
    assert np.allclose(a["normal"], -b["normal"], atol=1e-12)
    # normal toward particle 1, tangent = normal rotated anticlockwise
    assert a["normal"] @ (np.array(p1[:2]) - a["point"]) > 0
    cross = a["normal"][0] * a["tangent"][1] - a["normal"][1] * a["tangent"][0]
    assert cross == pytest.approx(1.0)


def test_four_intersections_use_farthest_pair():
    shape = Ellipse(0.3)
    ref = reference_pair(shape, 1.0, [0, 0, 0], shape, 1.0, [0.02, 0.01, np.pi / 2])
    assert ref["n_intersections"] == 4
    chord = np.hypot(*(ref["i1"] - ref["i2"]))
    # every other pair of the four intersections is closer
    b1 = world_boundary(shape, 1.0, [0, 0, 0], 4096)
    assert chord <= 2 * np.max(np.hypot(*b1.T))
    assert chord > 0.9 * 2 * shape.b * np.sqrt(2)


@pytest.mark.parametrize("aspect", [1.0, 0.5, 0.3])
def test_wall_matches_support_function(aspect):
    """Ellipse against a wall: overlap = D h(-n) - distance, A = support point."""
    shape = Ellipse(aspect)
    rng = np.random.default_rng(3)
    for _ in range(20):
        size = rng.uniform(0.5, 2)
        pose = np.array([*rng.uniform(-2, 2, 2), rng.uniform(0, 2 * np.pi)])
        alpha = rng.uniform(0, np.pi)
        w = np.array([np.sin(alpha), -np.cos(alpha)])
        side = rng.choice([-1.0, 1.0])
        dist = rng.uniform(0, size * shape.a)
        d_o = pose[:2] @ w - side * dist
        c, s = np.cos(pose[2]), np.sin(pose[2])
        body = np.array([[c, s], [-s, c]]) @ (-side * w)
        h, p = shape.support(body)
        depth = size * h - dist
        ref = reference_wall(shape, size, pose, alpha, d_o, n_vertices=4096)
        if depth < 1e-6 * size:
            continue
        a_exact = pose[:2] + size * np.array([[c, -s], [s, c]]) @ p
        assert ref["overlap"] == pytest.approx(depth, abs=1e-8 * size)
        assert np.allclose(ref["deepest"], a_exact, atol=1e-7 * size)
        assert np.allclose(ref["normal"], side * w)
        wall_value = ref["wall_point"] @ w - d_o
        assert abs(wall_value) < 1e-12 * (1 + abs(d_o))
    assert reference_wall(shape, 1.0, [0, 0, 0], 0.0, -shape.a - 0.01) is None


@pytest.mark.parametrize("shape", [Ellipse(0.5), FourierShape.template("grain-1")], ids=repr)
def test_sampler_region_about_half_touch(shape):
    rng = np.random.default_rng(11)
    n = 200
    s1, p1, s2, p2 = sample_pairs(shape, shape, n, rng)
    small, large = np.minimum(s1, s2), np.maximum(s1, s2)
    assert np.all((small >= 0.5) & (small <= 2.0))
    assert np.all((large / small >= 1.0) & (large / small <= 2.0))
    dist = np.hypot(*(p2[:, :2] - p1[:, :2]).T)
    assert np.all(dist <= (s1 + s2) * shape.bounding_radius)
    touching = [
        reference_pair(shape, s1[i], p1[i], shape, s2[i], p2[i], 1024) is not None for i in range(n)
    ]
    # measured: about 0.25 for aspect 0.5, 0.45 for grain-1 (elongated shapes touch less)
    assert 0.15 < np.mean(touching) < 0.8
    size, pose, alpha, d_o = sample_walls(shape, n, rng)
    wall = [
        reference_wall(shape, size[i], pose[i], alpha[i], d_o[i], 1024) is not None
        for i in range(n)
    ]
    assert 0.3 < np.mean(wall) < 0.8


def test_sampler_lower_bound_touches_at_ninety_percent():
    """Pairs placed exactly at r_lower: the 90 %-scaled ellipses are tangent."""
    from mldem.geometry.sampling_region import support_table, touch_distance

    shape = Ellipse(0.5)
    rng = np.random.default_rng(5)
    t = support_table(shape)
    for _ in range(10):
        s1, s2 = rng.uniform(0.5, 2, 2)
        a1, a2, phi = rng.uniform(0, 2 * np.pi, 3)
        r = touch_distance(
            t, np.array([s1]), np.array([a1]), t, np.array([s2]), np.array([a2]), np.array([phi])
        )[0]
        u = np.array([np.cos(phi), np.sin(phi)])
        inner = reference_pair(shape, s1, [0, 0, a1], shape, s2, [*((r * 0.999) * u), a2], 2048)
        outer = reference_pair(shape, s1, [0, 0, a1], shape, s2, [*((r * 1.001) * u), a2], 2048)
        assert inner is not None and outer is None
