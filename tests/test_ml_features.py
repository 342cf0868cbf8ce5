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


def _cue_path(shape, rel, phi, theta, n=2001):
    """Cue poses (n, 3) moved outward along polar angle phi from r_lower to r_upper."""
    from mldem.ml.sampling import pp_radius_bounds

    lo, hi = pp_radius_bounds(shape, shape, rel)
    r = np.linspace(lo, hi, n)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), np.full(n, theta)])


def test_pp_normal_training_targets_are_continuous_across_the_chord_flip():
    """The labels' n.(O1 - M) > 0 rule flips n inside the sampling region; the targets the
    normal nets train on (centroid side) must not jump, and the rule must be recoverable.

    The shipped ellipse-0.5 normal nets were trained on the raw labels and could not fit
    this jump (validation error stuck ~50x above the training error)."""
    shape = Ellipse(0.5)
    geo = GeometricResolver(shape)
    cue = _cue_path(shape, 1.9, 0.5, 0.5)
    b = geo.particle_particle(1.0, np.zeros(3), 1.9, cue)
    t = b.touching
    assert t.sum() > 1000
    point, normal, c = b.point[t], b.normal[t], cue[t, :2]
    raw = np.column_stack([np.full(len(c), 1.9), cue[t]])
    labels = np.column_stack([point, b.overlap[t], normal])
    target = features.pp_training_targets(raw, labels)[:, 3:5]  # what train_model fits
    step = np.linalg.norm(np.diff(cue[t, :2], axis=0), axis=1).max()
    # smooth targets: a change of at most ~25 x the step (measured ~2 x along this path)
    assert np.abs(np.diff(target, axis=0)).max() < 25 * step
    np.testing.assert_allclose(np.einsum("ij,ij->i", target, -c) > 0, True)
    rule = features.pp_normal_sign_rule(c, point, normal)
    if rule == "chord":  # the path does cross the flip: the raw labels jump by ~2
        assert np.abs(np.diff(normal, axis=0)).max() > 1.0
        np.testing.assert_array_equal(features.pp_normal_chord_rule(point, target), normal)
    else:
        np.testing.assert_array_equal(target, normal)


def test_sampled_labels_follow_the_centroid_rule():
    """The geometry orients n by n.(O1 - O2) > 0 (docs/contact-geometry.md), so sampled
    labels have no sign flips, the rule is recovered as 'centroid', and the nets'
    centroid-side target equals the label."""
    from mldem.ml.sampling import label_pp, sample_pp

    shape = Ellipse(0.5)
    raw = sample_pp(shape, shape, 6000, 2.0, np.random.default_rng(4))
    status, tg = label_pp(GeometricResolver(shape), raw)
    c, point, normal = raw[status, 1:3], tg[status, 0:2], tg[status, 3:5]
    assert features.pp_normal_sign_rule(c, point, normal) == "centroid"
    assert (np.einsum("ij,ij->i", normal, c) < 0).all()  # c = O2 - O1 in the object frame
    np.testing.assert_array_equal(features.pp_normal_centroid_side(c, normal), normal)


def test_pp_normal_sign_rule_refuses_inconsistent_labels():
    import pytest

    from mldem.errors import InputError

    c = np.array([[1.0, 0.0], [1.0, 0.0]])
    point = np.array([[0.5, 0.0], [0.5, 0.0]])
    normal = np.array([[1.0, 0.0], [-1.0, 0.0]])
    with pytest.raises(InputError, match="normal labels"):
        features.pp_normal_sign_rule(c, point, normal)
    assert features.pp_normal_sign_rule(c[1:], point[1:], normal[1:]) == "centroid"
