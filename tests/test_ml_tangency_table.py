"""The tangency-table pp method (ml/tangency_table.py, ml/_tangency_kernels.py) against
independent references: its closed-form derivatives against finite differences of the
bisected tangency distance, its certificate against a corrupted table, and the shipped
grain-1 model's rows against GeoDEM's on 1e5 pairs around tangency, on exact tangency
and on the committed settled bed (models/README.md, "Pairs from the tangency table")."""

import numpy as np
import pytest

from mldem import GeometricResolver, NetworkResolver
from mldem.errors import InputError
from mldem.ml import _tangency_kernels, export, tangency_table
from mldem.shapes import FourierShape

GRAIN = FourierShape.template("grain-1")
SIZE = 0.05


@pytest.fixture(scope="module")
def model():
    return NetworkResolver.load("grain-1")


@pytest.fixture(scope="module")
def exact():
    return tangency_table._Exact(GRAIN)


def _pairs(phi, dth, rho, seed=0):
    """Pairs of size SIZE at the configurations (phi, dth, rho) (particle 1's frame,
    unit size), moved to random world poses."""
    rng = np.random.default_rng(seed)
    n = len(phi)
    a1 = rng.uniform(-30.0, 30.0, n)
    p1 = np.column_stack([rng.uniform(-2.0, 2.0, n), rng.uniform(-2.0, 2.0, n), a1])
    world = phi + a1
    p2 = np.column_stack(
        [p1[:, 0] + SIZE * rho * np.cos(world), p1[:, 1] + SIZE * rho * np.sin(world), a1 + dth]
    )
    s = np.full(n, SIZE)
    return s, np.ascontiguousarray(p1), s.copy(), np.ascontiguousarray(p2)


def _rows(resolver, pairs):
    out = np.empty((len(pairs[0]), 6))
    resolver.particle_particle_into(*pairs, out)
    return out


def test_node_derivatives_are_the_finite_differences(exact):
    """r*_phi and r*_dth from the tangency's normal and point (closed form) against
    central differences (step 1e-5 rad) of the bisected r*: the derivation in
    ``tangency_table``'s docstring."""
    rng = np.random.default_rng(3)
    phi, dth = rng.uniform(0.0, 2.0 * np.pi, 200), rng.uniform(0.0, 2.0 * np.pi, 200)
    r = exact.tangency(GRAIN, phi, dth)
    r_phi, r_dth, _ = tangency_table._node_values(exact, phi, dth, r).T
    e = 1e-5
    fd_phi = (exact.tangency(GRAIN, phi + e, dth) - exact.tangency(GRAIN, phi - e, dth)) / (2 * e)
    fd_dth = (exact.tangency(GRAIN, phi, dth + e) - exact.tangency(GRAIN, phi, dth - e)) / (2 * e)
    # a kink of r* within 1e-5 rad of a point would break the difference; none in 200
    assert np.abs(r_phi - fd_phi).max() < 1e-6
    assert np.abs(r_dth - fd_dth).max() < 1e-6


def test_certificate_refuses_a_corrupted_node(model, exact):
    """Moving one node's r* by 1e-4 must uncertify the four cells that share it, while
    those cells pass on the intact table (the same check points and tests)."""
    table = model.model.pp_tangency
    n = table.size
    ok = table.safe.astype(bool)
    around = ok & np.roll(ok, 1, 0) & np.roll(ok, 1, 1) & np.roll(np.roll(ok, 1, 0), 1, 1)
    i, j = np.argwhere(around)[len(np.argwhere(around)) // 2]  # node (i, j): cells (i-1..i, j-1..j)
    cells = np.array([((i - a) % n, (j - b) % n) for a in (0, 1) for b in (0, 1)])
    assert tangency_table.certify(GRAIN, table.nodes, table.band, exact=exact, cells=cells).all()
    nodes = table.nodes.copy()
    nodes[i, j, 0] += 1e-4
    assert not tangency_table.certify(GRAIN, nodes, table.band, exact=exact, cells=cells).any()


def test_rows_around_tangency_match_geodem(model):
    """1e5 pairs at depths and gaps up to 1.5x the band around the tangency distance
    (random directions and rotations), plus deep and far pairs: every status equals
    GeoDEM's except where GeoDEM's gap or overlap is below 1e-5 of a size (#16's bar).
    The table rows' overlaps are within the certificate's 5 % + 1e-5 of a size for all
    but 1e-4 of them: the certificate holds at a cell's check points, not between them
    (measured: 1 of 21782 rows beyond, at 37 % of a 4e-5 overlap); none is off by more
    than 2e-4 of a size, and the median relative error is below 5e-3."""
    rng = np.random.default_rng(11)
    n = 100_000
    phi, dth = rng.uniform(0.0, 2.0 * np.pi, n), rng.uniform(0.0, 2.0 * np.pi, n)
    table = model.model.pp_tangency
    cells = [_tangency_kernels.cell(table.nodes, a, b) for a, b in zip(phi, dth, strict=True)]
    i, j, s, t = np.array(cells).T
    r = _tangency_kernels.interpolate_many(table.nodes, phi, dth)[:, 0]
    offset = rng.uniform(-1.5, 1.5, n) * table.band
    offset[: n // 20] = rng.uniform(-0.3, -0.01, n // 20)  # deep
    offset[n // 20 : n // 10] = rng.uniform(0.01, 0.3, n // 20)  # far
    pairs = _pairs(phi, dth, r + offset, seed=12)
    want = _rows(GeometricResolver(GRAIN), pairs)
    got = _rows(model, pairs)
    differ = want[:, 0] != got[:, 0]
    assert np.maximum(want[differ, 1], got[differ, 1]).max(initial=0.0) <= 1e-5 * SIZE
    on_table = table.safe[i.astype(int), j.astype(int)].astype(bool) & (
        got[:, 1] <= table.band * SIZE
    )
    both = on_table & (want[:, 0] > 0) & (got[:, 0] > 0)
    assert both.sum() > 20_000
    err = np.abs(got[both, 1] - want[both, 1])
    assert np.mean(err <= 0.05 * want[both, 1] + 1e-5 * SIZE) >= 1.0 - 1e-4
    assert err.max() <= 2e-4 * SIZE
    assert np.median(err / want[both, 1]) < 5e-3


def test_exact_tangency_reports_no_overlap_above_1e5(model, exact):
    """2400 layouts at GeoDEM's exact tangency (bisection of its status to 1e-15): the
    reported overlap is below 1e-5 of a size (#16 requirement 2; measured 8e-6: the
    certificate's 1e-6 holds at check points, not between them), and at a gap of 1e-5
    of a size (the line of centres lengthened by 1e-5 / (m . u)) no contact is reported
    (at a radial 1e-5, one of 2400 was, with an overlap of 3e-7)."""
    rng = np.random.default_rng(21)
    phi, dth = rng.uniform(0.0, 2.0 * np.pi, 2400), rng.uniform(0.0, 2.0 * np.pi, 2400)
    r = exact.tangency(GRAIN, phi, dth)
    at = _rows(model, _pairs(phi, dth, r, seed=22))
    assert at[:, 1].max() <= 1e-5 * SIZE
    r_phi = _tangency_kernels.interpolate_many(model.model.pp_tangency.nodes, phi, dth)[:, 1]
    mu = 1.0 / np.sqrt(1.0 + (r_phi / r) ** 2)
    beyond = _rows(model, _pairs(phi, dth, r + 1e-5 / mu, seed=23))
    assert not beyond[:, 0].any()


def test_settled_bed_matches_geodem(model):
    """Every candidate pair of the committed settled grain-1 bed: status identical to
    GeoDEM's, overlap MAE below 1 % of the median bed overlap (#16's bar is 10 %), and
    at least a third of the touching pairs resolved from the table."""
    state = np.load("examples/data/irregular_packing_state_geo.npz")
    size, pos, ang = state["sizes"], state["positions"], state["angles"]
    a, b = np.triu_indices(len(size), 1)
    near = np.hypot(*(pos[a] - pos[b]).T) < GRAIN.bounding_radius * (size[a] + size[b])
    a, b = a[near], b[near]

    def pose(k):
        return np.ascontiguousarray(np.column_stack([pos[k], ang[k]]))

    pairs = (np.ascontiguousarray(size[a]), pose(a), np.ascontiguousarray(size[b]), pose(b))
    want = _rows(GeometricResolver(GRAIN), pairs)
    model.reset_counts()
    got = _rows(model, pairs)
    assert np.array_equal(want[:, 0], got[:, 0])
    touching = want[:, 0] > 0
    median = np.median(want[touching, 1])
    assert np.abs(want[touching, 1] - got[touching, 1]).mean() < 0.01 * median
    args = model.model.pp_tangency.kernel_args()
    on_table = np.array(
        [
            _tangency_kernels.table_row(*args, *(x[k] for x in pairs), np.empty(6))
            for k in range(len(a))
        ]
    )
    assert model.counts()["fallbacks"] == np.count_nonzero(~on_table)
    assert on_table[touching].mean() > 1 / 3


def test_unequal_sizes_go_to_exact_geometry(model):
    """Pairs of unequal sizes are all fallbacks, with GeoDEM's status and its features to
    round-off (the same exact kernel, called from another numba function: 3e-14 seen)."""
    rng = np.random.default_rng(5)
    n = 500
    s1, p1, s2, p2 = _pairs(rng.uniform(0, 6.3, n), rng.uniform(0, 6.3, n), np.full(n, 1.0))
    s2 = s2 * 1.3
    model.reset_counts()
    got = _rows(model, (s1, p1, s2, p2))
    want = _rows(GeometricResolver(GRAIN), (s1, p1, s2, p2))
    assert model.counts()["fallbacks"] == np.count_nonzero(
        np.hypot(*(p2[:, :2] - p1[:, :2]).T) < GRAIN.bounding_radius * (s1 + s2)
    )
    assert np.array_equal(got[:, 0], want[:, 0])
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)


def test_refine_and_a_missing_table_are_refused(tmp_path, model):
    with pytest.raises(InputError, match="no nets to refine"):
        NetworkResolver.load("grain-1+refine")
    src = model.model.loaded.path
    broken = tmp_path / "broken"
    broken.mkdir()
    for name in ("manifest.json", "weights.npz"):
        (broken / name).write_bytes((src / name).read_bytes())
    with pytest.raises(InputError, match="needs tangency.npz"):
        export.load_model(broken)
    (broken / "tangency.npz").write_bytes(b"not a table")
    with pytest.raises(InputError, match="corrupt"):
        NetworkResolver.load(broken).particle_particle_into(
            np.ones(1), np.zeros((1, 3)), np.ones(1), np.array([[0.9, 0.0, 0.0]]), np.empty((1, 6))
        )


def test_build_refuses_bad_input():
    from mldem import Ellipse

    with pytest.raises(InputError, match="Fourier grain"):
        tangency_table.build(Ellipse(0.5), 64)
    with pytest.raises(InputError, match="power of two"):
        tangency_table.build(GRAIN, 100)


def test_predict_pp_raw_is_the_resolvers_rows(model):
    """``NetworkModel.predict_pp_raw`` (``mldem evaluate``'s path) of the tangency model:
    the status of GeoDEM's rows in the standardized frame (unit object at the origin)."""
    rng = np.random.default_rng(9)
    n = 3000
    phi, dth = rng.uniform(0.0, 2.0 * np.pi, n), rng.uniform(0.0, 2.0 * np.pi, n)
    rho = rng.uniform(0.9, 1.2, n)
    raw = np.column_stack([np.ones(n), rho * np.cos(phi), rho * np.sin(phi), dth])
    status, feats = model.model.predict_pp_raw(raw)
    want = _rows(
        GeometricResolver(GRAIN), (np.ones(n), np.zeros((n, 3)), np.ones(n), raw[:, 1:4].copy())
    )
    assert np.array_equal(status, want[:, 0] > 0)
    assert 0.2 < status.mean() < 0.9
    np.testing.assert_allclose(feats[status][:, 2], want[status, 1], rtol=0.05, atol=1e-5)
