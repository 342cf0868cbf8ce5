"""A sweep's metric against one swept key: mean +- standard deviation over seeds (the
rows that differ only in ``run.seed``), one line per combination of the other keys."""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import InputError
from .sweep import LEAD_COLUMNS, read_results

SEED = "run.seed"


def _number(text: str) -> float | None:
    try:
        v = float(text)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def series(rows: list[dict], metric: str, x: str) -> dict[str, list[tuple[str, float, float, int]]]:
    """``{label of the other keys: [(x value, mean, std, n), ...]}`` over the "ok" rows;
    std is the sample standard deviation (0 for one seed)."""
    if not rows:
        raise InputError("results.csv has no rows yet")
    cols = list(rows[0])
    if metric not in cols:
        raise InputError(f"metric {metric!r}: not a column of results.csv; columns: {cols}")
    if x not in cols:
        raise InputError(f"--x {x!r}: not a column of results.csv; columns: {cols}")
    swept = [c for c in cols[1 : cols.index("status")] if c not in (x, SEED)]
    groups: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        v = _number(r[metric])
        if r.get("status") != "ok" or v is None:
            continue
        label = ", ".join(f"{k}={r[k]}" for k in swept)
        groups.setdefault(label, {}).setdefault(r[x], []).append(v)
    out = {}
    for label, by_x in groups.items():
        pts = []
        for xv, vals in by_x.items():
            n = len(vals)
            mean = sum(vals) / n
            std = math.sqrt(sum((v - mean) ** 2 for v in vals) / (n - 1)) if n > 1 else 0.0
            pts.append((xv, mean, std, n))
        nums = [_number(p[0]) for p in pts]
        if all(v is not None for v in nums):
            pts.sort(key=lambda p: float(p[0]))
        out[label] = pts
    return out


def plot(folder: str | Path, metric: str, x: str, out: str | Path | None = None) -> Path:
    """Draw ``metric`` against ``x`` from ``folder/results.csv``; the figure's path."""
    from ..analysis.plotting import new_figure, save

    if metric in LEAD_COLUMNS[:3]:
        raise InputError(f"metric {metric!r}: not a number column")
    folder = Path(folder)
    data = series(read_results(folder), metric, x)
    if not data:
        raise InputError(f"metric {metric!r}: no finished run has a number there")
    fig, ax = new_figure(5.5, 3.8)
    numeric = all(_number(p[0]) is not None for pts in data.values() for p in pts)
    for label, pts in data.items():
        xs = [float(p[0]) for p in pts] if numeric else [p[0] for p in pts]
        ax.errorbar(
            xs, [p[1] for p in pts], yerr=[p[2] for p in pts], marker="o", capsize=3,
            label=label or None,
        )  # fmt: skip
    ax.set_xlabel(x)
    ax.set_ylabel(metric)
    n = max(p[3] for pts in data.values() for p in pts)
    ax.set_title(f"{metric}: mean +- std over seeds (up to {n} per point)", fontsize=9)
    if any(data):
        ax.legend(fontsize=7)
    return save(fig, Path(out) if out is not None else folder / f"sweep_{metric}.png")
