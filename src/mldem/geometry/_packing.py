"""Packing of shape templates into the flat float64 arrays of the generic kernels.

``pack_shape`` runs once per template (Python, numpy, scipy); the layout of
its output is named in ``_shape_layout``.

- Ellipse: the header only (semi-axes; closed forms in the kernels).
- Fourier grain: radius about the centroid R(psi) tabulated at ``_N_TABLE``
  nodes of the pseudo-angle u in [0, 4) (u = y / (|x| + |y|) per quadrant, no
  trigonometry needed), with exact R and dR/du at the nodes and cubic Hermite
  interpolation between them, stored as the cubic's coefficients per interval
  (interpolation error ~1e-10 of the size for grain-1, see
  docs/contact-geometry.md). Extra tables: the boundary speed bound per block
  of intervals (local step limit of the walks) and the convex hull of the
  nodes (support points by binary search).
- Polygon: exact vertices, unit edge vectors and edge lengths.

Fourier and polygon rows also hold the sector prefix (column ``_SEC``) and the
header the enclosed area (``_AREA``), for the overlap areas of ``_area_kernels``;
the Fourier sectors integrate the tabulated curve (the Hermite cubic) with the
same Gauss-Legendre rule as the kernels, so prefix and partial sums agree.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from ..errors import InputError
from ..shapes import Ellipse, FourierShape, Polygon, Shape
from ._outline_tree import build_tree, leaf_count
from ._shape_layout import (
    _A,
    _AREA,
    _B,
    _BLOCK,
    _C0,
    _C3,
    _EX,
    _EY,
    _HDR,
    _HULL_BINS,
    _KIND,
    _LEN,
    _LIP,
    _N_STEPS,
    _N_TABLE,
    _NBLK,
    _NHULL,
    _NLEAF,
    _NTAB,
    _OFF_BLK,
    _OFF_HULL,
    _OFF_SEED,
    _OFF_TREE,
    _PX,
    _PY,
    _RB,
    _RIN,
    _SEC,
    _SEED_BINS,
    _SEED_W,
    _SPEED,
    _STEP,
    _TW,
    _VX,
    _VY,
    ELLIPSE,
    FOURIER,
    POLYGON,
    _pseudo_angle,
)
from ._support import _fill_support_seeds


def _fourier_table(shape: FourierShape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact radius about the centroid and its derivative in the pseudo-angle at the nodes."""
    u = 4.0 * np.arange(_N_TABLE) / _N_TABLE
    q = np.floor(u)
    f = u - q
    loc = np.arctan2(f, 1.0 - f)  # angle inside the quadrant
    psi = loc + 0.5 * np.pi * q
    theta = shape.parameter_of_angle(psi)
    for _ in range(3):  # polish the inversion of the polar angle to machine precision
        p, dp = shape._point_and_derivative(theta)
        err = np.angle(np.exp(1j * (np.arctan2(p[:, 1], p[:, 0]) - psi)))
        rate = (p[:, 0] * dp[:, 1] - p[:, 1] * dp[:, 0]) / np.sum(p * p, axis=1)
        theta = theta - err / rate
    p, dp = shape._point_and_derivative(theta)
    r = np.hypot(p[:, 0], p[:, 1])
    dr_dtheta = np.sum(p * dp, axis=1) / r
    dpsi_dtheta = (p[:, 0] * dp[:, 1] - p[:, 1] * dp[:, 0]) / r**2
    dpsi_du = 1.0 / ((1.0 - f) ** 2 + f**2)
    dr_du = dr_dtheta / dpsi_dtheta * dpsi_du
    return r, dr_du, dr_dtheta / dpsi_dtheta


def _hermite_coefficients(r: np.ndarray, dr_du: np.ndarray) -> np.ndarray:
    """(n, 4) coefficients c0..c3 of R(t) = c0 + c1 t + c2 t^2 + c3 t^3 per table interval."""
    h = 4.0 / len(r)
    r1, d0, d1 = np.roll(r, -1), dr_du * h, np.roll(dr_du, -1) * h
    return np.column_stack([r, d0, 3.0 * (r1 - r) - 2.0 * d0 - d1, 2.0 * (r - r1) + d0 + d1])


def _speed_blocks(coef: np.ndarray) -> np.ndarray:
    """Upper bound (2 % margin) of |dp/du| of the Hermite curve over blocks b and b + 1."""
    n = len(coef)
    t = np.linspace(0.0, 1.0, 17)
    c0, c1, c2, c3 = (coef[:, k : k + 1] for k in range(4))
    rad = c0 + t * (c1 + t * (c2 + t * c3))
    drad = (c1 + t * (2.0 * c2 + 3.0 * t * c3)) * (n / 4.0)
    f = ((np.arange(n) % (n // 4))[:, None] + t) / (n / 4.0)
    speed = np.sqrt(drad**2 + (rad / ((1.0 - f) ** 2 + f**2)) ** 2)
    block = 1.02 * speed.reshape(n // _BLOCK, -1).max(axis=1)
    return np.maximum(block, np.roll(block, -1))


#: Gauss-Legendre nodes on [0, 1] and weights of the Fourier sector integrals (5 points:
#: exact for the degree-6 R(t)^2 times a linear factor; dpsi/du is smooth and varies by
#: under 1e-3 over an interval, so the rule's error is far below rounding)
GL_T = 0.5 * (1.0 + np.polynomial.legendre.leggauss(5)[0])
GL_W = 0.5 * np.polynomial.legendre.leggauss(5)[1]


def _fourier_sector_table(coef: np.ndarray) -> tuple[np.ndarray, float]:
    """Sector prefix at each interval start (1/2 int R^2 dpsi from u = 0) and the enclosed
    area, of the Hermite curve of coefficients coef (n, 4) (unit frame)."""
    n = len(coef)
    t = GL_T[None, :]
    c0, c1, c2, c3 = (coef[:, k : k + 1] for k in range(4))
    rad = c0 + t * (c1 + t * (c2 + t * c3))
    f = ((np.arange(n) % (n // 4))[:, None] + t) / (n / 4.0)  # fraction of the quadrant
    dpsi_du = 1.0 / ((1.0 - f) ** 2 + f**2)
    per = 0.5 * (4.0 / n) * np.sum(GL_W * rad**2 * dpsi_du, axis=1)
    csum = np.concatenate([[0.0], np.cumsum(per)])
    return csum[:-1], float(csum[-1])


def _polygon_sector_table(v: np.ndarray) -> tuple[np.ndarray, float]:
    """Sector prefix at each vertex (1/2 sum of v_k x v_k+1 before it) and the area."""
    w = np.roll(v, -1, axis=0)
    per = 0.5 * (v[:, 0] * w[:, 1] - v[:, 1] * w[:, 0])
    csum = np.concatenate([[0.0], np.cumsum(per)])
    return csum[:-1], float(csum[-1])


def _hull_tables(px: np.ndarray, py: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hull of the nodes: (pseudo-angles of the outward edge normals, ascending;
    node index of each edge's first vertex, then the first edge of each of the
    _HULL_BINS + 1 bins of the normal's pseudo-angle)."""
    pts = np.column_stack([px, py])
    idx = ConvexHull(pts).vertices  # anticlockwise
    nxt = np.roll(idx, -1)
    ex, ey = px[nxt] - px[idx], py[nxt] - py[idx]
    ang = np.array([_pseudo_angle(y, -x) for x, y in zip(ex, ey, strict=True)])  # normal (ey, -ex)
    k = int(np.argmin(ang))
    ang, idx = np.roll(ang, -k), np.roll(idx, -k).astype(float)
    first = np.searchsorted(ang, 4.0 * np.arange(_HULL_BINS + 1) / _HULL_BINS, side="left")
    return ang, np.concatenate([idx, first.astype(float)])


def _header(kind: int, shape: Shape) -> np.ndarray:
    """(_HDR,) header with the kind and bounding radius set, the rest zero."""
    hdr = np.zeros(_HDR)
    hdr[_KIND] = kind
    hdr[_RB] = shape.bounding_radius
    return hdr


def pack_shape(shape: Shape) -> np.ndarray:
    """Numba-friendly data of a template: one float64 array (header, tables, outline tree)."""
    sp = _pack_tables(shape)
    tree = build_tree(sp)
    sp[_NLEAF] = leaf_count(sp)
    sp[_OFF_TREE] = len(sp)
    return np.concatenate([sp, tree.ravel()])


def _pack_tables(shape: Shape) -> np.ndarray:
    """Header and tables of a template (the tree slots zero)."""
    if not isinstance(shape, Shape):
        raise InputError(
            f"shape must be an Ellipse, FourierShape or Polygon (generic kernel), got {shape!r}"
        )
    if isinstance(shape, Ellipse):
        hdr = _header(ELLIPSE, shape)
        hdr[_RIN] = shape.b
        hdr[_LIP] = 1.0 / shape.b
        hdr[_SPEED] = shape.a
        hdr[_A], hdr[_B] = shape.a, shape.b
        hdr[_STEP] = 2.0 * np.pi / _N_STEPS
        hdr[_AREA] = np.pi * shape.a * shape.b
        return hdr
    if isinstance(shape, FourierShape):
        hdr = _header(FOURIER, shape)
        r, dr_du, dr_dpsi = _fourier_table(shape)
        u = 4.0 * np.arange(_N_TABLE) / _N_TABLE
        dx, dy = _direction_np(u)
        coef = _hermite_coefficients(r, dr_du)
        tab = np.zeros((_N_TABLE, _TW))
        tab[:, _C0 : _C3 + 1] = coef
        tab[:, _PX], tab[:, _PY] = r * dx, r * dy
        tab[:, _SEC], hdr[_AREA] = _fourier_sector_table(coef)
        hdr[_RIN] = r.min()
        hdr[_LIP] = 1.02 * np.max(np.sqrt(1.0 + (dr_dpsi / r) ** 2) / r)
        f = u - np.floor(u)
        dpsi_du = 1.0 / ((1.0 - f) ** 2 + f**2)
        blocks = _speed_blocks(coef)
        hdr[_SPEED] = max(1.02 * np.max(np.sqrt(r**2 + dr_dpsi**2) * dpsi_du), blocks.max())
        hdr[_NTAB] = _N_TABLE
        hdr[_STEP] = 4.0 / _N_STEPS
        ang, hull_idx = _hull_tables(tab[:, _PX], tab[:, _PY])
        hdr[_NBLK] = len(blocks)
        hdr[_OFF_BLK] = _HDR + tab.size
        hdr[_NHULL] = len(ang)
        hdr[_OFF_HULL] = hdr[_OFF_BLK] + len(blocks)
        hdr[_OFF_SEED] = hdr[_OFF_HULL] + len(ang) + len(hull_idx)
        seeds = np.full(_SEED_W * _SEED_BINS, np.nan)
        sp = np.concatenate([hdr, tab.ravel(), blocks, ang, hull_idx, seeds])
        _fill_support_seeds(sp)
        return sp
    if isinstance(shape, Polygon):
        hdr = _header(POLYGON, shape)
        v = shape.vertices
        e = np.roll(v, -1, axis=0) - v
        length = np.hypot(e[:, 0], e[:, 1])
        tab = np.zeros((len(v), _TW))
        tab[:, _VX : _VY + 1] = v
        tab[:, _EX : _EY + 1] = e / length[:, None]
        tab[:, _LEN] = length
        tab[:, _SEC], hdr[_AREA] = _polygon_sector_table(v)
        hdr[_RIN] = shape.inner_radius
        hdr[_LIP] = 1.0
        hdr[_SPEED] = 1.0
        hdr[_NTAB] = len(v)
        hdr[_STEP] = 2.0 * np.pi * shape.bounding_radius / _N_STEPS
        ang, hull_idx = _hull_tables(v[:, 0], v[:, 1])  # support points by binary search
        hdr[_NHULL] = len(ang)
        hdr[_OFF_HULL] = _HDR + tab.size
        return np.concatenate([hdr, tab.ravel(), ang, hull_idx])
    raise InputError(
        f"shape must be an Ellipse, FourierShape or Polygon for the generic kernel, got {shape!r}"
    )


def _direction_np(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (x, y components) of pseudo-angles u (numpy, for the tables)."""
    q = np.floor(u).astype(int) % 4
    f = u - np.floor(u)
    cx = np.choose(q, [1.0 - f, -f, f - 1.0, f])
    cy = np.choose(q, [f, 1.0 - f, -f, f - 1.0])
    n = np.hypot(cx, cy)
    return cx / n, cy / n
