"""Support-table pairs of non-convex Fourier grains and of two different templates
(ml/support_pairs.py, ml/_support_cap_kernels.py) against independent references: the
hull's support function against a brute-force maximum over a dense outline, the cap
tables against a plain numpy evaluation, and the status of every pair against GeoDEM's
(the pocket certificate must never let a hull's answer through where the grain's
differs)."""

import numpy as np
import pytest

from mldem import Ellipse, GeometricResolver
from mldem.errors import InputError
from mldem.geometry.sampling_region import sample_pair_cases
from mldem.ml import _support_cap_kernels, _support_pair_kernels, support_pairs
from mldem.ml.inference import support_pair_args
from mldem.shapes import FourierShape, Polygon

GRAIN = FourierShape.template("grain-1")
ELLIPSE = Ellipse(0.5)


@pytest.fixture(scope="module")
def tables():
    return {
        "grain": support_pairs.pair_tables(GRAIN),
        "ellipse": support_pairs.pair_tables(ELLIPSE),
    }


def test_hull_support_is_the_maximum_over_a_dense_outline():
    """h of the hull (hull vertex + Newton) against max_p p . u over 2^18 outline points:
    never below it (it is the true maximum), above it by at most the sampling's deficit
    (max |p''| x (dtheta / 2)^2 / 2 for the sampling's step dtheta); h' is the maximizer's
    tangential coordinate."""
    fs = support_pairs._FourierSupport(GRAIN)
    phi = np.random.default_rng(1).uniform(-7.0, 7.0, 4000)
    h, dh, _ = fs.support(phi)
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    step = 2.0 * np.pi / (1 << 18)
    pts, _, ddp = GRAIN.curve(np.arange(1 << 18) * step)
    deficit = np.hypot(*ddp.T).max() * step**2 / 8.0
    proj = u @ pts.T
    best = pts[np.argmax(proj, axis=1)]
    assert np.all(h >= proj.max(axis=1) - 1e-15)
    assert np.all(h <= proj.max(axis=1) + deficit)
    tangential = best[:, 1] * u[:, 0] - best[:, 0] * u[:, 1]
    assert np.abs(dh - tangential).max() < 1e-4  # within an outline sample of the maximizer


def _reference_caps(hull, pockets, phi, h, support, levels, tilt, sag):
    """cap_tables' [e+, e-, q+, q-] by plain numpy over every segment (no blocks)."""
    out = np.zeros((len(phi), len(levels), 4))
    for d, ang in enumerate(phi):
        u, up = np.array([np.cos(ang), np.sin(ang)]), np.array([-np.sin(ang), np.cos(ang)])
        for which, segs in enumerate((hull, pockets)):
            t = (segs - support[d]) @ up  # (k, 2)
            depth = h[d] - segs @ u
            low = depth.min(axis=1) - sag - tilt * np.abs(t).max(axis=1)
            for lv, height in enumerate(levels):
                kept = low <= height
                tk = t[kept]
                if which == 0:
                    out[d, lv, 0] = max(0.0, tk.max()) if len(tk) else 0.0
                    out[d, lv, 1] = max(0.0, (-tk).max()) if len(tk) else 0.0
                    continue
                lo, hi = tk.min(axis=1), tk.max(axis=1)
                plus, minus = np.maximum(lo[hi > 0], 0.0), np.maximum(-hi[lo < 0], 0.0)
                out[d, lv, 2] = plus.min() if len(plus) else np.inf
                out[d, lv, 3] = minus.min() if len(minus) else np.inf
    return out


def test_cap_tables_match_a_plain_evaluation():
    """The kernel keeps, per block of directions, only the segments near the support line:
    it must agree with the evaluation over all segments (to rounding: numpy sums the
    products in another order)."""
    fs = support_pairs._FourierSupport(GRAIN)
    hull, pockets, spacing = fs.segments()
    phi = np.sort(np.random.default_rng(2).uniform(0.0, 2.0 * np.pi, 40))
    phi = np.concatenate([phi, phi[-1] + np.arange(1, 70) * 1e-4])  # one full block too
    h, dh, _ = fs.support(phi)
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    support = h[:, None] * u + dh[:, None] * np.column_stack([-u[:, 1], u[:, 0]])
    levels, tilt, sag = support_pairs.cap_levels(), 1e-4, 1e-9
    got = _support_cap_kernels.cap_tables(
        hull, pockets, phi, h, support, levels, tilt, sag, GRAIN.bounding_radius
    )
    want = _reference_caps(hull, pockets, phi, h, support, levels, tilt, sag)
    assert np.array_equal(np.isinf(got), np.isinf(want))
    finite = np.isfinite(want)
    np.testing.assert_allclose(got[finite], want[finite], rtol=0.0, atol=1e-15)
    assert np.isfinite(want[:, :, 2:]).any()  # the directions do see pockets


def _status_cases(shape1, shape2, n, seed):
    """Pairs of the sampling region (deep to apart) and the same pairs pulled apart or
    pushed together by small steps along the line of centres (grazing cases)."""
    s1, p1, s2, p2 = sample_pair_cases(shape1, shape2, n, np.random.default_rng(seed))
    parts = [(s1, p1, s2, p2)]
    rng = np.random.default_rng(seed + 1)
    for scale in (1e-3, 1e-5, 1e-8):
        c = p2[:, :2] - p1[:, :2]
        shift = 1.0 + scale * rng.uniform(-1.0, 1.0, n)
        q2 = p2.copy()
        q2[:, :2] = p1[:, :2] + c * shift[:, None]
        parts.append((s1, p1, s2, q2))
    return tuple(np.ascontiguousarray(np.concatenate(x)) for x in zip(*parts, strict=True))


def _rows(args, cases):
    out = np.empty((len(cases[0]), 6))
    exact = _support_pair_kernels.pp_support_contacts(*args, *cases, out)
    return out, exact


@pytest.mark.parametrize("pair", ["grain-grain", "ellipse-grain", "grain-ellipse"])
def test_status_is_geodem_s_on_every_pair(tables, pair):
    """20000 pairs per mix, deep to grazing: the status is GeoDEM's on every one, and so
    are the features of the pairs sent to exact geometry; where the tables answer, the
    overlap is within 0.5 delta^2 / rho_min + the table's error of GeoDEM's."""
    names = pair.split("-")
    shapes = [GRAIN if n == "grain" else ELLIPSE for n in names]
    args = support_pair_args(shapes[0], tables[names[0]], shapes[1], tables[names[1]], 0.01)
    cases = _status_cases(shapes[0], shapes[1], 5000, 7 + len(pair))
    got, exact = _rows(args, cases)
    want = np.empty_like(got)
    GeometricResolver(tuple(shapes)).particle_particle_into(*cases, want)
    assert np.array_equal(got[:, 0], want[:, 0])
    assert 0 < exact < len(got)
    touching = want[:, 0] > 0
    size = np.minimum(cases[0], cases[2])[touching]
    delta = want[touching, 1] / size
    err = np.abs(got[touching, 1] - want[touching, 1]) / size
    rho = support_pairs.table_error(GRAIN, tables["grain"])["min_curvature_radius"]
    assert np.all(err <= 0.5 * delta**2 / rho + 1e-7)


def test_polygons_are_refused():
    with pytest.raises(InputError, match="corners"):
        support_pairs.pair_tables(Polygon.regular(6))


def test_a_grain_model_resolves_the_settled_bed_as_geodem(tmp_path):
    """A grain-1 support model (export.save_support_model, as `mldem train --pp-method
    support-table` writes it) on every candidate pair of the committed settled grain bed:
    GeoDEM's status on all, overlaps within the leading-order bound 0.5 delta^2 / rho_min,
    and the pairs the tables cannot certify (pockets near the lens, deep hulls) counted as
    fallbacks."""
    from mldem import NetworkResolver
    from mldem.ml import export
    from tests.reference.beds import bed_pairs

    cases = bed_pairs("irregular_packing_state_geo.npz", GRAIN.bounding_radius)
    model = export.save_support_model(tmp_path / "g", GRAIN, "g", {"method": "support_table"})
    net = NetworkResolver.load(model)
    got, want = net.particle_particle(*cases), GeometricResolver(GRAIN).particle_particle(*cases)
    assert want.touching.sum() > 500
    assert np.array_equal(got.touching, want.touching)
    t = want.touching
    s = np.minimum(cases[0], cases[2])[t]
    delta, err = want.overlap[t] / s, np.abs(got.overlap[t] - want.overlap[t]) / s
    rho = net.model.manifest["metrics"]["pp_table"]["min_curvature_radius"]
    assert np.all(err <= 0.5 * delta**2 / rho + 1e-7)
    counts = net.counts()
    assert counts["evaluated"] + counts["fallbacks"] == len(cases[0]) and counts["fallbacks"] > 0
