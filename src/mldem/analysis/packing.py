"""Packing fraction (solid area / region area) of particles in a rectangular region.

Method: a particle whose bounding circle lies inside the region counts with
its exact area (template area x size^2); one whose bounding circle misses the
region counts 0; a particle cut by the region boundary counts with the area of
its boundary polygon (``n_boundary`` vertices) clipped to the rectangle
(Sutherland-Hodgman), rescaled by exact area / polygon area so that the
polygon's discretisation error (O(n^-2)) cancels for the uncut part.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .frame import frame, world_outlines


def _check_region(region) -> tuple[float, float, float, float]:
    try:
        x0, y0, x1, y1 = (float(v) for v in region)
    except (TypeError, ValueError):
        raise InputError(f"region must be (x0, y0, x1, y1), got {region!r}") from None
    if not (np.isfinite([x0, y0, x1, y1]).all() and x1 > x0 and y1 > y0):
        raise InputError(f"region must be finite with x1 > x0 and y1 > y0, got {region!r}")
    return x0, y0, x1, y1


def clip_to_rectangle(polygon, region) -> np.ndarray:
    """Polygon (m, 2) clipped to the rectangle (x0, y0, x1, y1) (Sutherland-Hodgman)."""
    x0, y0, x1, y1 = _check_region(region)
    pts = np.asarray(polygon, dtype=float)
    # each edge of the rectangle: keep points with sign * coordinate <= limit
    for axis, sign, limit in ((0, -1, -x0), (0, 1, x1), (1, -1, -y0), (1, 1, y1)):
        if len(pts) == 0:
            break
        g = sign * pts[:, axis] - limit  # <= 0 inside
        nxt = np.roll(pts, -1, axis=0)
        gn = np.roll(g, -1)
        out = []
        for p, q, gp, gq in zip(pts, nxt, g, gn, strict=True):
            if gp <= 0:
                out.append(p)
            if (gp <= 0) != (gq <= 0):
                out.append(p + (q - p) * (gp / (gp - gq)))
        pts = np.array(out).reshape(-1, 2)
    return pts


def polygon_area(pts) -> float:
    """Unsigned area (m^2) of a polygon (m, 2), shoelace formula."""
    p = np.asarray(pts, dtype=float).reshape(-1, 2)
    if len(p) < 3:
        return 0.0
    x, y = p[:, 0], p[:, 1]
    return float(abs(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


def solid_area_in_region(
    shapes, shape_id, sizes, positions, angles, region, n_boundary: int = 256
) -> float:
    """Area (m^2) of the particles inside ``region`` = (x0, y0, x1, y1), method in module doc."""
    x0, y0, x1, y1 = _check_region(region)
    sid = np.asarray(shape_id, dtype=np.int64)
    d = np.asarray(sizes, dtype=float)
    pos = np.asarray(positions, dtype=float)
    ang = np.asarray(angles, dtype=float)
    exact = np.array([s.area for s in shapes])[sid] * d**2
    r = np.array([s.bounding_radius for s in shapes])[sid] * d
    x, y = pos[:, 0], pos[:, 1]
    inside = (x - r >= x0) & (x + r <= x1) & (y - r >= y0) & (y + r <= y1)
    outside = (x + r <= x0) | (x - r >= x1) | (y + r <= y0) | (y - r >= y1)
    total = float(exact[inside].sum())
    cut = np.flatnonzero(~inside & ~outside)
    if len(cut):
        outlines = world_outlines(shapes, sid[cut], d[cut], pos[cut], ang[cut], n_boundary)
        for k, i in enumerate(cut):
            full = polygon_area(outlines[k])
            total += exact[i] * polygon_area(clip_to_rectangle(outlines[k], region)) / full
    return total


def packing_fraction(
    shapes, shape_id, sizes, positions, angles, region, n_boundary: int = 256
) -> float:
    """Solid area fraction (dimensionless) of ``region`` = (x0, y0, x1, y1) m."""
    x0, y0, x1, y1 = _check_region(region)
    area = solid_area_in_region(shapes, shape_id, sizes, positions, angles, region, n_boundary)
    return area / ((x1 - x0) * (y1 - y0))


def packing_fraction_at(record, index: int, region, n_boundary: int = 256) -> float:
    """Packing fraction of ``region`` at frame ``index`` of a Record."""
    f = frame(record, index)
    return packing_fraction(
        f.shapes, f.shape_id, f.sizes, f.positions, f.angles, region, n_boundary
    )
