"""Network input encodings and scalers of NetDEM (the frame itself is tested with geometry)."""

import numpy as np

from mldem import Ellipse, GeometricResolver
from mldem.ml import features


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
