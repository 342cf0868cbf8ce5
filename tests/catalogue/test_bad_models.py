"""Issue 14 catalogue: broken NetDEM models are one-line InputErrors naming the file, the
field and the value; NaN or infinite net outputs go to exact geometry, counted.

Broken models are copies of the shipped ellipse-0.5-paper (located through
``resolve_model_path``) with an edited manifest.json or weights.npz."""

from __future__ import annotations

import json
import shutil
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from mldem import cli
from mldem.errors import InputError
from mldem.geometry import GeometricResolver
from mldem.geometry.records import FEATURE_WIDTH
from mldem.geometry.sampling_region import sample_pair_cases, sample_wall_cases
from mldem.ml import export
from mldem.ml.inference import NetworkModel, NetworkResolver, resolve_model_path

runner = CliRunner()
SHIPPED = ("ellipse-0.5-paper", "ellipse-0.5-gap", "grain-1-paper", "grain-1-gap")


def broken(tmp_path, manifest=None, weights=None, name="broken"):
    """A copy of ellipse-0.5: ``manifest(dict)`` edits the manifest in place (or returns
    the file's new text), ``weights(dict)`` the arrays (or returns the file's bytes)."""
    out = tmp_path / name
    shutil.copytree(resolve_model_path("ellipse-0.5-paper"), out)
    if manifest is not None:
        data = json.loads((out / "manifest.json").read_text())
        text = manifest(data)
        (out / "manifest.json").write_text(text if isinstance(text, str) else json.dumps(data))
    if weights is not None:
        arrays = dict(np.load(out / "weights.npz"))
        raw = weights(arrays)
        if isinstance(raw, bytes):
            (out / "weights.npz").write_bytes(raw)
        else:
            np.savez(out / "weights.npz", **arrays)
    return out


def _set(*path, value):
    def edit(m):
        for key in path[:-1]:
            m = m[key]
        if value is KeyError:
            del m[path[-1]]
        else:
            m[path[-1]] = value

    return edit


MANIFESTS = [
    ("symmetry-0", _set("symmetry_order", value=0), "field symmetry_order = 0: "),
    ("symmetry-string", _set("symmetry_order", value="2"), "field symmetry_order = '2': "),
    ("symmetry-huge", _set("symmetry_order", value=10**6), "field symmetry_order = 1000000"),
    ("no-ranges", _set("ranges", value=KeyError), "field ranges is missing"),
    ("no-pw-range", _set("ranges", "pw", value=KeyError), "field ranges.pw is missing"),
    (
        "nan-range",
        lambda m: m["ranges"]["pp"].update(rel_size=[1.0, float("nan")]),
        "field ranges.pp.rel_size.1 = nan: Input should be a finite number",
    ),
    (
        "nan-input-scaler",
        lambda m: m["pp"]["input_scaler"]["min"].__setitem__(0, float("nan")),
        "field pp.input_scaler.min.0 = nan: Input should be a finite number",
    ),
    (
        "inf-input-scaler",
        lambda m: m["pw"]["input_scaler"]["max"].__setitem__(2, float("inf")),
        "field pw.input_scaler.max.2 = inf: Input should be a finite number",
    ),
    (
        "nan-output-scaler",
        lambda m: m["pp"]["nets"][1]["output_scaler"]["min"].__setitem__(0, float("nan")),
        "field pp.nets.1.output_scaler.min.0 = nan: Input should be a finite number",
    ),
    (
        "column-out-of-range",
        lambda m: m["pp"]["nets"][1].update(columns=[7]),
        "field pp: the regressors' columns [1, 2, 3, 4, 7] must cover the 5 outputs",
    ),
    (
        "column-negative",
        lambda m: m["pw"]["nets"][1].update(columns=[-1]),
        "field pw.nets.1.columns.0 = -1: ",
    ),
    (
        "width-huge",
        lambda m: m["pp"]["nets"][2].update(widths=[5, 10**9, 1]),
        "field pp.nets.2.widths.1 = 1000000000: ",
    ),
    (
        "status-3-outputs",
        lambda m: m["pp"]["nets"][0]["widths"].__setitem__(-1, 3),
        "field pp.nets.0: the status net needs 2 outputs",
    ),
    ("nets-not-a-list", _set("pp", "nets", value="abc"), "field pp.nets = 'abc': "),
    ("normal-sign", _set("pp", "normal_sign", value="up"), "field pp.normal_sign = 'up': "),
    ("not-an-object", lambda m: "[1, 2]", "manifest format must be"),
    ("not-json", lambda m: "{ truncated", "manifest.json is not valid JSON"),
]


@pytest.mark.parametrize(
    "edit, fragment", [c[1:] for c in MANIFESTS], ids=[c[0] for c in MANIFESTS]
)
def test_bad_manifest_is_one_line_naming_file_field_value(tmp_path, edit, fragment):
    model = broken(tmp_path, manifest=edit)
    with pytest.raises(InputError) as info:
        NetworkResolver.load(model)
    message = str(info.value)
    assert message.startswith(f"model at {str(model)!r} is corrupt or incompatible: "), message
    assert fragment in message and "\n" not in message, message


def test_huge_support_table_is_refused_before_allocating(tmp_path):
    edit = lambda m: m["pw"].update(method="support_table", table_size=10**9, nets=[])  # noqa: E731
    model = broken(tmp_path, manifest=edit)
    start = time.perf_counter()
    with pytest.raises(
        InputError, match=r"table_size must be an integer in \[64, 1048576\], got 1000000000$"
    ):
        export.load_model(model)
    assert time.perf_counter() - start < 2.0


WEIGHTS = [
    ("truncated", lambda w, raw: raw[: len(raw) // 2], "weights.npz unreadable (BadZipFile: "),
    ("empty", lambda w, raw: b"", "weights.npz unreadable (BadZipFile: "),
    (
        "missing-array",
        lambda w, raw: w.pop("pp/overlap/W1"),
        "weights for pp/overlap layer 1 missing",
    ),
    (
        "wrong-shape",
        lambda w, raw: w.update({"pp/overlap/W1": np.zeros((3, 3))}),
        "pp/overlap/W1 has shape (3, 3), manifest says (15, 15)",
    ),
    (
        "nan-weight",
        lambda w, raw: w["pw/status/b0"].__setitem__(0, np.nan),
        "pw/status/b0 holds NaN or infinity",
    ),
    (
        "beyond-float32",
        lambda w, raw: w["pp/status/W0"].__setitem__((0, 0), 1e39),
        "pp/status/W0 holds values beyond float32",
    ),
    (
        "integer-weights",
        lambda w, raw: w.update({"pp/point_x/b0": np.zeros(15, dtype=np.int64)}),
        "weights pp/point_x/b0 are int64, not float64",
    ),
]


@pytest.mark.parametrize("edit, fragment", [c[1:] for c in WEIGHTS], ids=[c[0] for c in WEIGHTS])
def test_bad_weights_are_one_line_naming_the_array(tmp_path, edit, fragment):
    raw = (resolve_model_path("ellipse-0.5-paper") / "weights.npz").read_bytes()
    model = broken(tmp_path, weights=lambda w: edit(w, raw))
    with pytest.raises(InputError) as info:
        export.load_model(model)
    message = str(info.value)
    assert message.startswith(f"model at {str(model)!r} is corrupt or incompatible: "), message
    assert fragment in message and "\n" not in message, message


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_models_still_load(name):
    loaded = export.load_model(resolve_model_path(name))
    assert {net.name for net in loaded.nets["pp"]} >= {"status", "overlap"}


def _nan_scaler_resolver(kind: str, net: str, strict: bool = False) -> NetworkResolver:
    """ellipse-0.5-paper with one regressor's output scaler set to NaN after loading (the
    manifest check refuses such a file; a model object can still hold one)."""
    loaded = export.load_model(resolve_model_path("ellipse-0.5-paper"))
    target = next(n for n in loaded.nets[kind] if n.name == net)
    target.output_scaler.lo = np.full_like(target.output_scaler.lo, np.nan)
    return NetworkResolver(NetworkModel(loaded), strict=strict)


@pytest.mark.parametrize("n", [300, 9000])  # one block, and several blocks
@pytest.mark.parametrize("net", ["point_x", "overlap", "normal_y"])
def test_nan_pair_outputs_are_resolved_exactly_and_counted(n, net):
    good = NetworkResolver.load("ellipse-0.5-paper")
    shape = good.model.shape
    s1, p1, s2, p2 = sample_pair_cases(shape, shape, n, np.random.default_rng(3))
    ref, out, exact = (np.empty((n, FEATURE_WIDTH)) for _ in range(3))
    good.particle_particle_into(s1, p1, s2, p2, ref)
    bad = _nan_scaler_resolver("pp", net)
    bad.particle_particle_into(s1, p1, s2, p2, out)
    GeometricResolver(shape).particle_particle_into(s1, p1, s2, p2, exact)
    by_nets = ref[:, 0] > 0  # the pairs whose regressors ran
    assert by_nets.sum() > 0 and np.isfinite(out).all()
    np.testing.assert_array_equal(out[by_nets], exact[by_nets])
    np.testing.assert_array_equal(out[~by_nets], ref[~by_nets])
    assert bad.counts()["invalid_outputs"] == by_nets.sum()
    assert bad.counts()["fallbacks"] == 0 and good.counts()["invalid_outputs"] == 0


def test_nan_wall_outputs_are_resolved_exactly_and_counted():
    good = NetworkResolver.load("ellipse-0.5-paper")
    shape, n = good.model.shape, 2000
    size, pose, alpha, d_o = sample_wall_cases(shape, n, np.random.default_rng(4))
    wall = np.ascontiguousarray(np.column_stack([alpha, d_o]))
    ref, out, exact = (np.empty((n, FEATURE_WIDTH)) for _ in range(3))
    good.particle_wall_into(size, pose, wall, ref)
    bad = _nan_scaler_resolver("pw", "overlap")
    bad.particle_wall_into(size, pose, wall, out)
    GeometricResolver(shape).particle_wall_into(size, pose, wall, exact)
    by_nets = ref[:, 0] > 0
    np.testing.assert_array_equal(out[by_nets], exact[by_nets])
    assert bad.counts()["invalid_outputs"] == by_nets.sum() > 0


def test_nan_outputs_raise_in_strict_mode():
    bad = _nan_scaler_resolver("pp", "overlap", strict=True)
    shape = bad.model.shape
    s1, p1, s2, p2 = sample_pair_cases(shape, shape, 500, np.random.default_rng(5))
    with pytest.raises(InputError, match=r"^\d+ particle-particle pairs got NaN or infinite"):
        bad.particle_particle(s1, p1, s2, p2)


def test_finite_outputs_count_no_invalid():
    net = NetworkResolver.load("grain-1-paper")
    s1, p1, s2, p2 = sample_pair_cases(
        net.model.shape, net.model.shape, 2000, np.random.default_rng(6)
    )
    net.particle_particle(s1, p1, s2, p2)
    assert net.counts()["invalid_outputs"] == 0 and net.counts()["evaluated"] == 2000


def _experiment(tmp_path, resolver: str, model):
    out = tmp_path / "out"
    args = ["experiment", "pendulum", "--resolver", resolver, "--model", str(model), "--quick"]
    return runner.invoke(cli.get_app(), [*args, "--out", str(out)]), out


def test_resolver_both_with_a_broken_model_runs_geodem_with_a_note(tmp_path):
    model = broken(tmp_path, weights=lambda w: b"PK\x03\x04 not a zip")
    result, out = _experiment(tmp_path, "both", model)
    assert result.exit_code == 0, result.output
    notes = [line for line in result.output.splitlines() if line.startswith("note: ")]
    assert notes and notes[0].startswith("note: NetDEM skipped, GeoDEM only: NetDEM model "), notes
    assert "weights.npz unreadable" in notes[0]
    assert (out / "summary.json").is_file()


def test_resolver_net_with_a_broken_model_is_one_error_line(tmp_path):
    model = broken(tmp_path, manifest=_set("symmetry_order", value=0))
    result, out = _experiment(tmp_path, "net", model)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: resolver 'net': NetDEM model ")
    assert "field symmetry_order = 0" in lines[0]
    assert not (out / "summary.json").exists()
