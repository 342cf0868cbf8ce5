"""Pairs of one smooth template at equal sizes from a table of its tangency distance (issue 16).

Two particles of one template and one size (unit), particle 1 at the origin without
rotation and particle 2 at c = rho u(phi) rotated by dth, touch iff rho < r*(phi, dth):
r* is the radius of the configuration obstacle P1 + (-P2) along u(phi), a function of
two angles only (the paper's nets regress a 5-D function; #16's "learn in the right
coordinates"). ``build`` tabulates it on an N x N periodic grid, from the exact
kernels: r* by bisection of their status; r*_phi and r*_dth in closed form from the
tangency's normal m and contact point q (the gap's gradient is m in c and (q - c) x m
in dth, so r*_phi = -r* (m . u_perp) / (m . u) and r*_dth = -(m . perp(q - c)) /
(m . u)); r*_phi,dth by central differences of those. ``_tangency_kernels`` interpolates
(bicubic Hermite) and derives the features.

r* is smooth only piecewise: where another pair of outline points becomes the first
contact (a bump of one grain meeting a pocket of the other: two contact points) it has
a kink, and a settled bed of rough grains sits near those kinks (docs/contact-geometry.md,
"Tangency tables"). ``certify`` therefore marks each cell safe only when, at its centre
and the midpoints of its edges, the interpolated r* brackets the exact status within
``TOLERANCE``, the features at depths up to ``BAND`` agree with the exact kernels' (overlap
within 5 % + TOLERANCE, normal within 0.05 rad), the ray leaves the obstacle only once
(apart at r* + 0.02 and + 0.1 at the centre) and m . u >= 0.3. Pairs in other cells go
to the exact kernels.

Files: ``tangency.npz`` beside a model's manifest: ``r`` (N, N) float64, ``derivs``
(N, N, 4) float32 [h r*_phi, h r*_dth, h^2 r*_phi,dth, a], ``safe`` (N, N) uint8.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.resolver import GeometricResolver
from ..shapes import FourierShape, Shape
from . import _tangency_kernels

TWO_PI = 2.0 * np.pi
TABLE_SIZE = 512  # nodes per angle (grain-1: r* within 1.1e-7 at the median random pair)
BAND = 3e-3  # deepest pair (unit size) resolved from the table; deeper: exact kernels
TOLERANCE = 1e-6  # unit sizes: the certified error of r* at a cell's check points
FILE = "tangency.npz"
_BISECTIONS = 50  # of [2 inner radius, 2 bounding radius]: r* to ~1e-15
_TANGENT_DEPTH = 1e-10  # unit sizes: the depth at which a node's normal and point are read
_MIN_MU = 0.3  # m . u below this: the ray grazes the obstacle, the cell is not certified
_DEPTHS = (BAND / 16.0, BAND / 4.0, BAND)  # where the features are checked
_OVERLAP_REL, _NORMAL_RAD = 0.05, 0.05  # the features' tolerances there
_RAY = (0.02, 0.1)  # unit sizes beyond r*: apart (one crossing of the ray)
_CHUNK = 1 << 16  # configurations per exact-kernel call


def takes(shape: Shape) -> bool:
    """Whether the method handles ``shape``: a Fourier grain (smooth; convex or not)."""
    return isinstance(shape, FourierShape)


@dataclass(frozen=True)
class TangencyTable:
    """The table of one template: ``nodes`` (N, N, 5) float64 [r*, h r*_phi, h r*_dth,
    h^2 r*_phi,dth, a] (``_tangency_kernels``), ``safe`` (N, N) uint8 (certified cells),
    ``reach`` = 2 x the bounding radius and ``band`` (unit size)."""

    nodes: np.ndarray
    safe: np.ndarray
    reach: float
    band: float

    @property
    def size(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def safe_fraction(self) -> float:
        return float(self.safe.mean())

    def kernel_args(self) -> tuple:
        """(nodes, safe, reach, band) of ``_tangency_kernels.pp_tangency_contacts``."""
        return self.nodes, self.safe, self.reach, self.band


class _Exact:
    """The exact kernels on configurations (phi, dth, rho) of two unit particles."""

    def __init__(self, shape: Shape):
        self.geo = GeometricResolver(shape, coherent=False)

    def rows(self, phi, dth, rho) -> np.ndarray:
        """(m, 6) exact rows of particle 2 at rho u(phi) rotated by dth."""
        m = len(phi)
        out = np.empty((m, 6))
        for a in range(0, m, _CHUNK):
            b = min(m, a + _CHUNK)
            ones = np.ones(b - a)
            p2 = np.column_stack(
                [rho[a:b] * np.cos(phi[a:b]), rho[a:b] * np.sin(phi[a:b]), dth[a:b]]
            )
            self.geo.particle_particle_into(ones, np.zeros((b - a, 3)), ones, p2, out[a:b])
        return out

    def touching(self, phi, dth, rho) -> np.ndarray:
        return self.rows(phi, dth, rho)[:, 0] > 0.0

    def tangency(self, shape: Shape, phi, dth) -> np.ndarray:
        """r* (m,) by bisection of the status on [2 inner radius, 2 bounding radius]."""
        lo = np.full(len(phi), 2.0 * shape.inner_radius)
        hi = np.full(len(phi), 2.0 * shape.bounding_radius)
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            inside = self.touching(phi, dth, mid)
            lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
        return 0.5 * (lo + hi)


def _node_values(exact: _Exact, phi, dth, r) -> np.ndarray:
    """(m, 3) [r*_phi, r*_dth, a] at tangent configurations (module docstring)."""
    rows = exact.rows(phi, dth, r - _TANGENT_DEPTH)
    if not (rows[:, 0] > 0.0).all():
        raise RuntimeError("a node is not touching just inside its tangency distance")
    m, q = -rows[:, 4:6], rows[:, 2:4]
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    mu = np.einsum("ij,ij->i", m, u)
    v = q - r[:, None] * u
    r_phi = -r * (m[:, 1] * u[:, 0] - m[:, 0] * u[:, 1]) / mu
    r_dth = -(m[:, 1] * v[:, 0] - m[:, 0] * v[:, 1]) / mu
    return np.column_stack([r_phi, r_dth, np.einsum("ij,ij->i", q, m)])


def _check_points(n: int) -> np.ndarray:
    """(3 N^2, 2) grid positions (i + s, j + t) of each cell's centre and the midpoints
    of its lower and left edges (the others are its neighbours')."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    i, j = i.ravel().astype(float), j.ravel().astype(float)
    return np.concatenate([np.column_stack([i + s, j + t]) for s, t in _OWN_POINTS])


_OWN_POINTS = ((0.5, 0.5), (0.5, 0.0), (0.0, 0.5))  # a cell's centre, lower and left edges
_EDGE_POINTS = ((0.5, 1.0), (1.0, 0.5))  # its upper and right edges


def _points_pass(
    shape: Shape, nodes: np.ndarray, pts: np.ndarray, ray: np.ndarray, band: float,
    tolerance: float, exact: _Exact,
) -> np.ndarray:  # fmt: skip
    """(m,) bool: whether the check points ``pts`` (m, 2) (grid positions) pass the tests
    of the module docstring; ``ray`` (m,) bool: where the ray is checked too."""
    h = TWO_PI / nodes.shape[0]
    phi, dth = pts[:, 0] * h, pts[:, 1] * h
    val = _tangency_kernels.interpolate_many(nodes, phi, dth)
    r, r_phi = val[:, 0], val[:, 1]
    k = r_phi / r
    mu = 1.0 / np.sqrt(1.0 + k * k)
    good = mu >= _MIN_MU
    good &= exact.touching(phi, dth, r - tolerance) & ~exact.touching(phi, dth, r + tolerance)
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    m = mu[:, None] * (u - k[:, None] * np.column_stack([-u[:, 1], u[:, 0]]))
    for depth in (d * band / BAND for d in _DEPTHS):
        rows = exact.rows(phi, dth, r - depth / mu)
        good &= rows[:, 0] > 0.0
        good &= np.abs(rows[:, 1] - depth) <= _OVERLAP_REL * depth + tolerance
        cos = -np.einsum("ij,ij->i", m, rows[:, 4:6])  # the table's normal -m, the exact one
        good &= cos >= np.cos(_NORMAL_RAD)
    for gap in _RAY:
        good[ray] &= ~exact.touching(phi[ray], dth[ray], r[ray] + gap)
    return good


def certify(
    shape: Shape,
    nodes: np.ndarray,
    band: float = BAND,
    tolerance: float = TOLERANCE,
    exact: _Exact | None = None,
    cells: np.ndarray | None = None,
) -> np.ndarray:
    """(N, N) uint8: the cells whose check points pass at ``tolerance`` (unit sizes;
    module docstring); or, for ``cells`` (m, 2) [i, j], (m,) bool for those alone (the
    same points and tests)."""
    exact = exact or _Exact(shape)
    n = nodes.shape[0]
    if cells is not None:
        corner = np.asarray(cells, dtype=float).reshape(-1, 1, 2)
        pts = (corner + np.array(_OWN_POINTS + _EDGE_POINTS)).reshape(-1, 2)
        ray = np.zeros(len(pts), dtype=bool)
        ray[:: len(_OWN_POINTS) + len(_EDGE_POINTS)] = True  # the centres
        good = _points_pass(shape, nodes, pts, ray, band, tolerance, exact)
        return good.reshape(len(corner), -1).all(axis=1)
    pts = _check_points(n)
    ray = np.arange(len(pts)) < n * n  # the centres
    by_point = _points_pass(shape, nodes, pts, ray, band, tolerance, exact).reshape(3, n, n)
    safe = by_point[0] & by_point[1] & by_point[2]
    safe &= np.roll(by_point[1], -1, axis=1)  # the upper edge: the lower edge of cell (i, j + 1)
    safe &= np.roll(by_point[2], -1, axis=0)  # the right edge: the left edge of cell (i + 1, j)
    return safe.astype(np.uint8)


def build(
    shape: Shape,
    n: int = TABLE_SIZE,
    band: float = BAND,
    tolerance: float = TOLERANCE,
    progress: Callable[[str], None] | None = None,
) -> TangencyTable:
    """The certified tangency table of ``shape`` on an n x n grid (n a power of two)."""
    if not takes(shape):
        raise InputError(f"the tangency-table pp method needs a Fourier grain; got {shape!r}")
    if n < 16 or n & (n - 1):
        raise InputError(f"a tangency table's size must be a power of two >= 16, got {n}")
    say = progress or (lambda _msg: None)
    exact = _Exact(shape)
    h = TWO_PI / n
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    phi, dth = i.ravel() * h, j.ravel() * h
    t0 = time.perf_counter()
    r = exact.tangency(shape, phi, dth)
    r_phi, r_dth, a = _node_values(exact, phi, dth, r).T
    say(f"tangency distance at {n * n} nodes in {time.perf_counter() - t0:.0f} s")
    r, r_phi, r_dth, a = (x.reshape(n, n) for x in (r, r_phi, r_dth, a))
    cross = (
        0.5
        * (
            (np.roll(r_phi, -1, 1) - np.roll(r_phi, 1, 1))
            + (np.roll(r_dth, -1, 0) - np.roll(r_dth, 1, 0))
        )
        / (2.0 * h)
    )
    nodes = np.stack([r, h * r_phi, h * r_dth, h * h * cross, a], axis=-1)
    nodes = _stored(nodes)
    t0 = time.perf_counter()
    safe = certify(shape, nodes, band, tolerance, exact)
    say(f"{safe.mean():.1%} of the cells certified in {time.perf_counter() - t0:.0f} s")
    return TangencyTable(nodes, safe, 2.0 * float(shape.bounding_radius), float(band))


def _stored(nodes: np.ndarray) -> np.ndarray:
    """The nodes as the file keeps them (r* in float64, the rest in float32), so that a
    table certified in memory is the table loaded."""
    out = np.array(nodes, dtype=np.float64)
    out[..., 1:] = out[..., 1:].astype(np.float32)
    return np.ascontiguousarray(out)


def save(path: str | Path, table: TangencyTable) -> None:
    np.savez_compressed(
        path,
        r=table.nodes[..., 0],
        derivs=table.nodes[..., 1:].astype(np.float32),
        safe=table.safe,
        reach=table.reach,
        band=table.band,
    )


def load(path: str | Path) -> TangencyTable:
    """The table in ``path`` (``save``); InputError when it is missing or malformed."""
    try:
        with np.load(path) as z:
            r, derivs, safe = z["r"], z["derivs"], z["safe"]
            reach, band = float(z["reach"]), float(z["band"])
    except (OSError, KeyError, ValueError) as e:
        raise InputError(f"tangency table {str(path)!r} is missing or corrupt: {e}") from None
    n = r.shape[0] if r.ndim == 2 else 0
    if not (n and r.shape == (n, n) and derivs.shape == (n, n, 4) and safe.shape == (n, n)):
        raise InputError(f"tangency table {str(path)!r} has inconsistent shapes")
    nodes = np.concatenate([r[..., None], derivs.astype(np.float64)], axis=-1)
    return TangencyTable(
        np.ascontiguousarray(nodes), np.ascontiguousarray(safe, dtype=np.uint8), reach, band
    )
