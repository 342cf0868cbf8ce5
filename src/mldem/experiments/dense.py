"""What the dense experiments (3-6: packing, compression, repose, irregular) share.

Deck variants built from the committed decks (--quick boxes, walls rescaled, a
saved packing state as the particles), reuse of saved packing states, the
per-run outputs (HDF5, VTK, GIF) and the snapshot and settling figures.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import coordination, motion
from ..deck.state_file import load_state
from ..errors import InputError
from . import common
from .animation import write_gif

#: the packing deck every dense experiment on ellipses starts from
PACKING_DECK = "packing"
#: its --quick variant: 100 ellipses in a 0.5 m x 1.2 m box (the paper's number density), 1.5 s
PACKING_QUICK: dict[str, float] = {"count": 100, "width": 0.5, "height": 1.2, "duration": 1.5}
#: records of the quick runs (s)
QUICK_RECORD_EVERY = 0.02
#: VTK files are written at this many instants of each run
VTK_INSTANTS = 3

# -- decks ------------------------------------------------------------------------------------


def load_raw(name: str) -> dict[str, Any]:
    """The committed deck ``examples/<name>.toml`` as a plain dict (for variants), on the
    contact law of ``--contact`` (:func:`.common.raw_deck`)."""
    return common.raw_deck(name)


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


def packing_raw(
    quick: bool, name: str = PACKING_DECK, quick_spec: dict | None = None
) -> dict[str, Any]:
    """Raw packing deck, or its --quick variant (smaller box, same number density)."""
    raw = load_raw(name)
    if not quick:
        return raw
    q = PACKING_QUICK if quick_spec is None else quick_spec
    block = raw["particles"][0]
    x0, y0, x1, y1 = block["box"]
    sx, sy = q["width"] / (x1 - x0), q["height"] / (y1 - y0)
    block["box"] = [x0 * sx, y0 * sy, x1 * sx, y1 * sy]
    block["count"] = int(q["count"])
    scale_walls(raw, sx, sy)
    raw["run"]["duration"] = float(q["duration"])
    raw["run"]["record_every"] = QUICK_RECORD_EVERY
    return raw


def width_scale(quick: bool, name: str = PACKING_DECK, quick_spec: dict | None = None) -> float:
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


# -- saved states and run outputs -------------------------------------------------------------


def state_path(folder: Path, key: str) -> Path:
    """Where the final state of resolver ``key`` is saved in ``folder``."""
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


def write_run_outputs(folder: Path, stem: str, key: str, record, title: str) -> list[str]:
    """record_<key>.h5, vtk_<key>/ (VTK_INSTANTS instants) and <stem>_<key>.gif; names."""
    from ..engine.recorders import write_hdf5, write_vtk

    write_hdf5(record, folder / f"record_{key}.h5", attrs={"experiment": stem, "resolver": key})
    frames = np.unique(np.linspace(0, len(record.time) - 1, VTK_INSTANTS).round().astype(int))
    write_vtk(record, folder / f"vtk_{key}", frames=frames)
    write_gif(record, folder / f"{stem}_{key}.gif", title=f"{title} ({common.label(key)})")
    return [f"record_{key}.h5", f"vtk_{key}/", f"{stem}_{key}.gif"]


# -- figures ----------------------------------------------------------------------------------


def columns(runs: dict) -> list[str]:
    """Resolver keys of ``runs`` in figure-column order (NetDEM first, as in the paper)."""
    return [k for k in ("net", "geo") if k in runs]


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


def fig_snapshots(runs: dict, folder: Path, stem: str, times: list[float], title: str) -> Path:
    """Snapshots at ``times`` (s), one row per resolver (Figs. 17, 26)."""
    from ..analysis.plotting import new_figure, save

    keys = columns(runs)
    fig, ax0 = new_figure(2.2 * len(times), 3.2 * len(keys))
    ax0.remove()
    axes = np.atleast_2d(fig.subplots(len(keys), len(times), squeeze=False))
    for r, key in enumerate(keys):
        rec = runs[key].record
        for c, t in enumerate(times):
            k = int(np.argmin(np.abs(rec.time - t)))
            draw_frame(
                axes[r, c], rec, k, f"({chr(65 + r)}) {common.label(key)}, t = {rec.time[k]:.2f} s"
            )
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return save(fig, folder / f"{stem}.png")


def fig_motion(runs: dict, folder: Path, stem: str, title: str) -> Path:
    """Mean speed and kinetic / contact-potential energy vs time (Figs. 20, 25)."""
    from ..analysis.plotting import new_figure, save

    fig, ax0 = new_figure(9.0, 3.2)
    ax0.remove()
    ax1, ax2, ax3 = fig.subplots(1, 3)
    for key in columns(runs):
        rec = runs[key].record
        h = motion.motion_history(rec)
        st = common.style(key)
        lab = common.label(key)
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
