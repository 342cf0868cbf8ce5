"""Exact ellipse kernels against the shapely reference, closed forms and invariances."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from mldem import Contact, ContactBatch, Ellipse, GeometricResolver
from mldem.errors import InputError
from tests.reference.cases import sample_pairs, sample_walls
from tests.reference.shapely_reference import reference_pair, reference_wall

NEAR_TANGENT = 1e-6  # |overlap| below this times the smaller size: status may differ
PAIR_TYPES = [(0.5, 0.5), (0.3, 0.8)]


def compare_pairs(aspects, n, n_vertices, seed):
    """Max errors (overlap, point, normal; relative to the smaller size) over n sampled pairs."""
    e1, e2 = Ellipse(aspects[0]), Ellipse(aspects[1])
    s1, p1, s2, p2 = sample_pairs(e1, e2, n, np.random.default_rng(seed))
    batch = GeometricResolver((e1, e2)).particle_particle(s1, p1, s2, p2)
    err = dict(overlap=0.0, point=0.0, normal=0.0, status=0, touching=0)
    err.update(near_tangent=0, near_tangent_status_differs=0)
    for i in range(n):
        ref = reference_pair(e1, s1[i], p1[i], e2, s2[i], p2[i], n_vertices)
        small = min(s1[i], s2[i])
        ref_overlap = 0.0 if ref is None else ref["overlap"]
        if ref is None and not batch.touching[i]:
            continue
        if max(ref_overlap, batch.overlap[i]) < NEAR_TANGENT * small:
            err["near_tangent"] += 1
            err["near_tangent_status_differs"] += int((ref is not None) != batch.touching[i])
            continue
        if (ref is not None) != batch.touching[i]:
            err["status"] += 1
            continue
        err["touching"] += 1
        err["overlap"] = max(err["overlap"], abs(ref["overlap"] - batch.overlap[i]) / small)
        err["point"] = max(err["point"], np.hypot(*(ref["point"] - batch.point[i])) / small)
        err["normal"] = max(err["normal"], np.hypot(*(ref["normal"] - batch.normal[i])))
    return err


def compare_walls(aspect, n, n_vertices, seed):
    shape = Ellipse(aspect)
    size, pose, alpha, d_o = sample_walls(shape, n, np.random.default_rng(seed))
    batch = GeometricResolver(shape).particle_wall(size, pose, alpha, d_o)
    err = dict(overlap=0.0, point=0.0, normal=0.0, status=0, touching=0)
    err.update(near_tangent=0, near_tangent_status_differs=0)
    for i in range(n):
        ref = reference_wall(shape, size[i], pose[i], alpha[i], d_o[i], n_vertices)
        ref_overlap = 0.0 if ref is None else ref["overlap"]
        if ref is None and not batch.touching[i]:
            continue
        if max(ref_overlap, batch.overlap[i]) < NEAR_TANGENT * size[i]:
            err["near_tangent"] += 1
            err["near_tangent_status_differs"] += int((ref is not None) != batch.touching[i])
            continue
        if (ref is not None) != batch.touching[i]:
            err["status"] += 1
            continue
        err["touching"] += 1
        err["overlap"] = max(err["overlap"], abs(ref["overlap"] - batch.overlap[i]) / size[i])
        err["point"] = max(err["point"], np.hypot(*(ref["point"] - batch.point[i])) / size[i])
        err["normal"] = max(err["normal"], np.hypot(*(ref["normal"] - batch.normal[i])))
    return err


def assert_agrees(err, n_min_touching):
    print(err)
    assert err["status"] == 0
    assert err["touching"] >= n_min_touching
    assert err["overlap"] < 1e-6
    assert err["point"] < 1e-6
    assert err["normal"] < 1e-6


@pytest.mark.parametrize("aspects", PAIR_TYPES)
def test_pairs_match_reference(aspects):
    assert_agrees(compare_pairs(aspects, 300, 8192, seed=1), 40)


@pytest.mark.parametrize("aspect", [0.5, 0.3])
def test_walls_match_reference(aspect):
    assert_agrees(compare_walls(aspect, 300, 4096, seed=2), 80)


@pytest.mark.slow
@pytest.mark.parametrize("aspects", PAIR_TYPES)
def test_pairs_match_reference_full(aspects):
    assert_agrees(compare_pairs(aspects, 2000, 16384, seed=10), 300)


@pytest.mark.slow
@pytest.mark.parametrize("aspect", [0.5, 0.3])
def test_walls_match_reference_full(aspect):
    assert_agrees(compare_walls(aspect, 2000, 16384, seed=20), 500)


def test_four_intersections_and_containment_match_reference():
    shape = Ellipse(0.3)
    geo = GeometricResolver(shape)
    cases = [
        (1.0, [0.0, 0.0, 0.0], 1.0, [0.02, 0.01, np.pi / 2]),  # crossed: 4 intersections
        (1.0, [0.1, 0.0, 0.2], 1.3, [0.0, 0.05, 0.5]),  # 4 intersections, sizes differ
        (0.4, [0.05, 0.02, 0.3], 1.8, [0.0, 0.0, 0.1]),  # 1 inside 2
        (1.8, [0.0, 0.0, 0.1], 0.4, [0.05, 0.02, 0.3]),  # 2 inside 1
        (0.4, [0.0, 0.0, 0.3], 1.8, [0.0, 0.0, 0.1]),  # concentric: normal along x
    ]
    for s1, p1, s2, p2 in cases:
        ref = reference_pair(shape, s1, p1, shape, s2, p2, 16384)
        c = geo.particle_particle(s1, p1, s2, p2)
        assert ref is not None and c is not None
        assert c.overlap == pytest.approx(ref["overlap"], abs=1e-6 * min(s1, s2))
        assert np.allclose(c.point, ref["point"], atol=1e-6 * min(s1, s2))
        assert np.allclose(c.normal, ref["normal"], atol=1e-6)
        assert np.all(np.isfinite(c.point))


def exact_touch_distance(e1, s1, a1, e2, s2, a2, phi):
    """Centroid distance along phi at which two convex ellipses touch: radial function of
    the Minkowski sum, min over v of (h1(v) + h2(-v)) / (v.u), with exact support functions."""

    def h(e, angle):
        return np.hypot(e.a * np.cos(angle), e.b * np.sin(angle))

    def objective(psi):
        return (s1 * h(e1, psi - a1) + s2 * h(e2, psi + np.pi - a2)) / np.cos(psi - phi)

    grid = phi + np.linspace(-1.5, 1.5, 3001)
    k = int(np.argmin(objective(grid)))
    res = minimize_scalar(objective, bounds=(grid[k - 1], grid[k + 1]), method="bounded",
                          options=dict(xatol=1e-12))  # fmt: skip
    return res.fun


def test_tangency_scan_is_continuous():
    """Fig. 27 scan: at the contact threshold the overlap is ~0, then grows smoothly."""
    e1, e2 = Ellipse(0.5), Ellipse(0.5)
    geo = GeometricResolver((e1, e2))
    s1, s2, a1, a2 = 1.0, 1.4, 0.4, 1.3
    phi = np.linspace(0.0, 2.0 * np.pi, 120, endpoint=False)
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    n = len(phi)

    def contact(dist):
        pose2 = np.column_stack([dist[:, None] * u, np.full(n, a2)])
        return geo.particle_particle(s1, [0.0, 0.0, a1], s2, pose2)

    lo = np.full(n, 0.5 * (e1.b * s1 + e2.b * s2))
    hi = np.full(n, 1.01 * (e1.a * s1 + e2.a * s2))
    assert np.all(contact(lo).touching) and not np.any(contact(hi).touching)
    for _ in range(60):  # bisection on the centroid distance, all directions at once
        mid = 0.5 * (lo + hi)
        touching = contact(mid).touching
        lo, hi = np.where(touching, mid, lo), np.where(touching, hi, mid)
    at = contact(lo)
    assert np.all(at.touching) and np.all(at.overlap <= 1e-9 * s1)
    exact = [exact_touch_distance(e1, s1, a1, e2, s2, a2, p) for p in phi[::10]]
    assert np.allclose(lo[::10], exact, rtol=1e-9)
    overlaps = [at.overlap]
    for k in range(1, 30):  # push together by small steps
        step = contact(lo - 1e-7 * k * s1)
        assert np.all(step.touching)
        overlaps.append(step.overlap)
    ov = np.array(overlaps)  # (steps, directions)
    assert np.all(np.diff(ov, axis=0) > 0.0)
    # smooth: approach rate (overlap per unit push) nearly constant after the first steps
    rate = np.diff(ov, axis=0) / 1e-7
    assert np.all(np.ptp(rate[2:], axis=0) < 0.05 * rate.mean(axis=0))


def random_config(rng, n):
    e = Ellipse(0.4)
    return (e, *sample_pairs(e, e, n, rng))


def rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def test_translation_rotation_scaling_invariance():
    rng = np.random.default_rng(7)
    e, s1, p1, s2, p2 = random_config(rng, 400)
    geo = GeometricResolver(e)
    base = geo.particle_particle(s1, p1, s2, p2)
    shift, turn, scale = np.array([3.0, -1.5]), 0.83, 2.5
    rot = rotation(turn)

    def move(p):
        xy = (p[:, :2] @ rot.T + shift) * scale
        return np.column_stack([xy, p[:, 2] + turn])

    moved = geo.particle_particle(s1 * scale, move(p1), s2 * scale, move(p2))
    t = base.touching
    assert np.array_equal(t, moved.touching) and t.sum() > 50
    assert np.allclose(moved.overlap[t], scale * base.overlap[t], atol=1e-9)
    assert np.allclose(moved.point[t], (base.point[t] @ rot.T + shift) * scale, atol=1e-9)
    assert np.allclose(moved.normal[t], base.normal[t] @ rot.T, atol=1e-9)


def test_swap_flips_normal_and_tangent():
    rng = np.random.default_rng(8)
    e, s1, p1, s2, p2 = random_config(rng, 400)
    geo = GeometricResolver(e)
    a = geo.particle_particle(s1, p1, s2, p2)
    b = geo.particle_particle(s2, p2, s1, p1)
    t = a.touching
    assert np.array_equal(t, b.touching)
    assert np.allclose(a.overlap[t], b.overlap[t], atol=1e-12)
    assert np.allclose(a.point[t], b.point[t], atol=1e-12)
    assert np.allclose(a.normal[t], -b.normal[t], atol=1e-12)
    assert np.allclose(a.tangent[t], -b.tangent[t], atol=1e-12)
    # conventions: normal toward particle 1, unit length, tangent = normal rotated ccw
    assert np.all(np.einsum("ij,ij->i", a.normal[t], a.branch1[t]) > 0)
    assert np.allclose(np.hypot(*a.normal[t].T), 1.0)
    assert np.allclose(a.tangent[t], np.column_stack([-a.normal[t, 1], a.normal[t, 0]]))
    assert np.allclose(a.branch2[t], p2[t, :2] - a.point[t])


def test_scalar_and_batch_agree():
    rng = np.random.default_rng(9)
    e, s1, p1, s2, p2 = random_config(rng, 50)
    geo = GeometricResolver(e)
    batch = geo.particle_particle(s1, p1, s2, p2)
    assert isinstance(batch, ContactBatch) and len(batch) == 50
    for i in range(50):
        c = geo.particle_particle(float(s1[i]), p1[i], float(s2[i]), p2[i])
        assert (c is None) == (not batch.touching[i])
        if c is not None:
            assert isinstance(c, Contact)
            assert c.overlap == batch.overlap[i]
            assert np.array_equal(c.point, batch.point[i])
            assert np.array_equal(c.normal, batch.normal[i])
    size, pose, alpha, d_o = sample_walls(e, 50, rng)
    wb = geo.particle_wall(size, pose, alpha, d_o)
    for i in range(50):
        c = geo.particle_wall(float(size[i]), pose[i], float(alpha[i]), float(d_o[i]))
        assert (c is None) == (not wb.touching[i])
        if c is not None:
            assert c.overlap == wb.overlap[i] and c.branch2 is None


@pytest.mark.parametrize("bad", [np.nan, np.inf, -1.0, 0.0])
def test_bad_sizes_and_poses_raise(bad):
    geo = GeometricResolver(Ellipse(0.5))
    with pytest.raises(InputError, match="size"):
        geo.particle_particle(bad, [0, 0, 0], 1.0, [0.5, 0, 0])
    with pytest.raises(InputError, match="size"):
        geo.particle_wall(bad, [0, 0, 0], 0.0, 0.0)
    if not np.isfinite(bad):
        with pytest.raises(InputError, match="pose"):
            geo.particle_particle(1.0, [0, bad, 0], 1.0, [0.5, 0, 0])
        with pytest.raises(InputError, match="wall"):
            geo.particle_wall(1.0, [0, 0, 0], bad, 0.0)


def test_wall_closed_form_for_circle():
    """Circle of radius r at height y above the wall y = 0 (alpha = 0, d_o = 0)."""
    geo = GeometricResolver(Ellipse(1.0))
    for y, side in ((0.3, 1.0), (-0.2, -1.0)):
        c = geo.particle_wall(1.0, [1.0, y, 0.7], 0.0, 0.0)
        assert c.overlap == pytest.approx(0.5 - abs(y), abs=1e-14)
        assert np.allclose(c.normal, [0.0, side])
        # A = (1, y - side r), N = (1, 0): M halfway
        assert np.allclose(c.point, [1.0, 0.5 * (y - side * 0.5)], atol=1e-14)
    assert geo.particle_wall(1.0, [1.0, 0.5, 0.0], 0.0, 0.0) is None
