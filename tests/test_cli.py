"""The mldem command line (typer CliRunner)."""

from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import mldem
from mldem import cli

runner = CliRunner()
EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))

SMALL_DECK = """
[run]
dt = 1e-4
duration = 0.01
record_every = 0.005

[contact]
kn = 1e6
kt = 1e6
friction = 0.2

[shapes.ell]
type = "ellipse"
aspect = 0.5

[[particles]]
shape = "ell"
generator = "grid"
box = [0.0, 0.0, 0.3, 0.2]
count = 6
size = 0.04

[[walls]]
type = "segment"
p0 = [0.0, 0.0]
p1 = [0.3, 0.0]

[output]
hdf5 = true
vtk_every = 1
checkpoint = true
"""


def test_version_prints_the_package_version():
    result = runner.invoke(cli.get_app(), ["version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"mldem {mldem.__version__}"


def test_invalid_deck_prints_one_line_and_exits_2(tmp_path):
    deck = tmp_path / "bad.toml"
    deck.write_text(SMALL_DECK.replace("p0 = [0.0, 0.0]", "p0 = [0.0]"))
    result = runner.invoke(cli.get_app(), ["run", str(deck), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert result.output.strip() == "error: walls[0].p0: expected 2 numbers, got [0.0]"
    assert "Traceback" not in result.output
    assert not (tmp_path / "out").exists()


def test_missing_deck_exits_2(tmp_path):
    result = runner.invoke(cli.get_app(), ["run", str(tmp_path / "no.toml"), "-o", str(tmp_path)])
    assert result.exit_code == 2 and "cannot read deck" in result.output


def test_subsystem_commands_register_and_missing_modules_are_skipped(tmp_path, monkeypatch):
    (tmp_path / "fake_cmds.py").write_text(
        "import typer\n"
        "def register(app):\n"
        "    @app.command()\n"
        "    def hello():\n"
        "        typer.echo('hello from fake_cmds')\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", ("mldem.no_such_cli", "fake_cmds"))
    app = typer.Typer(cls=cli._MldemGroup)
    app.command()(cli.version)
    cli.register_subsystems(app)
    result = runner.invoke(app, ["hello"])
    assert result.exit_code == 0 and "hello from fake_cmds" in result.output


def test_subsystem_import_errors_other_than_the_module_itself_propagate(tmp_path, monkeypatch):
    (tmp_path / "broken_cmds.py").write_text("import mldem_dependency_that_is_missing\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(cli, "SUBCOMMAND_MODULES", ("broken_cmds",))
    sys.modules.pop("broken_cmds", None)
    with pytest.raises(ModuleNotFoundError, match="mldem_dependency_that_is_missing"):
        cli.register_subsystems(typer.Typer())


def test_shipped_subsystem_commands_are_listed():
    result = runner.invoke(cli.get_app(), ["--help"])
    assert result.exit_code == 0
    for name in ("run", "version", "demo"):
        assert name in result.output


def _run_small(tmp_path, extra=()):
    deck = tmp_path / "small.toml"
    deck.write_text(SMALL_DECK)
    out = tmp_path / "out"
    args = ["run", str(deck), "--out", str(out), "--no-progress", *extra]
    return runner.invoke(cli.get_app(), args), out


def test_run_writes_record_vtk_summary_and_config(tmp_path):
    from mldem.engine.recorders import read_hdf5

    result, out = _run_small(tmp_path)
    assert result.exit_code == 0, result.output
    record = read_hdf5(out / "record.h5")
    assert record.position.shape[1] == 6
    assert record.time[-1] == pytest.approx(0.01)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["particles"] == 6 and summary["records"] == len(record.time)
    assert summary["steps"] == 100
    assert (out / "deck.toml").read_text() == SMALL_DECK
    with h5py.File(out / "record.h5") as f:
        assert f.attrs["deck"] == SMALL_DECK
    assert json.loads((out / "config.json").read_text())
    assert len(list((out / "vtk").glob("particles_*.vtu"))) == len(record.time)
    assert (out / "vtk" / "particles.pvd").is_file()
    assert (out / cli.CHECKPOINT_NAME).is_file()


def test_ctrl_c_saves_a_checkpoint_and_exits_cleanly(tmp_path, monkeypatch):
    import mldem.deck
    from mldem.engine import Simulation
    from mldem.geometry import GeometricResolver

    build = mldem.deck.build_simulation
    interrupt_at = 30  # steps

    def build_then_interrupt(deck):
        sim, kwargs = build(deck)

        def ctrl_c(sim_):
            if sim_.step_count == interrupt_at:
                os.kill(os.getpid(), signal.SIGINT)

        sim.add_callback(ctrl_c, every_steps=1)
        return sim, kwargs

    monkeypatch.setattr(mldem.deck, "build_simulation", build_then_interrupt)
    result, out = _run_small(tmp_path)
    assert result.exit_code == cli.EXIT_INTERRUPTED, result.output
    assert "checkpoint saved" in result.output and "Traceback" not in result.output
    from mldem.engine.recorders import read_hdf5

    # record.h5 is streamed: the frames up to the interrupt (t = 0, 0.005 s... none after 0)
    assert read_hdf5(out / "record.h5").time.tolist() == [0.0]
    resolver = GeometricResolver(mldem.Ellipse(0.5))
    restored = Simulation.load_checkpoint(out / cli.CHECKPOINT_NAME, resolver)
    assert restored.step_count == interrupt_at
    assert restored.state.n == 6


def test_interrupted_then_resumed_run_matches_the_uninterrupted_one(tmp_path, monkeypatch):
    import mldem.deck
    from mldem.engine.recorders import read_hdf5

    # a lid that starts pushing down at 0.005 s (step 50): a wall event after the interrupt
    deck_text = SMALL_DECK + (
        '\n[[walls]]\ntype = "segment"\np0 = [0.0, 0.07]\np1 = [0.3, 0.07]\n'
        "motion = [{ at = 0.005, velocity = [0.0, -1.0] }]\n"
    )
    deck = tmp_path / "lid.toml"
    deck.write_text(deck_text)
    full = tmp_path / "full"
    result = runner.invoke(cli.get_app(), ["run", str(deck), "-o", str(full), "--no-progress"])
    assert result.exit_code == 0, result.output

    build = mldem.deck.build_simulation

    def build_then_interrupt(spec):
        sim, kwargs = build(spec)
        sim.add_callback(lambda s: os.kill(os.getpid(), signal.SIGINT), every_steps=30)
        return sim, kwargs

    part = tmp_path / "part"
    with monkeypatch.context() as m:
        m.setattr(mldem.deck, "build_simulation", build_then_interrupt)
        result = runner.invoke(cli.get_app(), ["run", str(deck), "-o", str(part), "--no-progress"])
    assert result.exit_code == cli.EXIT_INTERRUPTED, result.output
    args = ["run", str(deck), "-o", str(part), "--no-progress"]
    result = runner.invoke(cli.get_app(), [*args, "--resume", str(part / cli.CHECKPOINT_NAME)])
    assert result.exit_code == 0, result.output
    a, b = read_hdf5(full / "record.h5"), read_hdf5(part / "record.h5")
    # the resumed run continues the same record.h5: the whole run, as uninterrupted
    np.testing.assert_array_equal(b.time, a.time)
    assert np.nanmax(np.abs(a.walls[-1][1] - a.walls[0][1])) > 0.004  # the lid moved
    np.testing.assert_array_equal(b.position, a.position)
    np.testing.assert_array_equal(np.stack(b.walls), np.stack(a.walls))
    assert json.loads((part / "summary.json").read_text())["steps"] == 70


def test_resume_rejects_a_finished_checkpoint(tmp_path):
    result, out = _run_small(tmp_path)
    assert result.exit_code == 0
    args = ["run", str(tmp_path / "small.toml"), "-o", str(out), "--no-progress"]
    result = runner.invoke(cli.get_app(), [*args, "--resume", str(out / cli.CHECKPOINT_NAME)])
    assert result.exit_code == 2 and "nothing left to run" in result.output


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_decks_run_briefly(path, tmp_path):
    out = tmp_path / "out"
    args = ["run", str(path), "--out", str(out), "--duration", "0.003", "--no-progress"]
    result = runner.invoke(cli.get_app(), args)
    assert result.exit_code == 0, result.output
    assert (out / "summary.json").is_file()
