"""``mldem paper [--quick]``: every experiment of Section 5 with both resolvers, then the
reproduction report ``results/paper/report.md`` + ``report.html``.

Each experiment writes under ``<out>/<experiment>/``; the report is built from
their summary.json files (:func:`.report.collect`, :mod:`.report_render`). A
failing experiment is reported, not fatal.

``--contact area`` runs them on AreaSpring (:func:`.common.contact_law`; GeoDEM
only) into ``results/paper-area`` (``results/paper-area/quick``) by default, and its
report compares the GeoDEM numbers with a depth-law run's (``--compare DIR``,
default the reproduction's folder, :func:`default_out`).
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

#: experiments whose NetDEM is a default model not of the paper's design: ``mldem paper``
#: also runs them with the paper's nets (``common.PAPER_MODEL`` for the ellipse ones,
#: ``irregular.PAPER_MODEL`` for the grains) into ``<out>/<name>_paper-nets``
PAPER_NETS_EXPERIMENTS = ("pendulum", "rockfall", "packing", "compression", "repose", "irregular")
PAPER_NETS_SUFFIX = "_paper-nets"


def run_all(
    out: Path, quick: bool, resolver: str = "both", progress: bool = False, only=None
) -> dict[str, Any]:
    """Run the experiments (``only``: a subset of EXPERIMENTS) under ``out``; summaries or
    {"error": ...} per experiment, and the wall time of each (s). With NetDEM (resolver
    "net" or "both", depth law) the ellipse experiments run once more with the paper's
    nets, labelled "NetDEM, paper's nets", into ``<out>/<name>_paper-nets`` (the report
    merges them as a third column): the paper's NetDEM, flaws included, beside ours."""
    models = {"ellipse": common.DEFAULT_MODEL, "grain": irregular.DEFAULT_MODEL}
    results = _run_each(out, "", quick, resolver, models, progress, only)
    if resolver != "geo" and common.contact_choice() == "depth":
        todo = [e for e in (only or EXPERIMENTS) if e in PAPER_NETS_EXPERIMENTS]
        paper_models = {"ellipse": common.PAPER_MODEL, "grain": irregular.PAPER_MODEL}
        with common.net_label(common.label("net-paper")):
            ran = _run_each(out, PAPER_NETS_SUFFIX, quick, "net", paper_models, progress, todo)
        for name, r in ran.items():
            if "error" in r:
                results[f"{name}{PAPER_NETS_SUFFIX}"] = r
            elif name in results:
                results[name]["_elapsed_s"] += r["_elapsed_s"]
    return results


def _run_each(
    out: Path, suffix: str, quick: bool, resolver: str, models: dict, progress: bool, only
) -> dict[str, Any]:
    """``run_all``'s loop: each experiment into ``<out>/<name><suffix>``, NetDEM with
    ``models["ellipse"]`` for the ellipse experiments and ``models["grain"]`` for the
    irregular one."""
    model = models["ellipse"]

    def folder_of(name: str) -> Path:
        return out / f"{name}{suffix}"

    calls = {
        "pendulum": lambda f: pendulum.run(resolver, f, quick, progress, model),
        "rockfall": lambda f: rockfall.run(resolver, f, quick, progress, model),
        "packing": lambda f: packing.run(resolver, f, quick, progress, model),
        "compression": lambda f: compression.run(
            resolver, f, quick, progress, model, packing_out=folder_of("packing")
        ),
        "repose": lambda f: repose.run(
            resolver, f, quick, progress, model, packing_out=folder_of("packing")
        ),
        "irregular": lambda f: irregular.run(resolver, f, quick, progress, models["grain"]),
        # GeoDEM only: its NetDEM (a library, exact geometry for 92 % of the bed's pairs,
        # benchmarks/results/library_pairs.json) runs no faster; `experiment gravel
        # --resolver both` runs it
        "gravel": lambda f: gravel.run("geo", f, quick, progress),
    }
    results: dict[str, Any] = {}
    for name in only or EXPERIMENTS:
        folder = folder_of(name)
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


def default_out(quick: bool, contact: str = "depth") -> Path:
    """The default output folder: results/paper (depth law) or results/paper-area (area
    law), with /quick for --quick (so that a quick run never overwrites a full one)."""
    folder = Path("results/paper" if common.check_contact(contact) == "depth" else
                  "results/paper-area")  # fmt: skip
    return folder / "quick" if quick else folder


def run(
    out: Path | str | None = None,
    quick: bool = False,
    resolver: str = "both",
    progress: bool = False,
    only=None,
    report_only: bool = False,
    realizations: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    contact: str = "depth",
    compare: Path | str | None = None,
) -> tuple[Path, Path]:
    """Run the experiments (unless ``report_only``) and write the report from the summaries
    under ``out`` (default :func:`default_out`); returns (report.md, report.html).
    ``realizations``: also N placements per resolver of the dense experiments
    (:mod:`.realizations`, on ``workers`` local processes or the cluster at ``scheduler``),
    reported as mean +- std. ``contact``: "depth" (the decks' law) or "area" (AreaSpring,
    GeoDEM only); an area report compares with the depth-law summaries under ``compare``
    (default ``default_out(quick)``)."""
    from ..cluster import check_options
    from . import realizations as real

    common.check_contact(contact)
    if contact == "area" and resolver == "net":
        raise InputError(common.area_without_netdem())
    if compare is not None and contact != "area":
        raise InputError("--compare: only with --contact area (the depth-law folder to compare)")
    check_options(workers, scheduler)
    if realizations is not None:
        real.seeds_of(real.STAGES["packing"], realizations)  # checks N before any run
    elif workers is not None or scheduler is not None:
        raise InputError("--workers / --scheduler: only with --realizations N")
    out = common.output_dir("paper", default_out(quick, contact) if out is None else out)
    start = time.perf_counter()
    commit = None if report_only else git_commit()  # the code that ran, not the code at the end
    with common.contact_law(contact):
        ran = {} if report_only else run_all(out, quick, resolver, progress, only)
        if realizations is not None and not report_only:
            dense = [e for e in (only or EXPERIMENTS) if e in real.STAGES]
            if dense:
                real.run(
                    dense, out, resolver, realizations, quick, None, workers, scheduler, progress
                )
    total = 0.0 if report_only else time.perf_counter() - start
    results = collect(out, quick, contact)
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
    against = None
    if contact == "area":
        folder = Path(compare) if compare is not None else default_out(quick)
        against = {"folder": str(folder), "results": collect(folder, quick, "depth")}
    return write_report(results, out, quick, total, commit, contact, against)
