"""Coincident and contained particles (issue 14): every shape pair gets the defined contact
of docs/contact-geometry.md ("Coincident centroids and containment"), never "apart", a
crash or NaN.

Rule checked: coincident centroids -> n = (1, 0); one particle inside the other ->
n = unit(O1 - O2); overlap = h2(n) + h1(-n) about the centroids (support functions),
the depth particle 1 must move along n to clear particle 2; n.M = the mean of the two
support values. References: support functions of 4096-vertex outlines
(tests/reference/shapely_reference.py, independent of the kernels), the closed-form
ellipse support, and the shapely containment reference.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the reference helpers
from reference.shapely_reference import reference_pair, world_boundary  # noqa: E402

from mldem import GeometricResolver, LinearSpring, Simulation  # noqa: E402
from mldem.shapes import Ellipse, FourierShape, Polygon  # noqa: E402

ELLIPSE = Ellipse(0.5)
PENTAGON = Polygon.regular(5)
GRAIN = FourierShape.template("grain-1")
PAIRS = {
    "ellipse-ellipse": (ELLIPSE, ELLIPSE),
    "ellipse-polygon": (ELLIPSE, PENTAGON),
    "ellipse-fourier": (ELLIPSE, GRAIN),
    "polygon-polygon": (PENTAGON, PENTAGON),
    "polygon-fourier": (PENTAGON, GRAIN),
    "fourier-fourier": (GRAIN, GRAIN),
}
N_REF = 4096
TOL = 2e-6  # of the size: the reference outline's sampling error of a support value


def support(shape, size, pose, d) -> float:
    """h(d) = max over the reference outline of (p - O).d (m), d a unit vector."""
    pts = world_boundary(shape, size, np.asarray(pose, dtype=float), N_REF)
    return float(np.max((pts - np.asarray(pose[:2])) @ np.asarray(d)))


def expected(shape1, size1, pose1, shape2, size2, pose2, n):
    """(overlap, n.M) of the containment rule along n."""
    h2 = support(shape2, size2, pose2, n)
    h1 = support(shape1, size1, pose1, -np.asarray(n))
    o1, o2 = np.asarray(pose1[:2]) @ n, np.asarray(pose2[:2]) @ n
    top2, low1 = o2 + h2, o1 - h1
    return top2 - low1, 0.5 * (top2 + low1)


def check_row(c, n_exp, ov_exp, nm_exp, scale):
    assert c is not None, "reported apart"
    assert np.all(np.isfinite(c.point)) and np.all(np.isfinite(c.normal))
    assert math.isfinite(c.overlap) and c.overlap > 0.0
    assert np.hypot(*c.normal) == pytest.approx(1.0, abs=1e-14)
    assert np.allclose(c.normal, n_exp, atol=1e-12)
    assert c.overlap == pytest.approx(ov_exp, abs=TOL * scale)
    assert c.point @ c.normal == pytest.approx(nm_exp, abs=TOL * scale)


@pytest.mark.parametrize("kind", PAIRS)
def test_identical_pose_and_size(kind):
    s1, s2 = PAIRS[kind]
    pose = (0.3, -0.2, 0.7)
    c = GeometricResolver((s1, s2)).particle_particle(1.3, pose, 1.3, pose)
    ov, nm = expected(s1, 1.3, pose, s2, 1.3, pose, (1.0, 0.0))
    check_row(c, (1.0, 0.0), ov, nm, 1.3)


@pytest.mark.parametrize("kind", PAIRS)
def test_concentric_other_angle_and_size(kind):
    s1, s2 = PAIRS[kind]
    p1, p2 = (2.0, 1.0, 0.3), (2.0, 1.0, 2.1)
    c = GeometricResolver((s1, s2)).particle_particle(0.8, p1, 1.1, p2)
    ov, nm = expected(s1, 0.8, p1, s2, 1.1, p2, (1.0, 0.0))
    check_row(c, (1.0, 0.0), ov, nm, 1.1)


def test_identical_ellipses_closed_form():
    a, b = 0.5 * 1.3 / math.sqrt(0.5), 0.5 * 1.3 * math.sqrt(0.5)  # b / a = 0.5, a b = (1.3 / 2)^2
    t = 0.7
    h = math.hypot(a * math.cos(t), b * math.sin(t))  # h((1, 0)) of the rotated ellipse
    c = GeometricResolver(ELLIPSE).particle_particle(1.3, (0.3, -0.2, t), 1.3, (0.3, -0.2, t))
    assert c.overlap == pytest.approx(2.0 * h, rel=1e-13)
    assert np.allclose(c.point, (0.3, -0.2), atol=1e-14)  # the two support points cancel


@pytest.mark.parametrize("kind", PAIRS)
@pytest.mark.parametrize("small_first", [True, False], ids=["small-in-large", "large-around"])
def test_contained_matches_shapely_reference(kind, small_first):
    s_small, s_large = PAIRS[kind]
    small = (0.2, (0.55, 0.23, 1.0))
    large = (1.0, (0.5, 0.2, 0.4))
    first, second = ((s_small, small), (s_large, large))
    if not small_first:
        first, second = second, first
    (sh1, (z1, p1)), (sh2, (z2, p2)) = first, second
    c = GeometricResolver((sh1, sh2)).particle_particle(z1, p1, z2, p2)
    ref = reference_pair(sh1, z1, p1, sh2, z2, p2, n_vertices=N_REF)
    assert ref is not None and ref["n_intersections"] == 0  # a containment case
    n = np.subtract(p1[:2], p2[:2])
    n /= np.hypot(*n)
    ov, nm = expected(sh1, z1, p1, sh2, z2, p2, n)
    check_row(c, n, ov, nm, 1.0)
    assert c.overlap == pytest.approx(ref["overlap"], abs=TOL)


@pytest.mark.parametrize("shape", [ELLIPSE, PENTAGON, GRAIN], ids=["ellipse", "polygon", "fourier"])
def test_centroid_on_wall_line(shape):
    """Centroid exactly on the wall: the + side (n = +w), overlap = h(-w)."""
    alpha = 0.4
    w = np.array([math.sin(alpha), -math.cos(alpha)])
    pose = (0.7 * math.cos(alpha), 0.7 * math.sin(alpha), 0.9)  # on x sin a - y cos a = 0
    c = GeometricResolver(shape).particle_wall(1.0, pose, alpha, 0.0)
    assert c is not None
    assert np.allclose(c.normal, w, atol=1e-12)
    assert c.overlap == pytest.approx(support(shape, 1.0, pose, -w), abs=TOL)


def test_nearly_coincident_grains_stay_finite():
    """Offsets of a few ulps: the walk sees gauge values of exactly zero (was a
    ZeroDivisionError); any defined contact is fine, but finite and touching."""
    r = GeometricResolver(GRAIN)
    for eps in (0.0, 1e-16, 3e-16, 1e-15):
        c = r.particle_particle(1.0, (0.3, 0.2, 0.4), 1.0, (0.3 + eps, 0.2, 0.4))
        assert c is not None and math.isfinite(c.overlap) and c.overlap > 0.0
        assert np.all(np.isfinite(c.normal)) and np.hypot(*c.normal) == pytest.approx(1.0)


@pytest.mark.parametrize("shape", [ELLIPSE, PENTAGON, GRAIN], ids=["ellipse", "polygon", "fourier"])
def test_coincident_particles_are_pushed_apart(shape):
    """Two identical particles at one pose, no gravity: the contact force kn x overlap
    pushes particle 0 along +x and particle 1 along -x (the rule's normal); a short run
    separates them."""
    size = 0.05
    sim = Simulation(
        GeometricResolver(shape), dt=2e-5, gravity=(0.0, 0.0), contact=LinearSpring(1e6, 0.0)
    )
    sim.add_particles(shape, size, [(0.1, 0.1), (0.1, 0.1)], angles=0.3)
    sim.run(0.0)  # forces at the start: the coincident contact along n = (1, 0)
    ov, _ = expected(shape, size, (0.1, 0.1, 0.3), shape, size, (0.1, 0.1, 0.3), (1.0, 0.0))
    f = sim.state.force
    assert f[0, 0] == pytest.approx(1e6 * ov, rel=1e-4) and f[1, 0] == -f[0, 0]
    assert f[0, 1] == 0.0 and f[1, 1] == 0.0
    sim.run(0.01)
    st = sim.state
    assert st.pos[0, 0] - st.pos[1, 0] > 0.5 * size
    pose = np.column_stack([st.pos, st.angle])
    assert GeometricResolver(shape).particle_particle(size, pose[0], size, pose[1]) is None
