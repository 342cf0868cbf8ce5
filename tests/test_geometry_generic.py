"""Generic exact contacts (Fourier grains, polygons, mixed pairs) against independent references.

References: the shapely polygon-clipping implementation of Appendix A
(tests/reference/shapely_reference.py) at two resolutions, closed-form
intersections, and symmetry/invariance laws. The kernel must be at least as
close to the fine reference as the coarse reference is (the reference's own
error converges like h^2, so this checks the kernel to well inside it).
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
from reference.all_crossings_rule import pair_all_crossings
from reference.cases import sample_pairs, sample_walls
from reference.shapely_reference import reference_pair, reference_wall
from shapely.geometry import Point
from shapely.geometry import Polygon as ShapelyPolygon

from mldem import GeometricResolver
from mldem.errors import InputError
from mldem.geometry import _generic_kernels, _packing, _shape_layout, _support
from mldem.shapes import Ellipse, FourierShape, Polygon

GRAIN = FourierShape.template("grain-1")
CONVEX = Polygon.regular(5)
NOTCHED = Polygon([(0, 0), (2, 0), (2, 2), (1, 0.7), (0, 2)])  # non-convex, not star-shaped
ELLIPSE = Ellipse(0.5)

PAIR_TYPES = {
    "fourier-fourier": (GRAIN, GRAIN),
    "convex-nonconvex-polygon": (CONVEX, NOTCHED),
    "ellipse-polygon": (ELLIPSE, CONVEX),
    "ellipse-fourier": (ELLIPSE, GRAIN),
}
WALL_TYPES = {"fourier-wall": GRAIN, "polygon-wall": NOTCHED}

N_REF = 4096  # reference polygon resolution
TANGENT = 1e-4  # cases with overlap below TANGENT * min size (either method) count as tangent
FLOOR = 1e-9  # absolute tolerance floor (fraction of the size; exact polygon features)


def _sagitta(shape, size, n=N_REF):
    """Largest gap between the reference polygon (n vertices) and the true curve, world units.

    chord^2 * curvature / 8, with the longest chord of boundary(n) and the
    maximal curvature of the template (0 for polygons: their reference is exact).
    """
    if shape.family == "polygon":
        return 0.0
    pts = shape.boundary(n)
    chord = np.max(np.hypot(*(np.roll(pts, -1, axis=0) - pts).T))
    fine = shape.boundary(1 << 16)
    d1 = np.roll(fine, -1, axis=0) - fine
    turn = np.abs(np.angle(np.exp(1j * np.diff(np.arctan2(d1[:, 1], d1[:, 0]), append=0.0))))
    kappa = np.max(turn[:-1] / np.hypot(*d1[:-1].T))
    return float(chord**2 * kappa / 8.0) * size


def _tolerances(sag, overlap, chord):
    """Reference error bounds: overlap ~ 2 sag; I1, I2 slide along the boundary by
    sag / crossing angle, the angle being ~ overlap / chord for a lens."""
    amplify = 1.0 + chord / max(overlap, 1e-300)
    return {
        "overlap": 2.0 * sag,
        "point": 2.0 * sag * amplify,
        "normal": 4.0 * sag * amplify / chord,
    }


def _compare(mine, ref, tol, scale, stats):
    """Check mine vs the reference; stats collect errors relative to the size."""
    for key in ("overlap", "point", "normal"):
        err = float(np.max(np.abs(np.atleast_1d(getattr(mine, key)) - ref[key])))
        unit = 1.0 if key == "normal" else scale
        stats.setdefault(key, []).append(err / unit)
        assert err <= tol[key] + FLOOR * unit, (key, err, tol[key])


def _pair_check(shape1, shape2, n, seed):
    rng = np.random.default_rng(seed)
    s1, p1, s2, p2 = sample_pairs(shape1, shape2, n, rng)
    batch = GeometricResolver((shape1, shape2)).particle_particle(s1, p1, s2, p2)
    sag1, sag2 = _sagitta(shape1, 1.0), _sagitta(shape2, 1.0)
    stats, excluded = {}, 0
    for i in range(n):
        scale = min(s1[i], s2[i])
        ref = reference_pair(shape1, s1[i], p1[i], shape2, s2[i], p2[i], N_REF)
        mine = batch[i]
        ov_ref = 0.0 if ref is None else ref["overlap"] / scale
        ov_me = 0.0 if mine is None else mine.overlap / scale
        if max(ov_ref, ov_me) < TANGENT:
            excluded += (ref is None) != (mine is None)
            continue
        assert (ref is None) == (mine is None), (i, ov_ref, ov_me)
        if ref is None:
            continue
        chord = np.hypot(*(ref["i2"] - ref["i1"])) if ref["i1"] is not None else scale
        tol = _tolerances(sag1 * s1[i] + sag2 * s2[i], ref["overlap"], chord)
        _compare(mine, ref, tol, scale, stats)
    return stats, excluded, int(batch.touching.sum())


def _wall_check(shape, n, seed):
    rng = np.random.default_rng(seed)
    s, p, al, do = sample_walls(shape, n, rng)
    batch = GeometricResolver(shape).particle_wall(s, p, al, do)
    sag = _sagitta(shape, 1.0)
    stats, excluded = {}, 0
    for i in range(n):
        ref = reference_wall(shape, s[i], p[i], al[i], do[i], N_REF)
        mine = batch[i]
        ov_ref = 0.0 if ref is None else ref["overlap"] / s[i]
        ov_me = 0.0 if mine is None else mine.overlap / s[i]
        if max(ov_ref, ov_me) < TANGENT:
            excluded += (ref is None) != (mine is None)
            continue
        assert (ref is None) == (mine is None), (i, ov_ref, ov_me)
        if ref is None:
            continue
        # the deepest point of a smooth curve is located to ~ sqrt(depth error / curvature):
        # the reference's O(h^3) refinement leaves M uncertain by ~ chord^2 of its polygon
        chord = 2.0 * np.pi * shape.bounding_radius * s[i] / N_REF
        tol = {"overlap": 2.0 * sag * s[i], "point": 4.0 * chord + 2.0 * sag * s[i], "normal": 0.0}
        _compare(mine, ref, tol, s[i], stats)
    return stats, excluded, int(batch.touching.sum())


def _report(name, stats, excluded, touching, n):
    parts = [f"{name}: n={n} touching={touching} tangent-excluded mismatches={excluded}"]
    for key, e in stats.items():
        parts.append(f"{key} max {np.max(e):.2e} p99 {np.percentile(e, 99):.2e}")
    print("; ".join(parts))


@pytest.mark.parametrize("name", list(PAIR_TYPES))
def test_pairs_match_shapely_reference(name):
    stats, excluded, touching = _pair_check(*PAIR_TYPES[name], n=200, seed=11)
    assert touching > 40  # the sample really exercises contacts
    _report(name, stats, excluded, touching, 200)


@pytest.mark.parametrize("name", list(WALL_TYPES))
def test_walls_match_shapely_reference(name):
    stats, excluded, touching = _wall_check(WALL_TYPES[name], n=200, seed=12)
    assert touching > 40
    _report(name, stats, excluded, touching, 200)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PAIR_TYPES))
def test_pairs_match_shapely_reference_full(name):
    stats, excluded, touching = _pair_check(*PAIR_TYPES[name], n=2000, seed=21)
    _report(name, stats, excluded, touching, 2000)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(WALL_TYPES))
def test_walls_match_shapely_reference_full(name):
    stats, excluded, touching = _wall_check(WALL_TYPES[name], n=2000, seed=22)
    _report(name, stats, excluded, touching, 2000)


# --------------------------------------------------------------------------- tangency (Fig. 27)
def _touch_distance(geo, size1, size2, polar, angle2, lo, hi):
    """Centroid distance at which particle 2 (along ``polar``) stops touching, by bisection."""
    u = np.array([np.cos(polar), np.sin(polar)])

    def touching(d):
        return geo.particle_particle(size1, (0.0, 0.0, 0.3), size2, (*(d * u), angle2)) is not None

    assert touching(lo) and not touching(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if touching(mid) else (lo, mid)
    return lo, hi


@pytest.mark.parametrize("name", ["fourier-fourier", "ellipse-fourier", "ellipse-polygon"])
def test_tangential_scan_zero_overlap_and_smooth_growth(name):
    shape1, shape2 = PAIR_TYPES[name]
    geo = GeometricResolver((shape1, shape2))
    size1, size2 = 1.0, 1.3
    r_hi = size1 * shape1.bounding_radius + size2 * shape2.bounding_radius
    worst = 0.0
    for polar in np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False):
        angle2 = 1.1 + 0.7 * polar  # the cue also turns while sliding around
        lo, hi = _touch_distance(geo, size1, size2, polar, angle2, 0.2 * r_hi, 1.0001 * r_hi)
        u = np.array([np.cos(polar), np.sin(polar)])
        c = geo.particle_particle(size1, (0.0, 0.0, 0.3), size2, (*(lo * u), angle2))
        worst = max(worst, c.overlap / size1)
        # pushed together along the centre line: overlap grows from zero, monotone, finite slope
        push = np.geomspace(1e-8, 1e-3, 11)
        ov = []
        for dd in push:
            ci = geo.particle_particle(size1, (0.0, 0.0, 0.3), size2, (*((lo - dd) * u), angle2))
            ov.append(ci.overlap)
        ov = np.array(ov)
        assert np.all(np.diff(ov) > 0.0)
        slope = ov / push
        assert np.all(slope <= 1.0 + 1e-4)  # overlap never grows faster than the approach
        assert slope[0] > 1e-3
        # smooth: the slope converges as the push goes to zero
        assert abs(slope[1] - slope[0]) <= 1e-2 * slope[0]
    assert worst <= 1e-9, worst


# --------------------------------------------------------------------------- invariance, symmetry
def _some_contacts(shape1, shape2, n=60, seed=5):
    s1, p1, s2, p2 = sample_pairs(shape1, shape2, n, np.random.default_rng(seed))
    return s1, p1, s2, p2


@pytest.mark.parametrize("name", list(PAIR_TYPES))
def test_invariance_translate_rotate_scale(name):
    shape1, shape2 = PAIR_TYPES[name]
    geo = GeometricResolver((shape1, shape2))
    s1, p1, s2, p2 = _some_contacts(shape1, shape2)
    base = geo.particle_particle(s1, p1, s2, p2)
    assert base.touching.sum() > 10
    phi, k, shift = 0.83, 2.7, np.array([13.0, -7.5])
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])

    def move(p):
        out = p.copy()
        out[:, :2] = k * p[:, :2] @ rot.T + shift
        out[:, 2] = p[:, 2] + phi
        return out

    moved = geo.particle_particle(k * s1, move(p1), k * s2, move(p2))
    np.testing.assert_array_equal(moved.touching, base.touching)
    t = base.touching
    tol = 1e-9 * k * max(s1.max(), s2.max())
    np.testing.assert_allclose(moved.overlap[t], k * base.overlap[t], atol=tol)
    np.testing.assert_allclose(moved.point[t], k * base.point[t] @ rot.T + shift, atol=tol)
    np.testing.assert_allclose(moved.normal[t], base.normal[t] @ rot.T, atol=1e-7)


@pytest.mark.parametrize("name", list(PAIR_TYPES))
def test_swap_symmetry(name):
    shape1, shape2 = PAIR_TYPES[name]
    s1, p1, s2, p2 = _some_contacts(shape1, shape2, seed=6)
    a = GeometricResolver((shape1, shape2)).particle_particle(s1, p1, s2, p2)
    b = GeometricResolver((shape2, shape1)).particle_particle(s2, p2, s1, p1)
    np.testing.assert_array_equal(a.touching, b.touching)
    t = a.touching
    np.testing.assert_allclose(b.overlap[t], a.overlap[t], atol=1e-10)
    np.testing.assert_allclose(b.point[t], a.point[t], atol=1e-10)
    np.testing.assert_allclose(b.normal[t], -a.normal[t], atol=1e-8)
    np.testing.assert_allclose(b.tangent[t], -a.tangent[t], atol=1e-8)


# --------------------------------------------------------------------------- special cases
def _ellipse_segment_hits(centre, angle, a, b, p, q):
    """Closed-form intersections of a rotated ellipse with segment p-q (world)."""
    c, s = np.cos(angle), np.sin(angle)
    rot_t = np.array([[c, s], [-s, c]])
    p0, d = rot_t @ (p - centre), rot_t @ (q - p)
    qa = (d[0] / a) ** 2 + (d[1] / b) ** 2
    qb = 2.0 * (p0[0] * d[0] / a**2 + p0[1] * d[1] / b**2)
    qc = (p0[0] / a) ** 2 + (p0[1] / b) ** 2 - 1.0
    disc = qb * qb - 4 * qa * qc
    if disc < 0:
        return []
    ts = [(-qb - np.sqrt(disc)) / (2 * qa), (-qb + np.sqrt(disc)) / (2 * qa)]
    return [p + t * (q - p) for t in ts if 0.0 <= t <= 1.0]


def _segment_hits(p, q, verts):
    """Intersections of segment p-q with the closed polygon ``verts`` (world)."""
    hits = []
    for i in range(len(verts)):
        a, b = verts[i], verts[(i + 1) % len(verts)]
        m = np.column_stack([q - p, a - b])
        if abs(np.linalg.det(m)) < 1e-300:
            continue
        t, u = np.linalg.solve(m, a - p)
        if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
            hits.append(p + t * (q - p))
    return hits


def _inside(point, verts):
    return ShapelyPolygon(verts).contains(Point(*point))


def test_more_than_two_intersections_one_region_per_prong():
    # a U-shaped polygon crossed by a long, thin, slightly tilted ellipse through both
    # prongs: two overlap regions of four crossings each; per region the farthest pair
    # gives M and n, and the region with the larger |N1 N2| is reported
    u_shape = Polygon([(0, 0), (3, 0), (3, 2), (2, 2), (2, 1), (1, 1), (1, 2), (0, 2)])
    bar = Ellipse(0.06)
    size_u, pose_u = 1.0, np.array([0.4, -0.2, 0.0])
    verts = u_shape.vertices * size_u + pose_u[:2]
    y_band = 0.5 * (verts[:, 1].max() + verts[4, 1])  # mid-height of the prongs
    pose_bar = np.array([verts[:, 0].mean() + 0.05, y_band, 0.04])
    size_bar = 1.2
    c = GeometricResolver((bar, u_shape)).particle_particle(size_bar, pose_bar, size_u, pose_u)
    a, b = bar.a * size_bar, bar.b * size_bar
    cb, sb = np.cos(pose_bar[2]), np.sin(pose_bar[2])
    bar_verts = pose_bar[:2] + (bar.boundary(1 << 14) * size_bar) @ np.array([[cb, sb], [-sb, cb]])
    hits = []
    for i in range(len(verts)):
        hits += _ellipse_segment_hits(pose_bar[:2], pose_bar[2], a, b, verts[i], verts[(i + 1) % 8])
    hits = np.array(hits)
    assert len(hits) == 8  # both sides of both prongs, twice each
    regions = []
    for prong in (hits[:, 0] < verts[:, 0].mean(), hits[:, 0] > verts[:, 0].mean()):
        h = hits[prong]
        assert len(h) == 4
        d = np.hypot(*(h[:, None, :] - h[None, :, :]).transpose(2, 0, 1))
        i, j = np.unravel_index(np.argmax(d), d.shape)
        mid = 0.5 * (h[i] + h[j])
        t = (h[j] - h[i]) / d[i, j]
        normal = np.array([t[1], -t[0]])
        normal *= np.sign(normal @ (pose_bar[:2] - pose_u[:2]))  # n.(O1 - O2) > 0
        # N1 on the ellipse inside the U, N2 on the U inside the ellipse, nearest to M
        # (the nearest hit of all when none is inside: here the U's boundary)
        p, q = mid - 2.0 * normal, mid + 2.0 * normal
        n1 = _ellipse_segment_hits(pose_bar[:2], pose_bar[2], a, b, p, q)
        n2 = _segment_hits(p, q, verts)
        n1 = [x for x in n1 if _inside(x, verts)] or n1
        n2 = [x for x in n2 if _inside(x, bar_verts)] or n2
        n1 = min(n1, key=lambda x: np.hypot(*(x - mid)))
        n2 = min(n2, key=lambda x: np.hypot(*(x - mid)))
        regions.append((np.hypot(*(n1 - n2)), mid, normal))
    overlap, mid, normal = max(regions, key=lambda r: r[0])
    assert abs(regions[0][0] - regions[1][0]) > 1e-4  # the choice is not a tie
    assert c is not None
    np.testing.assert_allclose(c.point, mid, atol=1e-10)
    np.testing.assert_allclose(c.normal, normal, atol=1e-10)
    # N1 is found on the 16384-gon inside-test of the ellipse: error ~ its sagitta
    assert abs(c.overlap - overlap) < 1e-6
    ref = reference_pair(bar, size_bar, pose_bar, u_shape, size_u, pose_u, N_REF)
    assert ref["n_intersections"] == len(hits)
    assert abs(c.overlap - ref["overlap"]) < 1e-5
    np.testing.assert_allclose(ref["point"], mid, atol=1e-5)


def _comb_case(depth_b):
    """Comb (two teeth, tips at raw heights 0.3 and 0; size 1) above a wide bar whose top
    edge cuts the longer tooth B by depth_b (world units) and the shorter tooth A less."""
    comb = Polygon([(0, 1), (1, 1), (1, 0.3), (2, 0.3), (2, 1), (3, 1), (3, 0), (4, 0),
                    (4, 1), (5, 1), (5, 2), (0, 2)])  # fmt: skip
    bar = Polygon([(0, 0), (7, 0), (7, 1), (0, 1)])
    pose_c = np.array([0.1, 0.7, 0.0])
    v = comb.vertices + pose_c[:2]  # world vertices of the comb (size 1)
    tip_a, tip_b = v[2, 1], v[6, 1]
    assert 0.0 < tip_a - tip_b < depth_b  # the bar's top cuts both teeth, B deeper
    top = tip_b + depth_b
    size_b = 1.5 * np.ptp(v[:, 0]) / np.ptp(bar.vertices[:, 0])  # wider than the comb
    pose_b = np.array([v[:, 0].mean(), top - size_b * bar.vertices[:, 1].max(), 0.0])
    return comb, pose_c, bar, size_b, pose_b, v, top


def test_two_overlap_regions_report_the_deeper_tooth():
    # hand-built non-convex case: each tooth tip inside the bar is one rectangular overlap
    # region; its crossings are the tooth's two sides at the bar's top edge, so M = the
    # tooth's middle at the top edge, n = +y (toward the comb), overlap = that tooth's depth
    for depth_b in (0.15, 0.25):
        comb, pose_c, bar, size_b, pose_b, v, top = _comb_case(depth_b)
        assert v[-1, 1] > top  # the bar stays below the comb's base
        geo = GeometricResolver((comb, bar))
        c = geo.particle_particle(1.0, pose_c, size_b, pose_b)
        assert c is not None
        mid_b = np.array([0.5 * (v[6, 0] + v[7, 0]), top])  # tooth B spans vertices 6-7
        np.testing.assert_allclose(c.overlap, depth_b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(c.point, mid_b, rtol=0, atol=1e-12)
        np.testing.assert_allclose(c.normal, [0.0, 1.0], rtol=0, atol=1e-14)
        ref = reference_pair(comb, 1.0, pose_c, bar, size_b, pose_b, 64)
        assert ref["n_intersections"] == 4
        assert ref["overlap"] == pytest.approx(depth_b, abs=1e-12)
        np.testing.assert_allclose(ref["point"], mid_b, atol=1e-12)
        # swapping the particles reports the same region, n reversed
        s = GeometricResolver((bar, comb)).particle_particle(size_b, pose_b, 1.0, pose_c)
        np.testing.assert_allclose(s.overlap, depth_b, atol=1e-12)
        np.testing.assert_allclose(s.normal, [0.0, -1.0], atol=1e-14)
        # the rule for all crossings at once would take the chord across both teeth
        out = np.zeros((1, 6))
        packed = [_packing.pack_shape(x) for x in (comb, bar)]
        pair_all_crossings(*packed, np.ones(1), pose_c[None], np.array([size_b]),
                           pose_b[None], out)  # fmt: skip
        assert out[0, 2] < v[6, 0] - 0.1  # M between the teeth, not on tooth B


def _circle_jumps(packed, r, theta, n, regions):
    """The cue slides around grain-1 at distance r, rotation theta: steps (index k between
    cue k and k + 1) where the overlap changes by more than 20 step lengths."""
    phi = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    cue = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.full(n, theta)])
    out = np.zeros((n, 6))
    one = np.ones(n)
    pair = _generic_kernels.pair if regions else pair_all_crossings
    pair(packed, packed, one, np.zeros((n, 3)), one, cue, out)
    touching = out[:, 0] > 0.5
    both = touching[1:] & touching[:-1]
    rate = np.where(both, np.abs(np.diff(out[:, 1])), 0.0) / (2.0 * np.pi * r / n)
    return cue, rate


def _smallest_region(outline, pose):
    """Area of the smallest overlap region of grain-1 at the origin and at pose (shapely)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    other = ShapelyPolygon(outline @ np.array([[c, s], [-s, c]]) + pose[:2])
    inter = ShapelyPolygon(outline).intersection(other)
    areas = [g.area for g in getattr(inter, "geoms", [inter]) if g.area > 0]
    return len(areas), min(areas)


def test_region_births_keep_the_overlap_continuous():
    """Grain-1 cue sliding around a grain-1 object (r = 0.96, theta = 1.7, 200,000 steps).

    Bound: sliding the cue by ds moves N2 along n by ds / cos(angle between n and the
    local outline normal at N2), so on smooth parts |d overlap| / ds is set by the
    rough outline's local slopes: at most 6.6 with the per-region rule over the nine
    circles of benchmarks/investigations/rough_contacts.py sweep, and every step of 20
    step lengths or more is a discontinuity (refined 1000x, one sub-step carries > 92 %
    of it); 20 is 3x the steepest smooth slope. At a region birth or death (the smallest
    region below 1e-7 size^2 on one side of the step, where the previous rule jumps) the
    per-region rule must stay below 20; what still jumps is a region splitting or two merging
    (both pieces of finite area; documented in docs/contact-geometry.md).
    """
    packed = _packing.pack_shape(GRAIN)
    outline = GRAIN.boundary(8192)
    cue, old = _circle_jumps(packed, 0.96, 1.7, 200_000, regions=False)
    _, new = _circle_jumps(packed, 0.96, 1.7, 200_000, regions=True)
    births = 0
    for k in np.flatnonzero((old > 20) | (new > 20)):
        (na, sa), (nb, sb) = (
            _smallest_region(outline, cue[k]),
            _smallest_region(outline, cue[k + 1]),
        )
        if na != nb and min(sa, sb) < 1e-7:  # a region born or vanishing over this step
            births += 1
            assert new[k] < 20, (k, old[k], new[k])
        if new[k] > 20:  # what still jumps: a split or merge of regions of finite area
            assert na != nb and min(sa, sb) > 1e-6, (k, na, nb, sa, sb)
    assert births >= 5  # the path really crosses region births (measured: 7)


CONVEX_PAIRS = {
    "pentagon-pentagon": (CONVEX, CONVEX),
    "pentagon-square": (CONVEX, Polygon.regular(4)),
    "ellipse-pentagon": (ELLIPSE, CONVEX),
    "ellipse-ellipse": (Ellipse(0.3), Ellipse(0.3)),
}


@pytest.mark.parametrize("name", list(CONVEX_PAIRS))
def test_convex_pairs_unchanged_by_the_region_rule(name):
    # convex shapes overlap in one convex region: the per-region rule must give the
    # farthest pair over all crossings, bit for bit; half the cases are near-concentric
    # with the cue turned (>= 4 crossings: two congruent ellipses or pentagons sharing a
    # centre cross 4 or 10 times), half from the sampling region
    shape1, shape2 = CONVEX_PAIRS[name]
    rng = np.random.default_rng(31)
    n = 1500
    s1, p1, s2, p2 = sample_pairs(shape1, shape2, 2 * n, rng)
    s1[:n], s2[:n] = 1.0, 1.0
    p2[:n, :2] = p1[:n, :2] + rng.uniform(-0.02, 0.02, (n, 2))
    p2[:n, 2] = p1[:n, 2] + rng.uniform(0.2, 1.0, n) * rng.choice([-1, 1], n)
    packed = [_packing.pack_shape(x) for x in (shape1, shape2)]
    rows = {}
    for regions, pair in ((True, _generic_kernels.pair), (False, pair_all_crossings)):
        rows[regions] = np.zeros((2 * n, 6))
        pair(*packed, s1, p1, s2, p2, rows[regions])
    np.testing.assert_array_equal(rows[True], rows[False])
    assert rows[True][:n, 0].all() and rows[True][n:, 0].sum() > 200
    many = [reference_pair(shape1, 1.0, p1[i], shape2, 1.0, p2[i], 1024)["n_intersections"]
            for i in range(20)]  # fmt: skip
    assert np.mean(np.array(many) >= 4) >= 0.5, many  # the multi-crossing path is exercised


@pytest.mark.parametrize(
    "shape_in, shape_out", [(GRAIN, ELLIPSE), (CONVEX, GRAIN), (ELLIPSE, NOTCHED)]
)
def test_containment_matches_reference(shape_in, shape_out):
    # a small particle well inside a large one, both orders (object inside / cue inside)
    small, big = 0.15, 3.0
    pose_small, pose_big = np.array([0.12, -0.05, 0.4]), np.array([0.0, 0.0, 1.3])
    for first_small in (True, False):
        if first_small:
            args = (shape_in, small, pose_small, shape_out, big, pose_big)
        else:
            args = (shape_out, big, pose_big, shape_in, small, pose_small)
        c = GeometricResolver((args[0], args[3])).particle_particle(*args[1:3], *args[4:6])
        ref = reference_pair(*args, n_vertices=N_REF)
        assert ref is not None and ref["n_intersections"] == 0
        assert c is not None
        o1, o2 = args[2][:2], args[5][:2]
        np.testing.assert_allclose(c.normal, (o1 - o2) / np.hypot(*(o1 - o2)), atol=1e-14)
        assert abs(c.overlap - ref["overlap"]) < 1e-6 * big
        np.testing.assert_allclose(c.point, ref["point"], atol=1e-4 * big)


def test_polygon_features_are_exact():
    # two axis-aligned squares: the lens is a rectangle, I1 and I2 are opposite corners
    square = Polygon([(0, 0), (1, 0), (1, 1), (0, 1)])
    h = 0.5 * np.sqrt(np.pi / 4.0)  # half side at unit equivalent diameter
    off = np.array([2 * h - 0.1, 0.3])
    c = GeometricResolver(square).particle_particle(1.0, (0.0, 0.0, 0.0), 1.0, (*off, 0.0))
    i1, i2 = (
        np.array([h - 0.1, h]),
        np.array([h, off[1] - h]),
    )  # sq2 left/sq1 top, sq1 right/sq2 bottom
    mid = 0.5 * (i1 + i2)
    t = (i2 - i1) / np.hypot(*(i2 - i1))
    n = np.array([t[1], -t[0]])
    n *= np.sign(n @ (0.0 - mid))
    # line mid + s n meets sq1's boundary inside sq2 (right side x = h) and sq2's (left x = h - 0.1)
    s_right, s_left = (h - mid[0]) / n[0], (h - 0.1 - mid[0]) / n[0]
    assert c is not None
    np.testing.assert_allclose(c.point, mid, atol=1e-14)
    np.testing.assert_allclose(c.normal, n, atol=1e-14)
    assert abs(c.overlap - abs(s_right - s_left)) < 1e-14


def test_pack_shape_rejects_unknown_shapes():
    with pytest.raises(InputError, match="Ellipse, FourierShape or Polygon"):
        _packing.pack_shape(object())


# --------------------------------------------------------------------------- packed tables
def test_fourier_support_matches_dense_boundary():
    # hull binary search + refinement vs brute force over the exact series boundary
    sp = _packing.pack_shape(GRAIN)
    fine = GRAIN.boundary(1 << 16)
    phi = np.random.default_rng(3).uniform(0.0, 2.0 * np.pi, 500)
    worst = 0.0
    for a in phi:
        d = np.array([np.cos(a), np.sin(a)])
        h, px, py = _support._support(sp, d[0], d[1])
        assert abs(px * d[0] + py * d[1] - h) < 1e-15
        worst = max(worst, abs(h - np.max(fine @ d)))
        assert _support._support_bound(sp, d[0], d[1]) >= h
    chord = 2.0 * np.pi * GRAIN.bounding_radius / (1 << 16)
    assert worst < 1e-9 + chord**2 * 10.0, worst  # Hermite error + sagitta of the dense reference


@numba.njit(cache=True)
def _seeded_against_search(sp, directions):
    """Per direction: (|h - h_search|, |p - p_search|, bound - h_search, found by the seeds)."""
    out = np.empty((len(directions), 4))
    for i in range(len(directions)):
        dx, dy = directions[i, 0], directions[i, 1]
        h, px, py = _support._support(sp, dx, dy)
        hs, u = _support._fourier_support_search(sp, dx, dy)
        qx, qy = _shape_layout._point(sp, 0, u)
        found = _support._seeded_support_point(sp, dx, dy)[0]
        out[i, 0], out[i, 1] = abs(h - hs), np.hypot(px - qx, py - qy)
        out[i, 2] = _support._support_bound(sp, dx, dy) - hs
        out[i, 3] = 1.0 if found else 0.0
    return out


def test_seeded_support_is_the_search():
    """The support seeds' Newton start (and its one-step acceptance) against the hull search
    it replaces, on 1e5 random directions plus every bin's edges, middle and the directions
    1e-12 either side of each edge; and the seeds' bound is above h and tight."""
    sp = _packing.pack_shape(GRAIN)
    bins = _shape_layout._SEED_BINS
    edges = np.arange(bins) * 4.0 / bins
    a = np.random.default_rng(5).uniform(0.0, 4.0, 100_000)
    a = np.r_[a, edges, edges + 2.0 / bins, edges + 1e-12, edges + 4.0 - 1e-12] % 4.0
    directions = np.array([_shape_layout._direction(x) for x in a])
    got = _seeded_against_search(sp, directions)
    assert got[:, 0].max() <= 1e-15  # support values
    assert got[:, 1].max() <= 1e-13, got[:, 1].max()  # support points (unit frame)
    assert got[:, 2].min() >= 0.0  # the bound is an upper bound
    assert np.quantile(got[:, 2], 0.99) <= 1e-6  # and tight enough to reject
    seeds = sp[int(sp[_shape_layout._OFF_SEED]) :][: _shape_layout._SEED_W * bins]
    nan_bins = np.isnan(seeds[:: _shape_layout._SEED_W]).mean()
    assert got[:, 3].mean() >= 0.97 and nan_bins <= 0.02  # the seeds serve nearly all of them


def test_fourier_speed_blocks_bound_the_walked_curve():
    # the local step limit is safe only if each block's bound covers the curve's true speed
    sp = _packing.pack_shape(GRAIN)
    nblk = int(sp[_shape_layout._NBLK])
    blocks = sp[int(sp[_shape_layout._OFF_BLK]) :][:nblk]
    u = np.linspace(0.0, 4.0, 1 << 18, endpoint=False)
    du = 1e-7
    pts = np.array([_shape_layout._point(sp, 0, x) for x in np.r_[u, u + du]])
    speed = np.hypot(*(pts[len(u) :] - pts[: len(u)]).T) / du
    b = (u / (4.0 / nblk)).astype(int)
    assert np.all(speed <= blocks[b])  # block b's entry covers blocks b and b + 1
    assert np.all(speed <= blocks[(b - 1) % nblk])
    assert np.max(speed / blocks[b]) > 0.9  # and is not uselessly loose
