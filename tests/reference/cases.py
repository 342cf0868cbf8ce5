"""Random world-coordinate contact cases from the paper's sampling region (Section 3.3).

Thin wrappers of mldem.geometry.sampling_region (which needs no shapely, so the
benchmarks use the same logic). About half of the cases touch.
"""

from __future__ import annotations

import numpy as np

from mldem.geometry.sampling_region import sample_pair_cases, sample_wall_cases


def sample_pairs(shape1, shape2, n: int, rng: np.random.Generator, size_ratio=(1.0, 2.0)):
    """(size1 (n,), pose1 (n,3), size2 (n,), pose2 (n,3)); smaller size uniform in [0.5, 2]."""
    return sample_pair_cases(shape1, shape2, n, rng, size_ratio=tuple(size_ratio))


def sample_walls(shape, n: int, rng: np.random.Generator):
    """(size (n,), pose (n,3), alpha (n,), d_o (n,)) for walls x sin(a) - y cos(a) - d_o = 0."""
    return sample_wall_cases(shape, n, rng)


def random_walk(cases, steps: int, scale: float, rng: np.random.Generator):
    """The poses (pose1, pose2) of ``steps`` calls on ``cases`` (sample_pairs' tuple): each
    call moves both particles of every pair by a random displacement of about ``scale`` of
    the smaller size and a rotation of about ``scale`` rad (arrays reused between calls)."""
    size1, pose1, size2, pose2 = cases
    small = np.minimum(size1, size2)[:, None]
    p1, p2 = pose1.copy(), pose2.copy()
    for _ in range(steps):
        yield p1, p2
        for p in (p1, p2):
            p[:, :2] += rng.normal(0.0, scale, (len(p), 2)) * small
            p[:, 2] += rng.normal(0.0, scale, len(p))
