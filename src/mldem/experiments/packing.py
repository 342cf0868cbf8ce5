"""Experiment 3 (paper Section 5.3, Figs. 17-21): random packing of 500 ellipses.

Runs are built from ``examples/packing.toml`` (``cvt`` generator: centroidal
Voronoi positions, initial overlaps removed and counted). ``--quick`` runs the
same deck on a smaller box (:data:`QUICK`) at the same number density. Besides
the figures and summary.json, each run saves its final state
(``state_<geo|net>.npz``), from which compression and repose start through the
``packing_state`` deck generator (:func:`ensure_packing`). Experiment 6 runs the
same procedure (:func:`run_packing`) on its own deck.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import coordination, fabric, motion, packing, repose
from ..deck import Deck, cvt, parse_deck
from ..deck.state_file import save_state
from . import common, dense

DECK = dense.PACKING_DECK
#: --quick: 100 ellipses in a 0.5 m x 1.2 m box (the paper's number density), 1.5 s
QUICK = dense.PACKING_QUICK

# -- runs -------------------------------------------------------------------------------------


def ensure_packing(
    key: str,
    resolver_obj,
    quick: bool,
    folder: Path,
    model: str,
    progress: bool = False,
    name: str = DECK,
    quick_spec: dict | None = None,
) -> tuple[Path, bool]:
    """Path of a packing state for resolver ``key``: reused if present, else the packing run
    (with its figures) into ``folder``; and whether it was reused."""
    raw = dense.packing_raw(quick, name, quick_spec)
    found = dense.reusable_state(folder, key, raw, model)
    if found is not None:
        return found, True
    run_packing(
        {key: resolver_obj}, folder, quick, progress, model=model, name=name, quick_spec=quick_spec
    )
    return dense.state_path(folder, key), False


def bed_surface(record, index: int = -1) -> tuple[float, float]:
    """(lowest, highest) free-surface height (m) of the bed at frame ``index``."""
    prof = repose.surface_profile(
        record.shapes, record.shape_id, record.size, record.position[index], record.angle[index]
    )
    h = prof.height[np.isfinite(prof.height)]
    return float(np.min(h)), float(np.max(h))


def bulk_region(record, box, index: int = -1) -> tuple[float, float, float, float] | None:
    """Region of the bed a margin away from the walls and below the lowest surface point:
    two largest sizes, or one, or half of one for shallow beds; None if none fits."""
    dmax = float(np.max(record.size))
    low, _ = bed_surface(record, index)
    for margin in (2.0 * dmax, dmax, 0.5 * dmax):
        region = (box[0] + margin, box[1] + margin, box[2] - margin, low - margin)
        if region[3] > region[1] and region[2] > region[0]:
            return region
    return None


def measure_packing(record, res_obj, box) -> dict[str, Any]:
    """Key numbers of a settled packing (last frame)."""
    region = bulk_region(record, box)
    phi = float("nan") if region is None else packing.packing_fraction_at(record, -1, region)
    z = coordination.coordination_at(record, -1)
    z_exp = coordination.coordination_at(record, -1, resolver=res_obj, expansion=0.01)
    hist = motion.motion_history(record)
    orient = fabric.orientation_angles(record.shapes, record.shape_id, record.angle[-1])
    a, theta = fabric.anisotropy(fabric.fabric_tensor(fabric.unit_vectors(orient)))
    low, high = bed_surface(record)
    pos = record.position[-1]
    outside = (pos[:, 0] < box[0]) | (pos[:, 0] > box[2]) | (pos[:, 1] < box[1])
    tail = record.time >= record.time[-1] - 0.2 * record.time[-1]
    return {
        "packing_fraction": phi,
        "packing_region_m": region,
        "bed_surface_m": [low, high],
        "mean_coordination": coordination.mean_coordination(z),
        "mean_coordination_expanded_1pct": coordination.mean_coordination(z_exp),
        "coordination_histogram": coordination.coordination_histogram(z)[1],
        "coordination_histogram_expanded_1pct": coordination.coordination_histogram(z_exp)[1],
        "orientation_anisotropy": a,
        "orientation_major_direction_deg": float(np.degrees(theta)),
        "final_mean_speed_m_per_s": float(hist["mean_speed"][-1]),
        "final_relative_kinetic_energy": float(hist["relative_kinetic_energy"][-1]),
        "tail_mean_speed_m_per_s": float(np.mean(hist["mean_speed"][tail])),
        "final_kinetic_energy_J_per_m": float(
            record.energy["kinetic"][-1] + record.energy["rotational"][-1]
        ),
        "max_kinetic_energy_J_per_m": float(
            np.max(record.energy["kinetic"] + record.energy["rotational"])
        ),
        "particles_outside_box": int(np.sum(outside)),
        "energy_balance_drift_J_per_m": float(np.ptp(record.energy_balance())),
    }


# -- figures ----------------------------------------------------------------------------------


def fig_orientation(runs: dict, folder: Path, stem: str = "fig18_orientation") -> Path:
    """Polar histograms of the major-axis orientation, final frame (Fig. 18)."""
    from ..analysis.plotting import new_figure, rose_plot, save

    keys = dense.columns(runs)
    fig, ax0 = new_figure(3.4 * len(keys), 3.4)
    ax0.remove()
    for c, key in enumerate(keys):
        rec = runs[key].record
        ax = fig.add_subplot(1, len(keys), c + 1, projection="polar")
        theta = fabric.orientation_angles(rec.shapes, rec.shape_id, rec.angle[-1])
        rose_plot(ax, fabric.rose_histogram(theta, 18), color=common.STYLE[key]["color"])
        ax.set_title(f"({chr(65 + c)}) {common.label(key)}: major-axis orientation", fontsize=8)
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


def fig_coordination(
    runs: dict, resolvers: dict, folder: Path, stem: str = "fig19_coordination"
) -> Path:
    """Coordination number histograms, recorded and with 1 % expanded particles (Fig. 19)."""
    from ..analysis.plotting import new_figure, save

    keys = dense.columns(runs)
    fig, ax0 = new_figure(3.2 * len(keys), 5.2)
    ax0.remove()
    axes = fig.subplots(2, len(keys), squeeze=False)
    for c, key in enumerate(keys):
        rec = runs[key].record
        for r, exp in enumerate((0.0, 0.01)):
            z = (
                coordination.coordination_at(rec, -1)
                if exp == 0.0
                else coordination.coordination_at(rec, -1, resolver=resolvers[key], expansion=exp)
            )
            vals, cnt = coordination.coordination_histogram(z, max_count=9)
            ax = axes[r, c]
            ax.bar(vals, cnt, color=common.STYLE[key]["color"], edgecolor="k", lw=0.5)
            what = "as simulated" if exp == 0.0 else "particles expanded by 1 %"
            ax.set_title(
                f"{common.label(key)}, {what}: mean {coordination.mean_coordination(z):.2f}",
                fontsize=8,
            )
            ax.set_xticks(range(10))
            ax.set_xlabel("coordination number")
            ax.set_ylabel("particles")
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


def central_particle(record, index: int = -1) -> int:
    """The particle nearest the middle of the bed (used for Fig. 21)."""
    pos = record.position[index]
    low, _ = bed_surface(record, index)
    centre = np.array([0.5 * (np.min(pos[:, 0]) + np.max(pos[:, 0])), 0.5 * low])
    return int(np.argmin(np.hypot(*(pos - centre).T)))


def fig_contact_status(runs: dict, folder: Path, stem: str = "fig21_contact_status") -> Path:
    """Contacts of one bulk particle: its neighbours at the end, coloured by status, and its
    contact count over the last 20 % of the run (Fig. 21)."""
    from ..analysis.plotting import draw_particles, new_figure, save

    keys = dense.columns(runs)
    fig, ax0 = new_figure(3.4 * len(keys), 6.0)
    ax0.remove()
    axes = fig.subplots(2, len(keys), squeeze=False)
    for c, key in enumerate(keys):
        rec = runs[key].record
        p = central_particle(rec)
        pos = rec.position[-1]
        rad = np.array([s.bounding_radius for s in rec.shapes])[rec.shape_id] * rec.size
        near = np.flatnonzero(np.hypot(*(pos - pos[p]).T) < rad + rad[p] + 0.002)
        snap = rec.contacts[-1]
        mine = (snap.pairs[:, 0] == p) | (snap.pairs[:, 1] == p)
        touching = set(snap.pairs[mine].ravel().tolist()) - {p}
        colors = [
            "tab:orange" if i == p else ("tab:green" if i in touching else "0.85") for i in near
        ]
        ax = axes[0, c]
        draw_particles(
            ax,
            rec.shapes,
            rec.shape_id[near],
            rec.size[near],
            pos[near],
            rec.angle[-1][near],
            facecolor=colors,
            linewidth=0.5,
        )
        ax.autoscale_view()
        ax.set_title(
            f"{common.label(key)}: particle {p} (orange), touching (green), near (grey)",
            fontsize=7,
        )
        tail = np.flatnonzero(rec.time >= 0.8 * rec.time[-1])
        counts = [
            int(np.sum((rec.contacts[k].pairs[:, 0] == p) | (rec.contacts[k].pairs[:, 1] == p)))
            for k in tail
        ]
        axes[1, c].step(rec.time[tail], counts, where="post", **common.style(key))
        axes[1, c].set_xlabel("time (s)")
        axes[1, c].set_ylabel(f"contacts of particle {p}")
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


# -- run --------------------------------------------------------------------------------------


def run_packing(
    resolvers: dict,
    folder: Path,
    quick: bool,
    progress: bool = False,
    model: str = common.DEFAULT_MODEL,
    name: str = DECK,
    quick_spec: dict | None = None,
    stem: str = "packing",
    fig_prefix: dict[str, str] | None = None,
) -> tuple[dict[str, Any], dict[str, common.RunResult]]:
    """Packing runs on ``resolvers`` ({"geo"/"net": resolver}): figures, outputs and states
    under ``folder``; returns (summary part, runs)."""
    raw = dense.packing_raw(quick, name, quick_spec)
    deck: Deck = parse_deck(raw)
    box = deck.blocks[0].box
    runs: dict[str, common.RunResult] = {}
    part: dict[str, Any] = {"deck": str(common.deck_path(name)), "runs": {}, "outputs": []}
    for key, res_obj in resolvers.items():
        sim, kw = common.build(deck, res_obj)
        report = cvt.last_report()
        res = common.timed_run(sim, kw["duration"], kw["record_every"], progress)
        runs[key] = res
        meta = {
            "signature": dense.signature(raw),
            "model": model,
            "resolver": key,
            "time": sim.time,
        }
        save_state(sim, dense.state_path(folder, key), meta)
        m = measure_packing(res.record, res_obj, box)
        m["initial_overlaps_found"] = report.found if report else None
        m["initial_overlaps_removed"] = report.removed if report else None
        m["rotations_redrawn"] = report.redrawn if report else None
        m["particles"] = int(sim.state.n)
        part["runs"][common.label(key)] = {**m, **common.run_info(res)}
        part["outputs"] += dense.write_run_outputs(folder, stem, key, res.record, stem)
        part["outputs"].append(dense.state_path(folder, key).name)
    fp = fig_prefix or {}
    dur = deck.run.duration
    part["figures"] = [
        dense.fig_snapshots(
            runs,
            folder,
            fp.get("snap", "fig17_snapshots"),
            [0.0, dur / 3, 2 * dur / 3, dur],
            f"{stem}: snapshots",
        ).name,
        fig_orientation(runs, folder, fp.get("orient", "fig18_orientation")).name,
        fig_coordination(runs, resolvers, folder, fp.get("coord", "fig19_coordination")).name,
        dense.fig_motion(runs, folder, fp.get("motion", "fig20_motion"), f"{stem}: settling").name,
        fig_contact_status(runs, folder, fp.get("status", "fig21_contact_status")).name,
    ]
    return part, runs


def run(
    resolver: str = "both",
    out: str | Path | None = None,
    quick: bool = False,
    progress: bool = False,
    model: str = common.DEFAULT_MODEL,
) -> dict[str, Any]:
    """Experiment 3: figures, HDF5/VTK/GIF, states and summary.json under ``out`` (default
    results/packing); returns the summary."""
    deck = parse_deck(dense.packing_raw(quick))
    folder = common.output_dir("packing", out)
    shape = deck.shapes[deck.blocks[0].shape].build()
    resolvers, notes = common.select_resolvers(resolver, shape, model)
    part, _ = run_packing(resolvers, folder, quick, progress, model)
    summary = {
        "experiment": "packing (paper Section 5.3, Figs. 17-21)",
        "resolver": resolver,
        "quick": quick,
        "duration_s": deck.run.duration,
        "notes": notes,
        "damping_model": "PFC local damping (LocalDamping) alpha 0.7",
        **part,
    }
    common.write_summary(folder, summary)
    return summary
