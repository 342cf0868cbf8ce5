"""Walls from the support table (ml.wall_table): against closed forms and the GeometricResolver."""

import json

import numpy as np
import pytest

from mldem import Ellipse, FourierShape, GeometricResolver, Polygon
from mldem.errors import InputError
from mldem.geometry.records import FEATURE_WIDTH
from mldem.ml import NetworkModel, NetworkResolver, _net_kernels, features, wall_table
from mldem.ml.sampling import SamplingConfig, make_dataset

NOTCHED = Polygon([(0, 0), (2, 0), (2, 2), (1, 0.7), (0, 2)])  # neither convex nor star-shaped
SHAPES = [Ellipse(0.5), FourierShape.template("grain-1"), NOTCHED]


def _world_walls(rng, n, reach):
    """n particle-wall cases: sizes, poses, walls (n, 2) = [alpha, d_o] at centroid
    distances up to ``reach`` sizes, on both sides, alpha over several half turns."""
    s = rng.uniform(0.02, 0.05, n)
    p = np.column_stack([rng.uniform(-1, 1, (n, 2)), rng.uniform(-7, 7, n)])
    al = rng.uniform(-np.pi, 2 * np.pi, n)
    dist = rng.choice([-1, 1], n) * rng.uniform(0.0, reach, n) * s
    d_o = p[:, 0] * np.sin(al) - p[:, 1] * np.cos(al) - dist
    return s, p, np.ascontiguousarray(np.column_stack([al, d_o]))


def test_table_samples_the_closed_form_ellipse_support():
    """The table's h and A, labelled by the GeometricResolver's wall kernel, are the
    ellipse's closed-form support value and point at the sampled directions."""
    shape = Ellipse(0.5)
    table = wall_table.support_table(shape, 1024)
    assert table.shape == (3, 1025)
    np.testing.assert_array_equal(table[:, 0], table[:, -1])
    phi = np.arange(1024) * (2 * np.pi / 1024)
    h, point = shape.support(np.column_stack([np.cos(phi), np.sin(phi)]))
    np.testing.assert_allclose(table[0, :-1], h, atol=1e-12)
    np.testing.assert_allclose(table[1:, :-1].T, point, atol=1e-12)


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_table_walls_match_the_geometric_resolver(shape):
    """World wall cases through the table kernel against the exact resolver. Status
    differs only within the interpolation error of h, the normal is exact, the overlap
    within 1e-6 sizes except by a hull corner (the ellipse has none: 1e-7
    everywhere), and the point is off by more than 1e-4 sizes only in the table
    intervals where the support point jumps (a flat piece of the hull)."""
    rng = np.random.default_rng(3)
    n = 20000
    reach = float(np.max(wall_table.support_table(shape, 256)[0])) * 1.1
    s, p, wall = _world_walls(rng, n, reach)
    got, exact = np.full((n, FEATURE_WIDTH), np.nan), np.full((n, FEATURE_WIDTH), np.nan)
    _net_kernels.pw_table_contacts(s, p, wall, wall_table.support_table(shape), got)
    GeometricResolver(shape).particle_wall_into(s, p, wall, exact)
    touching = exact[:, 0] == 1
    assert 0.3 < touching.mean() < 0.9
    differ = got[:, 0] != exact[:, 0]
    assert np.all(np.maximum(got[differ, 1], exact[differ, 1]) < 1e-6 * s[differ])
    both = (got[:, 0] == 1) & touching
    np.testing.assert_array_equal(got[~both & ~differ], 0.0)
    np.testing.assert_allclose(got[both, 4:6], exact[both, 4:6], atol=1e-12)
    overlap_err = np.abs(got[both, 1] - exact[both, 1]) / s[both]
    point_err = np.hypot(*(got[both, 2:4] - exact[both, 2:4]).T) / s[both]
    if isinstance(shape, Ellipse):
        assert overlap_err.max() < 1e-7 and point_err.max() < 1e-6
    else:
        assert np.quantile(overlap_err, 0.99) < 1e-6 and overlap_err.max() < 1e-4
        assert np.mean(point_err > 1e-4) < 0.005 and point_err.mean() < 1e-4


@pytest.fixture(scope="module")
def table_model(tmp_path_factory):
    """A small ellipse model trained with pw_method "support_table" (a few epochs)."""
    pytest.importorskip("torch")
    from mldem.ml.train import TrainConfig, train_model

    out = tmp_path_factory.mktemp("model") / "tiny_table"
    ds = make_dataset(Ellipse(0.5), SamplingConfig(n_pp=1500, n_pw=600, seed=5))
    train_model(ds, TrainConfig(max_epochs=3, hidden=(6,), pw_method="support_table"), out,
                progress=False)  # fmt: skip
    return out, ds


def test_support_table_model_has_no_pw_nets_and_resolves_walls_exactly(table_model):
    out, ds = table_model
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["pw"]["method"] == "support_table" and manifest["pw"]["nets"] == []
    assert not [k for k in np.load(out / "weights.npz").files if k.startswith("pw/")]
    net, geo = NetworkResolver.load(out), GeometricResolver(Ellipse(0.5))
    s, p, wall = _world_walls(np.random.default_rng(4), 3000, 1.1)  # d_lower does not apply
    a = net.particle_wall(s, p, wall[:, 0], wall[:, 1])
    b = geo.particle_wall(s, p, wall[:, 0], wall[:, 1])
    assert net.fallback_count == 0 and net.evaluated_count == 3000
    np.testing.assert_array_equal(a.touching, b.touching)
    np.testing.assert_allclose(a.overlap, b.overlap, atol=1e-7 * 0.05)
    np.testing.assert_allclose(a.point, b.point, atol=1e-6 * 0.05)
    # evaluation (NetworkModel.predict) scores the same contacts in the standardized frame
    raw, status, targets = ds.split("pw", "test")
    pstatus, pfeat = NetworkModel.load(out).predict_pw_raw(raw)
    np.testing.assert_array_equal(pstatus, status.astype(bool))
    np.testing.assert_allclose(pfeat[pstatus], targets[pstatus], atol=1e-6)


def test_bad_pw_methods_are_refused(table_model, tmp_path):
    from mldem.ml import export
    from mldem.ml.train import TrainConfig, train_model

    out, ds = table_model
    with pytest.raises(InputError, match="pw_method"):
        TrainConfig(pw_method="spline").validate()
    with pytest.raises(InputError, match="no pw nets"):
        train_model(ds, TrainConfig(max_epochs=1, hidden=(6,), pw_method="support_table"), out,
                    progress=False, only={"pw/status"})  # fmt: skip
    with pytest.raises(InputError, match="no pw nets to keep"):
        train_model(ds, TrainConfig(max_epochs=1, hidden=(6,)), out, progress=False,
                    only={"pp/status"})  # fmt: skip
    for change, why in (({"method": "spline"}, "pw method"), ({"table_size": 3}, "table_size")):
        bad = tmp_path / why.replace(" ", "_")
        bad.mkdir()
        (bad / "weights.npz").write_bytes((out / "weights.npz").read_bytes())
        manifest = json.loads((out / "manifest.json").read_text())
        manifest["pw"].update(change)
        (bad / "manifest.json").write_text(json.dumps(manifest))
        with pytest.raises(InputError, match=why):
            export.load_model(bad)


def test_inputs_round_trip_through_the_table_path():
    """pw_contacts reads the foot direction and distance of features.pw_inputs: a wall
    case in the standardized frame gives the kernel's record at unit size and zero pose."""
    shape = FourierShape.template("grain-1")
    table = wall_table.support_table(shape)
    rng = np.random.default_rng(6)
    alpha, d = rng.uniform(0, np.pi, 500), rng.uniform(-1.2, 1.2, 500)
    status, feats = wall_table.pw_contacts(table, features.pw_inputs(alpha, d))
    rec = np.zeros((500, FEATURE_WIDTH))
    wall = np.ascontiguousarray(np.column_stack([alpha, d]))  # the frame: p = 0, unit size
    _net_kernels.pw_table_contacts(np.ones(500), np.zeros((500, 3)), wall, table, rec)
    np.testing.assert_array_equal(status, rec[:, 0] == 1)
    np.testing.assert_allclose(feats[status][:, [2, 0, 1]], rec[status, 1:4], atol=1e-12)
