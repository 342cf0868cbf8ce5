"""Pairs from the support function (ml/support_pairs.py, the shipped ellipse-0.5) against
GeoDEM: exact status at tangency, depth-law features to the leading order derived in
the kernel's docstring, the committed settled bed, deep pairs left to exact geometry."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from mldem import Ellipse, GeometricResolver, NetworkResolver
from mldem.errors import InputError
from mldem.ml import export, support_pairs
from mldem.ml.inference import resolve_model_path
from tests.reference.beds import bed_pairs

SHAPE = Ellipse(0.5)
BED = Path(__file__).resolve().parents[1] / "examples" / "data" / "packing_state_geo.npz"


def tangent_pairs(n: int, seed: int):
    """n pairs at exact tangency along random lines of centres, by bisection of GeoDEM's
    status (70 halvings: the distance is exact to 1e-16 of a size): (s1, p1, s2, direction,
    a2, distance) with particle 1 at the origin, size 1, random rotations, s2 in [1, 2]."""
    rng = np.random.default_rng(seed)
    geo = GeometricResolver(SHAPE)
    a1, a2, phi = (rng.uniform(0.0, 2.0 * np.pi, n) for _ in range(3))
    s1, s2 = np.ones(n), rng.uniform(1.0, 2.0, n)
    p1 = np.column_stack([np.zeros(n), np.zeros(n), a1])
    lo, hi = np.zeros(n), np.full(n, 3.0 * SHAPE.bounding_radius)
    rec = np.empty((n, 6))
    for _ in range(70):
        mid = 0.5 * (lo + hi)
        geo.particle_particle_into(s1, p1, s2, _poses(mid, phi, a2), rec)
        touching = rec[:, 0] > 0
        lo, hi = np.where(touching, mid, lo), np.where(touching, hi, mid)
    return s1, p1, s2, phi, a2, 0.5 * (lo + hi)


def _poses(dist, phi, a2):
    return np.ascontiguousarray(np.column_stack([dist * np.cos(phi), dist * np.sin(phi), a2]))


@pytest.fixture(scope="module")
def tangent():
    return tangent_pairs(3000, 20261217)


@pytest.fixture(scope="module")
def resolver():
    return NetworkResolver.load("ellipse-0.5")


def test_table_interpolates_the_support_function_to_1e_12():
    err = support_pairs.table_error(SHAPE, support_pairs.pair_tables(SHAPE))
    assert err["h_max_error"] < 1e-12
    # the ellipse's smallest radius of curvature b^2 / a, at unit equivalent diameter
    a, b = SHAPE.a, SHAPE.b
    assert err["min_curvature_radius"] == pytest.approx(b * b / a, rel=1e-4)


def test_no_overlap_at_tangency_and_no_contact_across_a_gap(tangent, resolver):
    """Fig. 27's question on 3000 tangent layouts: at tangency the reported overlap is
    below 1e-12 of a size (the paper nets: up to 1e-2); 1e-10 apart, no contact."""
    s1, p1, s2, phi, a2, dist = tangent
    at = resolver.particle_particle(s1, p1, s2, _poses(dist, phi, a2))
    assert np.nanmax(np.where(at.touching, at.overlap, 0.0)) < 1e-12
    apart = resolver.particle_particle(s1, p1, s2, _poses(dist + 1e-10, phi, a2))
    assert not apart.touching.any()


@pytest.mark.parametrize("radial_depth", [1e-9, 1e-6, 1e-4, 1e-3, 1e-2])
def test_shallow_features_follow_the_leading_order_bounds(tangent, resolver, radial_depth):
    """Moved a radial depth into contact: status as GeoDEM's everywhere; overlap within
    0.5 delta^2 / size, normal within delta / size rad and point within 0.6 delta of the
    chord construction (the measured constants are 0.35, 0.78 and 0.51). The floor on the
    overlap is the table's interpolation error (h_max_error, 2e-13) times s1 + s2 <= 3,
    plus 1e-13 for GeoDEM's rounding; on the point, the error of the table's h' (the
    support points' position along the tangent, 1e-10) times 3."""
    s1, p1, s2, phi, a2, dist = tangent
    p2 = _poses(dist - radial_depth, phi, a2)
    got = resolver.particle_particle(s1, p1, s2, p2)
    want = GeometricResolver(SHAPE).particle_particle(s1, p1, s2, p2)
    assert got.touching.all() and want.touching.all()
    delta = want.overlap
    err = support_pairs.table_error(SHAPE, support_pairs.pair_tables(SHAPE))
    floor, point_floor = 3.0 * err["h_max_error"] + 1e-13, 3.0 * err["dh_max_error"]
    assert np.all(np.abs(got.overlap - delta) <= 0.5 * delta**2 + floor)
    assert np.all(np.hypot(*(got.normal - want.normal).T) <= delta + 1e-9)
    assert np.all(np.hypot(*(got.point - want.point).T) <= 0.6 * delta + point_floor)


def test_settled_bed_contacts_match_geodem():
    """Every candidate pair of the committed settled ellipse bed: same status, overlap MAE
    below 1e-3 of the median overlap (the issue asks 10 %; the paper nets miss 28 % of
    these contacts and their overlap error is 1.8x the median)."""
    cases = bed_pairs(BED.name, SHAPE.bounding_radius)
    net = NetworkResolver.load("ellipse-0.5")
    got, want = net.particle_particle(*cases), GeometricResolver(SHAPE).particle_particle(*cases)
    assert want.touching.sum() > 500
    assert np.array_equal(got.touching, want.touching)
    t = want.touching
    mae = np.abs(got.overlap[t] - want.overlap[t]).mean()
    assert mae < 1e-3 * np.median(want.overlap[t])
    assert net.counts()["fallbacks"] == 0


def test_pairs_deeper_than_the_band_are_exact_and_counted(resolver):
    """A pair 5 % of a size deep is beyond the band (1 %): GeoDEM's row, counted."""
    resolver.reset_counts()
    p1, p2 = np.array([[0.0, 0.0, 0.3]]), np.array([[0.62, 0.05, 1.1]])
    geo = GeometricResolver(SHAPE).particle_particle(np.ones(1), p1, np.ones(1), p2)
    assert geo.overlap[0] > support_pairs.BAND
    got = resolver.particle_particle(np.ones(1), p1, np.ones(1), p2)
    assert got.overlap[0] == geo.overlap[0] and np.array_equal(got.normal, geo.normal)
    assert resolver.counts()["fallbacks"] == 1


def test_large_calls_run_in_blocks_with_the_same_rows(tangent, resolver):
    s1, p1, s2, phi, a2, dist = tangent
    reps = 4
    big = [np.tile(s1, reps), np.tile(p1, (reps, 1)), np.tile(s2, reps)]
    p2 = np.tile(_poses(dist - 1e-4, phi, a2), (reps, 1))
    whole = resolver.particle_particle(*big, p2)
    one = resolver.particle_particle(s1, p1, s2, p2[: len(s1)])
    assert np.array_equal(whole.overlap[: len(s1)], one.overlap)


def test_refine_is_refused_and_the_table_size_checked(tmp_path):
    with pytest.raises(InputError, match="support table"):
        NetworkResolver.load("ellipse-0.5+refine")
    out = tmp_path / "bad"
    shutil.copytree(resolve_model_path("ellipse-0.5"), out)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["pp"]["table_size"] = 1000
    (out / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(InputError, match="power of two") as exc:
        export.load_model(out)
    assert "\n" not in str(exc.value)
