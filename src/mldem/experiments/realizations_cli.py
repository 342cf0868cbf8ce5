"""``mldem experiment packing|compression|repose|irregular --realizations N [--workers N |
--scheduler ADDR]``: what the command prints (the work is :mod:`.realizations`)."""

from __future__ import annotations

from pathlib import Path

import typer

from ..errors import InputError
from . import realizations

#: the numbers printed per experiment
HEADLINE = {
    "packing": ("packing_fraction", "mean_coordination", "mean_coordination_expanded_1pct"),
    "compression": ("peak_axial_stress_Pa", "lateral_over_axial_last_quarter"),
    "repose": ("angle_of_repose_deg", "angle_uncertainty_deg"),
    "irregular": ("packing_fraction", "mean_coordination", "compression.peak_axial_stress_Pa"),
}


def lines(summary: dict, experiments: list[str]) -> list[str]:
    """One line per experiment, resolver and headline metric: mean +- std (n)."""
    out = []
    for name in experiments:
        for label, entry in summary["by_experiment"].get(name, {}).items():
            for metric in HEADLINE[name]:
                out.append(f"{name} {label} {metric}: {realizations.text(entry, metric, 4)}")
    return out


def realizations_command(
    name: str, resolver: str, folder: Path, quick: bool, model: str, progress: bool,
    n: int | None, workers: int | None, scheduler: str | None,
) -> None:  # fmt: skip
    """Run ``n`` realizations of experiment ``name`` under ``folder`` and print them."""
    if n is None:
        raise InputError("--workers / --scheduler: only with --realizations N")
    summary = realizations.run([name], folder, resolver, n, quick, model, workers, scheduler,
                               progress)  # fmt: skip
    for note in summary["notes"]:
        typer.echo(f"note: {note}", err=True)
    for err in summary["errors"]:
        typer.echo(f"failed: {err}", err=True)
    for line in lines(summary, [name]):
        typer.echo(line)
    where = Path(folder) / realizations.FOLDER
    typer.echo(f"wrote {where / 'results.csv'} and {where / realizations.SUMMARY}")
