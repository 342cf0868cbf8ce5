"""Simple polygons (convex or not), exact geometry."""

from __future__ import annotations

import operator
import re
import reprlib

import numpy as np
import shapely
from shapely.validation import explain_validity

from ..errors import InputError
from .base import UNIT_AREA, Shape, polygon_area_centroid_inertia

MAX_VERTICES = 100_000  # generous: contact walks get slow long before this

_EXTENT = (1e-150, 1e150)  # vertex extents whose squared areas stay finite and normal


def _whole(value) -> int | None:
    """``value`` as an int if it is an integer (not a bool), else None."""
    if isinstance(value, bool):
        return None
    try:
        return operator.index(value)
    except TypeError:
        return None


def _star_about_a_candidate(v: np.ndarray) -> bool:
    """True if ``v`` winds once around the origin, the vertex mean or the bounding-box
    centre with every edge turning by a clear margin in (0, pi): such a polygon is simple
    (edges sweep disjoint sectors). O(n); GEOS decides every other case."""
    for c in (np.zeros(2), v.mean(axis=0), 0.5 * (v.min(axis=0) + v.max(axis=0))):
        a = v - c
        b = np.roll(a, -1, axis=0)
        cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        r, rc = np.hypot(a[:, 0], a[:, 1]), np.hypot(*c)
        margin = 1e-13 * (r + rc) * (np.roll(r, -1) + rc)  # >> rounding of a and cross
        for sign in (1.0, -1.0):
            if np.all(sign * cross > margin):
                turn = np.arctan2(sign * cross, np.sum(a * b, axis=1)).sum()
                if abs(turn - 2.0 * np.pi) < 1e-6:
                    return True
    return False


def _simplicity_error(v: np.ndarray) -> str | None:
    """Why the closed polygon ``v`` (no zero-length edges) is not simple, or None.

    shapely (GEOS, robust predicates) decides, O(n log n); a ring whose vertices all
    lie on one line has zero area rather than crossing edges."""
    order = np.lexsort((v[:, 1], v[:, 0]))
    same = np.all(v[order[1:]] == v[order[:-1]], axis=1)
    if np.any(same):
        k = int(np.argmax(same))
        i, j = sorted((int(order[k]), int(order[k + 1])))
        return f"Polygon is self-intersecting: vertex {j} repeats vertex {i}"
    if _star_about_a_candidate(v) or shapely.LinearRing(v).is_simple:
        return None
    if shapely.MultiPoint(v).convex_hull.area == 0.0:
        return "Polygon has zero area (all vertices on one line)"
    where = re.search(r"\[([^\]]+)\]", explain_validity(shapely.Polygon(v)))
    if where is None:
        return "Polygon is self-intersecting"
    x, y = (float(t) for t in where.group(1).split()[:2])
    edges = shapely.linestrings(np.stack([v, np.roll(v, -1, axis=0)], axis=1))
    near = np.flatnonzero(shapely.distance(edges, shapely.Point(x, y)) <= 1e-9 * np.ptp(v))
    names = ", ".join(str(k) for k in near[:4]) + (", ..." if len(near) > 4 else "")
    return f"Polygon is self-intersecting: edges {names} cross or touch at ({x:.6g}, {y:.6g})"


class Polygon(Shape):
    """Simple polygon given by its vertices in order (either orientation).

    On construction the vertices are put in anticlockwise order, translated so
    the centroid is the origin and scaled to unit equivalent diameter. A
    self-intersecting polygon, repeated vertices or fewer than 3 vertices raise
    InputError.
    """

    family = "polygon"

    def __init__(self, vertices):
        try:
            v = np.array(vertices, dtype=float)
        except (TypeError, ValueError):
            raise InputError(
                f"Polygon vertices must be (n, 2) numbers, got {reprlib.repr(vertices)}"
            ) from None
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
            raise InputError(f"Polygon vertices must have shape (n >= 3, 2), got {v.shape}")
        if v.shape[0] > MAX_VERTICES:
            raise InputError(f"Polygon has {v.shape[0]} vertices; at most {MAX_VERTICES}")
        if not np.all(np.isfinite(v)):
            k = int(np.flatnonzero(~np.all(np.isfinite(v), axis=1))[0])
            raise InputError(f"Polygon vertices must be finite, vertex {k} is {v[k].tolist()}")
        if not _EXTENT[0] <= np.ptp(v) <= _EXTENT[1]:
            raise InputError(
                f"Polygon extent must be in [{_EXTENT[0]:g}, {_EXTENT[1]:g}], got {np.ptp(v):g}"
            )
        edges = np.roll(v, -1, axis=0) - v
        if np.any(np.hypot(edges[:, 0], edges[:, 1]) == 0.0):
            k = int(np.flatnonzero(np.hypot(edges[:, 0], edges[:, 1]) == 0.0)[0])
            raise InputError(f"Polygon has repeated consecutive vertices (zero-length edge {k})")
        reason = _simplicity_error(v)
        if reason is not None:
            raise InputError(reason)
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
        n = _whole(n_sides)
        if n is None or not 3 <= n <= MAX_VERTICES:
            raise InputError(
                f"regular polygon needs an integer n_sides in [3, {MAX_VERTICES}], got {n_sides!r}"
            )
        t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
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
        per_edge = share + 1  # edge i: its start vertex and share[i] points after it
        edge = np.repeat(np.arange(len(v)), per_edge)
        step = np.arange(len(edge)) - np.repeat(np.cumsum(per_edge) - per_edge, per_edge)
        return v[edge] + (step / per_edge[edge])[:, None] * d[edge]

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
