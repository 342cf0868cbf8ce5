"""``mldem paper [--quick]``: every experiment of Section 5 with both resolvers, then the
reproduction report ``results/paper/report.md`` + ``report.html``.

Each experiment writes under ``<out>/<experiment>/``; the report is built from
their summary.json files (:func:`.report.collect`, :mod:`.report_render`). A
failing experiment is reported, not fatal.
"""

from __future__ import annotations

import json
import time
import traceback
from pathlib import Path
from typing import Any

from ..errors import InputError
from . import common, compression, gravel, irregular, packing, pendulum, repose, rockfall
from .report import EXPERIMENTS, collect
from .report_render import git_commit, write_report


def run_all(
    out: Path, quick: bool, resolver: str = "both", progress: bool = False, only=None
) -> dict[str, Any]:
    """Run the experiments (``only``: a subset of EXPERIMENTS) under ``out``; summaries or
    {"error": ...} per experiment, and the wall time of each (s)."""
    calls = {
        "pendulum": lambda f: pendulum.run(resolver, f, quick, progress),
        "rockfall": lambda f: rockfall.run(resolver, f, quick, progress),
        "packing": lambda f: packing.run(resolver, f, quick, progress),
        "compression": lambda f: compression.run(
            resolver, f, quick, progress, packing_out=out / "packing"
        ),
        "repose": lambda f: repose.run(resolver, f, quick, progress, packing_out=out / "packing"),
        "irregular": lambda f: irregular.run(resolver, f, quick, progress),
        "gravel": lambda f: gravel.run(resolver, f, quick, progress),
    }
    results: dict[str, Any] = {}
    for name in only or EXPERIMENTS:
        folder = out / name
        folder.mkdir(parents=True, exist_ok=True)
        start = time.perf_counter()
        try:
            results[name] = calls[name](folder)
        except Exception as exc:  # reported in the report, the others still run
            results[name] = {
                "error": f"{type(exc).__name__}: {exc}",
                "trace": traceback.format_exc(),
            }
        results[name]["_elapsed_s"] = time.perf_counter() - start
    return results


def run(
    out: Path | str = "results/paper",
    quick: bool = False,
    resolver: str = "both",
    progress: bool = False,
    only=None,
    report_only: bool = False,
    realizations: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
) -> tuple[Path, Path]:
    """Run the experiments (unless ``report_only``) and write the report from the summaries
    under ``out``; returns (report.md, report.html). ``realizations``: also N placements
    per resolver of the dense experiments (:mod:`.realizations`, on ``workers`` local
    processes or the cluster at ``scheduler``), reported as mean +- std."""
    from ..cluster import check_options
    from . import realizations as real

    check_options(workers, scheduler)
    if realizations is not None:
        real.seeds_of(real.STAGES["packing"], realizations)  # checks N before any run
    elif workers is not None or scheduler is not None:
        raise InputError("--workers / --scheduler: only with --realizations N")
    out = common.output_dir("paper", out)
    start = time.perf_counter()
    commit = None if report_only else git_commit()  # the code that ran, not the code at the end
    ran = {} if report_only else run_all(out, quick, resolver, progress, only)
    if realizations is not None and not report_only:
        dense = [e for e in (only or EXPERIMENTS) if e in real.STAGES]
        if dense:
            real.run(dense, out, resolver, realizations, quick, None, workers, scheduler, progress)
    total = 0.0 if report_only else time.perf_counter() - start
    results = collect(out, quick)
    for name, r in ran.items():
        if "error" in r:
            results[name] = r
        elif name in results:
            results[name]["_elapsed_s"] = r["_elapsed_s"]
    (out / "results.json").write_text(
        json.dumps(
            {k: {kk: vv for kk, vv in v.items() if kk != "trace"} for k, v in results.items()},
            indent=1,
            default=str,
        )
    )
    return write_report(results, out, quick, total, commit)
