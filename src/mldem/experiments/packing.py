"""Experiment 3 (paper Section 5.3, Figs. 17-21): random packing of 500 ellipses.

Runs are built from ``examples/packing.toml`` (``cvt`` generator: centroidal
Voronoi positions, initial overlaps removed and counted). ``--quick`` runs the
same deck on a smaller box (:data:`QUICK`) at the same number density. Besides
the figures and summary.json, each run saves its final state
(``state_<geo|net>.npz``), from which compression and repose start through the
``packing_state`` deck generator registered here.

This module also holds what the dense experiments share: deck variants, the
per-run outputs (HDF5, VTK, GIF) and snapshots.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import coordination, fabric, motion, packing, repose
from ..deck import Deck, parse_deck
from ..deck.state_file import load_state, save_state
from ..errors import InputError
from . import common

DECK = "packing"
#: --quick: 100 ellipses in a 0.5 m x 1.2 m box (the paper's number density), 1.5 s
QUICK: dict[str, float] = {"count": 100, "width": 0.5, "height": 1.2, "duration": 1.5}
#: records of the quick runs (s)
QUICK_RECORD_EVERY = 0.02
#: VTK files are written at this many instants of each run
VTK_INSTANTS = 3

# -- decks ------------------------------------------------------------------------------------


def load_raw(name: str) -> dict[str, Any]:
    """The committed deck ``examples/<name>.toml`` as a plain dict (for variants)."""
    return tomllib.loads(common.deck_path(name).read_text())


def signature(raw: dict[str, Any]) -> str:
    """Short hash of a raw deck (identifies the run a state came from)."""
    return hashlib.sha256(json.dumps(raw, sort_keys=True).encode()).hexdigest()[:16]


def scale_walls(raw: dict[str, Any], sx: float, sy: float) -> None:
    """Scale the segment walls of a raw deck about the origin, in place."""
    for w in raw.get("walls", []):
        if w.get("type") != "segment":
            raise InputError("walls: only segment walls can be rescaled for --quick")
        w["p0"] = [w["p0"][0] * sx, w["p0"][1] * sy]
        w["p1"] = [w["p1"][0] * sx, w["p1"][1] * sy]


def packing_raw(quick: bool, name: str = DECK, quick_spec: dict | None = None) -> dict[str, Any]:
    """Raw packing deck, or its --quick variant (smaller box, same number density)."""
    raw = load_raw(name)
    if not quick:
        return raw
    q = QUICK if quick_spec is None else quick_spec
    block = raw["particles"][0]
    x0, y0, x1, y1 = block["box"]
    sx, sy = q["width"] / (x1 - x0), q["height"] / (y1 - y0)
    block["box"] = [x0 * sx, y0 * sy, x1 * sx, y1 * sy]
    block["count"] = int(q["count"])
    scale_walls(raw, sx, sy)
    raw["run"]["duration"] = float(q["duration"])
    raw["run"]["record_every"] = QUICK_RECORD_EVERY
    return raw


def width_scale(quick: bool, name: str = DECK, quick_spec: dict | None = None) -> float:
    """Width of the (quick) packing box / width of the full one: x scale of later decks."""
    full = load_raw(name)["particles"][0]["box"]
    box = packing_raw(quick, name, quick_spec)["particles"][0]["box"]
    return (box[2] - box[0]) / (full[2] - full[0])


def from_state_raw(name: str, state_file: Path, quick: bool) -> dict[str, Any]:
    """Raw deck ``name`` whose particles are the saved packing state ``state_file``."""
    raw = load_raw(name)
    blocks = raw["particles"]
    if len(blocks) != 1 or blocks[0].get("generator") != "packing_state":
        raise InputError(f"deck {name!r}: expected one [[particles]] block of 'packing_state'")
    blocks[0]["file"] = str(state_file)
    if quick:
        raw["run"]["record_every"] = QUICK_RECORD_EVERY
    return raw


# -- runs -------------------------------------------------------------------------------------


def state_path(folder: Path, key: str) -> Path:
    return Path(folder) / f"state_{key}.npz"


def reusable_state(folder: Path, key: str, raw: dict[str, Any], model: str) -> Path | None:
    """The saved state of ``key`` in ``folder`` if it came from this deck and model."""
    path = state_path(folder, key)
    if not path.is_file():
        return None
    try:
        _, meta = load_state(path)
    except InputError:
        return None
    ok = meta.get("signature") == signature(raw) and meta.get("model", model) == model
    return path if ok else None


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
    raw = packing_raw(quick, name, quick_spec)
    found = reusable_state(folder, key, raw, model)
    if found is not None:
        return found, True
    run_packing(
        {key: resolver_obj}, folder, quick, progress, model=model, name=name, quick_spec=quick_spec
    )
    return state_path(folder, key), False


def write_run_outputs(folder: Path, stem: str, key: str, record, title: str) -> list[str]:
    """record_<key>.h5, vtk_<key>/ (VTK_INSTANTS instants) and <stem>_<key>.gif; names."""
    from ..engine.recorders import write_hdf5, write_vtk
    from .animation import write_gif

    write_hdf5(record, folder / f"record_{key}.h5", attrs={"experiment": stem, "resolver": key})
    frames = np.unique(np.linspace(0, len(record.time) - 1, VTK_INSTANTS).round().astype(int))
    write_vtk(record, folder / f"vtk_{key}", frames=frames)
    write_gif(record, folder / f"{stem}_{key}.gif", title=f"{title} ({common.LABELS[key]})")
    return [f"record_{key}.h5", f"vtk_{key}/", f"{stem}_{key}.gif"]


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


def draw_frame(ax, record, index: int, title: str, values=None, clim=None, cmap="viridis"):
    """Particles and walls of frame ``index`` on ``ax``."""
    from ..analysis.plotting import draw_particles, draw_walls

    draw_particles(
        ax,
        record.shapes,
        record.shape_id,
        record.size,
        record.position[index],
        record.angle[index],
        values=values,
        clim=clim,
        cmap=cmap,
        linewidth=0.2,
        n_boundary=32,
    )
    draw_walls(ax, np.asarray(record.walls[index], dtype=float))
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=8)
    ax.tick_params(labelsize=6)


def _columns(runs: dict) -> list[str]:
    return [k for k in ("net", "geo") if k in runs]


def fig_snapshots(runs: dict, folder: Path, stem: str, times: list[float], title: str) -> Path:
    """Snapshots at ``times`` (s), one row per resolver (Figs. 17, 26)."""
    from ..analysis.plotting import new_figure, save

    keys = _columns(runs)
    fig, ax0 = new_figure(2.2 * len(times), 3.2 * len(keys))
    ax0.remove()
    axes = np.atleast_2d(fig.subplots(len(keys), len(times), squeeze=False))
    for r, key in enumerate(keys):
        rec = runs[key].record
        for c, t in enumerate(times):
            k = int(np.argmin(np.abs(rec.time - t)))
            draw_frame(
                axes[r, c], rec, k, f"({chr(65 + r)}) {common.LABELS[key]}, t = {rec.time[k]:.2f} s"
            )
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


def fig_orientation(runs: dict, folder: Path, stem: str = "fig18_orientation") -> Path:
    """Polar histograms of the major-axis orientation, final frame (Fig. 18)."""
    from ..analysis.plotting import new_figure, rose_plot, save

    keys = _columns(runs)
    fig, ax0 = new_figure(3.4 * len(keys), 3.4)
    ax0.remove()
    for c, key in enumerate(keys):
        rec = runs[key].record
        ax = fig.add_subplot(1, len(keys), c + 1, projection="polar")
        theta = fabric.orientation_angles(rec.shapes, rec.shape_id, rec.angle[-1])
        rose_plot(ax, fabric.rose_histogram(theta, 18), color=common.STYLE[key]["color"])
        ax.set_title(f"({chr(65 + c)}) {common.LABELS[key]}: major-axis orientation", fontsize=8)
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


def fig_coordination(
    runs: dict, resolvers: dict, folder: Path, stem: str = "fig19_coordination"
) -> Path:
    """Coordination number histograms, recorded and with 1 % expanded particles (Fig. 19)."""
    from ..analysis.plotting import new_figure, save

    keys = _columns(runs)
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
                f"{common.LABELS[key]}, {what}: mean {coordination.mean_coordination(z):.2f}",
                fontsize=8,
            )
            ax.set_xticks(range(10))
            ax.set_xlabel("coordination number")
            ax.set_ylabel("particles")
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


def fig_motion(runs: dict, folder: Path, stem: str, title: str) -> Path:
    """Mean speed and kinetic / contact-potential energy vs time (Figs. 20, 25)."""
    from ..analysis.plotting import new_figure, save

    fig, ax0 = new_figure(9.0, 3.2)
    ax0.remove()
    ax1, ax2, ax3 = fig.subplots(1, 3)
    for key in _columns(runs):
        rec = runs[key].record
        h = motion.motion_history(rec)
        st = common.style(key)
        lab = common.LABELS[key]
        ax1.semilogy(
            h["time"], np.where(h["mean_speed"] > 0, h["mean_speed"], np.nan), label=lab, **st
        )
        rke = np.where(
            np.isfinite(h["relative_kinetic_energy"]), h["relative_kinetic_energy"], np.nan
        )
        ax2.semilogy(h["time"], rke, label=lab, **st)
        zmean = [
            coordination.mean_coordination(
                coordination.coordination_numbers(s.pairs, len(rec.size))
            )
            for s in rec.contacts
        ]
        ax3.plot(rec.time, zmean, label=lab, **st)
    ax1.set_ylabel("mean particle speed (m/s)")
    ax2.set_ylabel("kinetic / contact potential energy")
    ax3.set_ylabel("mean coordination number (recorded)")
    for ax in (ax1, ax2, ax3):
        ax.set_xlabel("time (s)")
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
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

    keys = _columns(runs)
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
            f"{common.LABELS[key]}: particle {p} (orange), touching (green), near (grey)",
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
    from ..deck import cvt

    raw = packing_raw(quick, name, quick_spec)
    deck: Deck = parse_deck(raw)
    box = deck.blocks[0].box
    runs: dict[str, common.RunResult] = {}
    part: dict[str, Any] = {"deck": str(common.deck_path(name)), "runs": {}, "outputs": []}
    for key, res_obj in resolvers.items():
        sim, kw = common.build(deck, res_obj)
        report = cvt.last_report()
        res = common.timed_run(sim, kw["duration"], kw["record_every"], progress)
        runs[key] = res
        meta = {"signature": signature(raw), "model": model, "resolver": key, "time": sim.time}
        save_state(sim, state_path(folder, key), meta)
        m = measure_packing(res.record, res_obj, box)
        m["initial_overlaps_found"] = report.found if report else None
        m["initial_overlaps_removed"] = report.removed if report else None
        m["rotations_redrawn"] = report.redrawn if report else None
        m["particles"] = int(sim.state.n)
        part["runs"][common.LABELS[key]] = {**m, **common.run_info(res)}
        part["outputs"] += write_run_outputs(folder, stem, key, res.record, stem)
        part["outputs"].append(state_path(folder, key).name)
    fp = fig_prefix or {}
    dur = deck.run.duration
    part["figures"] = [
        fig_snapshots(
            runs,
            folder,
            fp.get("snap", "fig17_snapshots"),
            [0.0, dur / 3, 2 * dur / 3, dur],
            f"{stem}: snapshots",
        ).name,
        fig_orientation(runs, folder, fp.get("orient", "fig18_orientation")).name,
        fig_coordination(runs, resolvers, folder, fp.get("coord", "fig19_coordination")).name,
        fig_motion(runs, folder, fp.get("motion", "fig20_motion"), f"{stem}: settling").name,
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
    deck = parse_deck(packing_raw(quick))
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
