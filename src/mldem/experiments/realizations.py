"""``--realizations N``: the dense experiments on N placements (seeds) per resolver, as a
sweep (:func:`.sweep.run_tasks`), reported as mean +- standard deviation.

A realization is one resolver and one placement seed (``run.seed`` of the packing deck:
the deck's own seed, then the next N - 1): its packing (CVT positions and rotations
drawn from that seed), then the compression and/or the angle of repose from that
packing's final state, with the experiments' own decks, runners and measures
(:mod:`.dense`, :mod:`.packing`, :mod:`.compression`, :mod:`.repose`); no figures.
Outputs: ``<folder>/realizations/<run-id>/`` (state, records, result.json),
``<folder>/realizations/results.csv`` (one row per realization: metrics as
``<stage>.<metric>``) and ``<folder>/realizations/summary.json`` (mean, std, n per
experiment, resolver and metric).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..deck import parse_deck
from ..deck.state_file import save_state
from ..errors import InputError
from ..geometry import GeometricResolver
from . import common, compression, dense, irregular, packing, repose
from .sweep import Task, run_id, run_tasks

FOLDER = "realizations"
SUMMARY = "summary.json"
#: experiments that have a random placement, and the stages each runs
STAGES: dict[str, tuple[str, ...]] = {
    "packing": ("packing",),
    "compression": ("packing", "compression"),
    "repose": ("packing", "repose"),
    "irregular": ("irregular_packing", "irregular_compression"),
}
#: the experiment each stage's numbers belong to
STAGE_EXPERIMENT = {
    "packing": "packing",
    "compression": "compression",
    "repose": "repose",
    "irregular_packing": "irregular",
    "irregular_compression": "irregular",
}
#: the numbers kept of each stage (scalars of the experiments' measures, plus timing)
METRICS: dict[str, tuple[str, ...]] = {
    "packing": (
        "packing_fraction", "mean_coordination", "mean_coordination_expanded_1pct",
        "final_relative_kinetic_energy", "orientation_anisotropy", "wall_s",
    ),
    "compression": (
        "peak_axial_stress_Pa", "final_axial_stress_Pa", "final_lateral_stress_Pa",
        "lateral_over_axial_last_quarter", "max_normal_force_N_per_m", "wall_s",
    ),
    "repose": (
        "angle_of_repose_deg", "angle_uncertainty_deg", "heap_height_m", "runout_m", "wall_s",
    ),
}  # fmt: skip
METRICS["irregular_packing"] = METRICS["packing"]
METRICS["irregular_compression"] = METRICS["compression"]


def _chain(stages: tuple[str, ...]) -> dict[str, Any]:
    """Decks of a stage chain: the ellipse experiments' or the irregular grains'."""
    if stages[0] == "irregular_packing":
        return {"packing": irregular.PACKING_DECK, "compression": irregular.COMPRESSION_DECK,
                "quick_spec": irregular.QUICK}  # fmt: skip
    return {"packing": dense.PACKING_DECK, "compression": compression.DECK, "quick_spec": None}


def _keep(stage: str, measured: dict) -> dict[str, Any]:
    return {f"{stage}.{k}": measured.get(k) for k in METRICS[stage]}


def realization(payload: dict, folder: Path) -> dict[str, Any]:
    """One realization (on a worker): the packing of ``payload["seed"]`` on resolver
    ``payload["resolver"]`` ("geo" / "net"; GeoDEM built with ``payload["geo_options"]``
    where given, keyword arguments of GeometricResolver) and contact law
    ``payload["contact"]`` (absent: "depth"), then the later stages; their numbers."""
    with common.contact_law(payload.get("contact", "depth")):  # a worker has its own context
        return _realization(payload, folder)


def _realization(payload: dict, folder: Path) -> dict[str, Any]:
    stages, key, seed = tuple(payload["stages"]), payload["resolver"], int(payload["seed"])
    quick, model = bool(payload["quick"]), payload["model"]
    chain = _chain(stages)
    raw = dense.packing_raw(quick, chain["packing"], chain["quick_spec"])
    raw["run"]["seed"] = seed
    deck = parse_deck(raw)
    shape = deck.shapes[deck.blocks[0].shape].build()
    if key == "geo" and payload.get("geo_options"):  # e.g. {"tracking": False}
        res_obj = GeometricResolver(shape, **payload["geo_options"])
    else:
        res_obj = common.select_resolvers(key, shape, model)[0][key]
    sim, kw = common.build(deck, res_obj)
    res = common.timed_run(sim, kw["duration"], kw["record_every"])
    out = _keep(stages[0], {**packing.measure_packing(res.record, res_obj, deck.blocks[0].box),
                            **common.run_info(res)})  # fmt: skip
    state = folder / "state.npz"
    save_state(sim, state, {"signature": dense.signature(raw), "model": model, "resolver": key,
                            "time": sim.time, "seed": seed})  # fmt: skip
    width = dense.width_scale(quick, chain["packing"], chain["quick_spec"])
    for stage in stages[1:]:
        if stage.endswith("compression"):
            craw, _ = compression.compression_raw(
                chain["compression"], state, quick, width, [shape]
            )
            cdeck = parse_deck(craw)
            sim, kw = common.build(cdeck, res_obj)
            res = common.timed_run(sim, kw["duration"], kw["record_every"])
            m = compression.measure(res.record, compression.lid_index(craw), cdeck.contact.friction)
        else:
            rdeck = parse_deck(repose.repose_raw(state, quick, width))
            sim, kw = common.build(rdeck, res_obj)
            res = common.timed_run(sim, kw["duration"], kw["record_every"])
            m = repose.measure(res.record)
        out.update(_keep(stage, {**m, **common.run_info(res)}))
        from ..engine.recorders import write_hdf5

        write_hdf5(res.record, folder / f"record_{stage}.h5", attrs={"resolver": key})
    return out


def seeds_of(stages: tuple[str, ...], n: int) -> list[int]:
    """The deck's seed and the next ``n - 1``."""
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise InputError(f"--realizations must be >= 1, got {n!r}")
    chain = _chain(stages)
    base = dense.load_raw(chain["packing"])["run"].get("seed", 0)
    return list(range(base, base + n))


def resolver_keys(choice: str, stages: tuple[str, ...], model: str) -> tuple[list[str], list[str]]:
    """("geo" / "net" keys to run, notes): "both" drops NetDEM with a note if the model is
    not available; "net" then raises InputError."""
    chain = _chain(stages)
    deck = parse_deck(dense.packing_raw(True, chain["packing"], chain["quick_spec"]))
    shape = deck.shapes[deck.blocks[0].shape].build()
    resolvers, notes = common.select_resolvers(choice, shape, model)
    return list(resolvers), notes


def tasks(
    stages: tuple[str, ...], choice: str, n: int, quick: bool, model: str, out: Path
) -> tuple[list[Task], list[str]]:
    """The realization tasks (resolver x seed) of a stage chain, and notes."""
    keys, notes = resolver_keys(choice, stages, model)
    out_tasks = []
    for key in keys:
        for seed in seeds_of(stages, n):
            payload = {"stages": list(stages), "resolver": key, "seed": seed, "quick": quick,
                       "model": model if key == "net" else None}  # fmt: skip
            if common.contact_choice() != "depth":  # depth runs keep their run ids
                payload["contact"] = common.contact_choice()
            params = {"resolver": common.label(key), "seed": seed}
            out_tasks.append(Task(run_id(payload), params, realization, payload, str(out)))
    return out_tasks, notes


def stats(values: list[float]) -> dict[str, Any]:
    """mean, std (sample, n - 1; 0 for one value), min, max and n of the finite values."""
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    n = len(v)
    if not n:
        return {"n": 0, "mean": None, "std": None, "min": None, "max": None}
    mean = sum(v) / n
    std = math.sqrt(sum((x - mean) ** 2 for x in v) / (n - 1)) if n > 1 else 0.0
    return {"n": n, "mean": mean, "std": std, "min": min(v), "max": max(v)}


def summarize(rows: list[dict]) -> dict[str, dict[str, dict[str, Any]]]:
    """``{experiment: {resolver label: {metric: stats, "seeds": [...], "failed": k}}}``."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for label in dict.fromkeys(r["resolver"] for r in rows):
        mine = [r for r in rows if r["resolver"] == label]
        ok = [r for r in mine if r.get("status") == "ok"]
        stages = dict.fromkeys(k.split(".")[0] for r in ok for k in r if "." in k)
        for stage in stages:
            entry = out.setdefault(STAGE_EXPERIMENT[stage], {}).setdefault(label, {})
            prefix = "" if STAGE_EXPERIMENT[stage] == stage else stage.split("_", 1)[1] + "."
            for metric in METRICS[stage]:
                entry[prefix + metric] = stats([r.get(f"{stage}.{metric}") for r in ok])
            entry["seeds"] = [r["seed"] for r in ok]
            entry["failed"] = len(mine) - len(ok)
    return out


def run(
    experiments: list[str],
    folder: Path,
    choice: str,
    n: int,
    quick: bool,
    model: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Realizations of ``experiments`` (those of :data:`STAGES`) under
    ``folder/realizations``; the summary (also written to its summary.json)."""
    bad = [e for e in experiments if e not in STAGES]
    if bad:
        raise InputError(
            f"--realizations: {bad} have no random placement; choose from {list(STAGES)}"
        )
    ellipse = [s for e in experiments if e != "irregular" for s in STAGES[e]]
    chains = []
    if ellipse:
        chains.append((tuple(dict.fromkeys(ellipse)), model or common.DEFAULT_MODEL))
    if "irregular" in experiments:
        chains.append((STAGES["irregular"], model or irregular.DEFAULT_MODEL))
    out = common.output_dir(FOLDER, Path(folder) / FOLDER)
    all_tasks, notes = [], []
    for stages, m in chains:
        t, nt = tasks(stages, choice, n, quick, m, out)
        all_tasks += t
        notes += nt
    all_tasks.sort(key=lambda t: t.params["resolver"] != "NetDEM")  # the longer ones first
    result = run_tasks(all_tasks, out, workers, scheduler, progress, label="realizations")
    summary = {
        "realizations": n,
        "quick": quick,
        "contact_law": common.contact_choice(),
        "experiments": experiments,
        "notes": notes,
        "failed": result.failed,
        "errors": [r["error"] for r in result.rows if r.get("status") != "ok"],
        "by_experiment": summarize(result.rows),
        "seed_note": "placement seeds: the packing deck's run.seed and the next N - 1",
    }
    (out / SUMMARY).write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    return summary


def load(folder: Path) -> dict[str, Any] | None:
    """The realizations summary under ``folder`` (None if there is none)."""
    path = Path(folder) / FOLDER / SUMMARY
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def text(entry: dict[str, Any], metric: str, digits: int = 3) -> str:
    """ "mean +- std (n = k)" of one metric of a summary entry, or "-"."""
    s = entry.get(metric) or {}
    if not s.get("n"):
        return "-"
    return f"{s['mean']:.{digits}g} +- {s['std']:.2g} (n = {s['n']})"
