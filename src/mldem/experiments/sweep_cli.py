"""The sweep commands: ``mldem sweep DECK --set KEY=V1,V2 ... --out DIR`` and
``mldem sweep-plot DIR METRIC --x KEY`` (registered by :mod:`.cli`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

WorkersOpt = Annotated[
    int | None,
    typer.Option(
        help="run on a LocalCluster of N worker processes (one thread, one numba thread each)"
    ),
]
SchedulerOpt = Annotated[
    str | None,
    typer.Option(help="run on the Dask cluster at this address (e.g. tcp://10.0.0.5:8786)"),
]


def register_sweep(app: typer.Typer) -> None:
    """Add ``sweep`` and ``sweep-plot`` to ``app``."""

    @app.command(name="sweep")
    def sweep_command(
        deck: Annotated[Path, typer.Argument(help="TOML input deck")],
        out: Annotated[Path, typer.Option("--out", "-o", help="output folder (created)")],
        set_: Annotated[
            list[str] | None,
            typer.Option(
                "--set",
                help="KEY=V1,V2,...: a dotted deck key and its values (repeat for a "
                "Cartesian product), e.g. contact.friction=0.1,0.3; resolver.model=geo,ellipse-0.5",
            ),
        ] = None,
        seeds: Annotated[
            str | None, typer.Option(help="run.seed values: 1,2,3 or 1-8 (innermost axis)")
        ] = None,
        workers: WorkersOpt = None,
        scheduler: SchedulerOpt = None,
        plot: Annotated[
            list[str] | None,
            typer.Option(
                help="after the runs, draw METRIC against the first --set key "
                "(DIR/sweep_METRIC.png, error bars over seeds)"
            ),
        ] = None,
        progress: Annotated[bool, typer.Option(help="show a progress bar over runs")] = True,
    ) -> None:
        """Run every combination of --set values (x --seeds) as `mldem run` tasks on Dask.

        DIR/<run-id>/ holds each run's outputs; DIR/results.csv one row per run, written
        as runs finish. Finished runs are skipped when the command is run again; failed
        ones are recorded and run again."""
        from ..errors import InputError
        from . import sweep, sweep_plot

        sets = set_ or []
        if plot and not sets:
            raise InputError("--plot: needs a --set key to plot against")
        result = sweep.sweep(deck, sets, out, seeds, workers, scheduler, progress)
        ran = len(result.rows) - result.skipped
        typer.echo(
            f"{len(result.rows)} runs: {ran} ran, {result.skipped} skipped (finished before), "
            f"{result.failed} failed; wrote {', '.join(str(f) for f in result.files)}"
        )
        for row in result.rows:
            if row.get("status") != "ok":
                typer.echo(f"failed: {row['run_id']}: {row.get('error')}", err=True)
        x = sweep.parse_sets(sets)[0][0] if sets else None
        for metric in plot or []:
            typer.echo(f"wrote {sweep_plot.plot(out, metric, x)}")

    @app.command(name="sweep-plot")
    def sweep_plot_command(
        folder: Annotated[Path, typer.Argument(help="output folder of mldem sweep")],
        metric: Annotated[str, typer.Argument(help="a column of results.csv")],
        x: Annotated[str, typer.Option("--x", help="the swept key on the x axis")],
        out: Annotated[
            Path | None,
            typer.Option("--out", "-o", help="figure file (default DIR/sweep_METRIC.png)"),
        ] = None,
    ) -> None:
        """Draw METRIC against a swept key: mean and standard deviation over seeds, one
        line per combination of the other swept keys."""
        from . import sweep_plot

        typer.echo(f"wrote {sweep_plot.plot(folder, metric, x, out)}")
