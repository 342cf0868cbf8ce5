"""The experiment commands: ``mldem experiment
pendulum|rockfall|packing|compression|repose|irregular|gravel [--resolver geo|net|both] [--out DIR]
[--quick] [--contact depth|area]`` and ``mldem paper`` (every experiment, then the report)."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from .report import EXPERIMENTS


class ResolverChoice(StrEnum):
    geo = "geo"
    net = "net"
    both = "both"


ResolverOpt = Annotated[
    ResolverChoice,
    typer.Option(help="geo: exact geometry; net: trained model; both: NetDEM over GeoDEM"),
]


class ContactChoice(StrEnum):
    depth = "depth"
    area = "area"


ContactOpt = Annotated[
    ContactChoice,
    typer.Option(
        help="depth: the decks' law (the paper's Appendix A, on the overlap depth); area: "
        "AreaSpring (energy-conserving, on the overlap area; same kn, kt, friction, "
        "damping_ratio), GeoDEM only, default output under results/area/"
    ),
]
OutOpt = Annotated[
    Path | None, typer.Option("--out", "-o", help="output folder (default results/<name>)")
]
QuickOpt = Annotated[bool, typer.Option(help="shortened run (0.6 s) for tests and demos")]
Progress = Annotated[bool, typer.Option(help="show a progress bar")]
ModelOpt = Annotated[
    str,
    typer.Option(
        help="NetDEM model: shipped name or directory; append +refine for exact features "
        "searched from the nets' contact point, +exact-band (-gap models) for exact "
        "geometry on the pairs no rule decides and the classifier calls apart "
        "(e.g. grain-1-gap+refine+exact-band)"
    ),
]

RealizationsOpt = Annotated[
    int | None,
    typer.Option(
        help="run N placements (seeds) per resolver as a sweep (no figures) and report "
        "mean +- std across them"
    ),
]
WorkersOpt = Annotated[
    int | None, typer.Option(help="--realizations on a LocalCluster of N worker processes")
]
SchedulerOpt = Annotated[
    str | None, typer.Option(help="--realizations on the Dask cluster at this address")
]


def _on_law(contact: ContactChoice, resolver: ResolverChoice):
    """The block an experiment command runs in: ``common.contact_law(contact)``;
    ``--resolver net`` under ``--contact area`` refused before any folder is made."""
    from ..errors import InputError
    from . import common

    if contact == ContactChoice.area and resolver == ResolverChoice.net:
        raise InputError(common.area_without_netdem())
    return common.contact_law(contact.value)


def _report(summary: dict, out: Path) -> None:
    for note in summary.get("notes", []):
        typer.echo(f"note: {note}", err=True)
    typer.echo(f"wrote summary.json and figures under {out}")


def register(app: typer.Typer) -> None:
    """Add the ``experiment`` command group (experiments 1-6) and ``paper`` to ``app``."""
    group = typer.Typer(
        no_args_is_help=True, help="The paper's experiments: figures and summary.json."
    )

    @group.command()
    def pendulum(
        resolver: ResolverOpt = ResolverChoice.both,
        out: OutOpt = None,
        quick: QuickOpt = False,
        model: ModelOpt = "ellipse-0.5",
        contact: ContactOpt = ContactChoice.depth,
    ) -> None:
        """Experiment 1 (Figs. 13-14): pendulum hitting a wall (a) and a second pendulum (b)."""
        from . import common
        from . import pendulum as exp

        with _on_law(contact, resolver):
            folder = common.output_dir("pendulum", out)
            _report(exp.run(resolver.value, folder, quick, model=model), folder)

    @group.command()
    def rockfall(
        resolver: ResolverOpt = ResolverChoice.both,
        out: OutOpt = None,
        quick: QuickOpt = False,
        model: ModelOpt = "ellipse-0.5",
        contact: ContactOpt = ContactChoice.depth,
    ) -> None:
        """Experiment 2 (Figs. 15-16): an ellipse bouncing down a slope, two cases."""
        from . import common
        from . import rockfall as exp

        with _on_law(contact, resolver):
            folder = common.output_dir("rockfall", out)
            _report(exp.run(resolver.value, folder, quick, model=model), folder)

    def dense(name: str, doc: str, default_model: str = "ellipse-0.5") -> None:
        def command(
            resolver: ResolverOpt = ResolverChoice.both,
            out: OutOpt = None,
            quick: QuickOpt = False,
            model: ModelOpt = default_model,
            progress: Progress = False,
            realizations: RealizationsOpt = None,
            workers: WorkersOpt = None,
            scheduler: SchedulerOpt = None,
            contact: ContactOpt = ContactChoice.depth,
        ) -> None:
            import importlib

            from . import common

            with _on_law(contact, resolver):
                folder = common.output_dir(name, out)
                if realizations is not None or workers is not None or scheduler is not None:
                    from .realizations_cli import realizations_command

                    realizations_command(
                        name, resolver.value, folder, quick, model, progress, realizations,
                        workers, scheduler,
                    )  # fmt: skip
                    return
                exp = importlib.import_module(f"mldem.experiments.{name}")
                _report(exp.run(resolver.value, folder, quick, progress, model=model), folder)

        command.__doc__ = doc
        group.command(name=name)(command)

    dense("packing", "Experiment 3 (Figs. 17-21): 500 ellipses from a CVT settle for 5 s.")
    dense("compression", "Experiment 4 (Figs. 22-24): oedometric compression of the packing.")
    dense("repose", "Experiment 5 (Figs. 25-27): angle of repose; tangent-sliding scan.")
    dense("irregular", "Experiment 6 (Figs. 28-30): 500 grains, packing + compression.", "grain-1")
    dense(
        "gravel",
        "Real grains: packing + repose of gravel grains from a photograph; NetDEM is a library "
        "model of its shapes (built unless --model names one).",
        "",
    )

    @app.command(name="paper")
    def paper_command(
        quick: Annotated[bool, typer.Option(help="reduced sizes and durations (minutes)")] = False,
        out: Annotated[
            Path | None,
            typer.Option(
                "--out",
                "-o",
                help="output folder (default results/paper, --quick: results/paper/quick; "
                "--contact area: results/paper-area, results/paper-area/quick)",
            ),
        ] = None,
        resolver: ResolverOpt = ResolverChoice.both,
        progress: Progress = False,
        only: Annotated[
            str, typer.Option(help=f"comma-separated subset of {','.join(EXPERIMENTS)}")
        ] = "",
        report_only: Annotated[
            bool, typer.Option(help="only rewrite the report from the summaries under OUT")
        ] = False,
        realizations: RealizationsOpt = None,
        workers: WorkersOpt = None,
        scheduler: SchedulerOpt = None,
        contact: Annotated[
            ContactChoice,
            typer.Option(
                help="depth: the paper's Appendix A law (the reproduction); area: AreaSpring "
                "on GeoDEM (NetDEM skipped), its report compared with --compare"
            ),
        ] = ContactChoice.depth,
        compare: Annotated[
            Path | None,
            typer.Option(
                help="--contact area: the depth-law results folder to compare with (default "
                "results/paper, --quick: results/paper/quick)"
            ),
        ] = None,
    ) -> None:
        """Run every experiment of Section 5; write report.md and report.html under OUT."""
        from ..errors import InputError
        from . import paper

        subset = [x.strip() for x in only.split(",") if x.strip()] or None
        bad = sorted(set(subset or ()) - set(EXPERIMENTS))
        if bad:
            raise InputError(f"--only: unknown experiments {bad}; choose from {list(EXPERIMENTS)}")
        if out is None:  # quick runs must not overwrite the full runs' summaries, nor area runs
            out = paper.default_out(quick, contact.value)
        md, page = paper.run(
            out, quick, resolver.value, progress, subset, report_only, realizations, workers,
            scheduler, contact.value, compare,
        )  # fmt: skip
        typer.echo(f"wrote {md} and {page}")

    app.add_typer(group, name="experiment")
    from .sweep_cli import register_sweep

    register_sweep(app)
