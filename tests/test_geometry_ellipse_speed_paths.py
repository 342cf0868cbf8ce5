"""The fast paths of the exact ellipse kernel against high-precision (mpmath) references.

- the quartic root isolation (Taylor-parabola Newton starts, small-step stop) on
  quartics with close root pairs, four real roots and wide root ranges: roots as
  accurate as float64 evaluation allows (error bound from the condition number);
- dense-packing-like shallow contacts (overlaps 1e-6 .. 1e-2 of the size, where
  the shapely reference of tests/test_geometry_ellipse.py cannot resolve the
  overlap): an independent mpmath construction (intersections as roots of the
  implicit function of ellipse 2 along ellipse 1's parametric boundary, 40 digits)
  with the same rules (farthest pair, chord normal, line hits).
"""

import mpmath as mp
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from mldem import Ellipse, GeometricResolver
from mldem.geometry import _ellipse_kernels
from mldem.geometry._ellipse_kernels import _quartic_real_roots
from mldem.geometry.records import FEATURE_WIDTH
from mldem.geometry.sampling_region import sample_pair_cases

EPS = np.finfo(float).eps


def _quartic_from_roots(real, pairs):
    """Float coefficients (p4..p0) of prod (u - r) prod ((u - re)^2 + im^2)."""
    c = np.array([1.0])
    for r in real:
        c = np.polymul(c, [1.0, -r])
    for re, im in pairs:
        c = np.polymul(c, [1.0, -2.0 * re, re * re + im * im])
    return c


def _quartic_cases(rng, n):
    cases = []
    for k in range(n):
        kind = k % 4
        centre = rng.uniform(-2.0, 2.0)
        sep = 10.0 ** rng.uniform(-5.0, -1.0)
        cplx = (rng.uniform(-3.0, 3.0), rng.uniform(0.05, 2.0))
        if kind == 0:  # close real pair + complex pair (shallow contact)
            c = _quartic_from_roots([centre - sep, centre + sep], [cplx])
        elif kind == 1:  # two close pairs: four real roots
            other = centre + rng.choice([-1.0, 1.0]) * rng.uniform(0.1, 3.0)
            c = _quartic_from_roots([centre - sep, centre + sep, other - sep, other + sep], [])
        elif kind == 2:  # spread real roots, wide range
            c = _quartic_from_roots(np.sort(rng.uniform(-50.0, 50.0, 2)), [cplx])
        else:  # no real roots, one pair near the axis
            c = _quartic_from_roots([], [cplx, (centre, sep)])
        cases.append(c * 10.0 ** rng.uniform(-3.0, 3.0))  # overall scale must not matter
    return cases


def _reference_real_roots(coef):
    """Real roots of the float-coefficient quartic, 50 digits, ascending."""
    with mp.workdps(50):
        roots = mp.polyroots([mp.mpf(float(x)) for x in coef], maxsteps=400, extraprec=400)
        return sorted(float(r.real) for r in roots if abs(r.imag) < mp.mpf(10) ** -30)


def test_quartic_roots_as_accurate_as_float_evaluation_allows():
    """Count exact; each root within 64 condition-number units of the true root:
    |du| <= 64 eps sum_k |p_k u^k| / |p'(u)| (the float64 evaluation error of p over
    its slope), i.e. no bisection-limited or early-stopped roots."""
    rng = np.random.default_rng(3)
    w = np.zeros(48)
    worst = 0.0
    for coef in _quartic_cases(rng, 200):
        ref = _reference_real_roots(coef)
        n = _quartic_real_roots(*coef, w)
        assert n == len(ref), (coef, ref, w[20 : 20 + n])
        got = w[20 : 20 + n]
        assert np.all(np.diff(got) > 0.0)
        for u, r in zip(got, ref, strict=True):
            scale = np.polyval(np.abs(coef), abs(r))
            slope = abs(np.polyval(np.polyder(coef), r))
            units = abs(u - r) / (EPS * scale / slope)
            worst = max(worst, units)
            assert units <= 64.0, (coef, u, r, units)
    print("worst root error in condition-number units:", worst)


def _touch_distance(e, s1, a1, s2, a2, phi):
    """Exact centroid distance along phi at which the two ellipses touch (Minkowski sum
    radial function with the exact support functions)."""

    def h(angle):
        return np.hypot(e.a * np.cos(angle), e.b * np.sin(angle))

    def objective(psi):
        return (s1 * h(psi - a1) + s2 * h(psi + np.pi - a2)) / np.cos(psi - phi)

    grid = phi + np.linspace(-1.5, 1.5, 3001)
    k = int(np.argmin(objective(grid)))
    res = minimize_scalar(objective, bounds=(grid[k - 1], grid[k + 1]), method="bounded",
                          options=dict(xatol=1e-13))  # fmt: skip
    return res.fun


def _mp_contact(e, s1, p1, s2, p2):
    """[overlap, px, py, nx, ny] at 40 digits, or None when fewer than two intersections."""
    with mp.workdps(40):
        a1, b1, a2, b2 = (mp.mpf(float(v)) for v in (e.a * s1, e.b * s1, e.a * s2, e.b * s2))
        x1, y1, t1 = (mp.mpf(float(v)) for v in p1)
        x2, y2, t2 = (mp.mpf(float(v)) for v in p2)
        c1, sn1, c2, sn2 = mp.cos(t1), mp.sin(t1), mp.cos(t2), mp.sin(t2)

        def on1(t):
            ex, ey = a1 * mp.cos(t), b1 * mp.sin(t)
            return x1 + c1 * ex - sn1 * ey, y1 + sn1 * ex + c1 * ey

        def implicit(px, py, c, s, a, b, cx, cy):
            rx, ry = px - cx, py - cy
            return ((c * rx + s * ry) / a) ** 2 + ((-s * rx + c * ry) / b) ** 2 - 1

        def g(t):
            return implicit(*on1(t), c2, sn2, a2, b2, x2, y2)

        # brackets from a float64 scan of g, roots refined at 40 digits
        t = np.linspace(0.0, 2.0 * np.pi, 1 << 16, endpoint=False)
        ex, ey = float(a1) * np.cos(t), float(b1) * np.sin(t)
        c1f, s1f, c2f, s2f = np.cos(p1[2]), np.sin(p1[2]), np.cos(p2[2]), np.sin(p2[2])
        rx = p1[0] + c1f * ex - s1f * ey - p2[0]
        ry = p1[1] + s1f * ex + c1f * ey - p2[1]
        gf = ((c2f * rx + s2f * ry) / float(a2)) ** 2 + ((-s2f * rx + c2f * ry) / float(b2)) ** 2
        sign = gf < 1.0
        idx = np.flatnonzero(sign != np.roll(sign, -1))
        step = 2.0 * np.pi / len(t)
        roots = [mp.findroot(g, (mp.mpf(t[k]), mp.mpf(t[k]) + step), solver="anderson")
                 for k in idx]  # fmt: skip
        if len(roots) < 2:
            return None
        pts = [on1(r) for r in roots]
        pairs = [(i, j) for i in range(len(pts)) for j in range(i + 1, len(pts))]
        i, j = max(pairs, key=lambda ij: (pts[ij[1]][0] - pts[ij[0]][0]) ** 2
                   + (pts[ij[1]][1] - pts[ij[0]][1]) ** 2)  # fmt: skip
        (ax, ay), (bx, by) = pts[i], pts[j]
        chord = mp.sqrt((bx - ax) ** 2 + (by - ay) ** 2)
        nx, ny = (by - ay) / chord, -(bx - ax) / chord
        mx, my = (ax + bx) / 2, (ay + by) / 2
        if nx * (x1 - mx) + ny * (y1 - my) < 0:
            nx, ny = -nx, -ny

        def hit(c, s, a, b, cx, cy, other):
            """Line M + s n meets this ellipse: the hit inside the other, nearest to M."""
            rx, ry = mx - cx, my - cy
            qx, qy = (c * rx + s * ry) / a, (-s * rx + c * ry) / b
            vx, vy = (c * nx + s * ny) / a, (-s * nx + c * ny) / b
            qa, qb, qc = vx * vx + vy * vy, qx * vx + qy * vy, qx * qx + qy * qy - 1
            sq = mp.sqrt(max(qb * qb - qa * qc, 0))
            cands = [(-qb - sq) / qa, (-qb + sq) / qa]
            inside = [implicit(mx + sk * nx, my + sk * ny, *other) <= 0 for sk in cands]
            return min(zip(cands, inside, strict=True), key=lambda ci: (not ci[1], abs(ci[0])))[0]

        e1 = (c1, sn1, a1, b1, x1, y1)
        e2 = (c2, sn2, a2, b2, x2, y2)
        d = abs(hit(*e1, e2) - hit(*e2, e1))
        return np.array([float(v) for v in (d, mx, my, nx, ny)])


def _shallow_pairs(rng, n, e):
    """Packing-like pairs: sizes 0.04-0.06 m, placed at the exact touch distance times
    (1 - eps), eps log-uniform in [1e-6, 1e-2]; half nearly aligned (|angle| < 0.1)."""
    s1, s2 = rng.uniform(0.04, 0.06, n), rng.uniform(0.04, 0.06, n)
    aligned = np.arange(n) % 2 == 0
    a1 = np.where(aligned, rng.uniform(-0.1, 0.1, n), rng.uniform(0.0, 2.0 * np.pi, n))
    a2 = np.where(aligned, rng.uniform(-0.1, 0.1, n), rng.uniform(0.0, 2.0 * np.pi, n))
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    push = 10.0 ** rng.uniform(-6.0, -2.0, n)
    x1 = rng.uniform(-1.0, 1.0, (n, 2))
    dist = np.array([_touch_distance(e, s1[i], a1[i], s2[i], a2[i], phi[i]) for i in range(n)])
    x2 = x1 + ((1.0 - push) * dist)[:, None] * np.column_stack([np.cos(phi), np.sin(phi)])
    return s1, np.column_stack([x1, a1]), s2, np.column_stack([x2, a2]), push


@pytest.mark.parametrize("seed", [4, 5])
def test_shallow_contacts_match_high_precision_reference(seed):
    e = Ellipse(0.5)
    s1, p1, s2, p2, push = _shallow_pairs(np.random.default_rng(seed), 40, e)
    batch = GeometricResolver(e).particle_particle(s1, p1, s2, p2)
    assert np.all(batch.touching)
    err = dict(overlap=0.0, point=0.0, normal=0.0)
    for i in range(len(s1)):
        ref = _mp_contact(e, s1[i], p1[i], s2[i], p2[i])
        assert ref is not None
        small = min(s1[i], s2[i])
        # the overlaps span four decades: compare each to its own size too
        assert ref[0] > 0.1 * push[i] * small
        err["overlap"] = max(err["overlap"], abs(batch.overlap[i] - ref[0]) / ref[0])
        err["point"] = max(err["point"], np.hypot(*(batch.point[i] - ref[1:3])) / small)
        err["normal"] = max(err["normal"], np.hypot(*(batch.normal[i] - ref[3:5])))
    print(err)
    # overlap to 1e-8 of itself even at 1e-6 of the size (shapely resolves ~1e-8 of the size)
    assert err["overlap"] < 1e-8
    assert err["point"] < 1e-12
    assert err["normal"] < 1e-9


def test_threaded_and_serial_paths_agree_bitwise():
    """The prange path (batches >= THREADED_KERNEL_MIN_ROWS) runs the same per-pair code."""
    e = Ellipse(0.5)
    cases = sample_pair_cases(e, e, 5000, np.random.default_rng(6))
    cases = tuple(np.ascontiguousarray(a, dtype=float) for a in cases)
    semi = np.array([e.a, e.b])
    serial, threaded = np.zeros((5000, FEATURE_WIDTH)), np.zeros((5000, FEATURE_WIDTH))
    _ellipse_kernels._ellipse_ellipse_rows(semi, semi, *cases, serial, 0, 5000)
    _ellipse_kernels._ellipse_ellipse_parallel(semi, semi, *cases, threaded)
    assert serial[:, 0].sum() > 500
    assert np.array_equal(serial, threaded)


@pytest.mark.parametrize("turn", [0.0, np.pi, -np.pi])
def test_coincident_ellipses_give_the_containment_contact(turn):
    """Same ellipse twice (also turned by pi: the same set): Q vanishes identically, the
    containment rule applies with n = (1, 0): overlap = twice the support along x
    (this raised ZeroDivisionError before)."""
    e = Ellipse(0.4)
    geo = GeometricResolver(e)
    for angle in (0.0, 0.3, 1.2, 2.5):
        size = 0.05
        pose = [0.2, -0.1, angle]
        c = geo.particle_particle(size, pose, size, [0.2, -0.1, angle + turn])
        width = 2.0 * size * np.hypot(e.a * np.cos(angle), e.b * np.sin(angle))
        assert c is not None
        assert np.allclose(c.normal, [1.0, 0.0])
        assert c.overlap == pytest.approx(width, rel=1e-12)
        assert np.allclose(c.point, pose[:2], atol=1e-12 * size)
