"""``mldem paper [--quick]``: every experiment of Section 5 with both resolvers, and the
reproduction report ``results/paper/report.md`` + ``report.html`` (figures inline).

Each experiment writes under ``<out>/<experiment>/``; the report gathers their
summary.json files: the figures side by side (NetDEM and GeoDEM are panels of
each figure), our numbers against the paper's, and Table 2 with our wall times
next to the paper's. A failing experiment is reported, not fatal. Also adds
the CLI commands ``mldem experiment packing|compression|repose|irregular`` and
``mldem paper`` (:func:`register_commands`).
"""

from __future__ import annotations

import base64
import html
import json
import os
import platform
import subprocess
import time
import traceback
from pathlib import Path
from typing import Annotated, Any

import typer

from .cli import ModelOpt, OutOpt, QuickOpt, ResolverChoice, ResolverOpt

Progress = Annotated[bool, typer.Option(help="show a progress bar")]

#: the paper's Table 2: (NetDEM s, GeoDEM s), MATLAB on one Intel i5 core
PAPER_TABLE2: dict[str, tuple[int, int]] = {
    "pendulum (a)": (86, 88),
    "pendulum (b)": (67, 68),
    "rockfall": (44, 44),
    "packing": (25020, 41760),
    "compression": (18120, 24240),
    "angle of repose": (247860, 340560),
    "irregular packing": (19469, 68534),
    "irregular compression": (15179, 43444),
}
#: the paper's numbers quoted in the comparison table
PAPER = {
    "repose_geo_deg": 20.5,
    "repose_net_deg": 37.5,
    "pw_status_test_percent": 99.92,
    "pp_status_test_percent": 99.67,
}
#: simulated seconds of each Table 2 row in the paper
PAPER_PHYSICAL_S = {
    "pendulum (a)": 2.0,
    "pendulum (b)": 2.0,
    "rockfall": 2.0,
    "packing": 5.0,
    "compression": 2.0,
    "angle of repose": 30.0,
    "irregular packing": 5.0,
    "irregular compression": 2.0,
}
#: time step of every experiment (s), to turn steps into simulated seconds
DT = 1e-4
EXPERIMENTS = ("pendulum", "rockfall", "packing", "compression", "repose", "irregular")


# -- running ----------------------------------------------------------------------------------


def run_all(
    out: Path, quick: bool, resolver: str = "both", progress: bool = False, only=None
) -> dict[str, Any]:
    """Run the experiments (``only``: a subset of EXPERIMENTS) under ``out``; summaries or
    {"error": ...} per experiment, and the wall time of each (s)."""
    from . import compression, irregular, packing, pendulum, repose, rockfall

    calls = {
        "pendulum": lambda f: pendulum.run(resolver, f, quick, progress),
        "rockfall": lambda f: rockfall.run(resolver, f, quick, progress),
        "packing": lambda f: packing.run(resolver, f, quick, progress),
        "compression": lambda f: compression.run(
            resolver, f, quick, progress, packing_out=out / "packing"
        ),
        "repose": lambda f: repose.run(resolver, f, quick, progress, packing_out=out / "packing"),
        "irregular": lambda f: irregular.run(resolver, f, quick, progress),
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


# -- extracting numbers -----------------------------------------------------------------------


def _runs(summary: dict, *path: str) -> dict[str, dict]:
    node: Any = summary
    for p in path:
        node = node.get(p, {}) if isinstance(node, dict) else {}
    return node.get("runs", {}) if isinstance(node, dict) else {}


def _wall(runs: dict, label: str) -> float | None:
    r = runs.get(label)
    return None if r is None else r.get("wall_s")


def table2_rows(results: dict) -> list[tuple[str, dict[str, dict]]]:
    """(Table 2 row, runs by resolver label) from the experiment summaries."""
    get = lambda name: results.get(name, {})  # noqa: E731
    return [
        ("pendulum (a)", _runs(get("pendulum"), "case_a")),
        ("pendulum (b)", _runs(get("pendulum"), "case_b")),
        ("rockfall", _runs(get("rockfall"), "case1")),
        ("packing", _runs(get("packing"))),
        ("compression", _runs(get("compression"))),
        ("angle of repose", _runs(get("repose"))),
        ("irregular packing", _runs(get("irregular"), "packing")),
        ("irregular compression", _runs(get("irregular"), "compression")),
    ]


def _fmt(v, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def _model_metrics(name: str) -> dict | None:
    try:
        from ..ml.inference import resolve_model_path

        manifest = json.loads((resolve_model_path(name) / "manifest.json").read_text())
        m = manifest["metrics"]
        for kind in ("pp", "pw"):  # the fields the report quotes
            m[kind]["test"]["status_accuracy_percent"]
            m[kind]["test"]["mae"]["overlap"]
        return m
    except Exception:  # no model shipped, or no evaluation metrics in its manifest
        return None


def comparison_rows(results: dict) -> list[list[str]]:
    """Rows [quantity, paper, ours GeoDEM, ours NetDEM, comment]."""
    rows: list[list[str]] = []
    m = _model_metrics("ellipse-0.5")
    if m:
        rows.append(
            [
                "pp contact status correct, test (%)",
                f"{PAPER['pp_status_test_percent']}",
                "exact",
                _fmt(m["pp"]["test"]["status_accuracy_percent"], 5),
                "mldem evaluate metrics of the shipped model",
            ]
        )
        rows.append(
            [
                "pw contact status correct, test (%)",
                f"{PAPER['pw_status_test_percent']}",
                "exact",
                _fmt(m["pw"]["test"]["status_accuracy_percent"], 5),
                "",
            ]
        )
        rows.append(
            [
                "pp overlap MAE (unit size)",
                "~1e-4",
                "0",
                _fmt(m["pp"]["test"]["mae"]["overlap"]),
                "standardized frame",
            ]
        )
    pk = _runs(results.get("packing", {}))
    rows += [
        _row("packing: mean coordination", "NetDEM mostly 1-2, GeoDEM mostly 4-5", pk,
             "mean_coordination", "Fig. 19"),
        _row("packing: mean coordination, 1 % expanded", "NetDEM close to GeoDEM", pk,
             "mean_coordination_expanded_1pct", "Fig. 19C"),
        _row("packing: final kinetic / contact potential", "GeoDEM -> minimal, NetDEM plateau",
             pk, "final_relative_kinetic_energy", "Fig. 20"),
        _row("packing fraction (bulk region)", "not given (similar heights)", pk,
             "packing_fraction"),
        _row("initial overlaps removed", "not given", pk, "initial_overlaps_removed",
             "rotations redrawn"),
    ]  # fmt: skip
    cp = _runs(results.get("compression", {}))
    rows += [
        _row("compression: peak axial stress (kPa)", "NetDEM ~20 % from GeoDEM", cp,
             "peak_axial_stress_Pa", "Fig. 24", _kpa),
        _row("compression: lateral / axial, last quarter", "not given", cp,
             "lateral_over_axial_last_quarter", "K0"),
        _row("compression: max normal force (N/m)", "mostly 0-5e4", cp,
             "max_normal_force_N_per_m", "Fig. 23"),
    ]  # fmt: skip
    irr = results.get("irregular", {})
    ip, ic = _runs(irr, "packing"), _runs(irr, "compression")
    if ip or ic:
        rows += [
            _row("irregular packing: mean coordination (1 % expanded)", "figures only", ip,
                 ("mean_coordination", "mean_coordination_expanded_1pct"), "Fig. 28"),
            _row("irregular packing: final kinetic / contact potential", "figures only", ip,
                 "final_relative_kinetic_energy", "Fig. 28"),
            _row("irregular packing fraction (bulk region)", "figures only", ip,
                 "packing_fraction"),
            _row("irregular compression: peak axial stress (kPa)", "figures only", ic,
                 "peak_axial_stress_Pa", "Fig. 30", _kpa),
        ]  # fmt: skip
    rp = results.get("repose", {})
    r = _runs(rp)
    g, n = r.get("GeoDEM", {}), r.get("NetDEM", {})
    rows.append(
        [
            "angle of repose (deg)",
            f"GeoDEM {PAPER['repose_geo_deg']}, NetDEM {PAPER['repose_net_deg']}",
            _angle(g),
            _angle(n),
            "Fig. 26",
        ]
    )
    scan = rp.get("tangent_scan", {})
    rows.append(
        [
            "tangent scan: max overlap / size",
            "NetDEM: two spikes",
            _fmt(scan.get("GeoDEM", {}).get("max_overlap_over_size")),
            _fmt(scan.get("NetDEM", {}).get("max_overlap_over_size")),
            "Fig. 27",
        ]
    )
    return rows


def _row(quantity: str, paper: str, runs: dict, key, comment: str = "", convert=None) -> list:
    """[quantity, paper, GeoDEM, NetDEM, comment] from ``runs[label][key]``; a tuple of
    keys gives "a (b)"; ``convert`` maps each value first (e.g. Pa -> kPa)."""

    def cell(label: str) -> str:
        run = runs.get(label, {})
        keys = key if isinstance(key, tuple) else (key,)
        vals = [run.get(k) for k in keys]
        vals = [convert(v) if convert and v is not None else v for v in vals]
        text = [_fmt(v) for v in vals]
        return text[0] if len(text) == 1 else f"{text[0]} ({text[1]})"

    return [quantity, paper, cell("GeoDEM"), cell("NetDEM"), comment]


def _bed_top(packing_runs: dict, label: str) -> str:
    top = packing_runs.get(label, {}).get("bed_surface_m")
    return "-" if not top else f"{top[1]:.3f}"


def _kpa(v):
    return None if v is None else v / 1e3


def _angle(run: dict) -> str:
    if "angle_of_repose_deg" not in run:
        return "-"
    return f"{run['angle_of_repose_deg']:.1f} +- {run['angle_uncertainty_deg']:.1f}"


# -- rendering --------------------------------------------------------------------------------


def _blocks(
    results: dict, out: Path, quick: bool, total_s: float, commit: str | None = None
) -> list[tuple]:
    """The report as blocks: ("h", level, text), ("p", text), ("table", header, rows),
    ("img", relative path, caption)."""
    b: list[tuple] = [
        ("h", 1, "mldem: reproduction of the paper's Section 5" + (" (quick)" if quick else ""))
    ]
    commit = commit or _git_commit()
    b.append(
        (
            "p",
            f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
            f"(shared), Python {platform.python_version()}; commit {commit}; "
            "simulation loops run on one numba thread; "
            + (
                f"this call ran for {total_s:.0f} s."
                if total_s > 0
                else "report rebuilt from the summaries on disk (--report-only)."
            )
            + (
                " Quick mode: reduced sizes and durations, "
                "numbers are not comparable to the paper's."
                if quick
                else ""
            ),
        )
    )
    notes = sorted(
        {
            f"{name}: {n}"
            for name, s in results.items()
            for n in s.get("notes", [])
            if isinstance(n, str)
        }
    )
    if notes:
        b.append(("p", "Notes: " + " ".join(notes)))
    b.append(("h", 2, "Our numbers against the paper's"))
    b.append(
        (
            "table",
            ["quantity", "paper", "GeoDEM (ours)", "NetDEM (ours)", "comment"],
            comparison_rows(results),
        )
    )
    b.append(("h", 2, "Table 2: computing time (s)"))
    rows = []
    for name, runs in table2_rows(results):
        pn, pg = PAPER_TABLE2[name]
        gw, nw = _wall(runs, "GeoDEM"), _wall(runs, "NetDEM")
        g = runs.get("GeoDEM", {})
        sim_s = g.get("steps", 0) * DT if g else None
        ratio = None
        if gw and sim_s:  # (paper s per simulated s) / (ours s per simulated s)
            ratio = (pg / PAPER_PHYSICAL_S[name]) / (gw / sim_s)
        rows.append(
            [
                name,
                f"{PAPER_PHYSICAL_S[name]:g}",
                f"{pn:,}",
                f"{pg:,}",
                _fmt(sim_s, 3),
                _fmt(nw, 4),
                _fmt(gw, 4),
                _fmt(g.get("steps_per_s"), 4),
                _fmt(ratio, 3),
            ]
        )
    head = [
        "experiment",
        "paper simulated s",
        "paper NetDEM",
        "paper GeoDEM",
        "ours simulated s",
        "ours NetDEM",
        "ours GeoDEM",
        "ours GeoDEM steps/s",
        "GeoDEM speed-up vs paper (per simulated s)",
    ]
    b.append(("table", head, rows))
    b.append(
        (
            "p",
            "Ours: wall-clock time of the simulation loop on one thread (figures and "
            "I/O excluded), this machine; the paper's: MATLAB on one Intel i5 core. '-': not "
            "run (no model shipped, or failed, see below).",
        )
    )
    for name in EXPERIMENTS:
        s = results.get(name, {})
        b.append(("h", 2, f"{name}"))
        if not s:
            b.append(("p", "not run for this report (see --only)."))
            continue
        if "error" in s:
            b.append(("p", f"FAILED: {s['error']}"))
            continue
        b.append(
            (
                "p",
                s.get("experiment", "")
                + (
                    f"; run time with figures {s['_elapsed_s']:.1f} s."
                    if "_elapsed_s" in s
                    else "."
                ),
            )
        )
        for folder in s.get("_folders", [name]):
            for sub, part in _figure_parts(s if folder == name else s["_extra"][folder]):
                for fig in part.get("figures", []):
                    rel = Path(folder) / sub / fig
                    if (out / rel).is_file():
                        b.append(("img", rel.as_posix(), fig))
    b.append(("h", 2, "Differences from the paper, explained"))
    for text in explanations(results):
        b.append(("p", text))
    return b


def _figure_parts(s: dict):
    """(subfolder, part with a "figures" list) of a summary; nested cases included."""
    if "packing" in s and isinstance(s["packing"], dict) and "figures" in s["packing"]:
        return [("packing", s["packing"]), ("compression", s["compression"])]
    parts = [("", s)]
    for key in sorted(k for k in s if k.startswith("case")):  # pendulum: one figure per case
        if isinstance(s[key], dict) and isinstance(s[key].get("figure"), str):
            parts.append(("", {"figures": [s[key]["figure"]]}))
    return parts


def explanations(results: dict) -> list[str]:
    """Evidence-backed explanations of the differences, from our numbers."""
    out = []
    pk = _runs(results.get("packing", {}))
    if "NetDEM" in pk and "GeoDEM" in pk:
        n, g = pk["NetDEM"], pk["GeoDEM"]
        out.append(
            f"Coordination (Fig. 19): NetDEM's recorded mean coordination is "
            f"{n['mean_coordination']:.2f} against GeoDEM's {g['mean_coordination']:.2f}, "
            f"but with particles expanded by 1 % it is {n['mean_coordination_expanded_1pct']:.2f} "
            f"(GeoDEM {g['mean_coordination_expanded_1pct']:.2f}): as in the paper, the missing "
            "contacts are near-zero overlaps that the nets miss or that open and close as the "
            "particles oscillate, not a looser packing (packing fractions "
            f"{n['packing_fraction']:.3f} vs {g['packing_fraction']:.3f})."
        )
        out.append(
            f"Energy (Fig. 20): the final kinetic / contact-potential ratio is "
            f"{n['final_relative_kinetic_energy']:.3g} for NetDEM and "
            f"{g['final_relative_kinetic_energy']:.3g} for GeoDEM: NetDEM's spurious contact "
            "forces keep the bed vibrating, GeoDEM's decays, as in the paper."
        )
    elif pk:
        out.append(
            "NetDEM was not run for the packing (no shipped model), so the NetDEM "
            "columns are empty."
        )
    r = _runs(results.get("repose", {}))
    scan = results.get("repose", {}).get("tangent_scan", {})
    if "GeoDEM" in r:
        txt = (
            f"Angle of repose: GeoDEM {_angle(r['GeoDEM'])} deg (paper 20.5 deg; the "
            "uncertainty is of our fit only). Remaining sources of difference: the paper's "
            "'damping 0.7' is undefined (ours: PFC local damping, which also resists "
            "flowing grains), its angle-measuring method is not given (ours: line fit to "
            "the 15-85 % height band of the free surface), and the heap of 500 grains is "
            "about 20 grains high, so the band choice moves the angle by about a degree."
        )
        if "NetDEM" in r:
            txt += (
                f" NetDEM {_angle(r['NetDEM'])} deg (paper 37.5 deg). The tangent scan "
                f"(Fig. 27) shows NetDEM reporting overlaps up to "
                f"{scan.get('NetDEM', {}).get('max_overlap_over_size', float('nan')):.3g} of "
                "a size at exact tangency where the true overlap is zero (GeoDEM "
                f"{scan.get('GeoDEM', {}).get('max_overlap_over_size', float('nan')):.3g}): "
                "spurious roughness that adds shear resistance, the paper's explanation."
            )
        out.append(txt)
    if "NetDEM" in pk and "GeoDEM" in pk:
        out.append(
            f"Packing fraction: NetDEM {pk['NetDEM']['packing_fraction']:.3f} vs GeoDEM "
            f"{pk['GeoDEM']['packing_fraction']:.3f}, and NetDEM's expanded coordination is "
            "above GeoDEM's: NetDEM beds sit slightly closer, consistent with contacts that "
            "the classifier misses at small overlap, so that grains sink a little further "
            "before they are pushed apart."
        )
    m = _model_metrics("ellipse-0.5")
    if m:
        out.append(
            "Model accuracy: our shipped ellipse-0.5 model has test overlap MAE "
            f"{m['pp']['test']['mae']['overlap']:.2g} (unit size) and contact-point MAE "
            f"{m['pp']['test']['mae']['point']:.2g}, against the paper's ~1e-4: its "
            "near-contact errors are larger than the paper's, so NetDEM effects (missed "
            "contacts, spurious roughness) are expected to be at least as strong as the "
            "paper's."
        )
    cp = _runs(results.get("compression", {}))
    if "GeoDEM" in cp and "NetDEM" in cp:
        g, n = cp["GeoDEM"]["peak_axial_stress_Pa"], cp["NetDEM"]["peak_axial_stress_Pa"]
        out.append(
            f"Compression: peak axial stress NetDEM/GeoDEM = {n / g:.2f} (paper: about 20 % "
            "apart). Each resolver compresses its own packing, so the initial beds differ "
            f"(bed tops {_bed_top(pk, 'NetDEM')} vs {_bed_top(pk, 'GeoDEM')} m); with "
            "kn = 1e7 N/m the "
            "stress rise is set by the strain after first lid contact. NetDEM resolved "
            f"{cp['NetDEM'].get('netdem_fallbacks', 0)} pair evaluations exactly because they "
            "were compressed past the trained range."
        )
    irr = results.get("irregular", {})
    ip, ic = _runs(irr, "packing"), _runs(irr, "compression")
    if "GeoDEM" in ip and "NetDEM" in ip:
        g, n = ip["GeoDEM"], ip["NetDEM"]
        txt = (
            "Irregular grains (Figs. 28-30; the paper gives figures only): after 5 s the "
            f"GeoDEM bed has kinetic / contact energy {g['final_relative_kinetic_energy']:.3g}, "
            f"NetDEM's {n['final_relative_kinetic_energy']:.3g}. Rough outlines can overlap in "
            "several regions; GeoDEM reports the deepest region's features (ours, "
            "docs/contact-geometry.md), without which the features jump when a region is "
            "born and the bed keeps itself moving (docs/experiments.md, 'Rough grains: why "
            "the irregular bed did not come to rest'). The grain-1 nets are far less accurate "
            "than the ellipse ones (models/README.md), so NetDEM's "
            f"bed stays agitated and packs denser (packing fraction {n['packing_fraction']:.3f} "
            f"vs {g['packing_fraction']:.3f})."
        )
        if "GeoDEM" in ic and "NetDEM" in ic:
            ga, na = ic["GeoDEM"]["peak_axial_stress_Pa"], ic["NetDEM"]["peak_axial_stress_Pa"]
            txt += (
                f" Its compression peaks at {na / 1e3:.0f} kPa against GeoDEM's "
                f"{ga / 1e3:.0f} kPa: both lids start at the same height and move the same "
                f"distance, so the denser, lower NetDEM bed (top {_bed_top(ip, 'NetDEM')} m vs "
                f"{_bed_top(ip, 'GeoDEM')} m) is reached later and strained less."
            )
        out.append(txt)
    speed = []
    for name, runs in table2_rows(results):
        g = runs.get("GeoDEM", {})
        if g.get("wall_s") and g.get("steps"):
            per = g["wall_s"] / (g["steps"] * DT)
            speed.append((name, PAPER_TABLE2[name][1] / PAPER_PHYSICAL_S[name] / per))
    if speed:
        best = ", ".join(f"{n}: {x:.0f}x" for n, x in speed)
        out.append(
            f"Speed per simulated second, paper GeoDEM / ours: {best}. Ours are numba kernels "
            "with a Verlet list and one resolver call per step for all pairs; the "
            "paper's MATLAB code resolves pair by pair."
        )
    return out


def _git_commit() -> str:
    """The checkout's short commit hash, with "-dirty" if it has uncommitted changes."""
    try:
        return subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def to_markdown(blocks: list[tuple]) -> str:
    lines: list[str] = []
    for blk in blocks:
        if blk[0] == "h":
            lines += ["#" * blk[1] + " " + blk[2], ""]
        elif blk[0] == "p":
            lines += [blk[1], ""]
        elif blk[0] == "table":
            head, rows = blk[1], blk[2]
            lines.append("| " + " | ".join(head) + " |")
            lines.append("|" + "---|" * len(head))
            lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
            lines.append("")
        elif blk[0] == "img":
            lines += [f"![{blk[2]}]({blk[1]})", ""]
    return "\n".join(lines)


def to_html(blocks: list[tuple], root: Path) -> str:
    """HTML with every figure embedded (base64 PNG), so the file stands alone."""
    e = html.escape
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>mldem report</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #999;padding:3px 6px;"
        "font-size:13px}img{max-width:100%}</style></head><body>",
    ]
    for blk in blocks:
        if blk[0] == "h":
            parts.append(f"<h{blk[1]}>{e(blk[2])}</h{blk[1]}>")
        elif blk[0] == "p":
            parts.append(f"<p>{e(blk[1])}</p>")
        elif blk[0] == "table":
            parts.append("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in blk[1]) + "</tr>")
            for row in blk[2]:
                parts.append("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>")
            parts.append("</table>")
        elif blk[0] == "img":
            data = base64.b64encode((root / blk[1]).read_bytes()).decode()
            parts.append(
                f"<figure><img src='data:image/png;base64,{data}' alt='{e(blk[2])}'>"
                f"<figcaption>{e(blk[1])}</figcaption></figure>"
            )
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(
    results: dict, out: Path, quick: bool, total_s: float, commit: str | None = None
) -> tuple[Path, Path]:
    """report.md and report.html under ``out``."""
    blocks = _blocks(results, out, quick, total_s, commit)
    md, page = out / "report.md", out / "report.html"
    md.write_text(to_markdown(blocks) + "\n")
    page.write_text(to_html(blocks, out))
    return md, page


def _merge_runs(base: dict, extra: dict) -> None:
    """Add the resolver runs of ``extra`` that ``base`` lacks (nested parts too)."""
    for part in ("", "packing", "compression"):
        b = base.get(part) if part else base
        e = extra.get(part) if part else extra
        if isinstance(b, dict) and isinstance(e, dict) and "runs" in e:
            b["runs"] = {**e["runs"], **b.get("runs", {})}
    if "tangent_scan" in extra:
        base["tangent_scan"] = {**extra["tangent_scan"], **base.get("tangent_scan", {})}
    base["notes"] = [
        n
        for n in base.get("notes", [])
        if "NetDEM skipped" not in n or not any("NetDEM" in k for k in base.get("runs", {}))
    ]


def collect(out: Path, quick: bool) -> dict[str, Any]:
    """Summaries found on disk: ``<out>/<experiment>/summary.json``, merged with those of
    ``<out>/<experiment>_*/`` (e.g. a separate NetDEM run), whose figures are listed too;
    summaries of the other mode (quick / full) are left out."""
    results: dict[str, Any] = {}
    for name in EXPERIMENTS:
        main = out / name / "summary.json"
        if not main.is_file():
            continue
        s = json.loads(main.read_text())
        if bool(s.get("quick")) != quick:
            continue
        s["_folders"], s["_extra"] = [name], {}
        for extra in sorted(out.glob(f"{name}_*/summary.json")):
            e = json.loads(extra.read_text())
            if bool(e.get("quick")) != quick:
                continue
            _merge_runs(s, e)
            s["_folders"].append(extra.parent.name)
            s["_extra"][extra.parent.name] = e
        results[name] = s
    return results


def paper(
    out: Path | str = "results/paper",
    quick: bool = False,
    resolver: str = "both",
    progress: bool = False,
    only=None,
    report_only: bool = False,
) -> tuple[Path, Path]:
    """Run the experiments (unless ``report_only``) and write the report from the summaries
    under ``out``; returns (report.md, report.html)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    commit = None if report_only else _git_commit()  # the code that ran, not the code at the end
    ran = {} if report_only else run_all(out, quick, resolver, progress, only)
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


# -- CLI --------------------------------------------------------------------------------------


def register_commands(group, app) -> None:
    """Add ``packing|compression|repose|irregular`` to the ``experiment`` group and
    ``paper`` to the app."""
    import typer

    from .cli import _report

    def _dense(name: str, doc: str, default_model: str = "ellipse-0.5"):
        def command(
            resolver: ResolverOpt = ResolverChoice.both,
            out: OutOpt = None,
            quick: QuickOpt = False,
            model: ModelOpt = default_model,
            progress: Progress = False,
        ) -> None:
            import importlib

            from . import common

            exp = importlib.import_module(f"mldem.experiments.{name}")
            folder = common.output_dir(name, out)
            _report(exp.run(resolver.value, folder, quick, progress, model=model), folder)

        command.__doc__ = doc
        group.command(name=name)(command)

    _dense("packing", "Experiment 3 (Figs. 17-21): 500 ellipses from a CVT settle for 5 s.")
    _dense("compression", "Experiment 4 (Figs. 22-24): oedometric compression of the packing.")
    _dense("repose", "Experiment 5 (Figs. 25-27): angle of repose; tangent-sliding scan.")
    _dense("irregular", "Experiment 6 (Figs. 28-30): 500 grains, packing + compression.", "grain-1")

    @app.command(name="paper")
    def paper_command(
        quick: Annotated[bool, typer.Option(help="reduced sizes and durations (minutes)")] = False,
        out: Annotated[
            Path | None,
            typer.Option(
                "--out",
                "-o",
                help="output folder (default results/paper, --quick: results/paper/quick)",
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
    ) -> None:
        """Run every experiment of Section 5; write report.md and report.html under OUT."""
        from ..errors import InputError

        subset = [x.strip() for x in only.split(",") if x.strip()] or None
        bad = sorted(set(subset or ()) - set(EXPERIMENTS))
        if bad:
            raise InputError(f"--only: unknown experiments {bad}; choose from {list(EXPERIMENTS)}")
        if out is None:  # quick runs must not overwrite the full runs' summaries
            out = Path("results/paper/quick" if quick else "results/paper")
        md, page = paper(out, quick, resolver.value, progress, subset, report_only)
        typer.echo(f"wrote {md} and {page}")
