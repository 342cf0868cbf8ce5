"""NetworkResolver: export fidelity, parity with GeometricResolver, fallback, refusals."""

import json
import shutil

import numpy as np
import pytest

from mldem import ContactBatch, Ellipse, FourierShape, GeometricResolver
from mldem.errors import InputError
from mldem.ml import NetworkModel, NetworkResolver
from mldem.ml.evaluate import compute_metrics
from mldem.ml.sampling import SamplingConfig, make_dataset

torch = pytest.importorskip("torch")

SHAPE = Ellipse(0.5)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A small model trained for a few seconds, its dataset and measured test metrics."""
    from mldem.ml.train import TrainConfig, train_model

    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("model") / "tiny"
    ds = make_dataset(SHAPE, SamplingConfig(n_pp=3000, n_pw=1500, seed=7))
    train_model(ds, TrainConfig(max_epochs=20, hidden=(12, 12)), out, progress=False)
    model = NetworkModel.load(out, dtype=np.float64)
    return out, ds, compute_metrics(model, ds)


@pytest.fixture(scope="module")
def tiny_gap(tmp_path_factory):
    """As ``tiny``, trained with the centre-line inputs and rules, and a classifier of
    other widths than the regressors'."""
    from mldem.ml.train import TrainConfig, train_model

    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("model") / "tiny_gap"
    ds = make_dataset(SHAPE, SamplingConfig(n_pp=3000, n_pw=1500, seed=7))
    cfg = TrainConfig(max_epochs=20, hidden=(12, 12), centre_line=True, classifier_hidden=(14, 14))
    train_model(ds, cfg, out, progress=False)
    model = NetworkModel.load(out, dtype=np.float64)
    return out, ds, compute_metrics(model, ds)


@pytest.fixture(scope="module")
def tiny_hull(tmp_path_factory):
    """As ``tiny_gap``, with the hull rule (convex ellipse: the rules decide nearly all)."""
    from mldem.ml.train import TrainConfig, train_model

    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("model") / "tiny_hull"
    ds = make_dataset(SHAPE, SamplingConfig(n_pp=3000, n_pw=1500, seed=7))
    cfg = TrainConfig(max_epochs=20, hidden=(12, 12), centre_line=True, hull_rule=True)
    train_model(ds, cfg, out, progress=False)
    model = NetworkModel.load(out, dtype=np.float64)
    return out, ds, compute_metrics(model, ds)


def test_exported_weights_reproduce_torch(tiny):
    """The exported weights, through the reference MLP and through the inference code's
    stacked float32 nets, reproduce torch's outputs."""
    from mldem.ml import export
    from mldem.ml.nets import NetSpec, forward
    from tests.reference.net_resolver import mlp

    out, ds, _ = tiny
    loaded = export.load_model(out)
    x = loaded.input_scalers["pp"].forward(_pp_in(ds.pp_raw[:500]))
    stacked = NetworkModel(loaded, dtype=np.float32).nets["pp"]
    y32 = stacked.regress(x.astype(np.float32))
    for net in loaded.nets["pp"]:
        widths = [net.layers[0][0].shape[1]] + [W.shape[0] for W, _ in net.layers]
        spec = NetSpec(widths[0], widths[-1], tuple(widths[1:-1]), net.output)
        theta = torch.cat([torch.as_tensor(a).reshape(-1) for W, b in net.layers for a in (W, b)])
        ref = forward(spec, theta, torch.as_tensor(x)).numpy()
        np.testing.assert_allclose(mlp(net.layers, x, net.output == "softmax"), ref, atol=1e-12)
        layers32 = [(W.astype(np.float32), b.astype(np.float32)) for W, b in net.layers]
        got32 = mlp(layers32, x.astype(np.float32), net.output == "softmax")
        np.testing.assert_allclose(got32, ref, atol=2e-5)
        if net.output == "softmax":
            clear = np.abs(ref[:, 1] - 0.5) > 1e-4
            touching = stacked.touching(x.astype(np.float32))
            np.testing.assert_array_equal(touching[clear], ref[clear, 1] > 0.5)
        else:
            np.testing.assert_allclose(y32[:, net.columns], ref, atol=2e-5)


def _pp_in(raw):
    from mldem.ml import features

    return features.pp_inputs(raw[:, 0], raw[:, 1], raw[:, 2], raw[:, 3], 2)


def _world_pairs(rng, n, ratio=(0.55, 1.8), distance=(0.75, 1.35)):
    """Random world pairs: size ratio s2/s1 and centroid distance / mean size drawn
    uniformly from the given ranges (defaults: both orders of object and cue, inside
    r_max = 2, around contact)."""
    s1 = rng.uniform(0.02, 0.05, n)
    s2 = s1 * rng.uniform(*ratio, n)
    p1 = np.column_stack([rng.uniform(-1, 1, (n, 2)), rng.uniform(-7, 7, n)])
    ang = rng.uniform(0, 2 * np.pi, n)
    r = 0.5 * (s1 + s2) * rng.uniform(*distance, n)
    p2 = np.column_stack([p1[:, 0] + r * np.cos(ang), p1[:, 1] + r * np.sin(ang),
                          rng.uniform(-7, 7, n)])  # fmt: skip
    return s1, p1, s2, p2


def test_parity_with_geometric_resolver(tiny):
    """World-frame results agree with exact geometry to within a few times the measured MAE."""
    out, _, metrics = tiny
    net = NetworkResolver.load(out)
    geo = GeometricResolver(SHAPE)
    rng = np.random.default_rng(8)
    s1, p1, s2, p2 = _world_pairs(rng, 3000)
    a = net.particle_particle(s1, p1, s2, p2)
    b = geo.particle_particle(s1, p1, s2, p2)
    assert isinstance(a, ContactBatch)
    test = metrics["pp"]["test"]
    # status: world pairs are a different distribution than the test set; allow 2 points
    assert np.mean(a.touching == b.touching) * 100 > test["status_accuracy_percent"] - 2.0
    both = a.touching & b.touching
    so = np.minimum(s1, s2)[both]
    assert np.mean(np.abs(a.overlap - b.overlap)[both] / so) < 3 * test["mae"]["overlap"]
    assert np.mean(np.abs(a.point - b.point)[both] / so[:, None]) < 3 * test["mae"]["point"]
    assert np.mean(np.abs(a.normal - b.normal)[both]) < 3 * test["mae"]["normal"]
    # record conventions hold for learned contacts too
    np.testing.assert_allclose(np.hypot(*a.normal[both].T), 1.0, atol=1e-6)
    np.testing.assert_allclose(a.tangent[both], np.column_stack([-a.normal[both, 1],
                                                                 a.normal[both, 0]]))  # fmt: skip
    np.testing.assert_allclose(a.branch1[both], p1[both, :2] - a.point[both])
    np.testing.assert_allclose(a.branch2[both], p2[both, :2] - a.point[both])
    assert np.all(a.overlap[both] >= 0)


def test_normal_nets_predict_the_labels_rule(tiny, tmp_path):
    """The manifest records the labels' normal rule ("centroid" for the current geometry:
    n.(O1 - O2) > 0); the nets' normals are used as they are. A legacy "chord" model
    gets its normals re-signed so that n.(O1 - M) >= 0, as its labels had."""
    import shutil

    out, ds, _ = tiny
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["pp"]["normal_sign"] == "centroid"
    raw = ds.split("pp", "test")[0]
    status, f = NetworkModel.load(out, dtype=np.float64).predict_pp_raw(raw)
    assert status.sum() > 100
    assert np.mean(np.einsum("ij,ij->i", f[status, 3:5], -raw[status, 1:3]) > 0) > 0.99

    legacy = tmp_path / "legacy"
    shutil.copytree(out, legacy)
    manifest["pp"]["normal_sign"] = "chord"
    (legacy / "manifest.json").write_text(json.dumps(manifest))
    status_l, f_l = NetworkModel.load(legacy, dtype=np.float64).predict_pp_raw(raw)
    np.testing.assert_array_equal(status_l, status)
    assert np.all(np.einsum("ij,ij->i", f_l[status, 3:5], f_l[status, 0:2]) <= 0.0)


def test_swapping_particles_flips_only_the_normal(tiny):
    out, _, _ = tiny
    net = NetworkResolver.load(out)
    rng = np.random.default_rng(9)
    s1, p1, s2, p2 = _world_pairs(rng, 500)
    keep = np.abs(s1 - s2) > 1e-3 * s1
    a = net.particle_particle(s1[keep], p1[keep], s2[keep], p2[keep])
    b = net.particle_particle(s2[keep], p2[keep], s1[keep], p1[keep])
    np.testing.assert_array_equal(a.touching, b.touching)
    t = a.touching
    np.testing.assert_allclose(a.point[t], b.point[t], atol=1e-12)
    np.testing.assert_allclose(a.normal[t], -b.normal[t], atol=1e-12)


def test_wall_parity(tiny):
    out, _, metrics = tiny
    net = NetworkResolver.load(out)
    geo = GeometricResolver(SHAPE)
    rng = np.random.default_rng(10)
    n = 2000
    s = rng.uniform(0.02, 0.05, n)
    p = np.column_stack([rng.uniform(-1, 1, (n, 2)), rng.uniform(-7, 7, n)])
    al = rng.uniform(0, np.pi, n)
    dist = rng.choice([-1, 1], n) * rng.uniform(0.33, 0.7, n) * s  # inside d_lower..d_upper
    d_o = p[:, 0] * np.sin(al) - p[:, 1] * np.cos(al) - dist
    a, b = net.particle_wall(s, p, al, d_o), geo.particle_wall(s, p, al, d_o)
    assert net.fallback_count == 0
    test = metrics["pw"]["test"]
    assert np.mean(a.touching == b.touching) * 100 > test["status_accuracy_percent"] - 2.0
    both = a.touching & b.touching
    assert np.mean(np.abs(a.overlap - b.overlap)[both] / s[both]) < 3 * test["mae"]["overlap"]
    np.testing.assert_allclose(a.normal[both], b.normal[both], atol=1e-12)  # exact by construction
    assert np.all(np.isnan(a.branch2))


def test_out_of_range_pairs_fall_back_and_are_counted(tiny):
    out, _, _ = tiny
    net = NetworkResolver.load(out)
    geo = GeometricResolver(SHAPE)
    # size ratio 3 > r_max = 2, touching
    pose2 = np.array([0.9, 0.1, 0.3])
    c = net.particle_particle(1.0, np.zeros(3), 3.0, pose2)
    g = geo.particle_particle(1.0, np.zeros(3), 3.0, pose2)
    assert net.fallback_count == 1
    assert c is not None and c.overlap == pytest.approx(g.overlap, abs=1e-12)
    # centroids closer than r_lower = 0.9 (r_in1 + r_in2)
    c = net.particle_particle(1.0, np.zeros(3), 1.0, (0.1, 0.0, 0.0))
    assert net.fallback_count == 2 and c is not None
    # far apart (beyond bounding circles): None, no fallback, no net evaluation
    assert net.particle_particle(1.0, np.zeros(3), 1.0, (3.0, 0.0, 0.0)) is None
    assert net.fallback_count == 2
    # wall through the centroid
    assert net.particle_wall(1.0, np.zeros(3), 0.3, 0.0) is not None
    assert net.fallback_count == 3
    strict = NetworkResolver.load(out, strict=True)
    with pytest.raises(InputError, match="strict"):
        strict.particle_particle(1.0, np.zeros(3), 3.0, pose2)
    with pytest.raises(InputError, match="strict"):
        strict.particle_wall(1.0, np.zeros(3), 0.3, 0.0)


def test_wrong_shape_and_corrupt_models_are_refused(tiny, tmp_path):
    out, _, _ = tiny
    with pytest.raises(InputError, match="trained for"):
        NetworkResolver.load(out, shape=FourierShape.template("grain-1"))
    net = NetworkResolver.load(out, shape=Ellipse(0.5))
    with pytest.raises(InputError, match="covers only"):
        net.for_pair(SHAPE, Ellipse(0.7))
    assert net.for_pair(SHAPE, Ellipse(0.5)) is net
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    (bad / "manifest.json").write_text("{ truncated")
    with pytest.raises(InputError, match="corrupt"):
        NetworkResolver.load(bad)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["shape"]["aspect"] = 0.6  # hash no longer matches
    (bad / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(InputError, match="shape_hash"):
        NetworkResolver.load(bad)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["pp"]["nets"][1]["widths"][1] += 1
    (bad / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(InputError, match="manifest says"):
        NetworkResolver.load(bad)
    shutil.copy(out / "manifest.json", bad / "manifest.json")
    (bad / "weights.npz").write_bytes(b"not a zip file")
    with pytest.raises(InputError, match="weights"):
        NetworkResolver.load(bad)
    with pytest.raises(InputError, match="shipped"):
        NetworkResolver.load(tmp_path / "does-not-exist")


def test_inference_needs_no_torch(tiny):
    """Loading and using a model works with torch made unimportable."""
    import subprocess
    import sys

    out, _, _ = tiny
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "import numpy as np\n"
        "from mldem.ml import NetworkResolver\n"
        f"r = NetworkResolver.load({str(out)!r})\n"
        "cue = np.column_stack([np.linspace(0.6, 1.2, 5), np.zeros(5), np.zeros(5)])\n"
        "b = r.particle_particle(np.ones(5), np.zeros((5, 3)), np.ones(5), cue)\n"
        "r.particle_wall(1.0, (0.0, 0.0, 0.0), 0.0, -0.4)\n"
        "assert 'torch' not in [m for m in sys.modules if sys.modules[m] is not None]\n"
        "print(int(b.touching.sum()))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


def _mixed_world_pairs(rng, n):
    """World pairs spread over all three codes: apart, nets, and fallback (ratio > r_max
    or centroids closer than r_lower)."""
    return _world_pairs(rng, n, ratio=(0.4, 2.6), distance=(0.2, 1.6))


def _check_against_reference(got, ref, code, margin, s, atol_rel, exact_rows):
    """Fast path vs reference: identical codes/status away from the decision surface,
    features within atol_rel * size, fallback rows exact."""
    net_rows = code == 1
    decided = net_rows & (np.abs(margin) > 1e-4)
    np.testing.assert_array_equal(got[decided, 0], ref[decided, 0])
    np.testing.assert_array_equal(got[code == 0], 0.0)
    both = (got[:, 0] == 1) & (ref[:, 0] == 1) & net_rows
    assert both.sum() > 50
    scale = np.column_stack([np.ones_like(s), s, s, s, np.ones_like(s), np.ones_like(s)])
    np.testing.assert_allclose(got[both] / scale[both], ref[both] / scale[both], atol=atol_rel)
    fb = code == 2
    assert fb.sum() > 10
    np.testing.assert_allclose(got[fb], exact_rows[fb], atol=1e-12)


@pytest.mark.parametrize("model", ["tiny", "tiny_gap", "tiny_hull"])
@pytest.mark.parametrize("dtype, atol", [(np.float64, 1e-10), (np.float32, 2e-4)])
def test_fast_path_matches_the_slow_reference(request, model, dtype, atol):
    """The numba + stacked-net path against one float64 MLP per net through frame.py,
    for a model of the paper's inputs and one with the centre-line inputs and rules."""
    from mldem.geometry.records import FEATURE_WIDTH
    from mldem.ml import export
    from tests.reference.net_resolver import reference_pairs, reference_walls

    out, _, _ = request.getfixturevalue(model)
    loaded = export.load_model(out)
    net = NetworkResolver.load(out, dtype=dtype)
    geo = GeometricResolver(SHAPE)
    rng = np.random.default_rng(12)
    s1, p1, s2, p2 = _mixed_world_pairs(rng, 4000)
    got = np.full((len(s1), FEATURE_WIDTH), np.nan)
    net.particle_particle_into(s1, p1, s2, p2, got)
    ref, code, margin = reference_pairs(loaded, s1, p1, s2, p2)
    exact = np.zeros_like(got)
    geo.particle_particle_into(s1, p1, s2, p2, exact)
    assert net.fallback_count == int((code == 2).sum())
    assert net.evaluated_count == int((code == 1).sum())
    if model == "tiny_gap":  # the rule decides a good share of the evaluated pairs
        assert 0.2 < np.mean(np.isinf(margin[code == 1])) < 0.8
    if model == "tiny_hull":  # the convex ellipse's rules leave the classifier nothing
        assert np.all(np.isinf(margin[code == 1]))
    _check_against_reference(got, ref, code, margin, np.minimum(s1, s2), atol, exact)

    n = 3000
    s = rng.uniform(0.02, 0.05, n)
    p = np.column_stack([rng.uniform(-1, 1, (n, 2)), rng.uniform(-7, 7, n)])
    al = rng.uniform(-np.pi, 2 * np.pi, n)
    dist = rng.choice([-1, 1], n) * rng.uniform(0.0, 0.8, n) * s
    d_o = p[:, 0] * np.sin(al) - p[:, 1] * np.cos(al) - dist
    wall = np.ascontiguousarray(np.column_stack([al, d_o]))
    got = np.full((n, FEATURE_WIDTH), np.nan)
    net.particle_wall_into(s, p, wall, got)
    ref, code, margin = reference_walls(loaded, s, p, al, d_o)
    exact = np.zeros_like(got)
    geo.particle_wall_into(s, p, wall, exact)
    _check_against_reference(got, ref, code, margin, s, atol, exact)


def test_fast_path_re_signs_legacy_chord_rule_normals(tiny, tmp_path):
    from mldem.ml import export
    from tests.reference.net_resolver import reference_pairs

    out, _, _ = tiny
    legacy = tmp_path / "legacy"
    shutil.copytree(out, legacy)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["pp"]["normal_sign"] = "chord"
    (legacy / "manifest.json").write_text(json.dumps(manifest))
    rng = np.random.default_rng(13)
    s1, p1, s2, p2 = _mixed_world_pairs(rng, 3000)
    got = NetworkResolver.load(legacy, dtype=np.float64).particle_particle(s1, p1, s2, p2)
    ref, code, _ = reference_pairs(export.load_model(legacy), s1, p1, s2, p2)
    t = got.touching & (code == 1)
    np.testing.assert_allclose(got.normal[t], ref[t, 4:6], atol=1e-10)


def test_centre_line_model_follows_its_rules(tiny_gap):
    """Pairs whose outlines cross on the line of centres are touching, pairs whose
    projections on it are disjoint apart, whatever the classifier says; the classifier
    trained only on the band in between."""
    from mldem.ml import features

    out, ds, metrics = tiny_gap
    model = NetworkModel.load(out, dtype=np.float64)
    manifest = model.manifest
    assert manifest["pp"]["inputs"] == list(features.PP_INPUTS_CENTRE_LINE)
    widths = {net["name"]: net["widths"] for net in manifest["pp"]["nets"]}
    assert widths["status"] == [7, 14, 14, 2] and widths["overlap"] == [7, 12, 12, 1]
    raw, status, _ = ds.split("pp", "test")
    inputs = features.pp_model_inputs(raw, 2, model.centre_line_tables)
    touching, apart = features.centre_line_rules(inputs)
    assert touching.sum() > 100 and apart.sum() > 100 and not np.any(touching & apart)
    pred, feats = model.predict_pp_raw(raw)
    assert np.all(pred[touching]) and np.all(np.isfinite(feats[touching]))
    assert not np.any(pred[apart]) and np.all(np.isnan(feats[apart]))
    assert np.all(status[touching]) and not np.any(status[apart])  # the exact labels agree
    train_raw, _, _ = ds.split("pp", "train")
    t_touching, t_apart = features.centre_line_rules(
        features.pp_model_inputs(train_raw, 2, model.centre_line_tables)
    )
    band_rows = int((~(t_touching | t_apart)).sum())
    assert manifest["training"]["nets"]["pp/status"]["rows"] == band_rows
    test = metrics["pp"]["test"]
    assert test["status_accuracy_percent"] > 90.0
    assert test["ruled_touching_percent"] == pytest.approx(100.0 * np.mean(touching))
    assert test["ruled_apart_percent"] == pytest.approx(100.0 * np.mean(apart))
    band = ~(touching | apart)
    band_acc = 100.0 * np.mean(pred[band] == status[band])
    assert test["classifier_accuracy_percent_in_band"] == pytest.approx(band_acc)


def test_models_with_other_pp_inputs_are_refused(tiny, tiny_gap, tmp_path):
    """A manifest whose inputs do not match its nets, or are unknown, does not load."""
    bad = tmp_path / "bad"
    shutil.copytree(tiny_gap[0], bad)
    manifest = json.loads((tiny[0] / "manifest.json").read_text())
    gap_manifest = json.loads((tiny_gap[0] / "manifest.json").read_text())
    gap_manifest["pp"]["inputs"] = manifest["pp"]["inputs"]
    (bad / "manifest.json").write_text(json.dumps(gap_manifest))
    with pytest.raises(InputError, match="columns|does not take"):
        NetworkResolver.load(bad)
    gap_manifest["pp"]["inputs"] = [*manifest["pp"]["inputs"], "curvature"]
    (bad / "manifest.json").write_text(json.dumps(gap_manifest))
    with pytest.raises(InputError, match="none of"):
        NetworkResolver.load(bad)


def test_hull_rule_fast_path_matches_the_numpy_rules_on_a_grain(tmp_path):
    """A non-convex template's hull rule (GJK and outline probes) in the numba prepare
    kernel decides as the numpy path of evaluation (features.centre_line_rules), and
    leaves the classifier fewer pairs than the gaps alone."""
    from mldem.geometry.frame import to_standard_pair
    from mldem.ml import features
    from mldem.ml.train import TrainConfig, train_model

    torch.set_num_threads(1)
    grain = FourierShape.template("grain-1")
    ds = make_dataset(grain, SamplingConfig(n_pp=3000, n_pw=500, seed=8))
    cfg = TrainConfig(max_epochs=10, hidden=(8,), centre_line=True, hull_rule=True)
    train_model(ds, cfg, tmp_path / "m", progress=False)
    net = NetworkResolver.load(tmp_path / "m", dtype=np.float64)
    rng = np.random.default_rng(13)
    s1, p1, s2, p2 = _world_pairs(rng, 4000, ratio=(0.6, 1.6), distance=(0.6, 1.3))
    got = net.particle_particle(s1, p1, s2, p2).touching
    rel, cue, _, _ = to_standard_pair(s1, p1, s2, p2)
    status, _ = net.model.predict_pp_raw(np.column_stack([rel, cue]))
    c0, c1 = net.model.ranges["pp"]["r_lower"]
    in_range = np.hypot(cue[:, 0], cue[:, 1]) > (c0 + c1 * rel) * (1 + 1e-6)  # no fallback
    assert in_range.sum() > 2000
    assert np.mean(got[in_range] == status[in_range]) > 0.999
    inputs = features.pp_model_inputs(
        np.column_stack([rel, cue]), net.model.symmetry, net.model.centre_line_tables
    )
    band = [
        ~np.logical_or(*features.centre_line_rules(inputs, h)) for h in (None, net.model.hull_rule)
    ]
    assert band[1].sum() < 0.5 * band[0].sum()
