"""Real grains: packing and angle of repose of grains segmented from a photograph.

Not one of the paper's experiments: its method is meant for "any arbitrarily
irregular-shaped particles", and this one uses many different real outlines in one
bed. The shapes come from scikit-image's gravel photograph
(``skimage.data.gravel()``) by :func:`mldem.shapes.from_image.grains_from_image`
with :data:`IMAGE_OPTIONS` (``mldem shapes from-image skimage:gravel --threshold
local --pixel-size 1e-3``), written to ``<out>/shapes/`` (reused when it already
holds a from-image run with these options). The run is ``examples/gravel.toml``:
a library of 30 of those shapes (Fourier grains and polygons), 150 particles
falling into a 0.25 m box and settling (packing) until the right wall is removed
at :data:`REMOVE_AT` s; the bed then slumps into a heap (repose). Every pair type
(Fourier-Fourier, Fourier-polygon, polygon-polygon, particle-wall) is exact
geometry (GeoDEM); NetDEM (``--resolver net`` / ``both``) is a library model of the
deck's 30 shapes (``ml/library.py``, as ``mldem train --shapes`` builds it: support
tables for the Fourier grains, exact geometry for polygon pairs), built into
``<out>/library/`` or given with ``--model``.

Measured: at the wall's removal, the bulk packing fraction, mean coordination and
bed height; at the end, the angle of repose (:func:`mldem.analysis.repose`, as in
experiment 5), the angle of the slumped flank (:func:`flank_fit`) and the runout;
contacts by pair type over the run. ``--quick``:
:data:`QUICK` (40 grains of 20 shapes in a 0.12 m box, wall removed at 1 s, 2 s).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import coordination, motion
from ..analysis import packing as packing_analysis
from ..analysis import repose as repose_analysis
from ..deck import parse_deck
from ..deck.build import deck_shapes
from ..errors import InputError
from . import common, dense

DECK = "gravel"
#: from-image options of the shape library (the README's command)
IMAGE_OPTIONS: dict[str, Any] = {"threshold": "local", "pixel_size": 1e-3}
#: time (s) at which the right wall is removed (the deck's motion event)
REMOVE_AT = 1.5
#: --quick: grains, shapes, box width / height (m), removal time and duration (s)
QUICK: dict[str, float] = {
    "count": 40, "pick": 20, "width": 0.12, "height": 0.8, "remove_at": 1.0, "duration": 2.0,
}  # fmt: skip


# -- shapes -----------------------------------------------------------------------------------


def ensure_shapes(folder: Path) -> tuple[Path, bool]:
    """The shape library made from the gravel photograph in ``folder`` (made unless
    ``folder/summary.json`` records a from-image run with :data:`IMAGE_OPTIONS`);
    (folder, reused)."""
    from ..shapes.from_image import ImageOptions, grains_from_image, write_grains

    summary = folder / "summary.json"
    if summary.is_file():
        try:
            done = json.loads(summary.read_text())
            opts = done.get("options", {})
            if done.get("source") == "skimage:gravel" and all(
                opts.get(k) == v for k, v in IMAGE_OPTIONS.items()
            ):
                return folder, True
        except (OSError, ValueError):
            pass
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    gs = grains_from_image("skimage:gravel", ImageOptions(**IMAGE_OPTIONS))
    write_grains(gs, folder)
    return folder, False


# -- deck -------------------------------------------------------------------------------------


def gravel_raw(shapes: Path, quick: bool) -> dict[str, Any]:
    """The committed deck with the library at ``shapes`` (and the quick sizes)."""
    raw = dense.load_raw(DECK)
    raw["shapes"]["gravel"]["dir"] = str(Path(shapes).resolve())
    if quick:
        q = QUICK
        raw["shapes"]["gravel"]["pick"] = int(q["pick"])
        block = raw["particles"][0]
        block["count"] = int(q["count"])
        block["box"] = [0.0, 0.0, q["width"], q["height"]]
        raw["run"]["duration"] = q["duration"]
        raw["run"]["record_every"] = dense.QUICK_RECORD_EVERY
        right = raw["walls"][2]
        right["p0"], right["p1"] = [q["width"], 0.0], [q["width"], q["height"] + 0.1]
        right["motion"] = [{"at": q["remove_at"], "remove": True}]
        raw["walls"][1]["p1"] = [0.0, q["height"] + 0.1]
    return raw


def removal_time(raw: dict[str, Any]) -> float:
    return float(raw["walls"][2]["motion"][0]["at"])


# -- measures ---------------------------------------------------------------------------------


def pair_types(record, kinds: list[str]) -> dict[str, int]:
    """Contacts of every recorded frame by pair type ("fourier-polygon", "polygon-wall",
    ...); ``kinds`` the family of each shape id."""
    out: dict[str, int] = {}
    sid = np.asarray(record.shape_id)
    for snap in record.contacts:
        if not len(snap):
            continue
        i, j = snap.pairs[:, 0], snap.pairs[:, 1]
        for a, b in zip(i, j, strict=True):
            ka = kinds[sid[a]]
            kb = "wall" if b < 0 else kinds[sid[b]]
            key = "-".join(sorted((ka, kb))) if kb != "wall" else f"{ka}-wall"
            out[key] = out.get(key, 0) + 1
    return dict(sorted(out.items()))


def bed_measures(record, index: int, width: float) -> dict[str, Any]:
    """Packing of frame ``index`` (the bed before the wall goes): bed height (highest
    centroid, m), packing fraction of the bulk (one largest grain in from the walls,
    between 20 % and 80 % of the bed height), mean coordination."""
    pos = record.position[index]
    top = float(np.max(pos[:, 1]))
    d = float(np.max(record.size))
    region = (d, 0.2 * top, width - d, 0.8 * top)
    phi = packing_analysis.packing_fraction_at(record, index, region)
    z = coordination.coordination_numbers(record.contacts[index].pairs, len(record.size))
    return {
        "time_s": float(record.time[index]),
        "bed_height_m": top,
        "packing_fraction": float(phi),
        "packing_region_m": list(region),
        "mean_coordination": float(coordination.mean_coordination(z)),
        "mean_coordination_no_rattlers": float(coordination.mean_coordination(z, True)),
        "mean_speed_m_per_s": float(motion.motion_history(record)["mean_speed"][index]),
    }


def flank_fit(profile):
    """Line fit to the slumped flank: the profile bins right of the last one at >= 85 %
    of the heap's height (where the bed did not slump, its flat top, is left out)."""
    h = profile.height
    top = np.flatnonzero(np.isfinite(h) & (h >= 0.85 * np.nanmax(h)))[-1]
    fit = repose_analysis.fit_angle_of_repose(
        profile, x_range=(float(profile.x[top]), np.inf), rng=np.random.default_rng(0)
    )
    return fit, float(profile.x[top])


def heap_measures(record) -> dict[str, Any]:
    """The heap of the last frame: the angle of repose as experiment 5 measures it
    (15-85 % height band of the whole profile) and the angle of the slumped flank
    (:func:`flank_fit`; the bed slumps only near the removed wall, so its flat top
    enters the band and the whole-profile angle is low), heap height, runout."""
    fit, profile = repose_analysis.angle_of_repose_at(record, -1, rng=np.random.default_rng(0))
    flank, x0 = flank_fit(profile)
    pos = record.position[-1]
    return {
        "angle_of_repose_deg": fit.angle_deg,
        "angle_uncertainty_deg": max(fit.stderr_deg, fit.bootstrap_stderr_deg),
        "profile_bins_used": int(np.sum(fit.used)),
        "flank_angle_deg": flank.angle_deg,
        "flank_angle_uncertainty_deg": max(flank.stderr_deg, flank.bootstrap_stderr_deg),
        "flank_from_x_m": x0,
        "flank_bins_used": int(np.sum(flank.used)),
        "heap_height_m": float(np.nanmax(profile.height)),
        "runout_m": float(np.max(pos[:, 0])),
        "final_mean_speed_m_per_s": float(motion.motion_history(record)["mean_speed"][-1]),
        "particles_below_floor": int(np.sum(pos[:, 1] < 0.0)),
    }


# -- figures ----------------------------------------------------------------------------------


def fig_sizes(shapes_dir: Path, record, folder: Path, pixel_size: float) -> Path:
    """Equivalent diameters: every grain of the photograph (mm) against the bed's."""
    import csv

    from ..analysis.plotting import new_figure, save

    with open(shapes_dir / "grains.csv") as f:
        d_img = np.array([float(r["equivalent_diameter_px"]) for r in csv.DictReader(f)])
    fig, ax = new_figure(5.0, 3.2)
    bins = np.linspace(0, max(d_img.max() * pixel_size, record.size.max()) * 1e3, 30)
    ax.hist(d_img * pixel_size * 1e3, bins=bins, density=True, alpha=0.6, label="photograph")
    ax.hist(record.size * 1e3, bins=bins, density=True, alpha=0.6, label="bed (deck sizes)")
    ax.set_xlabel("equivalent diameter (mm)")
    ax.set_ylabel("density")
    ax.legend(fontsize=7)
    ax.set_title(f"gravel grains, {len(d_img)} in the photograph", fontsize=8)
    fig.tight_layout()
    return save(fig, folder / "gravel_sizes.png")


def fig_heap(record, folder: Path) -> Path:
    """Final heap with its free-surface profile, the whole-profile fit (red) and the
    flank fit (blue)."""
    from ..analysis.plotting import new_figure, save

    fit, prof = repose_analysis.angle_of_repose_at(record, -1, rng=np.random.default_rng(0))
    flank, _ = flank_fit(prof)
    fig, ax = new_figure(8.0, 3.0)
    dense.draw_frame(ax, record, -1, "")
    ax.plot(prof.x, prof.height, "k.", ms=2)
    for f, colour in ((fit, "r-"), (flank, "b-")):
        xs = prof.x[f.used]
        ax.plot(xs, f.slope * xs + f.intercept, colour, lw=1.5)
    unc = max(fit.stderr_deg, fit.bootstrap_stderr_deg)
    func = max(flank.stderr_deg, flank.bootstrap_stderr_deg)
    ax.set_xlim(-0.02, float(np.max(record.position[-1][:, 0])) + 0.1)
    ax.set_ylim(-0.01, 1.6 * float(np.nanmax(prof.height)))
    ax.set_title(
        f"gravel heap: 15-85 % band {fit.angle_deg:.1f} +- {unc:.1f} deg (red), slumped "
        f"flank {flank.angle_deg:.1f} +- {func:.1f} deg (blue)",
        fontsize=8,
    )
    fig.tight_layout()
    return save(fig, folder / "gravel_repose_fit.png")


# -- run --------------------------------------------------------------------------------------


def library_for(shapes: list, folder: Path, model: str | None):
    """The NetDEM library resolver of the deck's ``shapes``: the library model ``model``
    when given (not empty), else one built into ``folder`` (``mldem train --shapes``'s
    tables; reused when it holds exactly these shapes)."""
    from ..ml.library import LibraryResolver, build_library

    if model:
        lib = LibraryResolver.load(model)
        for shape in shapes:
            lib.model.template(shape)
        return lib
    hashes = sorted(s.shape_hash() for s in shapes)
    manifest = folder / "manifest.json"
    if manifest.is_file():
        try:
            held = sorted(e["shape_hash"] for e in json.loads(manifest.read_text())["shapes"])
            if held == hashes:
                return LibraryResolver.load(folder)
        except (OSError, ValueError, KeyError, TypeError, InputError):
            pass
    entries = [(s.shape_hash(), s) for s in shapes]
    command = "mldem experiment gravel (the deck's shapes; as mldem train --shapes)"
    return LibraryResolver.load(build_library(entries, folder, "gravel-library", command))


def run(
    resolver: str = "geo",
    out: str | Path | None = None,
    quick: bool = False,
    progress: bool = False,
    model: str | None = None,
) -> dict[str, Any]:
    """The gravel experiment under ``out`` (default results/gravel); returns the summary.
    ``model``: a library model for NetDEM (default: built from the deck's shapes)."""
    if resolver not in common.RESOLVER_CHOICES:
        raise InputError(
            f"resolver: expected one of {list(common.RESOLVER_CHOICES)}, got {resolver!r}"
        )
    keys = {"geo": ["geo"], "net": ["net"], "both": ["geo", "net"]}[resolver]
    notes = []
    if "net" in keys and common.contact_choice() == "area":
        if resolver == "net":
            raise InputError(common.area_without_netdem())
        keys, notes = ["geo"], [common.AREA_NETDEM_NOTE]
    folder = common.output_dir("gravel", out)
    shapes_dir, reused = ensure_shapes(folder / "shapes")
    raw = gravel_raw(shapes_dir, quick)
    deck = parse_deck(raw)
    t_remove = removal_time(raw)
    width = float(raw["particles"][0]["box"][2])
    runs, measures, outputs = {}, {}, []
    for key in keys:
        net = None
        if key == "net":
            net = library_for(deck_shapes(deck), folder / "library", model)
        sim, kw = common.build(deck, net)
        kinds = [s.family for s in sim.shapes]
        res = common.timed_run(sim, kw["duration"], kw["record_every"], progress)
        rec = res.record
        k_remove = int(np.searchsorted(rec.time, t_remove - 0.5 * deck.run.dt)) - 1
        measures[common.label(key)] = {
            "packing": bed_measures(rec, k_remove, width),
            **heap_measures(rec),
            "contacts_by_pair_type": pair_types(rec, kinds),
            **common.run_info(res),
        }
        runs[key] = res
        outputs += dense.write_run_outputs(folder, "gravel", key, rec, "gravel")
    rec = runs[keys[0]].record
    summary: dict[str, Any] = {
        "experiment": "real grains: packing and angle of repose of gravel grains segmented "
        "from a photograph (not in the paper)",
        "deck": str(common.deck_path(DECK)),
        "resolver": resolver,
        "quick": quick,
        "notes": notes,
        "shapes_folder": str(shapes_dir),
        "shapes_reused": reused,
        "image_options": IMAGE_OPTIONS,
        "particles": int(len(rec.size)),
        "distinct_shapes": len(sim.shapes),
        "shapes_by_kind": {k: kinds.count(k) for k in sorted(set(kinds))},
        "particles_by_kind": {
            k: int(sum(np.sum(rec.shape_id == i) for i, s in enumerate(kinds) if s == k))
            for k in sorted(set(kinds))
        },
        "wall_removed_at_s": t_remove,
        "duration_s": deck.run.duration,
        "runs": measures,
        "outputs": outputs,
    }
    if "net" in runs:
        summary["netdem_model"] = runs["net"].netdem
    dur = deck.run.duration
    summary["figures"] = [
        "shapes/outlines.png",
        fig_sizes(shapes_dir, rec, folder, IMAGE_OPTIONS["pixel_size"]).name,
        dense.fig_snapshots(
            runs, folder, "gravel_snapshots", [0.0, t_remove / 2, t_remove, dur], "gravel"
        ).name,
        dense.fig_motion(runs, folder, "gravel_motion", "gravel").name,
        fig_heap(rec, folder).name,
    ]
    common.write_summary(folder, summary)
    return summary
