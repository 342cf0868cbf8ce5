"""Fabric tensor and rose histograms against closed forms."""

import numpy as np
import pytest
from reference.disk_resolver import DiskResolver

from mldem import Ellipse, Polygon
from mldem.analysis import (
    anisotropy,
    contact_normal_angles,
    detect_contacts,
    fabric_tensor,
    major_axis_angle,
    orientation_angles,
    rose_histogram,
)
from mldem.analysis.fabric import unit_vectors
from mldem.errors import InputError


@pytest.mark.parametrize("k", [3, 4, 7, 60])
def test_evenly_spaced_axial_directions_are_exactly_isotropic(k):
    f = fabric_tensor(unit_vectors(np.arange(k) * np.pi / k + 0.3))
    assert np.allclose(f, 0.5 * np.eye(2), atol=1e-14)
    assert anisotropy(f)[0] == pytest.approx(0.0, abs=1e-13)


def test_random_isotropic_normals_approach_half_identity():
    n = 20000
    f = fabric_tensor(unit_vectors(np.random.default_rng(0).uniform(0, 2 * np.pi, n)))
    # each entry of F - I/2 is a mean of terms with variance 1/8: 5 sigma bound
    assert np.allclose(f, 0.5 * np.eye(2), atol=5 * np.sqrt(1 / 8 / n))
    assert np.trace(f) == pytest.approx(1.0)


@pytest.mark.parametrize("a, theta0", [(0.6, 0.4), (0.9, 2.0)])
def test_anisotropy_of_a_cos2_distribution(a, theta0):
    # density (1 + a cos 2(t - t0)) / pi on [0, pi) has F = I/2 + a/4 [[c, s], [s, -c]]
    rng = np.random.default_rng(1)
    t = rng.uniform(0, np.pi, 200000)
    keep = rng.uniform(0, 1 + a, len(t)) < 1 + a * np.cos(2 * (t - theta0))
    f = fabric_tensor(unit_vectors(t[keep]))
    a_est, th_est = anisotropy(f)
    c, s = np.cos(2 * theta0), np.sin(2 * theta0)
    assert np.allclose(f, 0.5 * np.eye(2) + a / 4 * np.array([[c, s], [s, -c]]), atol=0.005)
    assert a_est == pytest.approx(a, abs=0.02)
    assert th_est == pytest.approx(np.mod(theta0, np.pi), abs=0.02)


def test_lattice_contact_fabrics():
    d = 0.05
    disk = [Ellipse(1.0)]
    # a single row of touching disks: every normal along x, F = diag(1, 0), a = 2
    row = np.column_stack([np.arange(10) * d * 0.999, np.zeros(10)])
    found = detect_contacts(DiskResolver(), disk, np.zeros(10, int), np.full(10, d), row,
                            np.zeros(10))  # fmt: skip
    f = fabric_tensor(found.normal)
    assert np.allclose(f, [[1, 0], [0, 0]], atol=1e-12)
    assert anisotropy(f) == pytest.approx((2.0, 0.0))
    # a chain at 30 deg: F = [[c^2, cs], [cs, s^2]]
    th = np.radians(30)
    chain = row @ np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
    found = detect_contacts(DiskResolver(), disk, np.zeros(10, int), np.full(10, d), chain,
                            np.zeros(10))  # fmt: skip
    c, s = np.cos(th), np.sin(th)
    assert np.allclose(fabric_tensor(found.normal), [[c * c, c * s], [c * s, s * s]])
    assert np.allclose(contact_normal_angles(found.normal, found.pairs), th)
    # square lattice: bonds along x and y equally, F = I/2 exactly
    sq = np.array([(i, j) for i in range(6) for j in range(6)]) * d * 0.999
    found = detect_contacts(DiskResolver(), disk, np.zeros(36, int), np.full(36, d), sq,
                            np.zeros(36))  # fmt: skip
    assert len(found.pairs) == 2 * 6 * 5
    assert np.allclose(fabric_tensor(found.normal), 0.5 * np.eye(2), atol=1e-12)


def test_force_weighted_fabric():
    dirs = np.array([[1.0, 0.0], [0.0, 2.0]])  # normalised inside
    assert np.allclose(fabric_tensor(dirs, weights=[3.0, 1.0]), [[0.75, 0], [0, 0.25]])
    with pytest.raises(InputError, match="weights"):
        fabric_tensor(dirs, weights=[-1.0, 1.0])
    with pytest.raises(InputError, match="at least one"):
        fabric_tensor(np.zeros((0, 2)))


def test_rose_histogram_folds_and_mirrors():
    theta = np.radians([5.0, 185.0, -175.0, 95.0, 99.0])
    rose = rose_histogram(theta, bins=18)
    assert rose.counts[0] == 3 and rose.counts[9] == 2  # 5 deg bin; 90-100 deg bin
    assert np.array_equal(rose.counts[:18], rose.counts[18:])
    assert rose.fraction[:18].sum() == pytest.approx(1.0)
    assert rose.edges[0] == 0 and rose.edges[-1] == pytest.approx(2 * np.pi)


def test_major_axis_of_templates():
    assert major_axis_angle(Ellipse(0.5)) == pytest.approx(0.0, abs=1e-9)
    assert major_axis_angle(Ellipse(1.0)) == 0.0
    th = np.radians(30)
    rot = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
    rect = np.array([[-2, -1], [2, -1], [2, 1], [-2, 1]], dtype=float) @ rot
    assert major_axis_angle(Polygon(rect)) == pytest.approx(th, abs=1e-9)
    shapes = [Ellipse(0.5), Polygon(rect)]
    got = orientation_angles(shapes, [0, 1, 0], [np.pi + 0.1, 0.2, -0.1])
    assert np.allclose(got, [0.1, th + 0.2, np.pi - 0.1])
