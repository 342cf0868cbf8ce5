"""mldem dataset / train / evaluate commands on tiny sizes."""

import json

import pytest
import typer
from typer.testing import CliRunner

from mldem import Ellipse, FourierShape
from mldem.errors import InputError
from mldem.ml.cli import parse_shape, register


@pytest.fixture(scope="module")
def app():
    a = typer.Typer()
    register(a)
    return a


def test_parse_shape():
    assert parse_shape("ellipse:0.5") == Ellipse(0.5)
    assert parse_shape("grain-1") == FourierShape.template("grain-1")
    with pytest.raises(InputError):
        parse_shape("ellipse:wide")


def test_dataset_command_writes_data_and_metadata(app, tmp_path):
    res = CliRunner().invoke(
        app, ["dataset", "--shape", "ellipse:0.5", "--pp", "200", "--pw", "100",
              "--out", str(tmp_path / "d"), "--seed", "3"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    meta = json.loads((tmp_path / "d" / "dataset.json").read_text())
    assert meta["n_pp"] == 200 and meta["n_pw"] == 100 and meta["seed"] == 3
    assert (tmp_path / "d" / "dataset.npz").is_file()


def test_train_and_evaluate_end_to_end(app, tmp_path):
    pytest.importorskip("torch")
    model = tmp_path / "models" / "tiny"
    res = CliRunner().invoke(
        app, ["train", "--shape", "ellipse:0.5", "--out", str(model), "--pp", "800", "--pw", "400",
              "--max-epochs", "3", "--hidden", "6,6", "--results", str(tmp_path / "r"),
              "--threads", "1", "--classifier-optimizer", "lbfgs", "--classifier-loss", "ce"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "total wall time" in res.output
    manifest = json.loads((model / "manifest.json").read_text())
    assert manifest["metrics"]["pp"]["test"]["n"] == 400
    assert manifest["training"]["config"]["classifier_optimizer"] == "lbfgs"
    assert (tmp_path / "r" / "metrics.json").is_file()
    assert (tmp_path / "r" / "parity_pp.png").is_file()
    log = (tmp_path / "r" / "training_log.jsonl").read_text().splitlines()
    assert {json.loads(line)["net"] for line in log} >= {"pp/status", "pw/overlap"}
    # resume one net from its weights: its first new epoch starts where training ended
    first = [json.loads(line) for line in log if json.loads(line)["net"] == "pw/overlap"]
    res = CliRunner().invoke(
        app, ["train", "--shape", "ellipse:0.5", "--out", str(model), "--data",
              str(tmp_path / "r" / "dataset"), "--only", "pw/overlap", "--resume",
              "--max-epochs", "2", "--hidden", "6,6", "--results", str(tmp_path / "r2"),
              "--no-evaluate", "--threads", "1"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    again = (tmp_path / "r2" / "training_log.jsonl").read_text().splitlines()
    assert json.loads(again[0])["val_mse"] < 0.5 * first[0]["val_mse"]
    manifest = json.loads((model / "manifest.json").read_text())
    assert manifest["training"]["retrained_only"] == ["pw/overlap"]
    assert manifest["training"]["nets"]["pp/status"]["kept_from_previous_training"]
    res = CliRunner().invoke(app, ["evaluate", str(model), "--out", str(tmp_path / "e"),
                                   "--no-figures"])  # fmt: skip
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / "e" / "metrics.json").read_text())["pw"]["test"]["n"] == 200


def test_train_cli_exact_rule_options(app, tmp_path):
    """--centre-line --hull-rule --pw-method support-table reach the manifest; a wrong pw
    method is refused with a message that names the choices."""
    pytest.importorskip("torch")
    model = tmp_path / "m"
    common = ["train", "--shape", "ellipse:0.5", "--out", str(model), "--pp", "600", "--pw",
              "200", "--max-epochs", "2", "--hidden", "6", "--results", str(tmp_path / "r"),
              "--threads", "1", "--no-evaluate"]  # fmt: skip
    res = CliRunner().invoke(
        app, [*common, "--centre-line", "--hull-rule", "--pw-method", "support-table"]
    )
    assert res.exit_code == 0, res.output
    manifest = json.loads((model / "manifest.json").read_text())
    assert manifest["pp"]["hull_rule"] is True
    assert manifest["pw"]["method"] == "support_table" and manifest["pw"]["nets"] == []
    res = CliRunner().invoke(app, [*common, "--pw-method", "spline"])
    assert isinstance(res.exception, InputError) and "support_table" in str(res.exception)


def test_train_support_table_model_in_one_command(app, tmp_path):
    """--pp-method support-table writes a model without nets or data that loads and
    resolves pairs like the shipped ellipse-0.5; its manifest records the command. A
    polygon (corners) and a support-table pp with nets on the walls are refused."""
    import numpy as np

    from mldem import NetworkResolver, Polygon

    out = tmp_path / "sup"
    args = ["train", "--shape", "ellipse:0.5", "--out", str(out), "--pp-method",
            "support-table", "--pw-method", "support-table"]  # fmt: skip
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 0, res.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["pp"]["method"] == "support_table" and manifest["pp"]["nets"] == []
    assert "--pp-method support-table" in manifest["training"]["command"]
    mine, shipped = NetworkResolver.load(out), NetworkResolver.load("ellipse-0.5")
    pose1, pose2 = np.array([[0.0, 0.0, 0.3]]), np.array([[0.74, 0.1, 1.2]])
    a = mine.particle_particle(np.ones(1), pose1, np.ones(1), pose2)
    b = shipped.particle_particle(np.ones(1), pose1, np.ones(1), pose2)
    assert a.touching[0] and a.overlap[0] == b.overlap[0]
    hexagon = tmp_path / "hexagon.json"
    hexagon.write_text(json.dumps(Polygon.regular(6).descriptor()))
    bad = CliRunner().invoke(app, [*args[:2], str(hexagon), *args[3:]])
    assert bad.exit_code != 0 and "corners" in str(bad.exception or bad.output)
    walls = CliRunner().invoke(app, args[:-2] + ["--pw-method", "nets"])
    assert walls.exit_code != 0 and "support-table" in str(walls.exception or walls.output)
