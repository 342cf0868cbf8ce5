"""Appendix A contact features from high-resolution polygons, with shapely (test only).

Independent of the numba kernels: each particle becomes a polygon of
``n_vertices`` boundary points (``shape.boundary(n)`` scaled by the size,
rotated, translated), and the features follow the paper's definitions
literally, using shapely for ring/ring and line/ring intersections.

Rules shared with every kernel (see docs/contact-geometry.md):

- more than two boundary intersections (ours; the paper defines one overlap region):
  the intersection of the two polygons is split into its connected components
  (overlap regions); each region's crossings are the ring/ring intersection points
  on its boundary; per region I1, I2 = its pair farthest apart, n, M and |N1 N2|
  as for a single region; the region with the largest |N1 N2| is reported;
- fewer than two intersections and neither particle contains the other: no contact;
- containment (no boundary intersection, one particle inside the other):
  n = unit(O1 - O2) (x axis if O1 == O2), overlap = max_{p in P2} n.p -
  min_{p in P1} n.p, M = midpoint of those two extreme points;
- wall: the particle's side is the side of its centroid (+ side when on the line).

Extreme boundary points (wall contact, containment) of smooth templates (all
but Polygon) are refined by quadratic interpolation through the best vertex
and its two neighbours, so that their position error is O(h^3) instead of
O(h); the extreme value itself is then O(h^3) accurate too.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LinearRing, LineString
from shapely.geometry import Polygon as ShapelyPolygon


def world_boundary(shape, size: float, pose, n_vertices: int) -> np.ndarray:
    """Boundary (n, 2) of template ``shape`` scaled by ``size``, placed at pose (x, y, angle)."""
    pts = shape.boundary(int(n_vertices)) * float(size)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    return pts @ rot.T + np.asarray(pose[:2], dtype=float)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.hypot(v[0], v[1])


def _extreme_point(pts: np.ndarray, direction: np.ndarray, smooth: bool) -> np.ndarray:
    """Boundary point maximizing p.direction; quadratic sub-vertex refinement if ``smooth``."""
    proj = pts @ direction
    k = int(np.argmax(proj))
    if not smooth:
        return pts[k].copy()
    m = len(pts)
    pm, p0, pp = pts[(k - 1) % m], pts[k], pts[(k + 1) % m]
    ym, y0, yp = proj[(k - 1) % m], proj[k], proj[(k + 1) % m]
    curv = ym - 2.0 * y0 + yp
    delta = 0.0 if curv >= 0.0 else float(np.clip(0.5 * (ym - yp) / curv, -0.5, 0.5))
    return p0 + 0.5 * delta * (pp - pm) + 0.5 * delta * delta * (pp - 2.0 * p0 + pm)


def _points(geom) -> np.ndarray:
    """Coordinates (k, 2) of every vertex of a shapely geometry, duplicates removed."""
    xy = shapely.get_coordinates(geom)
    if len(xy) == 0:
        return np.zeros((0, 2))
    return np.unique(xy, axis=0)


def _line_hit(ring, other_poly, point, normal, half_length) -> np.ndarray:
    """Where the line through ``point`` along ``normal`` meets ``ring``, taking the point
    inside ``other_poly`` nearest to ``point`` (the nearest of all if none is inside)."""
    seg = LineString([point - half_length * normal, point + half_length * normal])
    hits = _points(ring.intersection(seg))
    if len(hits) == 0:
        return point.copy()
    inside = shapely.intersects_xy(other_poly, hits[:, 0], hits[:, 1])
    cand = hits[inside] if np.any(inside) else hits
    dist = np.hypot(*(cand - point).T)
    return cand[int(np.argmin(dist))]


def _features(overlap, point, normal, n_intersections, **extra) -> dict:
    tangent = np.array([-normal[1], normal[0]])
    return dict(
        overlap=float(overlap),
        point=np.asarray(point, dtype=float),
        normal=np.asarray(normal, dtype=float),
        tangent=tangent,
        n_intersections=int(n_intersections),
        **extra,
    )


def reference_pair(
    shape1, size1, pose1, shape2, size2, pose2, n_vertices: int = 4096
) -> dict | None:
    """Appendix A particle-particle features, or None when not in contact.

    Returns dict(overlap, point (2,), normal (2,) toward particle 1, tangent (2,),
    n_intersections, i1, i2).
    """
    pose1 = np.asarray(pose1, dtype=float)
    pose2 = np.asarray(pose2, dtype=float)
    b1 = world_boundary(shape1, size1, pose1, n_vertices)
    b2 = world_boundary(shape2, size2, pose2, n_vertices)
    ring1, ring2 = LinearRing(b1), LinearRing(b2)
    poly1, poly2 = ShapelyPolygon(b1), ShapelyPolygon(b2)
    o1, o2 = pose1[:2], pose2[:2]
    pts = _points(ring1.intersection(ring2))
    if len(pts) < 2:
        inside = poly1.contains(poly2) or poly2.contains(poly1)
        if len(pts) == 1 or not inside:
            return None
        d = o1 - o2
        normal = _unit(d) if np.hypot(*d) > 0.0 else np.array([1.0, 0.0])
        top2 = _extreme_point(b2, normal, shape2.family != "polygon")
        low1 = _extreme_point(b1, -normal, shape1.family != "polygon")
        overlap = normal @ top2 - normal @ low1
        return _features(overlap, 0.5 * (top2 + low1), normal, 0, i1=None, i2=None)
    half = 4.0 * (size1 * shape1.bounding_radius + size2 * shape2.bounding_radius)
    best = None
    for group in _region_crossings(poly1, poly2, pts, min(size1, size2)):
        feat = _chord_features(group, ring1, ring2, poly1, poly2, o1, o2, half)
        if feat is not None and (best is None or feat["overlap"] > best["overlap"]):
            best = feat
    if best is None:
        return None
    return _features(
        best["overlap"], best["point"], best["normal"], len(pts), i1=best["i1"], i2=best["i2"]
    )


def overlap_regions(poly1, poly2) -> list:
    """Connected components (shapely Polygons of positive area) of poly1 & poly2."""
    inter = poly1.intersection(poly2)
    parts = getattr(inter, "geoms", [inter])
    return [g for g in parts if g.geom_type == "Polygon" and g.area > 0.0]


def _region_crossings(poly1, poly2, pts, scale) -> list[np.ndarray]:
    """The boundary intersections ``pts`` grouped by the overlap region they bound.

    A point belongs to a region when it lies on the region's boundary (distance below
    1e-9 of the size). Without any region of positive area (tangency) all points form
    one group.
    """
    groups = []
    for region in overlap_regions(poly1, poly2):
        dist = shapely.distance(region.boundary, shapely.points(pts))
        on = pts[dist <= 1e-9 * scale]
        if len(on) >= 2:
            groups.append(on)
    return groups if groups else [pts]


def _chord_features(pts, ring1, ring2, poly1, poly2, o1, o2, half) -> dict | None:
    """Single-region Appendix A features from that region's crossings ``pts`` (k, 2)."""
    diff = pts[:, None, :] - pts[None, :, :]
    dist = np.hypot(diff[..., 0], diff[..., 1])
    i, j = np.unravel_index(int(np.argmax(dist)), dist.shape)
    if dist[i, j] <= 0.0:
        return None
    i1, i2 = pts[i], pts[j]
    tangent = _unit(i2 - i1)
    normal = np.array([tangent[1], -tangent[0]])  # tangent rotated clockwise
    mid = 0.5 * (i1 + i2)
    if normal @ (o1 - o2) < 0.0:  # toward particle 1
        normal = -normal
    n1 = _line_hit(ring1, poly2, mid, normal, half)
    n2 = _line_hit(ring2, poly1, mid, normal, half)
    overlap = float(np.hypot(*(n1 - n2)))
    return dict(overlap=overlap, point=mid, normal=normal, i1=i1, i2=i2)


def reference_wall(shape, size, pose, alpha, d_o, n_vertices: int = 4096) -> dict | None:
    """Appendix A particle-wall features for the line x sin(a) - y cos(a) - d_o = 0, or None.

    Returns dict(overlap, point (2,) = M, normal (2,) toward the particle, tangent (2,),
    n_intersections (0), deepest (2,) = A, wall_point (2,) = N).
    """
    pose = np.asarray(pose, dtype=float)
    b = world_boundary(shape, size, pose, n_vertices)
    w = np.array([np.sin(alpha), -np.cos(alpha)])
    o = pose[:2]
    f_centre = o @ w - d_o
    side = 1.0 if f_centre >= 0.0 else -1.0
    deepest = _extreme_point(b, -side * w, shape.family != "polygon")
    f_deep = deepest @ w - d_o
    depth = -side * f_deep
    if depth <= 0.0:
        return None
    u = f_deep / (f_deep - f_centre)
    wall_point = deepest + u * (o - deepest)
    mid = 0.5 * (deepest + wall_point)
    return _features(depth, mid, side * w, 0, deepest=deepest, wall_point=wall_point)
