"""Issue 14 catalogue: damaged checkpoints and records, output folders that cannot be
created and --shape files that are not descriptors are one-line InputErrors naming the
file (through the CLI: exit 2, one `error:` line, nothing written)."""

from __future__ import annotations

import json
import os
import shutil

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from mldem import cli
from mldem.deck import build_simulation, load_deck
from mldem.engine import Simulation
from mldem.engine.recorders import read_hdf5, write_hdf5
from mldem.errors import InputError
from mldem.experiments.common import deck_path

runner = CliRunner()


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A pendulum run of a few steps: its simulation, checkpoint and record.h5."""
    folder = tmp_path_factory.mktemp("saved")
    sim, _ = build_simulation(load_deck(deck_path("pendulum_a")))
    record = sim.run(duration=10 * sim.dt, record_every=5 * sim.dt)
    sim.save_checkpoint(folder / "checkpoint.npz")
    write_hdf5(record, folder / "record.h5")
    return sim, folder / "checkpoint.npz", folder / "record.h5"


def _rewrite(path, drop=(), change=None, meta=None):
    """Rewrite the checkpoint ``path`` without arrays ``drop``, with arrays ``change``
    replaced and metadata entries ``meta`` set (None: removed)."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    info = json.loads(str(arrays["meta"]))
    for key, value in (meta or {}).items():
        info.pop(key) if value is None else info.__setitem__(key, value)
    arrays["meta"] = np.array(json.dumps(info))
    arrays.update(change or {})
    arrays = {k: v for k, v in arrays.items() if k not in drop}
    np.savez(path, **arrays)


CHECKPOINTS = [
    ("truncated", lambda p: p.write_bytes(p.read_bytes()[:2000]), "cannot be read (BadZipFile: "),
    ("empty", lambda p: p.write_bytes(b""), "is not a checkpoint (.npz) file"),
    ("text", lambda p: p.write_text("hello"), "is not a checkpoint (.npz) file"),
    ("no-array", lambda p: _rewrite(p, drop=["state.pos"]), "lacks the array 'state.pos'"),
    ("no-meta", lambda p: _rewrite(p, drop=["meta"]), "has no metadata"),
    ("no-dt", lambda p: _rewrite(p, meta={"dt": None}), "metadata has no 'dt'"),
    (
        "dt-string",
        lambda p: _rewrite(p, meta={"dt": "x"}),
        "metadata entry 'dt' = 'x' is not valid",
    ),
    (
        "wrong-shape",
        lambda p: _rewrite(p, change={"state.vel": np.zeros((7, 2))}),
        "array 'state.vel' has shape (7, 2), not (",
    ),
    (
        "wall-history",
        lambda p: _rewrite(p, change={"wall_hist": np.zeros(3)}),
        "array 'wall_hist' of shape (3,) is not ",
    ),
    (
        "pair-index",
        lambda p: _rewrite(p, change={"pb.pairs": np.full((1, 2), 99, dtype=np.int64)}),
        "array 'pb.pairs' of shape (1, 2) is not (M, 2) particle indices",
    ),
    ("bad-shape", lambda p: _rewrite(p, meta={"shapes": [{"family": "blob"}]}), "metadata shape "),
]


@pytest.mark.parametrize(
    "damage, fragment", [c[1:] for c in CHECKPOINTS], ids=[c[0] for c in CHECKPOINTS]
)
def test_damaged_checkpoint_is_one_line_naming_the_file(saved, tmp_path, damage, fragment):
    sim, good, _ = saved
    path = tmp_path / "checkpoint.npz"
    shutil.copy(good, path)
    damage(path)
    with pytest.raises(InputError) as info:
        Simulation.load_checkpoint(path, sim.resolver)
    message = str(info.value)
    assert message.startswith(f"checkpoint {str(path)!r} ") and fragment in message, message
    assert "\n" not in message


def test_good_checkpoint_still_loads(saved):
    sim, good, _ = saved
    again = Simulation.load_checkpoint(good, sim.resolver)
    assert again.step_count == sim.step_count


def _drop(name):
    def damage(path):
        with h5py.File(path, "a") as f:
            del f[name]

    return damage


def _attr(node, key, value):
    def damage(path):
        with h5py.File(path, "a") as f:
            f[node].attrs[key] = value

    return damage


RECORDS = [
    ("truncated", lambda p: p.write_bytes(p.read_bytes()[:5000]), "cannot be read as HDF5 ("),
    ("junk", lambda p: p.write_bytes(b"x" * 100), "cannot be read as HDF5 ("),
    ("no-time", _drop("time"), "is corrupt or incomplete (KeyError: "),
    ("no-offsets", _drop("contacts/offsets"), "is corrupt or incomplete (KeyError: "),
    (
        "bad-descriptors",
        _attr("shapes", "descriptors", "{no"),
        "is corrupt or incomplete (JSONDecodeError: ",
    ),
    ("bad-version", _attr("/", "format_version", "x"), "is corrupt or incomplete (ValueError: "),
]


@pytest.mark.parametrize("damage, fragment", [c[1:] for c in RECORDS], ids=[c[0] for c in RECORDS])
def test_damaged_record_is_one_line_naming_the_file(saved, tmp_path, damage, fragment):
    _, _, good = saved
    path = tmp_path / "record.h5"
    shutil.copy(good, path)
    damage(path)
    with pytest.raises(InputError) as info:
        read_hdf5(path)
    message = str(info.value)
    assert message.startswith(f"record file {str(path)!r} ") and fragment in message, message
    assert "\n" not in message


def test_good_record_still_reads(saved):
    assert len(read_hdf5(saved[2]).time) == 3


def assert_one_error(result, start: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: " + start), result.output


def _commands(out):
    """Every command with an output folder, pointed at ``out``."""
    pendulum = str(deck_path("pendulum_a"))
    return {
        "run": (["run", pendulum, "--out", out, "--duration", "0.001", "--no-progress"], "--out"),
        "experiment": (
            ["experiment", "pendulum", "--resolver", "geo", "--quick", "--out", out],
            "output folder",
        ),
        "dataset": (
            ["dataset", "--shape", "ellipse:0.5", "--out", out, "--pp", "10", "--pw", "10"],
            "--out",
        ),
        "train": (
            ["train", "--shape", "ellipse:0.5", "--out", out, "--pp", "10", "--pw", "10"],
            "--out",
        ),
        "evaluate": (["evaluate", "ellipse-0.5", "--out", out, "--no-figures"], "--out"),
    }


@pytest.mark.parametrize("command", ["run", "experiment", "dataset", "train", "evaluate"])
@pytest.mark.parametrize("where", ["a-file", "under-a-file"])
def test_out_that_is_a_file_is_one_error_line(tmp_path, command, where):
    blocker = tmp_path / "blocker"
    blocker.write_text("keep me")
    out = blocker if where == "a-file" else blocker / "sub"
    args, option = _commands(str(out))[command]
    result = runner.invoke(cli.get_app(), args)
    assert_one_error(result, f"{option} {str(out)!r} cannot be created")
    assert blocker.read_text() == "keep me"


@pytest.mark.skipif(os.geteuid() == 0, reason="permissions do not bind root")
@pytest.mark.parametrize("command", ["run", "experiment", "dataset", "evaluate"])
def test_out_under_a_read_only_folder_is_one_error_line(tmp_path, command):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        out = locked / "sub"
        args, option = _commands(str(out))[command]
        result = runner.invoke(cli.get_app(), args)
        assert_one_error(result, f"{option} {str(out)!r} cannot be created")
        assert not out.exists()
    finally:
        locked.chmod(0o700)


def _file(text: str):
    def make(folder):
        (folder / "shape.json").write_text(text)
        return folder / "shape.json"

    return make


SHAPES = [
    ("not-json", _file("{nope"), "is not a JSON shape descriptor ("),
    ("json-list", _file("[1]"), ": a shape descriptor is a JSON object"),
    ("no-field", _file('{"family": "ellipse"}'), ": bad shape descriptor (KeyError: "),
    ("missing", lambda folder: folder / "nothere.json", ": no such file (or not a file)"),
    ("a-folder", lambda folder: folder, ": no such file (or not a file)"),
]


@pytest.mark.parametrize("command", ["dataset", "train"])
@pytest.mark.parametrize("make, fragment", [c[1:] for c in SHAPES], ids=[c[0] for c in SHAPES])
def test_shape_file_that_is_not_a_descriptor_is_one_error_line(tmp_path, command, make, fragment):
    shape = make(tmp_path)
    out = tmp_path / "out"
    result = runner.invoke(cli.get_app(), [command, "--shape", str(shape), "--out", str(out)])
    assert_one_error(result, f"--shape {str(shape)!r}")
    assert fragment in result.output and not out.exists()


def test_resume_from_a_damaged_checkpoint_is_one_error_line(saved, tmp_path):
    path = tmp_path / "checkpoint.npz"
    path.write_bytes(saved[1].read_bytes()[:1000])
    out = tmp_path / "out"
    args = ["run", str(deck_path("pendulum_a")), "--out", str(out), "--resume", str(path)]
    result = runner.invoke(cli.get_app(), [*args, "--no-progress"])
    assert_one_error(result, f"checkpoint {str(path)!r} cannot be read (BadZipFile: ")
    assert not out.exists()
