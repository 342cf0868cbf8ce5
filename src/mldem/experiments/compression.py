"""Experiment 4 (paper Section 5.4, Figs. 22-24): oedometric compression of the packing.

Runs are built from ``examples/compression.toml``, whose particles are the final
state of the packing run of the same resolver (reused from
``results/packing/state_<key>.npz`` when it came from the same deck, else the
packing is run first). The lid starts at 1.3 m and moves down at 0.1 m/s.

Stresses (2D, per metre of thickness): axial = normal force on the lid / lid
length; lateral = mean normal force on the two side walls / current sample
height (lid height above the floor), not the side walls' length, so that a
side wall taller than the sample does not dilute it. If the packed bed reaches
above the deck's lid height, the lid (and side walls) are raised to just above
it and the summary says so. ``--quick`` compresses the quick packing with the
lid placed :data:`QUICK_GAP` above the bed for :data:`QUICK_DURATION`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import forces
from ..analysis.frame import world_outlines
from ..deck import parse_deck
from ..deck.state_file import load_state
from ..errors import InputError
from . import common, dense, packing

DECK = "compression"
#: --quick: lid this far above the top of the bed (m), compressed for QUICK_DURATION s
QUICK_GAP = 0.01
QUICK_DURATION = 0.6
#: smallest clearance between the bed top and the lid at the start (m)
MIN_CLEARANCE = 0.002


def bed_top(state_file: Path, shapes) -> float:
    """Highest boundary point (m) of the particles in a packing state."""
    a, _ = load_state(state_file)
    n = len(a["sizes"])
    out = world_outlines(shapes, np.zeros(n, int), a["sizes"], a["positions"], a["angles"], 64)
    return float(out[..., 1].max())


def lid_index(raw: dict[str, Any]) -> int:
    """Index of the moving wall (the lid) of a raw compression deck."""
    moving = [w for w, spec in enumerate(raw["walls"]) if spec.get("motion")]
    if len(moving) != 1:
        raise InputError(f"walls: a compression deck needs exactly one moving wall, got {moving}")
    return moving[0]


def compression_raw(
    name: str, state_file: Path, quick: bool, width_scale: float, shapes
) -> tuple[dict[str, Any], list[str]]:
    """Raw compression deck on ``state_file``, with the lid placed for this bed; notes."""
    raw = dense.from_state_raw(name, state_file, quick)
    lid = lid_index(raw)
    y_lid = float(raw["walls"][lid]["p0"][1])
    top = bed_top(state_file, shapes)
    notes = []
    if quick:
        new = top + QUICK_GAP
        raw["run"]["duration"] = QUICK_DURATION
    elif top > y_lid - MIN_CLEARANCE:
        new = top + MIN_CLEARANCE
        notes.append(
            f"the packed bed reaches {top:.4f} m, above the deck's lid at {y_lid} m: lid and side "
            f"walls raised to {new:.4f} m"
        )
    else:
        new = y_lid
    dense.scale_walls(raw, width_scale, new / y_lid)
    return raw, notes


def stresses(record, lid: int) -> dict[str, np.ndarray]:
    """time (T,), lid height (T,) m, axial (T,) Pa, lateral (T,) Pa (module docstring)."""
    walls = np.stack([np.asarray(w, dtype=float) for w in record.walls])  # (T, W, 2, 2)
    f = np.asarray(record.wall_force, dtype=float)
    d = walls[:, :, 1] - walls[:, :, 0]
    length = np.hypot(d[..., 0], d[..., 1])
    vertical = np.abs(d[0, :, 0]) < 1e-9 * length[0]
    horizontal = np.abs(d[0, :, 1]) < 1e-9 * length[0]
    floor = [w for w in np.flatnonzero(horizontal) if w != lid]
    if not floor or vertical.sum() != 2:
        raise InputError("walls: expected a floor, a lid and two vertical side walls")
    height = walls[:, lid, 0, 1] - walls[:, floor[0], 0, 1]
    axial = np.abs(f[:, lid, 1]) / length[:, lid]
    lateral = np.mean(np.abs(f[:, vertical, 0]), axis=1) / height
    return {"time": record.time, "height": height, "axial": axial, "lateral": lateral}


def measure(record, lid: int, friction: float) -> dict[str, Any]:
    """Key numbers of a compression run."""
    s = stresses(record, lid)
    snap = record.contacts[-1]
    fn, fs = np.abs(snap.normal_force), np.abs(snap.shear_force)
    tail = s["time"] >= s["time"][0] + 0.75 * (s["time"][-1] - s["time"][0])
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = s["lateral"][tail] / s["axial"][tail]
    h0 = float(s["height"][0])
    return {
        "initial_height_m": h0,
        "final_height_m": float(s["height"][-1]),
        "strain": float((h0 - s["height"][-1]) / h0),
        "peak_axial_stress_Pa": float(np.max(s["axial"])),
        "peak_lateral_stress_Pa": float(np.max(s["lateral"])),
        "final_axial_stress_Pa": float(s["axial"][-1]),
        "final_lateral_stress_Pa": float(s["lateral"][-1]),
        "lateral_over_axial_last_quarter": float(np.nanmean(ratio)),
        "contacts_final": len(snap),
        "mean_normal_force_N_per_m": float(np.mean(fn)) if len(fn) else 0.0,
        "max_normal_force_N_per_m": float(np.max(fn)) if len(fn) else 0.0,
        "mean_shear_force_N_per_m": float(np.mean(fs)) if len(fs) else 0.0,
        "max_shear_over_friction_normal": float(np.max(fs / np.maximum(friction * fn, 1e-300)))
        if len(fn)
        else 0.0,
    }


# -- figures ----------------------------------------------------------------------------------


def fig_force_chains(runs: dict, folder: Path, stem: str = "fig22_force_chains") -> Path:
    """Contact-force network at the end, line width proportional to normal force (Fig. 22)."""
    from ..analysis.plotting import draw_force_chains, new_figure, save

    keys = dense.columns(runs)
    fig, ax0 = new_figure(4.0 * len(keys), 5.5)
    ax0.remove()
    axes = fig.subplots(1, len(keys), squeeze=False)[0]
    top = max(
        float(np.max(np.abs(r.record.contacts[-1].normal_force), initial=0)) for r in runs.values()
    )
    for c, key in enumerate(keys):
        rec = runs[key].record
        snap = rec.contacts[-1]
        chains = forces.force_chains(snap.pairs, rec.position[-1], snap.point, snap.normal_force)
        dense.draw_frame(axes[c], rec, -1, "")
        for coll in axes[c].collections[:1]:
            coll.set_alpha(0.25)
        draw_force_chains(axes[c], chains.segments, chains.force, max_width=3.0, max_force=top)
        axes[c].set_title(
            f"({chr(65 + c)}) {common.label(key)}: normal forces, width ~ force "
            f"(max {top:.3g} N/m)",
            fontsize=8,
        )
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


def fig_force_histograms(runs: dict, folder: Path, stem: str = "fig23_force_histograms") -> Path:
    """Histograms of normal and shear contact force at the end (Fig. 23)."""
    from ..analysis.plotting import new_figure, save

    fig, ax0 = new_figure(8.0, 3.2)
    ax0.remove()
    axes = fig.subplots(1, 2)
    for k, (field, label) in enumerate((("normal_force", "normal"), ("shear_force", "shear"))):
        vals = {key: np.abs(getattr(r.record.contacts[-1], field)) for key, r in runs.items()}
        hi = max(float(np.max(v, initial=0)) for v in vals.values()) or 1.0
        for key in dense.columns(runs):
            edges, cnt = forces.force_histogram(vals[key], bins=30, range=(0, hi))
            axes[k].stairs(cnt, edges, label=common.label(key), color=common.STYLE[key]["color"])
        axes[k].set_xlabel(f"|{label} contact force| (N/m)")
        axes[k].set_ylabel("contacts")
        axes[k].set_title(f"({chr(65 + k)}) {label} force", fontsize=8)
        axes[k].legend(fontsize=7)
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


def fig_stresses(runs: dict, lids: dict, folder: Path, stem: str = "fig24_wall_stresses") -> Path:
    """Axial (lid) and lateral (side walls) stress vs time (Fig. 24)."""
    from ..analysis.plotting import new_figure, save

    fig, ax = new_figure(6.0, 3.6)
    for key in dense.columns(runs):
        s = stresses(runs[key].record, lids[key])
        st = common.style(key)
        ax.plot(s["time"], s["axial"] / 1e3, label=f"{common.label(key)} axial", **st)
        st["color"] = "tab:green" if key == "geo" else "tab:orange"
        ax.plot(s["time"], s["lateral"] / 1e3, label=f"{common.label(key)} lateral", **st)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("wall stress (kPa)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


# -- run --------------------------------------------------------------------------------------


def run_compression(
    resolvers: dict,
    folder: Path,
    packing_folder: Path,
    quick: bool,
    progress: bool = False,
    model: str = common.DEFAULT_MODEL,
    name: str = DECK,
    packing_name: str = dense.PACKING_DECK,
    quick_spec: dict | None = None,
    stem: str = "compression",
    fig_names: dict[str, str] | None = None,
) -> tuple[dict[str, Any], dict]:
    """Compression runs, each from its resolver's packing: (summary part, runs)."""
    runs, lids = {}, {}
    part: dict[str, Any] = {
        "deck": str(common.deck_path(name)),
        "runs": {},
        "outputs": [],
        "notes": [],
    }
    q = dense.PACKING_QUICK if quick_spec is None else quick_spec
    for key, res_obj in resolvers.items():
        state, reused = packing.ensure_packing(
            key, res_obj, quick, packing_folder, model, progress, packing_name, quick_spec
        )
        pdeck = parse_deck(dense.packing_raw(quick, packing_name, quick_spec))
        shapes = [pdeck.shapes[pdeck.blocks[0].shape].build()]
        width_scale = dense.width_scale(quick, packing_name, quick_spec)
        raw, notes = compression_raw(name, state, quick, width_scale, shapes)
        part["notes"] += [f"{common.label(key)}: {n}" for n in notes]
        deck = parse_deck(raw)
        lids[key] = lid_index(raw)
        sim, kw = common.build(deck, res_obj)
        res = common.timed_run(sim, kw["duration"], kw["record_every"], progress)
        runs[key] = res
        m = measure(res.record, lids[key], deck.contact.friction)
        m["packing_state"] = str(state)
        m["packing_state_reused"] = reused
        m["lid_start_m"] = float(raw["walls"][lids[key]]["p0"][1])
        m["quick_width_m"] = q["width"] if quick else None
        part["runs"][common.label(key)] = {**m, **common.run_info(res)}
        part["outputs"] += dense.write_run_outputs(folder, stem, key, res.record, stem)
    fn = fig_names or {}
    part["figures"] = [
        fig_force_chains(runs, folder, fn.get("chains", "fig22_force_chains")).name,
        fig_force_histograms(runs, folder, fn.get("hist", "fig23_force_histograms")).name,
        fig_stresses(runs, lids, folder, fn.get("stress", "fig24_wall_stresses")).name,
    ]
    return part, runs


def run(
    resolver: str = "both",
    out: str | Path | None = None,
    quick: bool = False,
    progress: bool = False,
    model: str = common.DEFAULT_MODEL,
    packing_out: str | Path | None = None,
) -> dict[str, Any]:
    """Experiment 4 under ``out`` (default results/compression), from the packing in
    ``packing_out`` (default: results/packing next to ``out``); returns the summary."""
    folder = common.output_dir("compression", out)
    pfolder = common.output_dir("packing", packing_out or folder.parent / "packing")
    deck = parse_deck(dense.packing_raw(quick))
    shape = deck.shapes[deck.blocks[0].shape].build()
    resolvers, notes = common.select_resolvers(resolver, shape, model)
    part, _ = run_compression(resolvers, folder, pfolder, quick, progress, model)
    summary = {
        "experiment": "oedometric compression (paper Section 5.4, Figs. 22-24)",
        "resolver": resolver,
        "quick": quick,
        "stress_definition": "axial: lid normal force / lid length; lateral: mean side-wall "
        "normal force / current sample height",
        **part,
        "notes": notes + part["notes"],
    }
    common.write_summary(folder, summary)
    return summary
