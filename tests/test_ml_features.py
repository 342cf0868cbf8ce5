"""Network input encodings, scalers and the standardized-frame transforms of NetDEM."""

import numpy as np
import pytest

from mldem import Ellipse, GeometricResolver
from mldem.ml import features
from mldem.ml.inference import frame_to_world, standardize_pair, standardize_wall


def test_pw_encoding_round_trip_and_continuity():
    rng = np.random.default_rng(1)
    alpha = rng.uniform(0.0, np.pi, 500)
    d = rng.choice([-1.0, 1.0], 500) * rng.uniform(0.1, 1.0, 500)
    a2, d2 = features.pw_wall_from_inputs(features.pw_inputs(alpha, d))
    np.testing.assert_allclose(a2, alpha, atol=1e-12)
    np.testing.assert_allclose(d2, d, atol=1e-12)
    # (alpha -> pi, d) is the same line as (0, -d): the encoding must agree
    eps = 1e-9
    np.testing.assert_allclose(
        features.pw_inputs([np.pi - eps], [0.4]), features.pw_inputs([0.0], [-0.4]), atol=1e-8
    )


def test_pp_rotation_encoding_matches_ellipse_symmetry():
    """k = 2 for ellipses: theta and theta + pi give equal inputs and equal exact contacts."""
    shape = Ellipse(0.5)
    assert features.symmetry_order(shape) == 2
    rng = np.random.default_rng(2)
    n = 300
    rel, theta = rng.uniform(1, 2, n), rng.uniform(0, 2 * np.pi, n)
    x, y = rng.uniform(-1.2, 1.2, (2, n))
    i1 = features.pp_inputs(rel, x, y, theta, 2)
    i2 = features.pp_inputs(rel, x, y, theta + np.pi, 2)
    np.testing.assert_allclose(i1, i2, atol=1e-12)
    geo = GeometricResolver(shape)
    b1 = geo.particle_particle(1.0, np.zeros(3), rel, np.column_stack([x, y, theta]))
    b2 = geo.particle_particle(1.0, np.zeros(3), rel, np.column_stack([x, y, theta + np.pi]))
    assert np.array_equal(b1.touching, b2.touching)
    np.testing.assert_allclose(b1.overlap, b2.overlap, atol=1e-9)


def test_minmax_scaler_maps_to_unit_interval_and_back():
    rng = np.random.default_rng(3)
    data = rng.normal(size=(100, 4)) * [1, 10, 0.01, 3] + [0, 5, -1, 2]
    data[:, 3] = 2.0  # constant column maps to 0 as in mapminmax
    sc = features.MinMaxScaler.fit(data)
    z = sc.forward(data)
    np.testing.assert_allclose(z[:, :3].min(axis=0), -1.0)
    np.testing.assert_allclose(z[:, :3].max(axis=0), 1.0)
    np.testing.assert_array_equal(z[:, 3], 0.0)
    np.testing.assert_allclose(sc.inverse(z), data, atol=1e-12)
    sc2 = features.MinMaxScaler.from_dict(sc.to_dict())
    np.testing.assert_allclose(sc2.forward(data), z)


def _random_pairs(rng, n):
    s1, s2 = rng.uniform(0.01, 0.1, (2, n))
    p1 = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(-7, 7, n)])
    p2 = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(-7, 7, n)])
    return s1, p1, s2, p2


def test_pair_frame_round_trip():
    rng = np.random.default_rng(4)
    s1, p1, s2, p2 = _random_pairs(rng, 400)
    rel, local, theta, swapped, so, po = standardize_pair(s1, p1, s2, p2)
    assert np.all(rel >= 1.0)
    np.testing.assert_array_equal(swapped, s2 < s1)
    np.testing.assert_allclose(so, np.minimum(s1, s2))
    cue = np.where(swapped[:, None], p1, p2)
    np.testing.assert_allclose(frame_to_world(local, so, po), cue[:, :2], atol=1e-12)
    np.testing.assert_allclose(np.cos(po[:, 2] + theta), np.cos(cue[:, 2]), atol=1e-9)
    np.testing.assert_allclose(np.sin(po[:, 2] + theta), np.sin(cue[:, 2]), atol=1e-9)
    np.testing.assert_allclose(rel * so, np.maximum(s1, s2))


@pytest.mark.parametrize("seed", [5, 6])
def test_wall_frame_preserves_the_line(seed):
    """Points on the world wall map to points on the standardized wall."""
    rng = np.random.default_rng(seed)
    n = 300
    s = rng.uniform(0.01, 0.1, n)
    p = np.column_stack([rng.uniform(-3, 3, (n, 2)), rng.uniform(-7, 7, n)])
    alpha, d_o = rng.uniform(0, np.pi, n), rng.uniform(-3, 3, n)
    a_loc, d_loc = standardize_wall(s, p, alpha, d_o)
    t = rng.uniform(-2, 2, n)
    on_wall = d_o[:, None] * np.column_stack([np.sin(alpha), -np.cos(alpha)]) + t[:, None] * (
        np.column_stack([np.cos(alpha), np.sin(alpha)])
    )
    c, si = np.cos(-p[:, 2]), np.sin(-p[:, 2])
    q = (on_wall - p[:, :2]) / s[:, None]
    q = np.column_stack([c * q[:, 0] - si * q[:, 1], si * q[:, 0] + c * q[:, 1]])
    np.testing.assert_allclose(q[:, 0] * np.sin(a_loc) - q[:, 1] * np.cos(a_loc), d_loc,
                               atol=1e-9)  # fmt: skip
