"""CVT placement and initial-overlap removal against independent checks."""

import importlib.util
import types

import numpy as np
import pytest
import shapely
from reference.disk_resolver import DiskResolver
from scipy.spatial import cKDTree

from mldem import Ellipse
from mldem.engine.walls import line_parameters
from mldem.errors import InputError
from mldem.placement import (
    bounding_circle_pairs,
    box_walls,
    cvt_positions,
    find_overlaps,
    lloyd_cvt,
    resolve_initial_overlaps,
    voronoi_cells,
)

BOX = (0.0, 0.0, 1.0, 3.0)


def _polygons(shape, sizes, positions, angles, n=128):
    """Shapely polygons of the particles (test-only reference geometry)."""
    pts = shape.boundary(n)
    polys = []
    for s, (x, y), a in zip(sizes, positions, angles, strict=True):
        c, si = np.cos(a), np.sin(a)
        world = s * pts @ np.array([[c, si], [-si, c]]) + (x, y)
        polys.append(shapely.Polygon(world))
    return polys


class ShapelyResolver:
    """Touching status from polygon intersection (shapely): a slow, independent stand-in."""

    def __init__(self, shape):
        self.shape = shape

    def particle_particle(self, s1, p1, s2, p2):
        a = _polygons(self.shape, s1, p1[:, :2], p1[:, 2])
        b = _polygons(self.shape, s2, p2[:, :2], p2[:, 2])
        touching = np.array([pa.intersects(pb) for pa, pb in zip(a, b, strict=True)])
        return types.SimpleNamespace(touching=touching)

    def particle_wall(self, s, p, alpha, d_o):
        polys = _polygons(self.shape, s, p[:, :2], p[:, 2])
        touching = []
        for poly in polys:
            x, y = np.asarray(poly.exterior.coords).T
            g = x * np.sin(alpha) - y * np.cos(alpha) - d_o
            touching.append(g.min() < 0 < g.max())
        return types.SimpleNamespace(touching=np.array(touching))


def test_voronoi_cells_tile_the_box_exactly():
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.uniform(0, 1, 40), rng.uniform(0, 3, 40)])
    cells = voronoi_cells(pts, BOX)
    union = shapely.union_all([shapely.Polygon(c) for c in cells])
    assert union.area == pytest.approx(3.0, rel=1e-12)
    assert sum(shapely.Polygon(c).area for c in cells) == pytest.approx(3.0, rel=1e-12)
    # each point is nearer its own generator than any other: check the cell centroids
    tree = cKDTree(pts)
    cents = np.array([shapely.Polygon(c).centroid.coords[0] for c in cells])
    assert np.array_equal(tree.query(cents)[1], np.arange(40))


def test_lloyd_energy_decreases_and_points_reach_their_centroids():
    res = lloyd_cvt(60, BOX, np.random.default_rng(3), iterations=400, tol=1e-3)
    assert np.all(np.diff(res.energy) <= 1e-12 * res.energy[0])
    assert res.energy[-1] < 0.8 * res.energy[0]
    cells = voronoi_cells(res.positions, BOX)
    cents = np.array([shapely.Polygon(c).centroid.coords[0] for c in cells])
    spacing = np.sqrt(3.0 / 60)
    assert np.max(np.hypot(*(cents - res.positions).T)) < 2e-3 * spacing
    assert res.converged and len(res.max_shift) < 400


def test_cvt_inside_box_reproducible_and_even():
    a = cvt_positions(100, BOX, np.random.default_rng(7), iterations=60)
    b = cvt_positions(100, BOX, np.random.default_rng(7), iterations=60)
    c = cvt_positions(100, BOX, np.random.default_rng(8), iterations=60)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.all((a[:, 0] > 0) & (a[:, 0] < 1) & (a[:, 1] > 0) & (a[:, 1] < 3))
    # a CVT is far more even than random points: nearest-neighbour distance spread is small
    nn = cKDTree(a).query(a, k=2)[0][:, 1]
    rand = np.random.default_rng(7).uniform((0, 0), (1, 3), (100, 2))
    nn_rand = cKDTree(rand).query(rand, k=2)[0][:, 1]
    assert nn.std() / nn.mean() < 0.5 * nn_rand.std() / nn_rand.mean()


def test_cvt_rejects_bad_input():
    with pytest.raises(InputError, match="box"):
        cvt_positions(10, (0, 0, -1, 1), np.random.default_rng(0))
    with pytest.raises(InputError, match="n "):
        cvt_positions(0, BOX, np.random.default_rng(0))
    with pytest.raises(InputError, match="rng"):
        cvt_positions(10, BOX, None)


def test_line_parameters_convention():
    alpha, d_o = line_parameters((0.0, 2.0), (1.0, 2.0))
    assert alpha == pytest.approx(0.0) and d_o == pytest.approx(-2.0)
    for (a, d), pts in zip(box_walls(BOX), [(0, 0), (1, 0), (1, 3), (0, 3)], strict=True):
        assert pts[0] * np.sin(a) - pts[1] * np.cos(a) - d == pytest.approx(0.0, abs=1e-12)
        assert 0 <= a < np.pi


def test_bounding_circle_pairs_match_brute_force():
    rng = np.random.default_rng(2)
    pos = rng.uniform(0, 1, (200, 2))
    rad = rng.uniform(0.01, 0.05, 200)
    d = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(d < rad[:, None] + rad[None], k=1))
    assert np.array_equal(bounding_circle_pairs(rad, pos), np.column_stack([i, j]))


def test_find_overlaps_of_disks_against_brute_force():
    rng = np.random.default_rng(4)
    n = 150
    pos = rng.uniform(0.01, 0.99, (n, 2))
    sizes = rng.uniform(0.04, 0.08, n)
    d = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
    contained = np.triu(d <= 0.5 * np.abs(sizes[:, None] - sizes[None]), k=1)
    keep = ~np.any(contained | contained.T, axis=1)  # the disk reference skips containment
    pos, sizes, n, d = pos[keep], sizes[keep], keep.sum(), d[np.ix_(keep, keep)]
    walls = box_walls((0, 0, 1, 1))
    found = find_overlaps(Ellipse(1.0), sizes, pos, np.zeros(n), DiskResolver(), walls)
    i, j = np.nonzero(np.triu(d < 0.5 * (sizes[:, None] + sizes[None]), k=1))
    pp = found[found[:, 1] >= 0]
    assert {tuple(r) for r in pp} == set(zip(i.tolist(), j.tolist(), strict=True))
    gap = np.column_stack([pos[:, 1], 1 - pos[:, 0], 1 - pos[:, 1], pos[:, 0]])
    hit_i, hit_w = np.nonzero(gap < 0.5 * sizes[:, None])
    pw = found[found[:, 1] < 0]
    assert {(a, -1 - b) for a, b in pw} == set(zip(hit_i.tolist(), hit_w.tolist(), strict=True))
    assert len(pp) > 0 and len(pw) > 0


def _ellipse_packing(n=100, seed=7):
    """The paper's experiment-3 density (500 ellipses in 3 m^2) in a 0.6 m x 1 m box."""
    rng = np.random.default_rng(seed)
    box = (0.0, 0.0, 0.6, 1.0)
    pos = cvt_positions(n, box, rng, iterations=40)
    sizes = rng.uniform(0.04, 0.06, n)
    angles = rng.uniform(0, np.pi, n)
    return box, pos, sizes, angles, rng


def test_resolve_initial_overlaps_of_ellipses_with_polygon_reference():
    shape = Ellipse(0.5)
    box, pos, sizes, angles, rng = _ellipse_packing()
    walls = box_walls(box)
    resolver = ShapelyResolver(shape)
    before = find_overlaps(shape, sizes, pos, angles, resolver, walls)
    assert len(before) >= 3  # the configuration is dense enough to need the fix
    new_angles, report = resolve_initial_overlaps(
        shape, sizes, pos, angles, resolver, rng, walls=walls
    )
    assert report.found == len(before) and report.remaining == 0
    assert report.removed == report.found and report.redrawn >= 1
    changed = np.flatnonzero(new_angles != angles)
    assert len(changed) == report.redrawn or len(changed) <= report.redrawn
    assert np.all((new_angles[changed] >= 0) & (new_angles[changed] < np.pi))
    # independent check: no two polygons intersect and none crosses the box edges
    polys = _polygons(shape, sizes, pos, new_angles)
    tree = shapely.STRtree(polys)
    left, right = tree.query(polys, predicate="intersects")
    assert np.all(left == right)
    boxpoly = shapely.box(*box)
    assert all(boxpoly.contains(p) for p in polys)


def test_resolve_reports_failure_when_rotation_cannot_help():
    # two disks on top of each other: no rotation removes the overlap
    pos = np.array([[0.0, 0.0], [0.01, 0.0]])
    angles, report = resolve_initial_overlaps(
        Ellipse(1.0), [0.05, 0.05], pos, [0.0, 0.0], DiskResolver(),
        np.random.default_rng(0), max_rounds=5,
    )  # fmt: skip
    assert report.found == 1 and report.remaining == 1 and report.removed == 0
    assert report.rounds == 6 and report.history == [1] * 6


@pytest.mark.skipif(
    importlib.util.find_spec("mldem.geometry._ellipse_kernels") is None,
    reason="ellipse kernels not written yet",
)
def test_find_overlaps_with_geometric_resolver_agrees_with_polygons():
    from mldem import GeometricResolver

    shape = Ellipse(0.5)
    box, pos, sizes, angles, _ = _ellipse_packing(seed=9)
    walls = box_walls(box)
    exact = find_overlaps(shape, sizes, pos, angles, GeometricResolver(shape), walls)
    poly = find_overlaps(shape, sizes, pos, angles, ShapelyResolver(Ellipse(0.5)), walls)
    assert len(exact) >= 3
    # polygons with 128 vertices are inscribed: they may miss only grazing contacts
    assert {tuple(r) for r in poly} <= {tuple(r) for r in exact}
    assert len(exact) - len(poly) <= 1
