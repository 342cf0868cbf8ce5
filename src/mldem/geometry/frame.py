"""The standardized frame of the paper's Fig. 6 (Section 3.2), vectorized over n cases.

The object particle (ours: the SMALLER of a pair; particle 1 on ties) is moved
to the origin with zero rotation and unit size; the cue is then described by
its relative size in [1, r_max], its centroid (x, y) and its rotation relative
to the object, in [0, 2 pi). A wall x sin(alpha) - y cos(alpha) - d_o = 0 is
described in the particle's frame by (alpha_rel in [0, pi), d_rel).

Features computed in the standard frame (with the object as particle 1) map
back to world coordinates with ``pair_to_world`` / ``wall_to_world``; when the
object was particle 2 of the world pair (``swapped``) the normal is flipped so
that it again points toward world particle 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class StandardFrame:
    """Placement of the object particle: origin (n, 2) world centroid, angle (n,) rad,
    scale (n,) size (equivalent diameter), swapped (n,) True where world particle 2
    is the object."""

    origin: np.ndarray
    angle: np.ndarray
    scale: np.ndarray
    swapped: np.ndarray

    def __len__(self) -> int:
        return len(self.scale)


def _rotate(v: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotate 2-vectors v (n, 2) anticlockwise by angle (n,) rad."""
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]])


def _pairs(size, pose) -> tuple[np.ndarray, np.ndarray]:
    return np.atleast_1d(np.asarray(size, dtype=float)), np.atleast_2d(np.asarray(pose, float))


def to_standard_pair(size1, pose1, size2, pose2):
    """World pair -> (rel_size (n,), cue_pose (n, 3), swapped (n,) bool, frame)."""
    s1, p1 = _pairs(size1, pose1)
    s2, p2 = _pairs(size2, pose2)
    swapped = s2 < s1
    obj_s = np.where(swapped, s2, s1)
    cue_s = np.where(swapped, s1, s2)
    obj_p = np.where(swapped[:, None], p2, p1)
    cue_p = np.where(swapped[:, None], p1, p2)
    frame = StandardFrame(obj_p[:, :2].copy(), obj_p[:, 2].copy(), obj_s, swapped)
    xy = _rotate(cue_p[:, :2] - obj_p[:, :2], -obj_p[:, 2]) / obj_s[:, None]
    rel_angle = np.mod(cue_p[:, 2] - obj_p[:, 2], TWO_PI)
    return cue_s / obj_s, np.column_stack([xy, rel_angle]), swapped, frame


def pair_from_standard(rel_size, cue_pose, frame: StandardFrame):
    """Inverse of to_standard_pair: (size1, pose1 (n, 3), size2, pose2 (n, 3)) in the world."""
    cue_pose = np.atleast_2d(np.asarray(cue_pose, dtype=float))
    obj_pose = np.column_stack([frame.origin, frame.angle])
    cue_xy = frame.origin + _rotate(cue_pose[:, :2], frame.angle) * frame.scale[:, None]
    cue = np.column_stack([cue_xy, frame.angle + cue_pose[:, 2]])
    cue_size = np.asarray(rel_size, dtype=float) * frame.scale
    sw = frame.swapped
    size1 = np.where(sw, cue_size, frame.scale)
    size2 = np.where(sw, frame.scale, cue_size)
    pose1 = np.where(sw[:, None], cue, obj_pose)
    pose2 = np.where(sw[:, None], obj_pose, cue)
    return size1, pose1, size2, pose2


def pair_to_world(frame: StandardFrame, point, normal, overlap):
    """Standard-frame features (point (n, 2), normal (n, 2) toward the object, overlap (n,))
    -> world (point, normal toward world particle 1, overlap)."""
    point = np.atleast_2d(np.asarray(point, dtype=float))
    normal = np.atleast_2d(np.asarray(normal, dtype=float))
    world_point = frame.origin + _rotate(point, frame.angle) * frame.scale[:, None]
    sign = np.where(frame.swapped, -1.0, 1.0)[:, None]
    world_normal = sign * _rotate(normal, frame.angle)
    return world_point, world_normal, np.asarray(overlap, dtype=float) * frame.scale


def to_standard_wall(size, pose, alpha, d_o):
    """World particle and wall -> (alpha_rel (n,) in [0, pi), d_rel (n,), frame).

    In the frame the particle has unit size at the origin with zero rotation and
    the wall is x sin(alpha_rel) - y cos(alpha_rel) - d_rel = 0.
    """
    s, p = _pairs(size, pose)
    alpha = np.asarray(alpha, dtype=float) * np.ones(len(s))
    d_o = np.asarray(d_o, dtype=float) * np.ones(len(s))
    # world point c + D R(theta) q is on the wall iff q.w(alpha - theta) = (d_o - c.w(alpha)) / D
    w_dot_c = p[:, 0] * np.sin(alpha) - p[:, 1] * np.cos(alpha)
    d_rel = (d_o - w_dot_c) / s
    rel = np.mod(alpha - p[:, 2], TWO_PI)
    flip = rel >= np.pi  # w(rel - pi) = -w(rel): keep alpha in [0, pi), flip d
    alpha_rel = np.where(flip, rel - np.pi, rel)
    d_rel = np.where(flip, -d_rel, d_rel)
    frame = StandardFrame(p[:, :2].copy(), p[:, 2].copy(), s, np.zeros(len(s), dtype=bool))
    return alpha_rel, d_rel, frame


def wall_from_standard(alpha_rel, d_rel, frame: StandardFrame):
    """Inverse of to_standard_wall: (size, pose (n, 3), alpha in [0, pi), d_o) in the world."""
    wrapped = np.mod(np.asarray(alpha_rel, dtype=float) + frame.angle, TWO_PI)
    flip = wrapped >= np.pi  # w(alpha - pi) = -w(alpha)
    alpha_w = np.where(flip, wrapped - np.pi, wrapped)
    d = np.asarray(d_rel, dtype=float) * frame.scale
    w_dot_c = frame.origin[:, 0] * np.sin(alpha_w) - frame.origin[:, 1] * np.cos(alpha_w)
    d_o = w_dot_c + np.where(flip, -d, d)
    pose = np.column_stack([frame.origin, frame.angle])
    return frame.scale.copy(), pose, alpha_w, d_o


def wall_to_world(frame: StandardFrame, point, normal, overlap):
    """Standard-frame wall features (point (n, 2), normal (n, 2), overlap (n,)) -> world."""
    point = np.atleast_2d(np.asarray(point, dtype=float))
    normal = np.atleast_2d(np.asarray(normal, dtype=float))
    world_point = frame.origin + _rotate(point, frame.angle) * frame.scale[:, None]
    return world_point, _rotate(normal, frame.angle), np.asarray(overlap, float) * frame.scale
