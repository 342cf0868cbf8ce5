"""Coordination numbers on disk lattices with known answers (4 square, 6 hexagonal)."""

import importlib.util

import numpy as np
import pytest
from reference.disk_resolver import DiskResolver

from mldem import Ellipse
from mldem.analysis import (
    coordination_histogram,
    coordination_numbers,
    detect_contacts,
    mean_coordination,
)
from mldem.errors import InputError

D = 0.05
DISK = [Ellipse(1.0)]


def square_lattice(n, spacing):
    ij = np.array([(i, j) for j in range(n) for i in range(n)], dtype=float)
    return ij * spacing


def hex_lattice(n, spacing):
    pts = [((i + 0.5 * (j % 2)) * spacing, j * spacing * np.sqrt(3) / 2) for j in range(n)
           for i in range(n)]  # fmt: skip
    return np.array(pts)


def interior(pos, spacing):
    """Particles at least one lattice spacing inside the lattice's bounding box."""
    lo, hi = pos.min(axis=0) + 1.01 * spacing, pos.max(axis=0) - 1.01 * spacing
    return np.all((pos >= lo) & (pos <= hi), axis=1)


def neighbours_within(pos, r):
    d = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
    return np.sum(d < r, axis=1) - 1


def counts(pos, expansion=0.0, walls=None, resolver=None):
    n = len(pos)
    found = detect_contacts(
        resolver or DiskResolver(), DISK, np.zeros(n, int), np.full(n, D), pos, np.zeros(n),
        walls, expansion,
    )  # fmt: skip
    return coordination_numbers(found.pairs, n), found


@pytest.mark.parametrize("lattice, z", [(square_lattice, 4), (hex_lattice, 6)])
def test_touching_lattices(lattice, z):
    s = D * (1 - 1e-6)
    pos = lattice(8, s)
    c, found = counts(pos)
    assert np.all(c[interior(pos, s)] == z) and interior(pos, s).sum() >= 16
    assert np.array_equal(c, neighbours_within(pos, 1.001 * s))  # edges and corners too
    # every particle-particle contact is one lattice bond: centres one spacing apart
    d = np.hypot(*(pos[found.pairs[:, 0]] - pos[found.pairs[:, 1]]).T)
    assert np.allclose(d, D * (1 - 1e-6))


@pytest.mark.parametrize("lattice, z", [(square_lattice, 4), (hex_lattice, 6)])
def test_one_percent_expansion_closes_small_gaps_only(lattice, z):
    near = lattice(6, D * 1.005)  # 0.5 % gaps
    far = lattice(6, D * 1.015)  # 1.5 % gaps
    assert counts(near)[0].sum() == 0
    c = counts(near, expansion=0.01)[0]
    assert np.all(c[interior(near, D * 1.005)] == z)
    assert np.array_equal(c, neighbours_within(near, 1.001 * D * 1.005))
    assert counts(far, expansion=0.01)[0].sum() == 0


def test_walls_complete_the_square_lattice():
    n, s = 5, D * (1 - 1e-6)
    pos = square_lattice(n, s) + D / 2
    lo, hi = 0.0 + 1e-7, (n - 1) * s + D - 1e-7  # walls a hair inside the outer disks
    box = np.array([[[lo, lo], [hi, lo]], [[hi, lo], [hi, hi]], [[hi, hi], [lo, hi]],
                    [[lo, hi], [lo, lo]]])  # fmt: skip
    c, found = counts(pos, walls=box)
    assert np.all(c == 4)
    wall_rows = found.pairs[found.pairs[:, 1] < 0]
    assert len(wall_rows) == 4 * n
    assert np.all(coordination_numbers(found.pairs, n * n, include_walls=False)[c == 4] <= 4)


def test_wall_contacts_only_on_the_segment():
    pos = np.array([[0.0, 0.02], [1.0, 0.02]])
    seg = np.array([[[-0.5, 0.0], [0.5, 0.0]]])  # under the first disk only
    found = detect_contacts(DiskResolver(), DISK, [0, 0], [D, D], pos, [0, 0], seg)
    assert found.pairs.tolist() == [[0, -1]]
    assert np.allclose(found.normal, [[0.0, 1.0]])  # toward the particle


def test_counts_histogram_and_mean_from_pairs():
    pairs = np.array([[0, 1], [1, 2], [2, -1], [0, -2]])
    assert coordination_numbers(pairs, 4).tolist() == [2, 2, 2, 0]
    assert coordination_numbers(pairs, 4, include_walls=False).tolist() == [1, 2, 1, 0]
    values, hist = coordination_histogram([2, 2, 2, 0])
    assert values.tolist() == [0, 1, 2] and hist.tolist() == [1, 0, 3]
    assert mean_coordination([2, 2, 2, 0]) == 1.5
    assert mean_coordination([2, 2, 2, 0], exclude_rattlers=True) == 2.0
    with pytest.raises(InputError, match="pairs"):
        coordination_numbers([[0, 5]], 4)


@pytest.mark.skipif(
    importlib.util.find_spec("mldem.geometry._ellipse_kernels") is None,
    reason="ellipse kernels not written yet",
)
def test_geometric_resolver_on_lattices_and_expansion():
    from mldem import GeometricResolver

    geo = GeometricResolver(Ellipse(1.0))
    pos = hex_lattice(6, D * 1.005)
    assert counts(pos, resolver=geo)[0].sum() == 0
    c = counts(pos, expansion=0.01, resolver=geo)[0]
    assert np.array_equal(c, counts(pos, expansion=0.01)[0])
    assert np.all(c[interior(pos, D * 1.005)] == 6)
