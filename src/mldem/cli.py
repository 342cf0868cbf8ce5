"""The ``mldem`` command line: ``mldem run deck.toml --out DIR``, ``mldem version``.

Subsystems add their own commands: at startup each module of
``SUBCOMMAND_MODULES`` that exists is imported and its ``register(app)``
called. Errors derived from :class:`mldem.errors.MldemError` print one line
(no traceback) and exit with status 2.
"""

from __future__ import annotations

import importlib
import json
import shutil
import time
from pathlib import Path
from typing import Annotated

import typer
from typer.core import TyperGroup

from .errors import MldemError
from .jsonenc import to_json_or_repr

SUBCOMMAND_MODULES = ("mldem.ml.cli", "mldem.experiments.cli", "mldem.demo")

EXIT_INPUT_ERROR = 2
EXIT_INTERRUPTED = 130  # conventional status after SIGINT
CHECKPOINT_NAME = "checkpoint.npz"


class _MldemGroup(TyperGroup):
    """Command group that turns MldemError into a one-line message and exit status 2."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except MldemError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(EXIT_INPUT_ERROR) from None


app = typer.Typer(
    name="mldem",
    cls=_MldemGroup,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    help="2D DEM for irregular particles with exact (GeoDEM) or learned (NetDEM) contacts.",
)


@app.command()
def version() -> None:
    """Print the mldem version."""
    from ._version import __version__

    typer.echo(f"mldem {__version__}")


def _write_json(path: Path, data) -> None:
    path.write_text(json.dumps(data, indent=2, default=to_json_or_repr, sort_keys=True) + "\n")


def _summary(sim, record, deck_path: Path, wall_s: float, steps: int, outputs: list[str]) -> dict:
    final = {k: float(v[-1]) for k, v in record.energy.items() if len(v)}
    return {
        "deck": str(deck_path),
        "resolver": sim.resolver.describe(),
        "resolver_counts": sim.resolver.counts(),
        "particles": int(len(record.size)),
        "records": int(len(record.time)),
        "simulated_time_s": float(record.time[-1]) if len(record.time) else 0.0,
        "steps": steps,
        "wall_clock_s": wall_s,
        "steps_per_s": steps / wall_s if wall_s > 0 else None,
        "final_energy_J_per_m": final,
        "final_contacts": int(len(record.contacts[-1])) if record.contacts else 0,
        "outputs": outputs,
    }


@app.command()
def run(
    deck: Annotated[Path, typer.Argument(help="TOML input deck")],
    out: Annotated[Path, typer.Option("--out", "-o", help="output folder (created)")],
    duration: Annotated[float | None, typer.Option(help="override run.duration (s)")] = None,
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
    resume: Annotated[
        Path | None, typer.Option(help="continue from this checkpoint of the same deck")
    ] = None,
    model: Annotated[
        str | None,
        typer.Option(
            help="run on NetDEM with this model (shipped name or directory, +refine / "
            "+exact-band suffixes), overriding the deck's [resolver]"
        ),
    ] = None,
) -> None:
    """Run a deck; write record.h5, vtk/, summary.json, deck.toml and config.json under OUT.

    The deck's [resolver] table chooses GeoDEM (type = "geo", the default) or NetDEM
    (type = "net", model = "..."); --model overrides it."""
    from .deck import build_simulation, load_deck, resume_simulation
    from .engine.recorders import write_hdf5, write_vtk
    from .errors import InputError

    spec = load_deck(deck)
    if model is not None:
        spec = spec.with_model(model)
    if duration is not None and not duration > 0:
        raise InputError(f"--duration must be > 0 s, got {duration!r}")
    # the simulation (resolver and model included) first: a bad deck or model touches no file
    if resume is not None:
        sim, run_kwargs = resume_simulation(spec, resume)
    else:
        sim, run_kwargs = build_simulation(spec)
    out.mkdir(parents=True, exist_ok=True)
    if deck.resolve() != (out / "deck.toml").resolve():
        shutil.copyfile(deck, out / "deck.toml")
    if duration is not None:
        run_kwargs["duration"] = duration
    _write_json(out / "config.json", sim.config())

    checkpoint = out / CHECKPOINT_NAME
    if resume is None or resume.resolve() != checkpoint.resolve():
        checkpoint.unlink(missing_ok=True)  # a stale one must not pass for this run's
    steps_before = sim.step_count
    start = time.perf_counter()
    try:
        # the engine stops at a step boundary on Ctrl-C and writes the checkpoint
        record = sim.run(**run_kwargs, progress=progress, checkpoint_path=checkpoint)
    except KeyboardInterrupt:
        if not checkpoint.exists():
            sim.save_checkpoint(checkpoint)
        typer.echo(
            f"interrupted at t = {sim.time:.6g} s; checkpoint saved to {checkpoint}", err=True
        )
        raise typer.Exit(EXIT_INTERRUPTED) from None
    wall_s = time.perf_counter() - start

    outputs = ["deck.toml", "config.json"]
    if spec.output.hdf5:
        write_hdf5(record, out / "record.h5", attrs={"deck": deck.read_text()})
        outputs.append("record.h5")
    if spec.output.vtk_every > 0:
        frames = range(0, len(record.time), spec.output.vtk_every)
        write_vtk(record, out / "vtk", frames=frames)
        outputs.append("vtk/")
    if spec.output.checkpoint:
        sim.save_checkpoint(checkpoint)
        outputs.append(CHECKPOINT_NAME)
    outputs.append("summary.json")
    steps = sim.step_count - steps_before
    summary = _summary(sim, record, deck, wall_s, steps, outputs)
    summary["resumed_from"] = None if resume is None else str(resume)
    _write_json(out / "summary.json", summary)
    typer.echo(f"wrote {', '.join(outputs)} under {out}")


_registered = False


def register_subsystems(target: typer.Typer = app) -> None:
    """Import each module of SUBCOMMAND_MODULES that exists and call its ``register(app)``.

    Only a missing module itself (or its missing parent package) is skipped; any
    other import error propagates.
    """
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is not None and (name == exc.name or name.startswith(exc.name + ".")):
                continue
            raise
        module.register(target)


def get_app() -> typer.Typer:
    """The app with every subsystem's commands registered (once)."""
    global _registered
    if not _registered:
        register_subsystems(app)
        _registered = True
    return app


def main() -> None:
    """Entry point of the ``mldem`` console script."""
    get_app()()
