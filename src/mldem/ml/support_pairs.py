"""Particle-particle contacts from the templates' support functions: no nets, no trained range.

A model whose pp method is ``"support_table"`` resolves pairs from a table of each
template's support function h and h' (``pair_table``) by the separable support
function of the two particles' Minkowski sum (``_support_pair_kernels``). Status
is exact up to the table's interpolation error (``table_error``, about 1e-13 of
the size for ellipse-0.5 at 4096 samples), so the force is continuous at first
contact; overlap, point and normal are the chord construction's to leading order
in the depth delta, with errors measured in docs/contact-geometry.md ("Pairs from
the support function"): overlap ~0.35 delta^2 / size, normal ~0.8 delta / size
rad, point ~0.5 delta. Pairs deeper than ``band`` (object sizes) get the exact
kernels in the same numba call and are counted as fallbacks.

Templates: an ellipse (exact support function, convex), or a smooth Fourier grain,
convex or not. For a non-convex grain the table is its convex hull's, and a third
cap tables (``PairTables.caps``) certify where the hull's answer is the grain's:
the overlap lens of two hulls at depth delta lies in each hull's cap of height
delta along the common normal, and between the caps' extents along the tangent;
when no point of a pocket (the hull minus the grain) lies there for either
particle, the grains overlap in exactly that lens. Pairs not so certified go to
the exact kernels. Polygons (corners: h' jumps)
are refused.

Why: the paper's nets (and any regressor of the depth) have errors near zero
overlap larger than the overlaps of a settled bed (models/README.md). In the
support-function coordinates the contact function is separable in the two
particles and linear in their sizes, so a 1-D table per template covers every
size ratio, rotation and pair of templates.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from ..errors import InputError
from ..shapes import Ellipse, FourierShape, Shape

TWO_PI = 2.0 * np.pi
TABLE_SIZE = 4096  # samples of h over 2 pi (a power of two); ellipse-0.5 error 1e-13
BAND = 0.01  # deepest pair (object sizes) resolved from the table; deeper: exact kernels
N_LEVELS = 10  # cap heights of a non-convex template's tables: BAND / 2^9 .. BAND
_MIN_CURVATURE_RADIUS = 1e-6  # unit sizes: below this the template has a corner
_OUTLINE = 1 << 16  # outline samples of a Fourier grain for its hull and pockets
_SUB = 8  # cap-table directions per table interval
_SEGMENTS = 1 << 14  # outline chords of a grain's cap tables


def takes(shape: Shape) -> bool:
    """Whether the support-function method handles the template: an ellipse or a Fourier
    grain (smooth; convex or not)."""
    return isinstance(shape, Ellipse | FourierShape)


def check_template(shape: Shape) -> None:
    """InputError unless the support-function method handles ``shape`` (``takes``)."""
    if not takes(shape):
        raise InputError(
            f"the support-table pp method needs a smooth template (an ellipse or a Fourier "
            f"grain); {shape!r} has corners"
        )


class _FourierSupport:
    """The exact support function of a Fourier grain's convex hull, and its pockets.

    The hull of a dense outline sampling (``_OUTLINE`` points) gives the support point's
    parameter to within a sample; Newton's method on d/dtheta (p(theta) . u) = 0 polishes
    it to rounding. A pocket is the region between a bridge (two consecutive hull
    vertices that are not neighbours on the outline) and the outline between them.
    """

    def __init__(self, shape: FourierShape):
        self.shape = shape
        theta = np.arange(_OUTLINE) * (2.0 * np.pi / _OUTLINE)
        pts = shape.point(theta)
        vertices = np.sort(ConvexHull(pts).vertices)
        self.theta, self.points = theta[vertices], pts[vertices]
        edge = np.roll(self.points, -1, axis=0) - self.points  # vertex k to k + 1
        # outward normal angle of edge k - 1 -> k, increasing (anticlockwise hull)
        self.normals = np.unwrap(
            np.arctan2(-np.roll(edge, 1, axis=0)[:, 0], np.roll(edge, 1, axis=0)[:, 1])
        )

    def support(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """h, h' (the support point along u_perp) and the support point's parameter at
        directions phi (n,)."""
        u = np.column_stack([np.cos(phi), np.sin(phi)])
        # the hull vertex whose two edges' outward normals bracket phi
        k = np.searchsorted(
            self.normals, self.normals[0] + np.mod(phi - self.normals[0], TWO_PI), "right"
        )
        th = self.theta[k - 1]  # normals[k - 1] <= phi < normals[k]
        for _ in range(4):
            _, dp, ddp = self.shape.curve(th)
            th = th - np.sum(dp * u, axis=1) / np.minimum(np.sum(ddp * u, axis=1), -1e-12)
        p = self.shape.curve(th)[0]
        return np.sum(p * u, axis=1), p[:, 1] * u[:, 0] - p[:, 0] * u[:, 1], th

    def segments(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The hull boundary's and the pockets' segments (k, 2, 2) from ``_SEGMENTS``
        outline samples (a bridge is in both), and the longest outline chord."""
        theta = np.arange(_SEGMENTS) * (2.0 * np.pi / _SEGMENTS)
        pts = self.shape.point(theta)
        vertices = np.sort(ConvexHull(pts).vertices)
        ends = np.append(vertices[1:], vertices[0] + _SEGMENTS)
        hull = np.stack([pts[vertices], pts[ends % _SEGMENTS]], axis=1)
        pockets = []
        for start, stop in zip(vertices, ends, strict=True):
            if stop - start > 1:
                arc = pts[np.arange(start, stop + 1) % _SEGMENTS]
                pockets.append(np.stack([arc[:-1], arc[1:]], axis=1))
                pockets.append(hull[vertices == start])  # the bridge
        spacing = float(np.hypot(*(np.roll(pts, -1, axis=0) - pts).T).max())
        return hull, np.concatenate(pockets), spacing

    @functools.cached_property
    def min_radius(self) -> float:
        """The smallest radius of curvature over the hull's outline points (unit size)."""
        _, dp, ddp = self.shape.curve(self.theta)
        speed = np.hypot(dp[:, 0], dp[:, 1])
        turn = dp[:, 0] * ddp[:, 1] - dp[:, 1] * ddp[:, 0]
        return float(np.min(speed**3 / np.maximum(turn, 1e-300)))


def _support(shape: Shape, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """h and h' of the template's (hull's) support function at directions phi (n,)."""
    if isinstance(shape, FourierShape):
        return _FourierSupport(shape).support(phi)[:2]
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    h, point = shape.support(u)
    return h, point[:, 1] * u[:, 0] - point[:, 0] * u[:, 1]


@dataclass(frozen=True)
class PairTables:
    """The support-table kernels' data of one template (unit size).

    ``table`` (m + 1, 2) [h, dh/dphi] at phi_i = 2 pi i / m (the last row repeats the
    first); dh/dphi is the support point's component along u_perp. ``caps`` (m, L, 4)
    [e+, e-, q+, q-] per table interval and cap height ``levels`` (L,)
    (``_support_cap_kernels``), the least favourable over the interval; NaN where the
    support point jumps across a bridge inside the interval (the table's interpolation is
    wrong there: such pairs go to the exact kernels). A convex template has L = 0.
    """

    table: np.ndarray
    caps: np.ndarray
    levels: np.ndarray

    def arrays(self) -> dict[str, np.ndarray]:
        return {"table": self.table, "caps": self.caps, "levels": self.levels}


def cap_levels(band: float = BAND) -> np.ndarray:
    """The cap heights (L,) of the pocket tables: band / 2^k, k = N_LEVELS - 1 .. 0."""
    return band * 0.5 ** np.arange(N_LEVELS - 1, -1, -1, dtype=float)


def pair_tables(shape: Shape, n: int = TABLE_SIZE, band: float = BAND) -> PairTables:
    """The ``PairTables`` of a template with n table intervals (a power of two >= 64)."""
    check_template(shape)
    if n < 64 or n & (n - 1):
        raise InputError(f"pp support table_size must be a power of two >= 64, got {n}")
    phi = np.arange(n + 1) * (2.0 * np.pi / n)
    if isinstance(shape, FourierShape) and not shape.is_convex:
        fs = _FourierSupport(shape)
        h, dh, _ = fs.support(phi)
        caps, levels = pocket_caps(fs, n, band), cap_levels(band)
    else:
        h, dh = _support(shape, phi)
        caps, levels = np.zeros((n, 0, 4)), np.zeros(0)
    table = np.column_stack([h, dh])
    table[-1] = table[0]
    return PairTables(np.ascontiguousarray(table), caps, levels)


def pocket_caps(fs: _FourierSupport, n: int, band: float) -> np.ndarray:
    """(n, L, 4) caps of ``PairTables`` for a non-convex grain: ``cap_tables`` at ``_SUB``
    directions per interval plus its ends, the largest extents and nearest pockets over
    them, widened by how far the support point travels between two of them."""
    from ._support_cap_kernels import cap_tables

    dphi = 2.0 * np.pi / (n * _SUB)
    phi = np.arange(n * _SUB + 1) * dphi
    h, dh, th = fs.support(phi)
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    support = h[:, None] * u + dh[:, None] * np.column_stack([-u[:, 1], u[:, 0]])
    hull, pockets, spacing = fs.segments()
    sag = spacing**2 / (8.0 * fs.min_radius)
    reach = fs.shape.bounding_radius
    raw = cap_tables(hull, pockets, phi, h, support, cap_levels(band), 0.5 * dphi, sag, reach)
    travel = np.hypot(*np.diff(support, axis=0).T)  # support point's path between samples
    # (n, SUB + 1, L, 4): each interval's sub-directions and the next interval's first
    per = np.concatenate([raw[:-1].reshape(n, _SUB, *raw.shape[1:]), raw[_SUB::_SUB, None]], 1)
    slack = travel.reshape(n, _SUB).max(axis=1)[:, None] + spacing
    caps = np.empty((n,) + raw.shape[1:])
    caps[..., :2] = per[..., :2].max(axis=1) + slack[..., None]
    caps[..., 2:] = per[..., 2:].min(axis=1) - slack[..., None]
    # a jump of the support point: its parameter moves by more than a few outline samples
    step = np.abs(np.angle(np.exp(1j * np.diff(th))))
    jumps = (step > 64 * (2.0 * np.pi / _OUTLINE)).reshape(n, _SUB).any(axis=1)
    caps[jumps] = np.nan
    return caps


def table_error(shape: Shape, tables: PairTables) -> dict:
    """Largest errors of the interpolated h and h' (the support point's position along
    the tangent) at four points in each interval between samples, against the template's
    exact (hull's) support, the smallest radius of curvature h + h'' (unit sizes), and the
    share of table intervals whose pairs always go to the exact kernels (a bridge's
    normal inside), which are left out: the table never answers there."""
    from ._support_pair_kernels import hermite

    table = tables.table
    m = len(table) - 1
    phi = (np.arange(4 * m) + 0.5) * (0.5 * np.pi / m)
    jumps = np.isnan(tables.caps).any(axis=(1, 2)) if tables.caps.size else np.zeros(m, bool)
    phi = phi[~jumps[np.arange(4 * m) // 4]]
    h_exact, dh_exact = _support(shape, phi)
    got = np.array([hermite(table, float(p)) for p in phi])
    rho = got[:, 0] + got[:, 2]
    if float(rho.min()) <= _MIN_CURVATURE_RADIUS:
        raise InputError(f"{shape!r} has a corner (radius of curvature {rho.min():.2e})")
    return {
        "h_max_error": float(np.abs(got[:, 0] - h_exact).max()),
        "dh_max_error": float(np.abs(got[:, 1] - dh_exact).max()),
        "min_curvature_radius": float(rho.min()),
        "exact_only_percent": 100.0 * float(np.mean(jumps)),
    }
