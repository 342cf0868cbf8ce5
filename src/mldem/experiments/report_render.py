"""The reproduction report ``report.md`` + ``report.html`` (figures inline) from the
collected results (:mod:`.report`). Its prose is the template
``templates/explanations.md``, filled from the results (:func:`explanations`).
"""

from __future__ import annotations

import base64
import functools
import html
import os
import platform
import subprocess
from importlib import resources
from pathlib import Path

from . import report
from .common import AREA_NETDEM_NOTE
from .report import EXPERIMENTS, angle, bed_top, runs_of

#: the shipped model whose test metrics the report quotes
MODEL = "ellipse-0.5-paper"  # whose nets the accuracy paragraph quotes


# -- blocks -----------------------------------------------------------------------------------


def report_blocks(
    results: dict,
    out: Path,
    quick: bool,
    total_s: float,
    commit: str | None = None,
    contact: str = "depth",
    compare: dict | None = None,
) -> list[tuple]:
    """The report as blocks: ("h", level, text), ("p", text), ("table", header, rows),
    ("img", relative path, caption). ``contact``: the contact law the results ran on
    ("depth" / "area"); ``compare`` (area runs): {"folder": depth-law results folder,
    "results": its collected results}, for the "Appendix A law vs area law" table."""
    area = contact == "area"
    title = "mldem: reproduction of the paper's Section 5"
    if area:
        title = "mldem: the paper's Section 5 with the area contact law (AreaSpring)"
    b: list[tuple] = [("h", 1, title + (" (quick)" if quick else ""))]
    commit = commit or git_commit()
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
    if area:
        b.append(("p", template()["area_law"]))
    notes = sorted(
        {
            f"{name}: {n}"
            for name, s in results.items()
            for n in s.get("notes", [])
            if isinstance(n, str) and n != AREA_NETDEM_NOTE  # said once, above
        }
    )
    if notes:
        b.append(("p", "Notes: " + " ".join(notes)))
    b.append(("h", 2, "Our numbers against the paper's"))
    b.append(
        (
            "table",
            report.COMPARISON_HEAD,
            report.comparison_rows(results),
        )
    )
    if area:
        b += law_blocks(results, compare)
    b.append(("h", 2, "Table 2: computing time (s)"))
    b.append(("table", report.TABLE2_HEAD, report.table2(results)))
    b.append(("p", template()["table2_note"]))
    real = results.get(report.REALIZATIONS)
    if real:
        n = sorted({str(v.get("_realizations")) for v in real.values()})
        b.append(("h", 2, f"Across realizations ({', '.join(n)} placement seeds per resolver)"))
        b.append(("table", report.REALIZATIONS_HEAD, report.realization_rows(real)))
        b.append(("p", template()["realizations_note"]))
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


def law_blocks(results: dict, compare: dict | None) -> list[tuple]:
    """The "Appendix A law vs area law" section of an area run: the GeoDEM headline
    metrics of the depth-law results ``compare`` next to ``results``, or why there are none."""
    b: list[tuple] = [("h", 2, "Appendix A law vs area law")]
    folder = None if compare is None else compare.get("folder")
    depth = {} if compare is None else compare.get("results") or {}
    rows = report.law_rows(depth, results) if depth else []
    if not rows:
        where = f"under {folder}" if folder else "given"
        b.append(("p", template()["law_comparison_missing"].format(where=where)))
        return b
    b.append(("table", report.LAW_HEAD, rows))
    b.append(("p", template()["law_comparison"].format(folder=folder)))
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


def git_commit() -> str:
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


# -- prose ------------------------------------------------------------------------------------


@functools.cache
def template() -> dict[str, str]:
    """Sections of ``templates/explanations.md``: name -> paragraph (lines joined)."""
    text = resources.files(__package__).joinpath("templates/explanations.md").read_text()
    sections: dict[str, list[str]] = {}
    lines: list[str] | None = None
    for line in text.splitlines():
        if line.startswith("## "):
            lines = sections.setdefault(line[3:].strip(), [])
        elif lines is not None and line.strip():
            lines.append(line.strip())
    return {name: " ".join(lines) for name, lines in sections.items()}


def paper_design(runs: dict) -> dict | None:
    """The NetDEM run of the paper's design among ``runs`` (label -> summary): the
    "NetDEM, paper's nets" run of ``mldem paper``, else a "NetDEM" run of a nets model
    (``netdem_pp_method`` "nets", or absent: results from before the support-function
    default); None if neither. The prose on NetDEM's flaws is about this run."""
    if report.PAPER_NETS in runs:
        return runs[report.PAPER_NETS]
    net = runs.get("NetDEM")
    if net is not None and net.get("netdem_pp_method", "nets") == "nets":
        return net
    return None


def ours(runs: dict) -> dict | None:
    """The "NetDEM" run when it is our support-function model, else None."""
    net = runs.get("NetDEM")
    return net if net is not None and net.get("netdem_pp_method") == "support_table" else None


def explanations(results: dict) -> list[str]:
    """Evidence-backed explanations of the differences, from our numbers."""
    t = template()
    out = []
    pk = runs_of(results.get("packing", {}))
    paper_pk = paper_design(pk)
    if paper_pk is not None and "GeoDEM" in pk:
        both = {"net": paper_pk, "geo": pk["GeoDEM"]}
        out.append(t["coordination"].format(**both))
        out.append(t["energy"].format(**both))
    elif pk and ours(pk) is None:
        out.append(t["packing_without_netdem"])
    rp = results.get("repose", {})
    r, scan = runs_of(rp), rp.get("tangent_scan", {})
    paper_r = paper_design(r)
    paper_scan_label = report.PAPER_NETS if report.PAPER_NETS in scan else "NetDEM"
    nan = float("nan")
    if "GeoDEM" in r:
        txt = t["repose"].format(geo_angle=angle(r["GeoDEM"]), paper=report.PAPER)
        if paper_r is not None:
            txt += " " + t["repose_netdem"].format(
                net_angle=angle(paper_r),
                paper=report.PAPER,
                net_scan=scan.get(paper_scan_label, {}).get("max_overlap_over_size", nan),
                geo_scan=scan.get("GeoDEM", {}).get("max_overlap_over_size", nan),
            )
        out.append(txt)
    if paper_pk is not None and "GeoDEM" in pk:
        out.append(t["packing_fraction"].format(net=paper_pk, geo=pk["GeoDEM"]))
    if ours(pk) is not None and "GeoDEM" in pk:
        out.append(
            t["ours_netdem"].format(
                net=ours(pk),
                geo=pk["GeoDEM"],
                net_angle=angle(ours(r)) if ours(r) is not None else "-",
                geo_angle=angle(r["GeoDEM"]) if "GeoDEM" in r else "-",
                net_scan=scan.get("NetDEM", {}).get("max_overlap_over_size", nan),
            )
        )
    m = report.model_metrics(MODEL)
    if m:
        out.append(t["model_accuracy"].format(model=MODEL, pp=m["pp"]["test"]))
    cp = runs_of(results.get("compression", {}))
    paper_cp = paper_design(cp)
    if "GeoDEM" in cp and paper_cp is not None:
        g, n = cp["GeoDEM"]["peak_axial_stress_Pa"], paper_cp["peak_axial_stress_Pa"]
        label = report.PAPER_NETS if report.PAPER_NETS in cp else "NetDEM"
        out.append(
            t["compression"].format(
                ratio=n / g,
                net_top=bed_top(pk, label),
                geo_top=bed_top(pk, "GeoDEM"),
                fallbacks=paper_cp.get("netdem_fallbacks", 0),
            )
        )
    irr = results.get("irregular", {})
    ip, ic = runs_of(irr, "packing"), runs_of(irr, "compression")
    if "GeoDEM" in ip and "NetDEM" in ip:
        g = ip["GeoDEM"]
        steps = g.get("steps")  # simulated time; the paper's 5 s where the run does not say
        duration = steps * report.DT if steps else report.PAPER_PHYSICAL_S["irregular packing"]
        txt = t["irregular"].format(geo=g, net=ip["NetDEM"], duration=duration)
        if "GeoDEM" in ic and "NetDEM" in ic:
            txt += " " + t["irregular_compression"].format(
                net_kpa=ic["NetDEM"]["peak_axial_stress_Pa"] / 1e3,
                geo_kpa=ic["GeoDEM"]["peak_axial_stress_Pa"] / 1e3,
                net_top=bed_top(ip, "NetDEM"),
                geo_top=bed_top(ip, "GeoDEM"),
            )
        out.append(txt)
    speed = report.speed_ups(results)
    if speed:
        out.append(t["speed"].format(speeds=", ".join(f"{n}: {x:.0f}x" for n, x in speed)))
    return out


# -- markdown and HTML ------------------------------------------------------------------------


def to_markdown(blocks: list[tuple]) -> str:
    """Markdown of the report blocks (figures linked by relative path)."""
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
    results: dict,
    out: Path,
    quick: bool,
    total_s: float,
    commit: str | None = None,
    contact: str = "depth",
    compare: dict | None = None,
) -> tuple[Path, Path]:
    """report.md and report.html under ``out`` (``contact``, ``compare``: as
    :func:`report_blocks`)."""
    page_blocks = report_blocks(results, out, quick, total_s, commit, contact, compare)
    md, page = out / "report.md", out / "report.html"
    md.write_text(to_markdown(page_blocks) + "\n")
    page.write_text(to_html(page_blocks, out))
    return md, page
