"""The normal points toward particle 1 by n.(O1 - O2) > 0, also for deep overlaps where
particle 1's centroid lies beyond the chord I1 I2 (docs/contact-geometry.md, "Sign rule")."""

import numpy as np
import pytest

from mldem import Ellipse, FourierShape, GeometricResolver, Polygon
from mldem.geometry.sampling_region import sample_pair_cases


@pytest.mark.parametrize(
    "shapes",
    [
        (Ellipse(0.5), Ellipse(0.5)),
        (Ellipse(0.3), Polygon.regular(5)),
        (FourierShape.template("grain-1"), Ellipse(0.4)),
    ],
    ids=["ellipse", "ellipse-pentagon", "grain-ellipse"],
)
def test_normal_toward_particle_1_and_swap_antisymmetric(shapes):
    s1, p1, s2, p2 = sample_pair_cases(shapes[0], shapes[1], 20000, np.random.default_rng(3))
    fwd = GeometricResolver(shapes).particle_particle(s1, p1, s2, p2)
    rev = GeometricResolver(shapes[::-1]).particle_particle(s2, p2, s1, p1)
    t = fwd.touching
    np.testing.assert_array_equal(t, rev.touching)
    assert np.all(np.einsum("ij,ij->i", fwd.normal[t], p1[t, :2] - p2[t, :2]) > 0)
    np.testing.assert_allclose(rev.normal[t], -fwd.normal[t], atol=1e-9)
    np.testing.assert_allclose(rev.overlap[t], fwd.overlap[t], rtol=1e-9, atol=1e-12)


def test_deep_overlaps_of_the_training_region_keep_the_rule():
    """NetDEM's sampling region (r_lower from the inscribed circles, mldem.ml.sampling) holds
    pairs whose object centroid lies beyond the chord; the rule and the swap hold there."""
    from mldem.ml.sampling import sample_pp

    e = Ellipse(0.5)
    raw = sample_pp(e, e, 20000, 2.0, np.random.default_rng(3))  # [rel, x, y, theta]
    n = len(raw)
    s1, p1 = np.ones(n), np.zeros((n, 3))
    s2, p2 = raw[:, 0], raw[:, 1:4]
    geo = GeometricResolver(e)
    c, rev = geo.particle_particle(s1, p1, s2, p2), geo.particle_particle(s2, p2, s1, p1)
    t = c.touching
    beyond = np.einsum("ij,ij->i", c.normal[t], -c.point[t]) < 0  # n.(O1 - M) < 0
    assert beyond.sum() >= 20
    assert np.all(np.einsum("ij,ij->i", c.normal[t], -p2[t, :2]) > 0)
    np.testing.assert_allclose(rev.normal[t], -c.normal[t], atol=1e-9)
