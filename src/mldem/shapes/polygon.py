"""Simple polygons (convex or not), exact geometry."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .base import UNIT_AREA, Shape, polygon_area_centroid_inertia


def _segments_cross(p1, p2, q1, q2) -> bool:
    """True if closed segments p1p2 and q1q2 share a point."""

    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on_segment(a, b, c):
        return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(
            a[1], b[1]
        )

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return (
        (d1 == 0 and on_segment(q1, q2, p1))
        or (d2 == 0 and on_segment(q1, q2, p2))
        or (d3 == 0 and on_segment(p1, p2, q1))
        or (d4 == 0 and on_segment(p1, p2, q2))
    )


class Polygon(Shape):
    """Simple polygon given by its vertices in order (either orientation).

    On construction the vertices are put in anticlockwise order, translated so
    the centroid is the origin and scaled to unit equivalent diameter. A
    self-intersecting polygon, repeated vertices or fewer than 3 vertices raise
    InputError.
    """

    family = "polygon"

    def __init__(self, vertices):
        v = np.array(vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
            raise InputError(f"Polygon vertices must have shape (n >= 3, 2), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise InputError("Polygon vertices must be finite")
        n = len(v)
        edges = np.roll(v, -1, axis=0) - v
        if np.any(np.hypot(edges[:, 0], edges[:, 1]) == 0.0):
            raise InputError("Polygon has repeated consecutive vertices (zero-length edge)")
        for i in range(n):
            for j in range(i + 2, n):
                if i == 0 and j == n - 1:
                    continue  # adjacent through the closing edge
                if _segments_cross(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]):
                    raise InputError(f"Polygon is self-intersecting: edges {i} and {j} cross")
        x, y = v[:, 0], v[:, 1]
        if 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) <= 1e-14 * np.ptp(v) ** 2:
            raise InputError("Polygon has zero area")
        area, cen, _ = polygon_area_centroid_inertia(v)
        if area < 0:
            v = v[::-1].copy()
            area = -area
        v = (v - cen) * np.sqrt(UNIT_AREA / area)
        self.vertices = v
        _, _, self._inertia = polygon_area_centroid_inertia(v)
        e = np.roll(v, -1, axis=0)
        self._star = bool(np.all(v[:, 0] * e[:, 1] - v[:, 1] * e[:, 0] > 0.0))
        d = np.roll(v, -1, axis=0) - v
        turn = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
        self.is_convex = bool(np.all(turn > 0.0))

    @classmethod
    def regular(cls, n_sides: int) -> Polygon:
        """Regular polygon with ``n_sides`` sides, a vertex on the body x axis."""
        if int(n_sides) < 3:
            raise InputError(f"regular polygon needs n_sides >= 3, got {n_sides!r}")
        t = np.linspace(0.0, 2.0 * np.pi, int(n_sides), endpoint=False)
        return cls(np.column_stack([np.cos(t), np.sin(t)]))

    def __repr__(self) -> str:
        return f"Polygon(n_vertices={len(self.vertices)}, hash={self.shape_hash()})"

    @property
    def inertia(self) -> float:
        return self._inertia

    @property
    def bounding_radius(self) -> float:
        return float(np.max(np.hypot(self.vertices[:, 0], self.vertices[:, 1])))

    @property
    def inner_radius(self) -> float:
        v, e = self.vertices, np.roll(self.vertices, -1, axis=0) - self.vertices
        t = np.clip(-np.sum(v * e, axis=1) / np.sum(e * e, axis=1), 0.0, 1.0)
        closest = v + t[:, None] * e
        return float(np.min(np.hypot(closest[:, 0], closest[:, 1])))

    @property
    def is_star_shaped(self) -> bool:
        """True when star-shaped about the centroid (every edge seen anticlockwise)."""
        return self._star

    def boundary(self, n: int = 256) -> np.ndarray:
        """About ``n`` points along the edges, every vertex included, anticlockwise.

        Each edge gets a share of the points proportional to its length (at
        least its start vertex); returns max(n, n_vertices) points.
        """
        v = self.vertices
        d = np.roll(v, -1, axis=0) - v
        length = np.hypot(d[:, 0], d[:, 1])
        extra = max(int(n) - len(v), 0)
        share = np.floor(extra * length / length.sum()).astype(int)
        share[np.argsort(-(extra * length / length.sum() - share))[: extra - share.sum()]] += 1
        parts = [v[i] + np.outer(np.arange(k + 1) / (k + 1), d[i]) for i, k in enumerate(share)]
        return np.vstack(parts)

    def radial(self, theta) -> np.ndarray:
        if not self._star:
            raise NotImplementedError("radial function of a polygon that is not star-shaped")
        th = np.asarray(theta, dtype=float)
        u = np.stack([np.cos(th), np.sin(th)], axis=-1)
        v, w = self.vertices, np.roll(self.vertices, -1, axis=0)
        # ray t*u meets edge v + s (w - v): solve t u = v + s d
        d = w - v
        den = u[..., None, 0] * d[:, 1] - u[..., None, 1] * d[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (v[:, 0] * d[:, 1] - v[:, 1] * d[:, 0]) / den
            s = (v[:, 0] * u[..., None, 1] - v[:, 1] * u[..., None, 0]) / den
        ok = (s >= -1e-12) & (s <= 1 + 1e-12) & (t > 0)
        return np.min(np.where(ok, t, np.inf), axis=-1)

    def support(self, direction):
        d = np.asarray(direction, dtype=float)
        proj = np.atleast_2d(d) @ self.vertices.T
        idx = np.argmax(proj, axis=1)
        h, p = proj[np.arange(len(idx)), idx], self.vertices[idx]
        if d.ndim == 1:
            return h[0], p[0]
        return h, p

    def descriptor(self) -> dict:
        return {"family": "polygon", "vertices": self.vertices.round(15).tolist()}
