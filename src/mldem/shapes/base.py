"""Common interface of particle shape templates.

A template has unit equivalent diameter (area pi/4) and its centroid at the
origin; a particle of size ``D`` is the template scaled by ``D``. Angles are
radians, measured anticlockwise from the body x axis.
"""

from __future__ import annotations

import functools
import hashlib
import json
from abc import ABC, abstractmethod

import numpy as np

UNIT_AREA = np.pi / 4.0  # area of the template: circle of unit diameter


class Shape(ABC):
    """A particle template of unit equivalent diameter, centroid at the origin."""

    #: short name of the family ("ellipse", "fourier", "polygon")
    family: str = ""

    @property
    def area(self) -> float:
        """Area of the template (pi/4, unit equivalent diameter)."""
        return UNIT_AREA

    @property
    def centroid(self) -> np.ndarray:
        """Centroid of the template, always the origin."""
        return np.zeros(2)

    @property
    @abstractmethod
    def inertia(self) -> float:
        """Polar moment of area about the centroid, int r^2 dA, of the template.

        The moment of inertia of a particle of size D and density rho (per unit
        thickness) is ``rho * inertia * D**4``.
        """

    @property
    @abstractmethod
    def bounding_radius(self) -> float:
        """Radius of the smallest origin-centred circle containing the template."""

    @property
    def inner_radius(self) -> float:
        """Radius of the largest origin-centred circle inside the template."""
        pts = self.boundary(4096)
        return float(np.min(np.hypot(pts[:, 0], pts[:, 1])))

    @property
    @abstractmethod
    def is_star_shaped(self) -> bool:
        """True when every ray from the centroid meets the boundary exactly once."""

    @functools.cached_property
    def is_convex(self) -> bool:
        """True when the template is its own convex hull: every turn of an 8192-point
        boundary sampling is to the left (subclasses may know exactly)."""
        d = np.diff(self._dense_boundary(), axis=0, append=self._dense_boundary()[:1])
        nxt = np.roll(d, -1, axis=0)
        return bool(np.all(d[:, 0] * nxt[:, 1] - d[:, 1] * nxt[:, 0] > 0.0))

    @abstractmethod
    def boundary(self, n: int = 256) -> np.ndarray:
        """``n`` points (n, 2) on the boundary, anticlockwise, without repetition."""

    def radial(self, theta) -> np.ndarray:
        """Distance from the centroid to the boundary along polar angle ``theta`` (rad).

        Defined for star-shaped templates only.
        """
        raise NotImplementedError(f"{type(self).__name__} is not star-shaped")

    def support(self, direction) -> tuple[np.ndarray, np.ndarray]:
        """Support function h(d) = max_p p.d over the boundary, and the maximizing point.

        ``direction`` is (2,) or (n, 2) unit vectors in the body frame. Returns
        ``(h, point)`` with shapes () / (2,) or (n,) / (n, 2). The default
        maximizes over a fine boundary sampling; subclasses may be exact.
        """
        d = np.asarray(direction, dtype=float)
        pts = self._dense_boundary()
        proj = np.atleast_2d(d) @ pts.T
        idx = np.argmax(proj, axis=1)
        h = proj[np.arange(len(idx)), idx]
        p = pts[idx]
        if d.ndim == 1:
            return h[0], p[0]
        return h, p

    def _dense_boundary(self) -> np.ndarray:
        cache = getattr(self, "_dense_cache", None)
        if cache is None:
            cache = self.boundary(8192)
            self._dense_cache = cache
        return cache

    @abstractmethod
    def descriptor(self) -> dict:
        """JSON-serializable description from which the template can be rebuilt."""

    def shape_hash(self) -> str:
        """Stable hash of the descriptor (hex, 16 chars): identifies the template."""
        text = json.dumps(self.descriptor(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Shape) and self.shape_hash() == other.shape_hash()

    def __hash__(self) -> int:
        return hash(self.shape_hash())


def polygon_area_centroid_inertia(pts: np.ndarray) -> tuple[float, np.ndarray, float]:
    """Signed area, centroid and polar moment about the centroid of a closed polygon.

    ``pts`` (n, 2) in order; positive area when anticlockwise. Shoelace formulas.
    """
    x, y = pts[:, 0], pts[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = 0.5 * np.sum(cross)
    cx = np.sum((x + xn) * cross) / (6.0 * area)
    cy = np.sum((y + yn) * cross) / (6.0 * area)
    ixx = np.sum((y * y + y * yn + yn * yn) * cross) / 12.0
    iyy = np.sum((x * x + x * xn + xn * xn) * cross) / 12.0
    polar_origin = ixx + iyy
    polar = polar_origin - area * (cx * cx + cy * cy)
    return float(area), np.array([cx, cy]), float(polar)
