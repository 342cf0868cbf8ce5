"""Experiment 2 (paper Section 5.2, Figs. 15-16): an ellipse bouncing down a slope of
three segments, without (case 1) and with (case 2) friction and damping.

Runs are built from ``examples/rockfall.toml`` (case 1). Case 2 is that deck
with the two changes of :data:`CASES` (friction 0.2; damping 0.2 read as PFC
local damping, **ours**, see PAPER_NOTES.md: it acts on every unbalanced force,
gravity in free flight included). The deck format has no notion of variants, so
they live here. Collisions are counted as onsets of wall contact in the records
(the deck records every 0.5 ms, a contact lasts about pi sqrt(m / kn) = 3 ms).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..deck import LocalDampingSpec
from ..errors import InputError
from . import common

DECK = "rockfall"
#: simulated time of --quick runs (s): the first three collisions
QUICK_DURATION = 0.6
#: the paper's two cases as changes to the deck: contact friction, PFC local damping alpha
CASES: dict[str, dict[str, float]] = {
    "case1": {"friction": 0.0, "local_damping": 0.0},
    "case2": {"friction": 0.2, "local_damping": 0.2},
}


def case_deck(deck, case: str):
    """The deck of ``case`` ("case1" / "case2"): friction and local damping from CASES."""
    if case not in CASES:
        raise InputError(f"case: expected one of {sorted(CASES)}, got {case!r}")
    c = CASES[case]
    damping = deck.damping
    if c["local_damping"] > 0.0:
        damping = LocalDampingSpec(type="local", alpha=c["local_damping"])
    elif isinstance(damping, LocalDampingSpec):
        raise InputError("damping: the rockfall deck is case 1 and must have no damping")
    return deck.model_copy(
        update={
            "contact": deck.contact.model_copy(update={"friction": c["friction"]}),
            "damping": damping,
        }
    )


def collisions(record, particle: int = 0) -> dict[str, Any]:
    """Collisions of ``particle`` with the walls: record indices, times (s), wall ids."""
    flags = common.contact_flags(record, particle, "wall")
    idx = common.onsets(flags)
    walls = []
    for k in idx:
        snap = record.contacts[k]
        mine = (snap.pairs[:, 0] == particle) & (snap.pairs[:, 1] < 0)
        walls.append(int(-1 - snap.pairs[mine, 1][0]))
    return {"index": idx, "time": record.time[idx], "wall": walls}


def energy_terms(record) -> dict[str, np.ndarray]:
    """Figs. 15-16 energies (J/m), [T]: kinetic, rotational, potential (m g y, y = 0 at
    the datum of the deck), strain, dissipated (friction + damping), and their total."""
    e = record.energy
    terms = {
        "kinetic": e["kinetic"],
        "rotational": e["rotational"],
        "potential": e["gravitational"],
        "strain": e["strain"],
        "dissipated": e["friction_dissipated"] + e["damping_dissipated"],
    }
    terms["total"] = sum(terms.values())
    return terms


def _measure(res: common.RunResult) -> dict[str, Any]:
    rec = res.record
    col = collisions(rec)
    terms = energy_terms(rec)
    mech = rec.total_energy()
    e0 = float(mech[0])
    return {
        "bounces": len(col["time"]),
        "collision_times_s": np.round(col["time"], 4),
        "collision_walls": col["wall"],
        "initial_energy_J_per_m": e0,
        "mechanical_energy_drift_percent": float(100.0 * np.abs(mech - e0).max() / e0),
        "energy_balance_drift_percent": float(
            100.0 * np.abs(terms["total"] - terms["total"][0]).max() / e0
        ),
        "dissipated_J_per_m": float(terms["dissipated"][-1]),
        "final_position_m": rec.position[-1, 0],
        "final_angle_rad": float(rec.angle[-1, 0]),
        "max_speed_m_per_s": float(np.hypot(*rec.velocity[:, 0].T).max()),
        **common.run_info(res),
    }


# -- figures ----------------------------------------------------------------------------------


def _walls(deck) -> np.ndarray:
    return np.array([[w.p0, w.p1] for w in deck.walls], dtype=float)


def _draw_scene(ax, deck, runs) -> None:
    """Walls, centroid paths and the particle at each collision (Fig. 15-16 left)."""
    from ..analysis.plotting import draw_particles, draw_walls

    draw_walls(ax, _walls(deck))
    faces = {"geo": "0.8", "net": "none"}
    edges = {"geo": "k", "net": "tab:red"}
    for key, res in runs.items():
        rec = res.record
        st = common.style(key)
        ax.plot(*rec.position[:, 0].T, label=f"{common.label(key)} centroid", **st)
        frames = np.concatenate([[0], collisions(rec)["index"]]).astype(int)
        n = len(frames)
        draw_particles(
            ax,
            rec.shapes,
            np.zeros(n, int),
            np.full(n, rec.size[0]),
            rec.position[frames, 0],
            rec.angle[frames, 0],
            facecolor=faces[key],
            edgecolor=edges[key],
            linewidth=0.6,
        )
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="upper right")


def _case_figure(case: str, deck, runs, folder: Path) -> Path:
    from ..analysis.plotting import new_figure, save

    fig, ax0 = new_figure(13.0, 4.2)
    ax0.remove()
    ax, axe = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.7, 1.0]})
    _draw_scene(ax, deck, runs)
    c = CASES[case]
    ax.set_title(
        f"(A) trajectory, {case}: friction {c['friction']:g}, local damping "
        f"{c['local_damping']:g}; particle at each collision"
    )
    colors = {
        "kinetic": "tab:orange",
        "rotational": "tab:purple",
        "potential": "tab:green",
        "strain": "tab:brown",
        "dissipated": "tab:gray",
        "total": "k",
    }
    for key, res in runs.items():
        ls = common.STYLE[key]["linestyle"]
        for name, val in energy_terms(res.record).items():
            label = name if key == "geo" or len(runs) == 1 else None
            if key == "net":
                label = f"{name} (NetDEM)" if "geo" not in runs else None
            axe.plot(res.record.time, val, color=colors[name], linestyle=ls, lw=1.2, label=label)
    if len(runs) > 1:
        axe.plot([], [], "k-", label="GeoDEM")
        axe.plot([], [], "k--", label="NetDEM")
    axe.set_xlabel("time (s)")
    axe.set_ylabel("energy (J per m)")
    axe.set_title("(B) energy")
    axe.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return save(fig, folder / f"rockfall_{case}.png")


def _setup_figure(deck, folder: Path) -> Path:
    """Our slope, with segment angles and end points, and the release pose."""
    from ..analysis.plotting import draw_particles, draw_walls, new_figure, save

    fig, ax = new_figure(8.0, 3.4)
    segs = _walls(deck)
    draw_walls(ax, segs)
    for k, (p, q) in enumerate(segs):
        angle = math.degrees(math.atan2(p[1] - q[1], q[0] - p[0]))
        mid = 0.5 * (p + q)
        ax.annotate(
            f"wall {k}: {angle:.0f} deg, {np.hypot(*(q - p)):.2f} m",
            mid,
            xytext=(4, 8),
            textcoords="offset points",
            fontsize=8,
        )
    for pt in np.unique(segs.reshape(-1, 2), axis=0):
        ax.plot(*pt, "k.", ms=4)
        ax.annotate(
            f"({pt[0]:g}, {pt[1]:g})", pt, xytext=(2, -11), textcoords="offset points", fontsize=6
        )
    from ..deck import place_particles

    name, p = place_particles(deck)[0]
    shape = deck.shapes[name].build()
    draw_particles(ax, [shape], np.zeros(len(p.sizes), int), p.sizes, p.positions, p.angles)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("rockfall setup (ours): release at rest, three segment walls")
    return save(fig, folder / "rockfall_setup.png")


# -- run --------------------------------------------------------------------------------------


def run(
    resolver: str = "geo",
    out: str | Path | None = None,
    quick: bool = False,
    progress: bool = False,
    model: str = common.DEFAULT_MODEL,
) -> dict[str, Any]:
    """Experiment 2, cases 1 and 2: figures and summary.json under ``out`` (default
    results/rockfall); returns the summary."""
    deck = common.load_experiment_deck(DECK)
    folder = common.output_dir("rockfall", out)
    shape = deck.shapes[deck.blocks[0].shape].build()
    resolvers, notes = common.select_resolvers(resolver, shape, model)
    duration = QUICK_DURATION if quick else deck.run.duration
    summary: dict[str, Any] = {
        "experiment": "rockfall (paper Section 5.2, Figs. 15-16)",
        "deck": str(common.deck_path(DECK)),
        "resolver": resolver,
        "quick": quick,
        "duration_s": duration,
        "notes": notes,
        "damping_model": "PFC local damping (LocalDamping), applied to all unbalanced forces",
        "figures": [_setup_figure(deck, folder).name],
    }
    for case in CASES:
        cdeck = case_deck(deck, case)
        runs = {}
        for key, res_obj in resolvers.items():
            sim, kw = common.build(cdeck, res_obj)
            runs[key] = common.timed_run(sim, duration, kw["record_every"], progress)
        summary["figures"].append(_case_figure(case, cdeck, runs, folder).name)
        summary[case] = {
            **CASES[case],
            "runs": {common.label(k): _measure(r) for k, r in runs.items()},
        }
    common.write_summary(folder, summary)
    return summary
