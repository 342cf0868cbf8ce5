"""Results of the paper's experiments for the reproduction report: the summaries found
on disk (:func:`collect`), our numbers against the paper's (:func:`comparison_rows`)
and Table 2 with our wall times next to the paper's (:func:`table2`).

Rendering is :mod:`.report_render`; running the experiments is :mod:`.paper`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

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
EXPERIMENTS = ("pendulum", "rockfall", "packing", "compression", "repose", "irregular", "gravel")


# -- extracting numbers -----------------------------------------------------------------------


def runs_of(summary: dict, *path: str) -> dict[str, dict]:
    """The runs by resolver label of ``summary`` (or of its part at ``path``); {} if none."""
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
        ("pendulum (a)", runs_of(get("pendulum"), "case_a")),
        ("pendulum (b)", runs_of(get("pendulum"), "case_b")),
        ("rockfall", runs_of(get("rockfall"), "case1")),
        ("packing", runs_of(get("packing"))),
        ("compression", runs_of(get("compression"))),
        ("angle of repose", runs_of(get("repose"))),
        ("irregular packing", runs_of(get("irregular"), "packing")),
        ("irregular compression", runs_of(get("irregular"), "compression")),
    ]


def fmt(v, digits: int = 3) -> str:
    """A table cell: '-' for None, floats to ``digits`` significant digits."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def model_metrics(name: str) -> dict | None:
    """Test metrics of the shipped model ``name``; None without a model or metrics."""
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


#: run label of the paper's nets in ``mldem paper`` (its ``<name>_paper-nets`` folders)
PAPER_NETS = "NetDEM, paper's nets"
#: header of the comparison table (:func:`comparison_rows`)
COMPARISON_HEAD = [
    "quantity", "paper", "GeoDEM (ours)", "NetDEM (ours)", "NetDEM, paper's nets (ours)", "comment"
]  # fmt: skip


def comparison_rows(results: dict) -> list[list[str]]:
    """Rows [quantity, paper, ours GeoDEM, ours NetDEM, ours NetDEM with the paper's nets,
    comment] (:data:`COMPARISON_HEAD`)."""
    rows: list[list[str]] = []
    m = model_metrics("ellipse-0.5-paper")  # the paper-design nets (Table 1)
    ours = model_metrics("ellipse-0.5")  # the default: the support function (issue 16)
    if m:

        def our(kind: str, *path: str, digits: int = 3) -> str:
            v = ours[kind]["test"] if ours else None
            for key in path:
                v = v.get(key) if isinstance(v, dict) else None
            return fmt(v, digits)

        rows.append(
            [
                "pp contact status correct, test (%)",
                f"{PAPER['pp_status_test_percent']}",
                "exact",
                our("pp", "status_accuracy_percent", digits=5),
                fmt(m["pp"]["test"]["status_accuracy_percent"], 5),
                "mldem evaluate metrics of the shipped models",
            ]
        )
        rows.append(
            [
                "pw contact status correct, test (%)",
                f"{PAPER['pw_status_test_percent']}",
                "exact",
                our("pw", "status_accuracy_percent", digits=5),
                fmt(m["pw"]["test"]["status_accuracy_percent"], 5),
                "",
            ]
        )
        rows.append(
            [
                "pp overlap MAE (unit size)",
                "~1e-4",
                "0",
                our("pp", "mae", "overlap"),
                fmt(m["pp"]["test"]["mae"]["overlap"]),
                "standardized frame",
            ]
        )
    pk = runs_of(results.get("packing", {}))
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
    cp = runs_of(results.get("compression", {}))
    rows += [
        _row("compression: peak axial stress (kPa)", "NetDEM ~20 % from GeoDEM", cp,
             "peak_axial_stress_Pa", "Fig. 24", _kpa),
        _row("compression: lateral / axial, last quarter", "not given", cp,
             "lateral_over_axial_last_quarter", "K0"),
        _row("compression: max normal force (N/m)", "mostly 0-5e4", cp,
             "max_normal_force_N_per_m", "Fig. 23"),
    ]  # fmt: skip
    irr = results.get("irregular", {})
    ip, ic = runs_of(irr, "packing"), runs_of(irr, "compression")
    if ip or ic:
        rows += [
            _row("irregular packing: mean coordination (1 % expanded)", "figures only", ip,
                 ("mean_coordination", "mean_coordination_expanded_1pct"),
                 "Fig. 28; NetDEM here is grain-1's tangency table (paper's nets: grain-1-paper)"),
            _row("irregular packing: final kinetic / contact potential", "figures only", ip,
                 "final_relative_kinetic_energy", "Fig. 28"),
            _row("irregular packing fraction (bulk region)", "figures only", ip,
                 "packing_fraction"),
            _row("irregular compression: peak axial stress (kPa)", "figures only", ic,
                 "peak_axial_stress_Pa", "Fig. 30", _kpa),
        ]  # fmt: skip
    rp = results.get("repose", {})
    r = runs_of(rp)
    g, n, p = r.get("GeoDEM", {}), r.get("NetDEM", {}), r.get(PAPER_NETS, {})
    rows.append(
        [
            "angle of repose (deg)",
            f"GeoDEM {PAPER['repose_geo_deg']}, NetDEM {PAPER['repose_net_deg']}",
            angle(g),
            angle(n),
            angle(p),
            "Fig. 26",
        ]
    )
    real = results.get(REALIZATIONS, {}).get("repose")
    if real:
        rows.append(
            [
                f"angle of repose (deg), {real['_realizations']} realizations",
                f"GeoDEM {PAPER['repose_geo_deg']}, NetDEM {PAPER['repose_net_deg']} (one run)",
                _mean_std(real.get("GeoDEM"), "angle_of_repose_deg", None),
                _mean_std(real.get("NetDEM"), "angle_of_repose_deg", None),
                _mean_std(real.get(PAPER_NETS), "angle_of_repose_deg", None),
                "mean +- std (n) over placement seeds",
            ]
        )
    gv = runs_of(results.get("gravel", {}))
    if gv:
        rows.append(
            _row("gravel (real grains): slumped flank angle (deg)", "not in the paper", gv,
                 "flank_angle_deg", "mldem experiment gravel (NetDEM: --resolver both)")
        )  # fmt: skip
    scan = rp.get("tangent_scan", {})
    rows.append(
        [
            "tangent scan: max overlap / size",
            "NetDEM: two spikes",
            fmt(scan.get("GeoDEM", {}).get("max_overlap_over_size")),
            fmt(scan.get("NetDEM", {}).get("max_overlap_over_size")),
            fmt(scan.get(PAPER_NETS, {}).get("max_overlap_over_size")),
            "Fig. 27",
        ]
    )
    return rows


def _row(quantity: str, paper: str, runs: dict, key, comment: str = "", convert=None) -> list:
    """[quantity, paper, GeoDEM, NetDEM, NetDEM with the paper's nets, comment] from
    ``runs[label][key]`` ("-" where a run is missing); a tuple of
    keys gives "a (b)"; ``convert`` maps each value first (e.g. Pa -> kPa)."""

    def cell(label: str) -> str:
        run = runs.get(label, {})
        keys = key if isinstance(key, tuple) else (key,)
        vals = [run.get(k) for k in keys]
        vals = [convert(v) if convert and v is not None else v for v in vals]
        text = [fmt(v) for v in vals]
        return text[0] if len(text) == 1 else f"{text[0]} ({text[1]})"

    return [quantity, paper, cell("GeoDEM"), cell("NetDEM"), cell(PAPER_NETS), comment]


def bed_top(packing_runs: dict, label: str) -> str:
    """Highest bed surface point (m) of run ``label``, as text."""
    top = packing_runs.get(label, {}).get("bed_surface_m")
    return "-" if not top else f"{top[1]:.3f}"


def _kpa(v):
    return None if v is None else v / 1e3


def angle(run: dict) -> str:
    """Angle of repose and its uncertainty (deg), as text."""
    if "angle_of_repose_deg" not in run:
        return "-"
    return f"{run['angle_of_repose_deg']:.1f} +- {run['angle_uncertainty_deg']:.1f}"


#: header of Table 2 in the report
TABLE2_HEAD = [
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


def table2(results: dict) -> list[list[str]]:
    """Rows of Table 2 (columns :data:`TABLE2_HEAD`): the paper's times and ours."""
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
                fmt(sim_s, 3),
                fmt(nw, 4),
                fmt(gw, 4),
                fmt(g.get("steps_per_s"), 4),
                fmt(ratio, 3),
            ]
        )
    return rows


def speed_ups(results: dict) -> list[tuple[str, float]]:
    """(Table 2 row, paper GeoDEM s / our GeoDEM s, per simulated second) where we ran."""
    speed = []
    for name, runs in table2_rows(results):
        g = runs.get("GeoDEM", {})
        if g.get("wall_s") and g.get("steps"):
            per = g["wall_s"] / (g["steps"] * DT)
            speed.append((name, PAPER_TABLE2[name][1] / PAPER_PHYSICAL_S[name] / per))
    return speed


# -- summaries on disk ------------------------------------------------------------------------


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


def _other_run(summary: dict, quick: bool, contact: str) -> bool:
    """Whether a summary is of the other mode (quick / full) or another contact law
    (``contact_law``; summaries without one are of the depth law)."""
    return bool(summary.get("quick")) != quick or summary.get("contact_law", "depth") != contact


def collect(out: Path, quick: bool, contact: str = "depth") -> dict[str, Any]:
    """Summaries found on disk: ``<out>/<experiment>/summary.json``, merged with those of
    ``<out>/<experiment>_*/`` (e.g. a separate NetDEM run), whose figures are listed too;
    summaries of the other mode (quick / full) or of another contact law ("depth" /
    "area") are left out."""
    results: dict[str, Any] = {}
    for name in EXPERIMENTS:
        main = out / name / "summary.json"
        if not main.is_file():
            continue
        s = json.loads(main.read_text())
        if _other_run(s, quick, contact):
            continue
        s["_folders"], s["_extra"] = [name], {}
        for extra in sorted(out.glob(f"{name}_*/summary.json")):
            e = json.loads(extra.read_text())
            if _other_run(e, quick, contact):
                continue
            _merge_runs(s, e)
            s["_folders"].append(extra.parent.name)
            s["_extra"][extra.parent.name] = e
        results[name] = s
    real = collect_realizations(out, quick, contact)
    if real:
        results[REALIZATIONS] = real
    return results


# -- realizations (--realizations N) ----------------------------------------------------------

#: key of the realizations summary in the collected results
REALIZATIONS = "_realizations"
#: rows of the realizations table: (experiment, metric, label, convert)
REALIZATION_ROWS = [
    ("packing", "packing_fraction", "packing fraction (bulk region)", None),
    ("packing", "mean_coordination", "packing: mean coordination", None),
    ("packing", "mean_coordination_expanded_1pct", "packing: mean coordination, 1 % expanded",
     None),
    ("compression", "peak_axial_stress_Pa", "compression: peak axial stress (kPa)", 1e-3),
    ("compression", "final_lateral_stress_Pa", "compression: final lateral stress (kPa)", 1e-3),
    ("compression", "lateral_over_axial_last_quarter", "compression: lateral / axial", None),
    ("repose", "angle_of_repose_deg", "angle of repose (deg)", None),
    ("repose", "angle_uncertainty_deg", "angle of repose: fit uncertainty (deg)", None),
    ("irregular", "packing_fraction", "irregular packing fraction", None),
    ("irregular", "mean_coordination", "irregular packing: mean coordination", None),
    ("irregular", "compression.peak_axial_stress_Pa",
     "irregular compression: peak axial stress (kPa)", 1e-3),
]  # fmt: skip
REALIZATIONS_HEAD = ["quantity", "GeoDEM mean +- std (n)", "NetDEM mean +- std (n)", "spread"]


def collect_realizations(out: Path, quick: bool, contact: str = "depth") -> dict[str, Any]:
    """The ``by_experiment`` realization statistics under ``out``: those of
    ``<out>/realizations/summary.json`` (mldem paper --realizations), then of
    ``<out>/<experiment>/realizations/summary.json`` (mldem experiment X --realizations),
    which win for their experiment; other modes (quick / full) and contact laws left out.
    {} if none."""
    found: dict[str, Any] = {}
    paths = [out / "realizations" / "summary.json"]
    paths += [out / name / "realizations" / "summary.json" for name in EXPERIMENTS]
    for path in paths:
        if not path.is_file():
            continue
        s = json.loads(path.read_text())
        if _other_run(s, quick, contact):
            continue
        for name, by_label in s.get("by_experiment", {}).items():
            found[name] = {**by_label, "_realizations": s.get("realizations"),
                           "_folder": str(path.parent.relative_to(out))}  # fmt: skip
    return found


def _mean_std(entry: dict | None, metric: str, scale: float | None) -> str:
    stat = (entry or {}).get(metric) or {}
    if not stat.get("n"):
        return "-"
    k = scale or 1.0
    return f"{stat['mean'] * k:.4g} +- {stat['std'] * k:.2g} ({stat['n']})"


def _spread(entry: dict | None, metric: str, scale: float | None) -> str:
    stat = (entry or {}).get(metric) or {}
    if not stat.get("n"):
        return ""
    k = scale or 1.0
    return f"{stat['min'] * k:.4g} .. {stat['max'] * k:.4g}"


def realization_rows(real: dict[str, Any]) -> list[list[str]]:
    """[quantity, GeoDEM mean +- std (n), NetDEM ..., min .. max of each] for the
    experiments with realizations."""
    rows = []
    for name, metric, label, scale in REALIZATION_ROWS:
        by = real.get(name)
        if not by:
            continue
        g, n = by.get("GeoDEM"), by.get("NetDEM")
        spread = "; ".join(
            f"{lab} {_spread(e, metric, scale)}" for lab, e in (("GeoDEM", g), ("NetDEM", n))
            if _spread(e, metric, scale)
        )  # fmt: skip
        rows.append([label, _mean_std(g, metric, scale), _mean_std(n, metric, scale), spread])
    return rows


# -- the two contact laws (mldem paper --contact area) ----------------------------------------

#: rows of the "Appendix A law vs area law" table: (quantity, summary path, GeoDEM run key,
#: scale); wall times follow, one row per Table 2 row and gravel
LAW_ROWS = [
    ("pendulum (a): max angle error (deg)", ("pendulum", "case_a"), "max_angle_error_deg", None),
    ("pendulum (a): energy drift (% of swing energy)", ("pendulum", "case_a"),
     "energy_drift_percent_of_swing_energy", None),
    ("pendulum (b): max angle error (deg)", ("pendulum", "case_b"), "max_angle_error_deg", None),
    ("pendulum (b): energy drift (% of swing energy)", ("pendulum", "case_b"),
     "energy_drift_percent_of_swing_energy", None),
    ("rockfall case 1: bounces", ("rockfall", "case1"), "bounces", None),
    ("rockfall case 1: mechanical energy drift (%)", ("rockfall", "case1"),
     "mechanical_energy_drift_percent", None),
    ("rockfall case 2: dissipated energy (J/m)", ("rockfall", "case2"), "dissipated_J_per_m",
     None),
    ("packing: mean coordination", ("packing",), "mean_coordination", None),
    ("packing: mean coordination, 1 % expanded", ("packing",),
     "mean_coordination_expanded_1pct", None),
    ("packing: final kinetic / contact potential", ("packing",),
     "final_relative_kinetic_energy", None),
    ("packing fraction (bulk region)", ("packing",), "packing_fraction", None),
    ("compression: peak axial stress (kPa)", ("compression",), "peak_axial_stress_Pa", 1e-3),
    ("compression: final lateral stress (kPa)", ("compression",), "final_lateral_stress_Pa",
     1e-3),
    ("compression: lateral / axial, last quarter", ("compression",),
     "lateral_over_axial_last_quarter", None),
    ("compression: max normal force (N/m)", ("compression",), "max_normal_force_N_per_m", None),
    ("angle of repose (deg)", ("repose",), "angle_of_repose_deg", None),
    ("angle of repose: fit uncertainty (deg)", ("repose",), "angle_uncertainty_deg", None),
    ("irregular packing: mean coordination", ("irregular", "packing"), "mean_coordination",
     None),
    ("irregular packing fraction (bulk region)", ("irregular", "packing"), "packing_fraction",
     None),
    ("irregular packing: final kinetic / contact potential", ("irregular", "packing"),
     "final_relative_kinetic_energy", None),
    ("irregular compression: peak axial stress (kPa)", ("irregular", "compression"),
     "peak_axial_stress_Pa", 1e-3),
    ("gravel: slumped flank angle (deg)", ("gravel",), "flank_angle_deg", None),
]  # fmt: skip
LAW_HEAD = ["quantity (GeoDEM)", "Appendix A law (depth)", "area law", "area / depth"]


def _geo(results: dict, path: tuple[str, ...], key: str, scale: float | None):
    """The GeoDEM run's ``key`` of the summary part at ``path`` (scaled), or None."""
    v = runs_of(results.get(path[0], {}), *path[1:]).get("GeoDEM", {}).get(key)
    if not isinstance(v, int | float) or isinstance(v, bool):
        return None
    return v * scale if scale else v


def law_rows(depth: dict, area: dict) -> list[list[str]]:
    """Rows [quantity, depth law, area law, area / depth] (columns :data:`LAW_HEAD`) of the
    GeoDEM runs of two collected results: the headline metrics (:data:`LAW_ROWS`), then
    the wall times of the Table 2 rows and of gravel; rows neither side has are left out."""
    rows = [
        (label, _geo(depth, path, key, scale), _geo(area, path, key, scale))
        for label, path, key, scale in LAW_ROWS
    ]
    d_rows, a_rows = table2_rows(depth), table2_rows(area)
    for (name, d_runs), (_, a_runs) in zip(d_rows, a_rows, strict=True):
        rows.append((f"wall time (s): {name}", _wall(d_runs, "GeoDEM"), _wall(a_runs, "GeoDEM")))
    rows.append(
        ("wall time (s): gravel", _geo(depth, ("gravel",), "wall_s", None),
         _geo(area, ("gravel",), "wall_s", None))
    )  # fmt: skip
    out = []
    for label, d, a in rows:
        if d is None and a is None:
            continue
        ratio = a / d if d is not None and a is not None and d != 0 else None
        out.append([label, fmt(d, 4), fmt(a, 4), fmt(ratio, 3)])
    return out
