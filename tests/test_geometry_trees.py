"""The outline trees' crossings (geometry/_tree_kernels.py) against the boundary walks.

The walks (``_generic_kernels.pair_walked``: every boundary walked with Lipschitz
steps, dips searched) are the kernels before the trees, themselves checked
against shapely clipping in test_geometry_generic.py and tests/catalogue. The
tree path must give the same status and features within 1e-9 of a size on
random, grazing, deep and containment pairs of every pair type, and on
polygons of many vertices; the polygon queries must equal the edge loops
they replace, and the Fourier support point must be the curve's.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference.cases import sample_pairs

from mldem.geometry import _generic_kernels as g
from mldem.geometry import _shape_layout, _support, _tree_queries
from mldem.shapes import Ellipse, FourierShape, Polygon

GRAIN = FourierShape.template("grain-1")
PENTAGON = Polygon([[0.0, 0.0], [2.0, 0.0], [2.5, 1.0], [1.0, 1.8], [-0.3, 1.0]])
NOTCHED = Polygon([(0, 0), (2, 0), (2, 2), (1, 0.7), (0, 2)])
ELLIPSE = Ellipse(0.5)


def _outline(n: int) -> Polygon:
    """A wavy star-shaped outline of n vertices (a digitized grain)."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    r = 1.0 + 0.15 * np.cos(3 * th) + 0.05 * np.sin(7 * th + 1.0)
    return Polygon(np.column_stack([r * np.cos(th), r * np.sin(th)]))


PAIRS = {
    "fourier-fourier": (GRAIN, GRAIN),
    "ellipse-fourier": (ELLIPSE, GRAIN),
    "fourier-polygon": (GRAIN, PENTAGON),
    "polygon-nonconvex": (PENTAGON, NOTCHED),
    "ellipse-polygon": (ELLIPSE, PENTAGON),
    "polygon-256": (_outline(256), _outline(256)),
    "fourier-polygon-256": (GRAIN, _outline(256)),
}


def _compare(a, b, cases):
    """Tree features vs walked features on cases; returns (status mismatches, worst
    difference over pairs touching in both, touching count).

    The difference is the largest of the length features' (overlap, M) divided by the
    smaller size and the normal's divided by its conditioning: n is the direction of the
    chord I1 I2, whose ends carry rounding errors of ~1e-16 of a size, so n is determined
    only to ~1e-16 size / |I1 I2|; the chord is at least of the order of the overlap (a
    polygon vertex just poking in), so n is compared to 1e-9 + 1e-15 size / overlap.
    """
    pa, pb = g.pack_shape(a), g.pack_shape(b)
    n = len(cases[0])
    tree, walk = np.zeros((n, 6)), np.zeros((n, 6))
    g.pair(pa, pb, *cases, tree)
    g.pair_walked(pa, pb, *cases, walk)
    both = (tree[:, 0] > 0.5) & (walk[:, 0] > 0.5)
    if not both.any():
        return int(np.sum(tree[:, 0] != walk[:, 0])), 0.0, 0
    size = np.minimum(cases[0], cases[2])[both]
    t, w = tree[both], walk[both]
    lengths = np.abs(t[:, 1:4] - w[:, 1:4]).max(axis=1) / size
    normal_tol = 1e-9 + 1e-15 * size / t[:, 1]
    normals = np.abs(t[:, 4:] - w[:, 4:]).max(axis=1) / normal_tol * 1e-9
    worst = float(max(lengths.max(), normals.max()))
    return int(np.sum(tree[:, 0] != walk[:, 0])), worst, int(both.sum())


def _grazing(a, b, n, rng):
    """Pairs moved along their centre line to within 1e-8..1e-3 of a size of tangency (in or
    out), found by bisection on the tree kernel's status."""
    s1, p1, s2, p2 = sample_pairs(a, b, n, rng)
    pa, pb = g.pack_shape(a), g.pack_shape(b)
    d = p2[:, :2] - p1[:, :2]
    dist = np.hypot(*d.T)
    u = d / dist[:, None]
    lo = np.zeros(n)  # touching at distance lo (centroids together: containment)
    hi = (s1 * a.bounding_radius + s2 * b.bounding_radius) * 1.001
    out = np.zeros((n, 6))
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        q = p2.copy()
        q[:, :2] = p1[:, :2] + mid[:, None] * u
        g.pair(pa, pb, s1, p1, s2, np.ascontiguousarray(q), out)
        t = out[:, 0] > 0.5
        lo, hi = np.where(t, mid, lo), np.where(t, hi, mid)
    offset = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-8, -3, n) * np.minimum(s1, s2)
    q = p2.copy()
    q[:, :2] = p1[:, :2] + (lo + offset)[:, None] * u
    return s1, p1, s2, np.ascontiguousarray(q)


def _deep(a, b, n, rng):
    """Pairs pushed to centre distances of 0..0.4 of the mean size (deep overlaps,
    multi-region contacts of rough grains, containment of a smaller particle)."""
    s1, p1, s2, p2 = sample_pairs(a, b, n, rng)
    s2 = s2 * rng.choice([1.0, 0.3], n)
    d = p2[:, :2] - p1[:, :2]
    u = d / np.hypot(*d.T)[:, None]
    q = p2.copy()
    q[:, :2] = p1[:, :2] + (rng.uniform(0.0, 0.4, n) * 0.5 * (s1 + s2))[:, None] * u
    return s1, p1, np.ascontiguousarray(s2), np.ascontiguousarray(q)


def _check(name, cases):
    a, b = PAIRS[name]
    bad, worst, touching = _compare(a, b, cases)
    assert touching > 0
    assert bad == 0, f"{name}: {bad} status mismatches"
    assert worst <= 1e-9, f"{name}: features differ by {worst:.3g} of a size"


@pytest.mark.parametrize("name", list(PAIRS))
def test_trees_equal_walks_random(name):
    a, b = PAIRS[name]
    n = 4000 if "256" in name else 20000
    _check(name, sample_pairs(a, b, n, np.random.default_rng(11)))


@pytest.mark.parametrize("name", ["fourier-fourier", "ellipse-fourier", "fourier-polygon"])
def test_trees_equal_walks_grazing_and_deep(name):
    a, b = PAIRS[name]
    rng = np.random.default_rng(12)
    _check(name, _grazing(a, b, 3000, rng))
    _check(name, _deep(a, b, 3000, rng))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PAIRS))
def test_trees_equal_walks_1e5(name):
    """At least 1e5 pairs per type: random, grazing and deep."""
    a, b = PAIRS[name]
    rng = np.random.default_rng(13)
    n = 20000 if "256" in name else 100000
    _check(name, sample_pairs(a, b, n, rng))
    _check(name, _grazing(a, b, n // 4, rng))
    _check(name, _deep(a, b, n // 4, rng))


def test_polygon_queries_equal_the_edge_loops():
    sp = g.pack_shape(_outline(512))
    rng = np.random.default_rng(3)
    pts = rng.uniform(-1.3, 1.3, (4000, 2))
    for x, y in pts:
        assert _tree_queries.polygon_inside(sp, x, y) == (_shape_layout._gauge(sp, x, y) < 0.0)
    # ray hits: the tree against the loop over every edge
    n = int(sp[_shape_layout._NTAB])
    for (x, y), ang in zip(pts[:1000], rng.uniform(0, 2 * np.pi, 1000), strict=True):
        dx, dy = np.cos(ang), np.sin(ang)
        best = np.nan
        for i in range(n):
            o = _shape_layout._HDR + _shape_layout._TW * i
            x0, y0 = sp[o + _shape_layout._VX], sp[o + _shape_layout._VY]
            fx = sp[o + _shape_layout._EX] * sp[o + _shape_layout._LEN]
            fy = sp[o + _shape_layout._EY] * sp[o + _shape_layout._LEN]
            den = dx * fy - dy * fx
            if den == 0.0:
                continue
            s = ((x0 - x) * fy - (y0 - y) * fx) / den
            t = ((x0 - x) * dy - (y0 - y) * dx) / den
            if 0.0 <= t <= 1.0 and 0.0 < s <= 3.0 and not (s >= best):
                best = s
        got = _tree_queries.polygon_ray_first(sp, x, y, dx, dy, 0.0, 3.0)
        assert (np.isnan(got) and np.isnan(best)) or got == best


def test_fourier_support_point_is_the_curves():
    """h(d) and the support point against a dense search of the tabulated curve, polished by
    golden section on the continuous curve (an independent slow maximization)."""
    sp = g.pack_shape(GRAIN)
    u = np.linspace(0.0, 4.0, 200_001)[:-1]
    pts = np.array([_shape_layout._point(sp, 0, x) for x in u])
    for ang in np.random.default_rng(4).uniform(0, 2 * np.pi, 200):
        d = np.array([np.cos(ang), np.sin(ang)])
        k = int(np.argmax(pts @ d))
        a, b = u[k] - 4e-5, u[k] + 4e-5
        for _ in range(40):  # golden section on p(u).d (unimodal on the bracket)
            c, e = a + 0.382 * (b - a), b - 0.382 * (b - a)
            fc = np.dot(_shape_layout._point(sp, 0, c), d)
            fe = np.dot(_shape_layout._point(sp, 0, e), d)
            a, b = (a, e) if fc > fe else (c, b)
        ref = np.array(_shape_layout._point(sp, 0, 0.5 * (a + b)))
        h, px, py = _support._support(sp, d[0], d[1])
        assert abs(h - ref @ d) <= 1e-14
        # the golden section resolves u only to ~1e-8 on a flat maximum (p.d is quadratic
        # there): the kernel's point must lie within that of the reference's
        assert np.hypot(px - ref[0], py - ref[1]) <= 1e-7
        # and the tangent there is perpendicular to d (the kernel's own condition, checked)
        uk = _shape_layout._pseudo_angle(px, py)
        _, _, tx, ty = _shape_layout._fourier_point_tangent(sp, uk)
        assert abs(tx * d[0] + ty * d[1]) / np.hypot(tx, ty) <= 1e-9


@pytest.mark.parametrize("shape", [GRAIN, ELLIPSE], ids=["grain", "ellipse"])
def test_curvature_ranges_bound_the_outline(shape):
    """Every leaf's and node's curvature range (``_KLO``, ``_KHI``; the one-box tracks'
    certificate) holds the outline's signed curvature, here by central differences of the
    tangent at 50 points inside each leaf (the Hermite pieces are C1 only at their ends),
    and a node's range is its children's hull."""
    from mldem.geometry._outline_tree import leaf_count
    from mldem.geometry._tree_kernels import _point_tangent

    sp = g.pack_shape(shape)
    n = leaf_count(sp)
    period = 4.0 if sp[_shape_layout._KIND] == _shape_layout.FOURIER else 2.0 * np.pi
    w = period / n
    h = 1e-4 * w
    u = ((np.arange(n)[:, None] + (np.arange(50) + 0.5)[None, :] / 50) * w).ravel()

    def tangent(v):
        return np.array([_point_tangent(sp, 0, x)[2:] for x in v])

    t, dt = tangent(u), (tangent(u + h) - tangent(u - h)) / (2.0 * h)
    kappa = (t[:, 0] * dt[:, 1] - t[:, 1] * dt[:, 0]) / np.hypot(t[:, 0], t[:, 1]) ** 3
    kappa = kappa.reshape(n, 50)
    lo, hi = np.full(n, np.nan), np.full(n, np.nan)
    k = 0
    while np.isnan(lo).any():
        o = _shape_layout._node_off(sp, k)
        first, last = int(sp[o + _shape_layout._LO]), int(sp[o + _shape_layout._HI])
        if last - first == 1:
            lo[first], hi[first] = sp[o + _shape_layout._KLO], sp[o + _shape_layout._KHI]
        elif last - first > 1:
            left, right = (
                _shape_layout._node_off(sp, 2 * k + 1),
                _shape_layout._node_off(sp, 2 * k + 2),
            )
            assert sp[o + _shape_layout._KLO] == min(
                sp[left + _shape_layout._KLO], sp[right + _shape_layout._KLO]
            )
            assert sp[o + _shape_layout._KHI] == max(
                sp[left + _shape_layout._KHI], sp[right + _shape_layout._KHI]
            )
        k += 1
    assert np.all(kappa >= lo[:, None]) and np.all(kappa <= hi[:, None])
    assert np.median(hi - lo) < 0.2 * np.ptp(kappa)  # ranges tight enough to certify
