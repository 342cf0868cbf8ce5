"""Standardized frame (Fig. 6): round trips and features computed in the frame."""

import numpy as np
import pytest

from mldem import Ellipse, GeometricResolver
from mldem.geometry.frame import (
    pair_from_standard,
    pair_to_world,
    to_standard_pair,
    to_standard_wall,
    wall_from_standard,
    wall_to_world,
)
from tests.reference.cases import sample_pairs, sample_walls

E1, E2 = Ellipse(0.5), Ellipse(0.3)


def angle_diff(a, b):
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b)))))


def test_pair_round_trip_and_ranges():
    s1, p1, s2, p2 = sample_pairs(E1, E2, 500, np.random.default_rng(1))
    rel, cue, swapped, frame = to_standard_pair(s1, p1, s2, p2)
    assert np.array_equal(swapped, s2 < s1) and 0 < swapped.sum() < 500
    assert np.all((rel >= 1.0) & (rel <= 2.0))
    assert np.all((cue[:, 2] >= 0.0) & (cue[:, 2] < 2 * np.pi))
    # the cue's distance in the frame is the world distance over the smaller size
    dist = np.hypot(*(p2[:, :2] - p1[:, :2]).T)
    assert np.allclose(np.hypot(*cue[:, :2].T), dist / np.minimum(s1, s2))
    b1, q1, b2, q2 = pair_from_standard(rel, cue, frame)
    assert np.allclose(b1, s1) and np.allclose(b2, s2)
    assert np.allclose(q1[:, :2], p1[:, :2], atol=1e-12)
    assert np.allclose(q2[:, :2], p2[:, :2], atol=1e-12)
    assert np.all(angle_diff(q1[:, 2], p1[:, 2]) < 1e-12)
    assert np.all(angle_diff(q2[:, 2], p2[:, 2]) < 1e-12)


def test_pair_features_in_frame_equal_world_features():
    s1, p1, s2, p2 = sample_pairs(E1, E2, 600, np.random.default_rng(2))
    world = GeometricResolver((E1, E2)).particle_particle(s1, p1, s2, p2)
    rel, cue, swapped, frame = to_standard_pair(s1, p1, s2, p2)
    n = len(rel)
    point, normal, overlap = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n)
    touching = np.zeros(n, dtype=bool)
    unit = np.ones(n)
    origin = np.zeros((n, 3))
    for mask, shapes in ((~swapped, (E1, E2)), (swapped, (E2, E1))):
        std = GeometricResolver(shapes).particle_particle(
            unit[mask], origin[mask], rel[mask], cue[mask]
        )
        touching[mask] = std.touching
        point[mask], normal[mask], overlap[mask] = std.point, std.normal, std.overlap
    assert np.array_equal(touching, world.touching) and touching.sum() > 100
    wp, wn, wo = pair_to_world(frame, point, normal, overlap)
    t = touching
    assert np.allclose(wo[t], world.overlap[t], atol=1e-10)
    assert np.allclose(wp[t], world.point[t], atol=1e-10)
    assert np.allclose(wn[t], world.normal[t], atol=1e-10)
    # normals still point toward world particle 1
    assert np.all(np.einsum("ij,ij->i", wn[t], p1[t, :2] - wp[t]) > 0)


def test_wall_round_trip_and_features():
    size, pose, alpha, d_o = sample_walls(E1, 600, np.random.default_rng(3))
    alpha_rel, d_rel, frame = to_standard_wall(size, pose, alpha, d_o)
    assert np.all((alpha_rel >= 0) & (alpha_rel < np.pi))
    b, q, a2, d2 = wall_from_standard(alpha_rel, d_rel, frame)
    assert np.allclose(b, size) and np.allclose(q, pose)
    assert np.allclose(a2, alpha, atol=1e-12)
    assert np.allclose(d2, d_o, atol=1e-12)
    # |d_rel| is the centroid-to-wall distance over the size
    w = np.column_stack([np.sin(alpha), -np.cos(alpha)])
    dist = np.abs(np.einsum("ij,ij->i", pose[:, :2], w) - d_o)
    assert np.allclose(np.abs(d_rel), dist / size)
    geo = GeometricResolver(E1)
    world = geo.particle_wall(size, pose, alpha, d_o)
    n = len(size)
    std = geo.particle_wall(np.ones(n), np.zeros((n, 3)), alpha_rel, d_rel)
    assert np.array_equal(std.touching, world.touching) and world.touching.sum() > 100
    wp, wn, wo = wall_to_world(frame, std.point, std.normal, std.overlap)
    t = world.touching
    assert np.allclose(wo[t], world.overlap[t], atol=1e-10)
    assert np.allclose(wp[t], world.point[t], atol=1e-10)
    assert np.allclose(wn[t], world.normal[t], atol=1e-10)


@pytest.mark.parametrize("alpha", [0.1, 2.9])
def test_wall_line_maps_to_the_same_points(alpha):
    """Points of the world wall, mapped into the frame, satisfy the standard-frame line."""
    size, pose = np.array([1.7]), np.array([[0.4, -0.3, 2.2]])
    d_o = 0.25
    alpha_rel, d_rel, _ = to_standard_wall(size, pose, alpha, d_o)
    u = np.array([np.cos(alpha), np.sin(alpha)])  # along the wall
    foot = d_o * np.array([np.sin(alpha), -np.cos(alpha)])
    for s in (-2.0, 0.0, 3.0):
        p = foot + s * u
        c, sn = np.cos(-pose[0, 2]), np.sin(-pose[0, 2])
        q = np.array([[c, -sn], [sn, c]]) @ (p - pose[0, :2]) / size[0]
        value = q[0] * np.sin(alpha_rel[0]) - q[1] * np.cos(alpha_rel[0]) - d_rel[0]
        assert abs(value) < 1e-12
