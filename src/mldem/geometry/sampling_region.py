"""Candidate contact configurations from the paper's sampling region (Section 3.3).

Pairs: the cue's rotation and the polar angle of its centroid about the object
are uniform in [0, 2 pi); the centroid distance is uniform in [r_lower,
r_upper], r_upper = sum of the (scaled) bounding radii and r_lower = the
distance at which both particles, scaled to 90 %, first touch along that polar
direction. Walls: alpha uniform in [0, pi), the particle on a random side,
centroid-to-wall distance uniform in [d_lower, d_upper] (90 %-scaled particle
touches; bounding radius).

r_lower and d_lower come from tabulated support functions: exact for convex
templates (up to the table resolution, ~1e-5 relative); for non-convex grains
they are the values of the convex hulls (touching may start slightly closer).
Needs numpy only (no shapely), so benchmarks can use it.
"""

from __future__ import annotations

import numpy as np

from ..shapes import Shape

_TABLE_SIZE = 2048


def support_table(shape: Shape, m: int = _TABLE_SIZE) -> np.ndarray:
    """Support function h(phi) of the template at phi = 2 pi k / m, k = 0..m-1 (unit size)."""
    phi = 2.0 * np.pi * np.arange(m) / m
    h, _ = shape.support(np.column_stack([np.cos(phi), np.sin(phi)]))
    return np.asarray(h, dtype=float)


def _support(table: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Periodic linear interpolation of a support table at body-frame angles ``phi`` (rad)."""
    m = len(table)
    x = np.mod(phi, 2.0 * np.pi) * (m / (2.0 * np.pi))
    k = np.floor(x).astype(np.int64) % m
    f = x - np.floor(x)
    return table[k] * (1.0 - f) + table[(k + 1) % m] * f


def touch_distance(table1, size1, angle1, table2, size2, angle2, polar) -> np.ndarray:
    """Centroid distance (n,) at which particle 2, along polar angle ``polar``, first touches 1.

    Radial function of the Minkowski sum K1 + (-K2) of the convex hulls:
    rho(u) = min over v (v.u > 0) of (h1(v) + h2(-v)) / (v.u), minimized on a
    coarse then a fine grid of v. Inputs are (n,) arrays; tables from support_table.
    """
    polar = np.asarray(polar, dtype=float)[:, None]

    def objective(psi):
        h = size1[:, None] * _support(table1, psi - angle1[:, None])
        h += size2[:, None] * _support(table2, psi + np.pi - angle2[:, None])
        return h / np.cos(psi - polar)

    coarse = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 26)[1:-1]
    val = objective(polar + coarse[None, :])
    best = coarse[np.argmin(val, axis=1)][:, None]
    step = coarse[1] - coarse[0]
    fine = np.linspace(-step, step, 25)[None, :]
    psi = np.clip(best + fine, -0.5 * np.pi + 1e-9, 0.5 * np.pi - 1e-9)
    return np.min(objective(polar + psi), axis=1)


def sample_pair_cases(
    shape1: Shape,
    shape2: Shape,
    n: int,
    rng: np.random.Generator,
    size_ratio: tuple[float, float] = (1.0, 2.0),
    size_range: tuple[float, float] = (0.5, 2.0),
    position_range: float = 5.0,
    lower_scale: float = 0.9,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``n`` world-coordinate candidate pairs: (size1 (n,), pose1 (n,3), size2 (n,), pose2 (n,3)).

    The smaller size is uniform in ``size_range``, the other is it times r, r
    uniform in ``size_ratio``; which particle is the larger is random. Particle 1
    (the object) has a uniform random position in [-position_range,
    position_range]^2 and rotation in [0, 2 pi); particle 2 (the cue) is placed
    about it as in Section 3.3.
    """
    small = rng.uniform(*size_range, n)
    large = small * rng.uniform(*size_ratio, n)
    first_small = rng.random(n) < 0.5
    size1 = np.where(first_small, small, large)
    size2 = np.where(first_small, large, small)
    angle1 = rng.uniform(0.0, 2.0 * np.pi, n)
    angle2 = rng.uniform(0.0, 2.0 * np.pi, n)
    polar = rng.uniform(0.0, 2.0 * np.pi, n)
    centre1 = rng.uniform(-position_range, position_range, (n, 2))
    t1, t2 = support_table(shape1), support_table(shape2)
    r_lower = touch_distance(
        t1, lower_scale * size1, angle1, t2, lower_scale * size2, angle2, polar
    )
    r_upper = size1 * shape1.bounding_radius + size2 * shape2.bounding_radius
    dist = rng.uniform(r_lower, r_upper)
    centre2 = centre1 + dist[:, None] * np.column_stack([np.cos(polar), np.sin(polar)])
    pose1 = np.column_stack([centre1, angle1])
    pose2 = np.column_stack([centre2, angle2])
    return size1, pose1, size2, pose2


def sample_wall_cases(
    shape: Shape,
    n: int,
    rng: np.random.Generator,
    size_range: tuple[float, float] = (0.5, 2.0),
    position_range: float = 5.0,
    lower_scale: float = 0.9,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``n`` candidate particle-wall cases: (size (n,), pose (n,3), alpha (n,), d_o (n,)).

    The wall is x sin(alpha) - y cos(alpha) - d_o = 0; the particle's centroid is
    at signed distance s * d from it, s = +-1 random, d uniform in [d_lower, d_upper].
    """
    size = rng.uniform(*size_range, n)
    angle = rng.uniform(0.0, 2.0 * np.pi, n)
    centre = rng.uniform(-position_range, position_range, (n, 2))
    alpha = rng.uniform(0.0, np.pi, n)
    side = np.where(rng.random(n) < 0.5, 1.0, -1.0)
    # the wall lies in direction -side * w from the particle, w = (sin a, -cos a)
    toward_wall = np.arctan2(side * np.cos(alpha), -side * np.sin(alpha))
    d_lower = lower_scale * size * _support(support_table(shape), toward_wall - angle)
    d_upper = size * shape.bounding_radius
    dist = rng.uniform(d_lower, d_upper)
    w_dot_c = centre[:, 0] * np.sin(alpha) - centre[:, 1] * np.cos(alpha)
    d_o = w_dot_c - side * dist
    return size, np.column_stack([centre, angle]), alpha, d_o
