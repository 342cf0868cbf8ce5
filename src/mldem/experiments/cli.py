"""``mldem experiment pendulum|rockfall [--resolver geo|net|both] [--out DIR] [--quick]``."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer


class ResolverChoice(StrEnum):
    geo = "geo"
    net = "net"
    both = "both"


ResolverOpt = Annotated[
    ResolverChoice,
    typer.Option(help="geo: exact geometry; net: trained model; both: NetDEM over GeoDEM"),
]
OutOpt = Annotated[
    Path | None, typer.Option("--out", "-o", help="output folder (default results/<name>)")
]
QuickOpt = Annotated[bool, typer.Option(help="shortened run (0.6 s) for tests and demos")]
ModelOpt = Annotated[
    str,
    typer.Option(
        help="NetDEM model: shipped name or directory; append +refine for exact features "
        "searched from the nets' contact point, +exact-band (-gap models) for exact "
        "geometry on the pairs no rule decides and the classifier calls apart "
        "(e.g. grain-1-gap+refine+exact-band)"
    ),
]


def _report(summary: dict, out: Path) -> None:
    for note in summary.get("notes", []):
        typer.echo(f"note: {note}", err=True)
    typer.echo(f"wrote summary.json and figures under {out}")


def register(app: typer.Typer) -> None:
    """Add the ``experiment`` command group to ``app``."""
    group = typer.Typer(
        no_args_is_help=True, help="The paper's experiments: figures and summary.json."
    )

    @group.command()
    def pendulum(
        resolver: ResolverOpt = ResolverChoice.both,
        out: OutOpt = None,
        quick: QuickOpt = False,
        model: ModelOpt = "ellipse-0.5",
    ) -> None:
        """Experiment 1 (Figs. 13-14): pendulum hitting a wall (a) and a second pendulum (b)."""
        from . import common
        from . import pendulum as exp

        folder = common.output_dir("pendulum", out)
        _report(exp.run(resolver.value, folder, quick, model=model), folder)

    @group.command()
    def rockfall(
        resolver: ResolverOpt = ResolverChoice.both,
        out: OutOpt = None,
        quick: QuickOpt = False,
        model: ModelOpt = "ellipse-0.5",
    ) -> None:
        """Experiment 2 (Figs. 15-16): an ellipse bouncing down a slope, two cases."""
        from . import common
        from . import rockfall as exp

        folder = common.output_dir("rockfall", out)
        _report(exp.run(resolver.value, folder, quick, model=model), folder)

    from .report import register_commands  # experiments 3-6 and `mldem paper`

    register_commands(group, app)
    app.add_typer(group, name="experiment")
