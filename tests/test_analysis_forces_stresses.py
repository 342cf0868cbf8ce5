"""Force vectors, histograms, chains and wall / Love stresses on hand-built cases."""

import numpy as np
import pytest
from reference.disk_resolver import DiskResolver

from mldem import Ellipse
from mldem.analysis import (
    contact_force_vectors,
    detect_contacts,
    force_chains,
    force_histogram,
    love_stress,
    wall_orientation,
    wall_stress,
)
from mldem.errors import InputError


def test_force_vectors_follow_the_tangent_convention():
    f = contact_force_vectors([[1.0, 0.0], [0.0, 1.0]], [2.0, 3.0], [1.0, -1.0])
    # tangent = normal rotated anticlockwise: (1,0) -> (0,1), (0,1) -> (-1,0)
    assert np.allclose(f, [[2.0, 1.0], [1.0, 3.0]])


def test_force_histogram_counts_known_forces():
    forces = np.array([1.0, 2.0, 2.0, 3.0, 3.0, 3.0, -3.0])  # magnitude is counted
    edges, counts = force_histogram(forces, bins=3, range=(0.5, 3.5))
    assert np.allclose(edges, [0.5, 1.5, 2.5, 3.5])
    assert counts.tolist() == [1, 2, 4]
    sample = np.random.default_rng(0).exponential(2.0, 5000)
    edges, dens = force_histogram(sample, bins=40, density=True)
    assert np.sum(np.diff(edges) * dens) == pytest.approx(1.0)
    assert edges[0] == sample.min() and edges[-1] == sample.max()
    with pytest.raises(InputError, match="finite"):
        force_histogram([1.0, np.nan])


def test_force_chains_segments_and_threshold():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    pairs = np.array([[0, 1], [1, 2], [2, -1]])
    point = np.array([[0.5, 0.0], [1.0, 0.5], [1.0, 1.4]])
    chains = force_chains(pairs, pos, point, [5.0, 1.0, 3.0], threshold=2.0)
    assert chains.pairs.tolist() == [[0, 1], [2, -1]]
    assert np.allclose(chains.segments[0], [[0, 0], [1, 0]])  # centroid to centroid
    assert np.allclose(chains.segments[1], [[1, 1], [1, 1.4]])  # centroid to wall point
    assert np.allclose(chains.force, [5.0, 3.0])
    total = force_chains(pairs, pos, point, [3.0, 0.0, 0.0], [4.0, 0, 0], measure="total")
    assert np.allclose(total.force, [5.0])
    assert len(force_chains(pairs, pos, point, [5.0, 1.0, 3.0], include_walls=False).pairs) == 2


def test_wall_stress_is_force_over_length_and_frame_independent():
    seg = np.array([[[0.0, 0.0], [2.0, 0.0]], [[3.0, 0.0], [3.0, 4.0]]])
    force = np.array([[0.5, -3.0], [8.0, 2.0]])
    sigma, tau = wall_stress(force, seg)
    assert np.allclose(sigma, [3.0 / 2.0, 8.0 / 4.0])
    assert np.allclose(tau, [0.5 / 2.0, 2.0 / 4.0])
    assert wall_orientation(seg) == ["horizontal", "vertical"]
    th = 0.7
    rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    s2, t2 = wall_stress(force @ rot.T, seg @ rot.T)
    assert np.allclose(s2, sigma) and np.allclose(t2, tau)
    assert wall_orientation(seg @ rot.T) == ["inclined", "inclined"]
    # history shape (T, W) and removed walls
    segs = np.stack([seg, np.full_like(seg, np.nan)])
    s3, _ = wall_stress(np.stack([force, np.zeros_like(force)]), segs)
    assert s3.shape == (2, 2) and np.all(np.isnan(s3[1]))


def test_love_stress_equals_wall_stress_for_a_compressed_lattice():
    # n x n square lattice of disks, every contact (walls included) with overlap delta:
    # each disk is in equilibrium, so the average stress equals the wall stress
    n, d, delta, kn = 6, 0.05, 1e-4, 1e7
    s = d - delta
    pos = np.array([(i, j) for j in range(n) for i in range(n)]) * s + (d / 2 - delta)
    side = (n - 1) * s + 2 * (d / 2 - delta)
    c = [(0, 0), (side, 0), (side, side), (0, side)]
    walls = np.array([[c[k], c[(k + 1) % 4]] for k in range(4)])
    found = detect_contacts(DiskResolver(), [Ellipse(1.0)], np.zeros(n * n, int),
                            np.full(n * n, d), pos, np.zeros(n * n), walls)  # fmt: skip
    assert np.allclose(found.overlap, delta, rtol=1e-6)
    force = contact_force_vectors(found.normal, kn * found.overlap, np.zeros(len(found.pairs)))
    sigma = love_stress(found.pairs, found.point, force, pos, side * side)
    # wall force = minus the sum of the forces on the particles touching each wall
    wall_force = np.array([-force[found.pairs[:, 1] == -1 - w].sum(axis=0) for w in range(4)])
    wall_sigma, wall_tau = wall_stress(wall_force, walls)
    assert np.allclose(wall_sigma, n * kn * delta / side)
    assert np.allclose(wall_tau, 0.0, atol=1e-9)
    # equilibrium: sigma = (1/A) sum over wall contacts of f (x_i - x_c); the wall contact
    # point M lies delta/2 beyond the wall, so the lever arm spans side + delta, not side
    expected = wall_sigma * (side + delta) / side
    assert np.allclose(sigma, np.diag([expected[1], expected[0]]), rtol=1e-9, atol=1e-6)
    assert sigma[0, 0] > 0  # compression positive
    with pytest.raises(InputError, match="area"):
        love_stress(found.pairs, found.point, force, pos, 0.0)
