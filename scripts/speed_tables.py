"""The speed tables of models/README.md, printed as markdown from the committed benchmark JSON.

Run: ``.venv/bin/python scripts/speed_tables.py`` after ``benchmarks/contacts.py``
and ``benchmarks/netdem_profile.py``. Prints the NetDEM-vs-GeoDEM table (one
row per model and pair kind, 1 and 2 threads), the refinement table and the
per-pair profile.
"""

from __future__ import annotations

import json
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
TARGETS = {"ellipse-0.5": 3, "ellipse-0.5-gap": 3, "grain-1": 10, "grain-1-gap": 10}


def _rows_by_key(rows):
    return {(r["model"], r["kind"], r["threads"]): r for r in rows if "error" not in r}


def _pct(x):
    return f"{100 * x:.2f} %" if x is not None else ""


def _sci(x):
    return f"{x:.2g}" if x is not None else ""


def _ratio(by, r):
    """NetDEM / GeoDEM of a one-thread row, with the two-thread row's in brackets."""
    two = by.get((r["model"], r["kind"], 2))
    return f"{r['speedup']:.2f}" + (f" ({two['speedup']:.2f})" if two else "")


def _markdown(columns: list[str], lines: list[str]) -> str:
    """A markdown table: header row, separator, then the body lines."""
    head = "| " + " | ".join(columns) + " |"
    return "\n".join([head, "|" + "---|" * len(columns), *lines])


def speed_table(rows) -> str:
    by = _rows_by_key(rows)
    lines = []
    for (model, kind, threads), r in by.items():
        if threads != 1 or "+" in model:
            continue
        wall = "table" if r["features_within_1e-9"] and kind == "wall" else "nets"
        pairs = "particle-particle" if kind == "pair" else f"particle-wall ({wall})"
        ratio = _ratio(by, r)
        target = TARGETS.get(model, "") if kind == "pair" else ""
        lines.append(
            f"| {model} | {pairs} | {r['geometric_pairs_per_s']:.3g} | "
            f"{r['network_pairs_per_s']:.3g} | {ratio} | {_pct(r['status_agreement'])} | {target} |"
        )
    columns = ["model", "pairs", "GeoDEM pairs/s", "NetDEM pairs/s"]
    columns += ["NetDEM / GeoDEM, 1 (2) threads", "status agrees", "target"]
    return _markdown(columns, lines)


def refine_table(rows) -> str:
    by = _rows_by_key(rows)
    lines = []
    for (model, kind, threads), r in by.items():
        if threads != 1 or kind != "pair" or not (r["refine"] or model.startswith("grain")):
            continue
        lines.append(
            f"| {model} | {r['network_pairs_per_s']:.3g} | {_ratio(by, r)} | "
            f"{_pct(r['status_agreement'])} | {_sci(r['overlap_mae'])} | {_sci(r['point_mae'])} | "
            f"{_sci(r['normal_mae'])} | {_pct(r['features_within_1e-9'])} | "
            f"{_pct(r['refine_exact_fraction'])} |"
        )
    columns = ["model", "NetDEM pairs/s", "vs GeoDEM, 1 (2) threads", "status agrees"]
    columns += ["overlap MAE", "point MAE", "normal MAE", "features within 1e-9"]
    return _markdown(columns + ["refined pairs to the exact kernel"], lines)


def profile_table(profile) -> str:
    lines = []
    for r in profile["rows"]:
        t = r["ns_per_pair"]
        refine = f"{t['refine']:.0f}" if "refine" in t else ""
        lines.append(
            f"| {r['model']} | {t['prepare']:.0f} | {t['classifier']:.0f} ({r['classified']} "
            f"pairs) | {t['regressors']:.0f} ({r['touching']} pairs) | {t['block']:.0f} | "
            f"{t['total']:.0f} | {refine} |"
        )
    columns = ["ns per pair", "prepare", "classifier", "regressors", "block (nets)"]
    return _markdown(columns + ["whole call", "refine"], lines)


def main() -> None:
    contacts = json.loads((RESULTS / "contacts.json").read_text())
    profile = json.loads((RESULTS / "netdem_profile.json").read_text())
    print(f"load average {contacts['machine']['load_average']}\n")
    print(speed_table(contacts["netdem"]), end="\n\n")
    print(refine_table(contacts["netdem"]), end="\n\n")
    print(profile_table(profile))


if __name__ == "__main__":
    main()
