"""Experiment 5 (paper Section 5.5, Figs. 25-27): angle of repose, and the tangent-sliding
overlap scan that explains NetDEM's steeper heap.

Runs are built from ``examples/repose.toml``: the packing's final state of the
same resolver (reused or run first) on a floor extended to the right, with the
right wall gone. The final angle is measured by
:func:`mldem.analysis.repose.angle_of_repose` (free-surface profile binned at a
quarter grain, line fit to the 15-85 % height band, uncertainty = the larger
of the block-corrected regression error and a moving-block bootstrap; see
docs/analysis.md). ``--quick``: the quick packing, floor scaled with the box
width, :data:`QUICK_DURATION` s.

Fig. 27 scan (:func:`tangent_scan`): particle 1 (object) at the origin at
rotation 0, particle 2 (cue) at a fixed rotation, placed for each direction
theta at the centre distance where the two are exactly tangent (bisection on
GeoDEM's touching flag, to 1e-9 relative: the midpoint of the final bracket); the
overlap each resolver reports there should be zero; NetDEM's non-zero values are
spurious surface roughness.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import motion
from ..analysis import repose as repose_analysis
from ..deck import parse_deck
from ..geometry import GeometricResolver
from . import common, dense, packing

DECK = "repose"
QUICK_DURATION = 3.0
#: speed (m/s) below which the heap counts as settled (reported time of first crossing)
SETTLED_SPEED = 1e-3
#: Fig. 27 scan: directions, sizes (m) and the cue's fixed rotation (rad)
SCAN_DIRECTIONS = 720
SCAN_SIZES = (0.05, 0.05)
SCAN_CUE_ANGLE = math.pi / 3


def repose_raw(state_file: Path, quick: bool, width_scale: float) -> dict[str, Any]:
    raw = dense.from_state_raw(DECK, state_file, quick)
    if quick:
        raw["run"]["duration"] = QUICK_DURATION
    dense.scale_walls(raw, width_scale, 1.0)
    return raw


def measure(record, rng_seed: int = 0) -> dict[str, Any]:
    """Angle of repose of the last frame and the settling history."""
    fit, profile = repose_analysis.angle_of_repose_at(
        record, -1, rng=np.random.default_rng(rng_seed)
    )
    h = motion.motion_history(record)
    below = np.flatnonzero(h["mean_speed"] < SETTLED_SPEED)
    below = below[below > 0]
    pos = record.position[-1]
    return {
        "angle_of_repose_deg": fit.angle_deg,
        "angle_stderr_deg": fit.stderr_deg,
        "angle_bootstrap_stderr_deg": fit.bootstrap_stderr_deg,
        "angle_uncertainty_deg": max(fit.stderr_deg, fit.bootstrap_stderr_deg),
        "profile_bins_used": int(np.sum(fit.used)),
        "heap_height_m": float(np.nanmax(profile.height)),
        "runout_m": float(np.max(pos[:, 0])),
        "particles_below_floor": int(np.sum(pos[:, 1] < 0.0)),
        "final_mean_speed_m_per_s": float(h["mean_speed"][-1]),
        "first_time_below_1e-3_m_per_s": float(record.time[below[0]]) if len(below) else None,
    }


# -- Fig. 27 ----------------------------------------------------------------------------------


def tangent_distances(shape, size1, size2, cue_angle: float, theta: np.ndarray) -> np.ndarray:
    """Centre distance (m) at which the cue (rotation ``cue_angle``) in direction theta (k,)
    just touches the object at rotation 0 (GeoDEM bisection, bracket < 1e-9 relative)."""
    geo = GeometricResolver(shape)
    k = len(theta)
    r1, r2 = shape.bounding_radius * size1, shape.bounding_radius * size2
    lo, hi = np.zeros(k), np.full(k, (r1 + r2) * 1.001)
    s1, s2 = np.full(k, size1), np.full(k, size2)
    pose1 = np.zeros((k, 3))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        pose2 = np.column_stack([mid * np.cos(theta), mid * np.sin(theta), np.full(k, cue_angle)])
        touch = np.asarray(geo.particle_particle(s1, pose1, s2, pose2).touching, dtype=bool)
        lo = np.where(touch, mid, lo)
        hi = np.where(touch, hi, mid)
        if np.all(hi - lo < 1e-9 * hi):
            break
    return 0.5 * (lo + hi)


def tangent_scan(resolvers: dict, shape, n: int = SCAN_DIRECTIONS) -> dict[str, Any]:
    """Overlap (m) reported by each resolver along the exact tangency path (module doc)."""
    theta = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    s1, s2 = SCAN_SIZES
    dist = tangent_distances(shape, s1, s2, SCAN_CUE_ANGLE, theta)
    pose1 = np.zeros((n, 3))
    pose2 = np.column_stack(
        [dist * np.cos(theta), dist * np.sin(theta), np.full(n, SCAN_CUE_ANGLE)]
    )
    out: dict[str, Any] = {"theta": theta, "distance": dist, "pose2": pose2}
    for key, res in resolvers.items():
        b = res.particle_particle(np.full(n, s1), pose1, np.full(n, s2), pose2)
        touch = np.asarray(b.touching, dtype=bool)
        out[key] = np.where(touch, np.asarray(b.overlap), 0.0)
        out[f"{key}_touching_fraction"] = float(np.mean(touch))
    return out


def paper_nets(resolvers: dict, shape, model: str) -> dict[str, Any]:
    """{"net-paper": the paper-design nets} for Fig. 27 beside a NetDEM run of another
    model (the default ellipse-0.5 is not nets: models/README.md), when they load for
    ``shape``; else {}."""
    if "net" not in resolvers or model == common.PAPER_MODEL:
        return {}
    net, _ = common.load_network(shape, common.PAPER_MODEL)
    return {} if net is None else {"net-paper": net}


def scan_summary(scan: dict, resolvers: dict) -> dict[str, Any]:
    s = {"directions": len(scan["theta"]), "sizes_m": SCAN_SIZES, "cue_angle_rad": SCAN_CUE_ANGLE}
    for key in resolvers:
        ov = scan[key]
        s[common.label(key)] = {
            "max_overlap_m": float(np.max(ov)),
            "mean_overlap_m": float(np.mean(ov)),
            "max_overlap_over_size": float(np.max(ov) / SCAN_SIZES[0]),
            "touching_fraction": scan[f"{key}_touching_fraction"],
        }
    return s


def fig_tangent_scan(scan: dict, shape, resolvers: dict, folder: Path) -> Path:
    """(A) the tangency path of the cue around the object, (B) overlap along it (Fig. 27)."""
    from ..analysis.plotting import draw_particles, new_figure, save

    fig, ax0 = new_figure(10.0, 4.0)
    ax0.remove()
    ax1, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.6]})
    s1, s2 = SCAN_SIZES
    pick = np.linspace(0, len(scan["theta"]), 12, endpoint=False).astype(int)
    draw_particles(ax1, [shape], [0], [s1], [[0.0, 0.0]], [0.0], facecolor="tab:orange")
    draw_particles(
        ax1, [shape], np.zeros(len(pick), int), np.full(len(pick), s2), scan["pose2"][pick, :2],
        scan["pose2"][pick, 2], facecolor="none", edgecolor="0.4",
    )  # fmt: skip
    ax1.plot(scan["pose2"][:, 0], scan["pose2"][:, 1], "k:", lw=0.8)
    ax1.set_aspect("equal")
    ax1.tick_params(labelsize=6)
    ax1.autoscale_view()
    ax1.set_title("(A) cue tangent to the object, centre path dotted", fontsize=8)
    deg = np.degrees(scan["theta"])
    keys = dense.columns({k: None for k in resolvers})
    keys += [k for k in ("net-paper",) if k in resolvers]
    for key in keys:
        ax2.plot(deg, scan[key] / s1, label=common.label(key), **common.style(key))
    ax2.set_xlabel("direction of the cue centre (deg)")
    ax2.set_ylabel("reported overlap / size")
    ax2.set_title("(B) overlap reported at exact tangency (should be 0)", fontsize=8)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    return save(fig, folder / "fig27_tangent_scan.png")


def fig_profile(runs: dict, folder: Path) -> Path:
    """Final heaps with their free-surface profile and fitted slope line."""
    from ..analysis.plotting import new_figure, save

    keys = dense.columns(runs)
    fig, ax0 = new_figure(7.0, 2.6 * len(keys))
    ax0.remove()
    axes = fig.subplots(len(keys), 1, squeeze=False)[:, 0]
    for r, key in enumerate(keys):
        rec = runs[key].record
        fit, prof = repose_analysis.angle_of_repose_at(rec, -1, rng=np.random.default_rng(0))
        dense.draw_frame(axes[r], rec, -1, "")
        axes[r].plot(prof.x, prof.height, "k.", ms=2)
        xs = prof.x[fit.used]
        axes[r].plot(xs, fit.slope * xs + fit.intercept, "r-", lw=1.5)
        unc = max(fit.stderr_deg, fit.bootstrap_stderr_deg)
        axes[r].set_title(
            f"({chr(65 + r)}) {common.label(key)}: angle of repose {fit.angle_deg:.1f} "
            f"+- {unc:.1f} deg (fit to the 15-85 % height band)",
            fontsize=8,
        )
    fig.tight_layout()
    return save(fig, folder / "fig26b_repose_fit.png")


# -- run --------------------------------------------------------------------------------------


def run(
    resolver: str = "both",
    out: str | Path | None = None,
    quick: bool = False,
    progress: bool = False,
    model: str = common.DEFAULT_MODEL,
    packing_out: str | Path | None = None,
) -> dict[str, Any]:
    """Experiment 5 under ``out`` (default results/repose); returns the summary."""
    folder = common.output_dir("repose", out)
    pfolder = common.output_dir("packing", packing_out or folder.parent / "packing")
    pdeck = parse_deck(dense.packing_raw(quick))
    shape = pdeck.shapes[pdeck.blocks[0].shape].build()
    resolvers, notes = common.select_resolvers(resolver, shape, model)
    runs = {}
    summary: dict[str, Any] = {
        "experiment": "angle of repose (paper Section 5.5, Figs. 25-27)",
        "deck": str(common.deck_path(DECK)),
        "resolver": resolver,
        "quick": quick,
        "notes": notes,
        "angle_method": "highest boundary point per quarter-grain x bin, least-squares line "
        "over the 15-85 % height band; uncertainty max(block-corrected regression stderr, "
        "moving-block bootstrap stderr)",
        "runs": {},
        "outputs": [],
    }
    for key, res_obj in resolvers.items():
        state, reused = packing.ensure_packing(key, res_obj, quick, pfolder, model, progress)
        raw = repose_raw(state, quick, dense.width_scale(quick))
        deck = parse_deck(raw)
        sim, kw = common.build(deck, res_obj)
        res = common.timed_run(sim, kw["duration"], kw["record_every"], progress)
        runs[key] = res
        m = measure(res.record)
        m["packing_state"] = str(state)
        m["packing_state_reused"] = reused
        summary["runs"][common.label(key)] = {**m, **common.run_info(res)}
        summary["outputs"] += dense.write_run_outputs(folder, "repose", key, res.record, "repose")
        summary["duration_s"] = deck.run.duration
    dur = summary["duration_s"]
    scanned = {**resolvers, **paper_nets(resolvers, shape, model)}
    scan = tangent_scan(scanned, shape)
    summary["tangent_scan"] = scan_summary(scan, scanned)
    summary["figures"] = [
        dense.fig_motion(runs, folder, "fig25_mean_velocity", "angle of repose").name,
        dense.fig_snapshots(
            runs, folder, "fig26_snapshots", [0.0, dur / 10, dur / 3, dur], "angle of repose"
        ).name,
        fig_profile(runs, folder).name,
        fig_tangent_scan(scan, shape, scanned, folder).name,
    ]
    common.write_summary(folder, summary)
    return summary
