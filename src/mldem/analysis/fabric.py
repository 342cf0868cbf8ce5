"""Orientation and contact-normal fabric: rose histograms and the fabric tensor (paper Fig. 18).

Directions are axial (a particle aligned at theta is also aligned at
theta + pi), so angles are folded into [0, pi) and roses are mirrored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


def fold_axial(theta) -> np.ndarray:
    """Angles (rad) folded into [0, pi)."""
    return np.mod(np.asarray(theta, dtype=float), np.pi)


def major_axis_angle(shape) -> float:
    """Body-frame angle (rad, in [0, pi)) of a template's major axis.

    The major axis is the eigenvector of the largest eigenvalue of the area
    second-moment tensor int x x^T dA (computed from a dense boundary polygon);
    0 for an isotropic template (a disk).
    """
    pts = shape.boundary(4096)
    x, y = pts[:, 0], pts[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    jxx = np.sum((x * x + x * xn + xn * xn) * cross) / 12.0  # int x^2 dA
    jyy = np.sum((y * y + y * yn + yn * yn) * cross) / 12.0  # int y^2 dA
    jxy = np.sum((x * yn + 2 * x * y + 2 * xn * yn + xn * y) * cross) / 24.0  # int xy dA
    if np.hypot(jxx - jyy, 2 * jxy) < 1e-9 * (jxx + jyy):
        return 0.0
    return float(np.mod(0.5 * np.arctan2(2 * jxy, jxx - jyy), np.pi))


def orientation_angles(shapes, shape_id, angles) -> np.ndarray:
    """Major-axis alignment (N,) rad in [0, pi) of each particle, from its rotation."""
    offset = np.array([major_axis_angle(s) for s in shapes])
    return fold_axial(np.asarray(angles, dtype=float) + offset[np.asarray(shape_id)])


def unit_vectors(theta) -> np.ndarray:
    """(k, 2) unit vectors at angles theta (k,) rad."""
    t = np.asarray(theta, dtype=float)
    return np.column_stack([np.cos(t), np.sin(t)])


def fabric_tensor(directions, weights=None) -> np.ndarray:
    """Fabric tensor F = sum w n n^T / sum w (2, 2) of directions (k, 2), normalised inside.

    trace(F) = 1; isotropic directions give I/2. ``weights`` (k,) >= 0, e.g.
    force magnitudes for a force-weighted fabric.
    """
    d = np.asarray(directions, dtype=float).reshape(-1, 2)
    if len(d) == 0:
        raise InputError("fabric_tensor needs at least one direction, got 0")
    norm = np.hypot(d[:, 0], d[:, 1])
    if np.any(norm == 0) or not np.all(np.isfinite(norm)):
        raise InputError("fabric_tensor directions must be finite and non-zero")
    n = d / norm[:, None]
    w = np.ones(len(n)) if weights is None else np.asarray(weights, dtype=float).ravel()
    if w.shape != (len(n),) or np.any(w < 0) or w.sum() <= 0:
        raise InputError(f"weights must be ({len(n)},), >= 0 and not all zero")
    return np.einsum("k,ki,kj->ij", w, n, n) / w.sum()


def anisotropy(tensor) -> tuple[float, float]:
    """(a, theta) of a 2x2 fabric tensor: a = 2 (l1 - l2) / (l1 + l2), theta = major direction.

    With trace 1, F = I/2 + (a/4) [[cos 2t, sin 2t], [sin 2t, -cos 2t]]; a = 0 is
    isotropic, a = 2 all directions parallel. theta in [0, pi) rad.
    """
    f = np.asarray(tensor, dtype=float)
    dev = np.hypot(f[0, 0] - f[1, 1], 2 * f[0, 1])  # l1 - l2
    a = 2.0 * dev / np.trace(f)
    theta = 0.5 * np.arctan2(2 * f[0, 1], f[0, 0] - f[1, 1])
    return float(a), float(np.mod(theta, np.pi))


@dataclass(frozen=True)
class RoseHistogram:
    """Counts of axial directions in ``bins`` sectors of [0, pi), mirrored onto [pi, 2 pi).

    edges (2 bins + 1,) rad over [0, 2 pi]; counts (2 bins,) with
    counts[k + bins] == counts[k]; fraction = counts / number of directions.
    """

    edges: np.ndarray
    counts: np.ndarray
    fraction: np.ndarray

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.edges[:-1] + self.edges[1:])

    @property
    def width(self) -> float:
        return float(self.edges[1] - self.edges[0])


def rose_histogram(theta, bins: int = 18) -> RoseHistogram:
    """Rose histogram of axial angles theta (rad): ``bins`` sectors over [0, pi), mirrored."""
    if int(bins) != bins or bins < 1:
        raise InputError(f"bins must be a positive integer, got {bins!r}")
    t = fold_axial(theta).ravel()
    counts, _ = np.histogram(t, bins=int(bins), range=(0.0, np.pi))
    full = np.concatenate([counts, counts])
    edges = np.linspace(0.0, 2 * np.pi, 2 * int(bins) + 1)
    return RoseHistogram(edges, full, full / max(len(t), 1))


def contact_normal_angles(normal, pairs=None, include_walls: bool = False) -> np.ndarray:
    """Axial angles (k,) rad in [0, pi) of contact normals (k, 2); walls dropped unless asked."""
    n = np.asarray(normal, dtype=float).reshape(-1, 2)
    if pairs is not None and not include_walls:
        n = n[np.asarray(pairs).reshape(-1, 2)[:, 1] >= 0]
    return fold_axial(np.arctan2(n[:, 1], n[:, 0]))
