"""Tracked contacts (geometry/_tracked_kernels.py): the tracked path against the plain kernel.

A track is a speed-up only: through it the features must be the plain kernel's at the
same poses to the Newton tolerance (about 1e-15 of a size; the bound asserted here is
1e-10, the issue's is 1e-9), with the same status on every pair, on random pairs of the
smooth pair types walked step by step inside and beyond the tracks' radii (so tracks are
kept, dropped and rebuilt), on the contacts of a settled grain bed, and in the engine.
The clearance descent the certificate rests on is checked against the distance between
densely sampled outline points.
"""

from __future__ import annotations

from pathlib import Path

import numba
import numpy as np
import pytest
from reference.beds import bed_pairs
from reference.cases import random_walk, sample_pairs
from scipy.spatial import cKDTree

from mldem import FourierShape, GeometricResolver
from mldem.geometry import _coherent_kernels as ck
from mldem.geometry import _generic_kernels as g
from mldem.geometry import _tracked_kernels as tk
from mldem.geometry._shape_layout import _KIND, _NLEAF, FOURIER
from mldem.geometry._tree_kernels import _point_tangent
from mldem.shapes import Ellipse, Polygon

GRAIN = FourierShape.template("grain-1")
ELLIPSE = Ellipse(0.5)
SKIN = GeometricResolver.COHERENCE_SKIN
TOL = 1e-10  # of the smaller size

PAIRS = {
    "fourier-fourier": (GRAIN, GRAIN),
    "ellipse-fourier": (ELLIPSE, GRAIN),
    "fourier-ellipse": (GRAIN, ELLIPSE),
}


def _follow(shape1, shape2, cases, walk, renewals=False):
    """Plain and tracked features over the poses of walk: (largest |difference| / smaller
    size, status mismatches, fraction of the touching calls served by a track), and with
    ``renewals`` the fraction of the touching calls served by a stale track renewed."""
    a, b = g.pack_shape(shape1), g.pack_shape(shape2)
    size1, _, size2, _ = cases
    n = len(size1)
    cache, rows = np.zeros((n, tk.TRACK_WIDTH)), np.arange(n)
    plain, tracked = np.zeros((n, 6)), np.zeros((n, 6))
    worst, mismatches, served, touching, renewed = 0.0, 0, 0, 0, 0
    small = np.minimum(size1, size2)
    for k, (p1, p2) in enumerate(walk):
        g.pair(a, b, size1, p1, size2, p2, plain)
        tr = cache[:, ck.CACHE_WIDTH :]
        before_ref, before_state = tr[:, 1:5].copy(), tr[:, 0].copy()
        g.pair(a, b, size1, p1, size2, p2, tracked, cache, rows, SKIN)
        hit = (
            (before_state == tk._TOUCHING)
            & (tr[:, 0] == tk._TOUCHING)
            & np.all(tr[:, 1:5] == before_ref, axis=1)
        )
        # renewed in the call: a new reference where the radius was moved (``WHY`` 11)
        renew = (
            (before_state == tk._TOUCHING)
            & (tr[:, 0] == tk._TOUCHING)
            & np.any(tr[:, 1:5] != before_ref, axis=1)
            & (tr[:, tk._WHY] == 11)
        )
        touch = plain[:, 0] > 0.5
        mismatches += int(np.sum(touch != (tracked[:, 0] > 0.5)))
        worst = max(worst, float(np.max(np.abs(plain - tracked).max(axis=1) / small)))
        if k:
            served += int(np.sum(hit & touch))
            renewed += int(np.sum(renew & touch))
            touching += int(np.sum(touch))
    if renewals:
        return worst, mismatches, served / max(touching, 1), renewed / max(touching, 1)
    return worst, mismatches, served / max(touching, 1)


@pytest.mark.parametrize("name", list(PAIRS))
def test_tracked_path_gives_the_plain_features(name):
    """Random pairs (grazing to deep, several regions, containment) moved by 1e-4 of a
    size per call: most touching calls served by tracks, every status the plain one."""
    shape1, shape2 = PAIRS[name]
    cases = sample_pairs(shape1, shape2, 2000, np.random.default_rng(11))
    walk = random_walk(cases, 8, SKIN / 10, np.random.default_rng(3))
    worst, mismatches, served = _follow(shape1, shape2, cases, walk)
    assert mismatches == 0
    assert worst < TOL, f"{name}: tracked features differ by {worst:.3g} of a size"
    assert served > 0.3, f"{name}: only {served:.0%} of the touching calls were tracked"


def test_tracked_path_across_drops():
    """Motions of 5e-3 of a size per call, beyond every track's radius: tracks dropped and
    rebuilt at every call, the features still the plain kernel's."""
    cases = sample_pairs(GRAIN, GRAIN, 1000, np.random.default_rng(5))
    walk = random_walk(cases, 5, 5 * SKIN, np.random.default_rng(4))
    worst, mismatches, served = _follow(GRAIN, GRAIN, cases, walk)
    assert mismatches == 0 and worst < TOL
    assert served < 0.05


def test_stale_tracks_renewed():
    """The bed's contacts moved by 3e-4 of a size per call, past most tracks' radii (about
    half a lens depth): stale tracks certified afresh at the new poses (``renew_touching``)
    serve most touching calls, every status and feature the plain kernel's; so do random
    pairs moved by 5e-3, where new lenses and separations appear between calls."""
    cases = bed_pairs("irregular_packing_state_geo.npz", GRAIN.bounding_radius)
    walk = random_walk(cases, 8, 3e-4, np.random.default_rng(9))
    worst, mismatches, _, renewed = _follow(GRAIN, GRAIN, cases, walk, renewals=True)
    assert mismatches == 0 and worst < TOL
    assert renewed > 0.3, f"only {renewed:.0%} of the touching calls came from renewals"
    cases = sample_pairs(GRAIN, GRAIN, 1000, np.random.default_rng(15))
    walk = random_walk(cases, 6, 5 * SKIN, np.random.default_rng(16))
    worst, mismatches, _, renewed = _follow(GRAIN, GRAIN, cases, walk, renewals=True)
    assert mismatches == 0 and worst < TOL
    assert renewed > 0.0


def test_settled_grain_bed():
    """The contacts of a settled grain bed moved by 1e-6 of a size per call (a bed at
    rest): nearly every touching call served by a track, the plain features."""
    cases = bed_pairs("irregular_packing_state_geo.npz", GRAIN.bounding_radius)
    walk = random_walk(cases, 12, 1e-6, np.random.default_rng(6))
    worst, mismatches, served = _follow(GRAIN, GRAIN, cases, walk)
    assert mismatches == 0 and worst < TOL
    assert served > 0.85, f"only {served:.0%} of the bed's touching calls were tracked"


@numba.njit
def _points(sp, u):
    out = np.empty((len(u), 2))
    for k in range(len(u)):
        out[k, 0], out[k, 1], _, _ = _point_tangent(sp, 0, u[k])
    return out


def _outline(sp, per_leaf=24):
    """Points (unit frame) and their leaf indices, per_leaf per leaf of sp."""
    n = int(sp[_NLEAF])
    w = (4.0 if sp[_KIND] == FOURIER else 2.0 * np.pi) / n
    u = (np.arange(n * per_leaf) + 0.5) * w / per_leaf
    return _points(sp, u), np.arange(n * per_leaf) // per_leaf


def test_clearance_bounds_the_outlines_distance():
    """clearance(r) = rho: no two outline points (8 per leaf) outside the boxes are within
    rho (1 + |p - c| / MOTION_LENGTH) of each other (p on outline 1), and rho is the
    points' own bound to within the leaves' capsule thickness; the plain test at r
    (floor = r) says clear exactly where the largest radius is r."""
    sp = g.pack_shape(GRAIN)
    pts, leaf = _outline(sp, per_leaf=8)
    tree2 = cKDTree(pts)
    stack = np.zeros((512, 2), np.int64)
    rng = np.random.default_rng(8)
    n = int(sp[_NLEAF])
    r_max = 1e-2
    widen_max = 1.0 + 2.0 * GRAIN.bounding_radius / tk.MOTION_LENGTH
    clear = limited = 0
    for _ in range(80):
        ang = rng.uniform(-np.pi, np.pi)
        s = rng.uniform(0.7, 1.4)
        d = rng.uniform(0.0, 2.0 * np.pi)
        dist = rng.uniform(0.75, 1.1) * (1.0 + s) * 0.5
        xf = np.array([dist * np.cos(d), dist * np.sin(d), s * np.cos(ang), s * np.sin(ang)])
        q = xf[:2] + pts @ np.array([[xf[2], xf[3]], [-xf[3], xf[2]]])
        c = pts[rng.integers(len(pts))]
        i0 = rng.integers(n)
        boxes = np.array([[i0, rng.integers(1, 64), rng.integers(n), rng.integers(1, 64)]])
        nbox = int(rng.integers(0, 2))
        rho = tk.clearance(sp, sp, xf, s, r_max, 0.0, boxes, nbox, c[0], c[1], stack)
        near = cKDTree(q).sparse_distance_matrix(tree2, r_max * widen_max, output_type="ndarray")
        li, lj = leaf[near["i"]], leaf[near["j"]]
        if nbox:
            boxed = ((li - boxes[0, 0]) % n < boxes[0, 1]) & ((lj - boxes[0, 2]) % n < boxes[0, 3])
            near = near[~boxed]
        widen = 1.0 + np.hypot(*(pts[near["i"]] - c).T) / tk.MOTION_LENGTH
        points_bound = min(r_max, np.min(near["v"] / widen)) if len(near) else r_max
        assert rho <= points_bound, (
            f"clearance {rho:.3g} above the points' bound {points_bound:.3g}"
        )
        # capsules are the leaves' chords thickened by their sagitta (< 1e-4 of a size here)
        assert rho >= points_bound - 2e-4, (rho, points_bound)
        r = 10.0 ** rng.uniform(-5, -2.5)
        ok = tk.clear_outside(sp, sp, xf, s, r, boxes, nbox, c[0], c[1], stack)
        assert ok == (min(rho, r_max) >= r) or abs(rho - r) < 1e-12
        clear += ok
        limited += rho < r_max
    assert 5 < clear < 75 and limited > 10  # both outcomes seen


def test_track_motion_bounds_every_point():
    """A point p of outline 1 moves by at most m (1 + |p - c| / MOTION_LENGTH), m the
    track's motion bound, for random reference maps, motions and centres."""
    sp = g.pack_shape(GRAIN)
    pts, _ = _outline(sp, per_leaf=2)
    rng = np.random.default_rng(3)
    tr = np.zeros(tk.TRACK_SLOTS)
    for _ in range(200):
        s = rng.uniform(0.7, 1.4)
        a0, da = rng.uniform(-np.pi, np.pi), rng.normal(0.0, 10.0 ** rng.uniform(-6, -1))
        t0, dt = rng.normal(size=2), rng.normal(size=2) * 10.0 ** rng.uniform(-6, -1)
        tr[1:5] = *t0, s * np.cos(a0), s * np.sin(a0)
        tr[tk._CENTRE : tk._CENTRE + 2] = pts[rng.integers(len(pts))]
        xf = np.array([*(t0 + dt), s * np.cos(a0 + da), s * np.sin(a0 + da)])
        m = tk._track_motion(xf, tr)
        dsc, dss = xf[2] - tr[3], xf[3] - tr[4]
        moved = dt + pts @ np.array([[dsc, dss], [-dss, dsc]])
        bound = m * (1.0 + np.hypot(*(pts - tr[tk._CENTRE : tk._CENTRE + 2]).T) / tk.MOTION_LENGTH)
        assert np.all(np.hypot(*moved.T) <= bound * (1.0 + 1e-12) + 1e-15)


def test_refusals_and_drops_have_reasons():
    """Every refused row of the bed names its reason (WHY)."""
    cases = bed_pairs("irregular_packing_state_geo.npz", GRAIN.bounding_radius)
    sp = g.pack_shape(GRAIN)
    n = len(cases[0])
    cache, out = np.zeros((n, tk.TRACK_WIDTH)), np.zeros((n, 6))
    g.pair(sp, sp, *cases, out, cache, np.arange(n), SKIN)
    tr = cache[:, ck.CACHE_WIDTH :]
    refused = tr[:, 0] == tk._REFUSED
    assert refused.any() and np.all(tr[refused, tk._WHY] >= 1)
    assert np.all(tr[refused, tk._WHY] < len(tk.WHY))
    assert np.mean(tr[:, 0] == tk._TOUCHING) > 0.4


def test_resolver_widths():
    assert GeometricResolver(GRAIN).pair_cache_width == tk.TRACK_WIDTH
    assert GeometricResolver(GRAIN, tracking=False).pair_cache_width == ck.CACHE_WIDTH
    pentagon = Polygon([[0.0, 0.0], [2.0, 0.0], [2.5, 1.0], [1.0, 1.8], [-0.3, 1.0]])
    assert GeometricResolver(GRAIN).for_pair(GRAIN, pentagon).pair_cache_width == ck.CACHE_WIDTH
    assert GeometricResolver((ELLIPSE, GRAIN)).pair_cache_width == tk.TRACK_WIDTH
    assert GeometricResolver(GRAIN, tracking=False).for_pair(ELLIPSE, GRAIN).tracking is False


def test_engine_tracked_run_follows_the_plain_run():
    """60 steps of the grain compression (the settled bed under a moving lid): the tracked
    run stays within 1e-12 m of the plain run (round-off, not physics), with tracks in use."""
    from mldem.deck import build_simulation, load_deck

    deck = load_deck(Path(__file__).parents[1] / "examples" / "irregular_compression.toml")
    sims = []
    for coherent in (False, True):
        sim, _ = build_simulation(deck, GeometricResolver(GRAIN, coherent=coherent))
        for _ in range(60):
            sim.step()
        sims.append(sim)
    a, b = (s.dynamic.particles for s in sims)
    assert np.max(np.abs(a.pos - b.pos)) < 1e-12
    assert np.max(np.abs(a.angle - b.angle)) < 1e-9
    cache = sims[1].dynamic.pairs.cache
    act = sims[1].dynamic.pairs.act[: sims[1].dynamic.n_active]
    assert np.mean(cache[act, ck.CACHE_WIDTH] == tk._TOUCHING) > 0.1  # 22 % measured
