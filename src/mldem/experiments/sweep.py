"""``mldem sweep DECK --set KEY=V1,V2 [--seeds 1-8] [--workers N | --scheduler ADDR] --out DIR``:
parameter sweeps and ensembles of deck runs on Dask.

A variant is the deck's TOML dict with dotted keys set (``contact.friction``,
``shapes.ell.aspect``, ``particles.0.count``, ``resolver.model``, ``run.seed``),
validated by the deck schema (:func:`mldem.deck.parse_deck`) before anything runs.
Its run id is a hash of the variant. Each run is ``mldem run`` itself (a child
process, one numba thread) into ``DIR/<run-id>/``; ``DIR/results.csv`` (and
``results.parquet`` when pyarrow is importable) holds one row per run, rewritten as
runs finish, rows in variant order.

The generic part (:func:`run_tasks`) also runs the experiments' realizations: a task
writes into a fresh folder under ``DIR/.work/`` that is renamed to ``DIR/<run-id>/``
when it ends, with ``result.json`` (its row) in it; a run whose ``result.json`` says
"ok" is skipped when the command is run again, a failed one is run again. A task
whose worker dies is resubmitted by the scheduler; a copy that finishes second
finds the folder taken and returns the first one's row.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
import time
import tomllib
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..cluster import WORKER_ENV, map_tasks, open_client
from ..deck import parse_deck
from ..errors import InputError
from ..jsonenc import to_json
from ..outputs import output_folder
from ..progress import TaskProgress

RESULT_NAME = "result.json"
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
WORK_DIR = ".work"
#: the leading columns of every results row, in order
LEAD_COLUMNS = ("run_id", "status", "error", "wall_s")
#: ``resolver.model`` value that means GeoDEM (exact geometry)
GEO = "geo"

# -- --set and --seeds -------------------------------------------------------------------------


def split_values(text: str) -> list[str]:
    """``"a,[1, 2],b"`` -> ``["a", "[1, 2]", "b"]``: commas outside brackets and quotes."""
    out, depth, quote, cur = [], 0, "", ""
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
            continue
        cur += ch
    out.append(cur.strip())
    return out


def parse_value(text: str) -> Any:
    """A --set value: a TOML value (``0.3``, ``true``, ``[1, 2]``, ``"x"``), else the text
    as a string (``ellipse-0.5``)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_sets(sets: Sequence[str]) -> list[tuple[str, list]]:
    """``["contact.friction=0.1,0.3"]`` -> ``[("contact.friction", [0.1, 0.3])]``;
    InputError naming the option for a malformed or repeated one."""
    out: list[tuple[str, list]] = []
    for item in sets:
        key, eq, values = item.partition("=")
        key = key.strip()
        if not eq or not key or not values.strip():
            raise InputError(
                f"--set {item!r}: expected KEY=V1,V2,... (e.g. contact.friction=0.1,0.3)"
            )
        if any(key == k for k, _ in out):
            raise InputError(f"--set {key}: given twice; list all its values in one --set")
        parts = split_values(values)
        if any(not p for p in parts):
            raise InputError(f"--set {item!r}: empty value in the list")
        out.append((key, [parse_value(p) for p in parts]))
    return out


def parse_seeds(text: str) -> list[int]:
    """``"1,2,3"``, ``"1-8"`` or a mix (``"1-3,7"``) -> the seeds, each once, in order."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part[1:]:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi < lo:
                    raise ValueError
                seeds += range(lo, hi + 1)
            else:
                seeds.append(int(part))
        except ValueError:
            raise InputError(
                f"--seeds {text!r}: expected seeds like 1,2,3 or 1-8 (integers >= 0), got {part!r}"
            ) from None
    if any(s < 0 for s in seeds):
        raise InputError(f"--seeds {text!r}: seeds must be >= 0")
    return list(dict.fromkeys(seeds))


def set_key(raw: dict, key: str, value: Any) -> None:
    """Set the dotted ``key`` of a raw deck in place (``particles.0.count``: list index 0).

    ``resolver.model = "geo"`` makes the deck GeoDEM; another model makes it NetDEM
    with that model. The tables on the way must exist; the leaf is checked by the schema.
    """
    parts = key.split(".")
    if any(not p for p in parts):
        raise InputError(f"--set {key}: not a dotted deck key (e.g. contact.friction)")
    if parts == ["resolver", "model"]:
        table = raw.setdefault("resolver", {})
        if value == GEO:
            table.pop("model", None)
            table.pop("strict", None)
            table["type"] = "geo"
        else:
            table["type"] = "net"
            table["model"] = value
        return
    node: Any = raw
    for depth, part in enumerate(parts[:-1]):
        where = ".".join(parts[: depth + 1])
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise InputError(
                    f"--set {key}: {where!r}: expected an index 0..{len(node) - 1} of the list"
                )
            node = node[int(part)]
        elif isinstance(node, dict):
            if part not in node:
                if parts[0] in ("run", "contact", "damping", "resolver", "output") and depth == 0:
                    node[part] = {}  # a table the schema defaults
                else:
                    have = sorted(k for k in node) if node is not raw else sorted(raw)
                    raise InputError(f"--set {key}: the deck has no {where!r} (there: {have})")
            node = node[part]
        else:
            raise InputError(f"--set {key}: {where!r} is a value, not a table")
    leaf = parts[-1]
    if isinstance(node, list):
        if not leaf.isdigit() or int(leaf) >= len(node):
            raise InputError(f"--set {key}: expected an index 0..{len(node) - 1} of the list")
        node[int(leaf)] = value
    elif isinstance(node, dict):
        node[leaf] = value
    else:
        raise InputError(f"--set {key}: the parent is a value, not a table")


# -- variants ----------------------------------------------------------------------------------


def run_id(raw: dict) -> str:
    """12 hex digits of the SHA-256 of the variant's canonical JSON."""
    text = json.dumps(raw, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


@dataclass(frozen=True)
class Variant:
    """One run of a sweep: its id, the swept values (column -> value) and its raw deck."""

    run_id: str
    params: dict[str, Any]
    raw: dict = field(repr=False)


def variants(
    raw: dict, sets: list[tuple[str, list]], seeds: Sequence[int] | None, base: Path | None
) -> list[Variant]:
    """The Cartesian product of the --set values (seeds innermost), each validated by the
    deck schema; InputError "--set KEY=V: <the schema's message>" for the first bad one."""
    if seeds is not None and any(k == "run.seed" for k, _ in sets):
        raise InputError("--seeds and --set run.seed exclude each other: give one")
    axes = list(sets) + ([("run.seed", list(seeds))] if seeds is not None else [])
    out: list[Variant] = []
    checked: dict[str, Any] = {}
    for combo in itertools.product(*(values for _, values in axes)):
        v = json.loads(json.dumps(raw))  # a deep copy of plain TOML data
        params = {}
        for (key, _), value in zip(axes, combo, strict=True):
            set_key(v, key, value)
            params[key] = value
        where = ", ".join(f"{k}={_text(x)}" for k, x in params.items())
        try:
            deck = parse_deck(v, base=base)
        except InputError as exc:
            raise InputError(f"--set {where}: {exc}") from None
        _check_resolver(deck, where, checked)
        params.setdefault("run.seed", deck.run.seed)
        out.append(Variant(run_id(v), params, v))
    ids = [x.run_id for x in out]
    if len(set(ids)) != len(ids):
        raise InputError("--set: two variants are the same deck (a value given twice?)")
    return out


def _check_resolver(deck, where: str, checked: dict) -> None:
    """Load each NetDEM model of the sweep once (a bad name fails before anything runs)."""
    if deck.resolver.type != "net":
        return
    key = (
        deck.resolver.model,
        deck.resolver.strict,
        json.dumps(deck.model_dump(mode="json")["shapes"]),
    )
    if key not in checked:
        from ..deck import make_resolver

        try:
            make_resolver(deck)
        except InputError as exc:
            raise InputError(f"--set {where}: {exc}") from None
        checked[key] = True


def _text(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value)


# -- TOML out ----------------------------------------------------------------------------------


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise InputError(f"deck value {v!r} ({type(v).__name__}) cannot be written as TOML")


def to_toml(raw: dict) -> str:
    """A raw deck as TOML, one top-level key a line (inline tables); checked to read back
    as ``raw``."""
    text = "".join(f"{json.dumps(k)} = {_toml_value(v)}\n" for k, v in raw.items())
    if tomllib.loads(text) != raw:
        raise InputError("deck variant: TOML writing does not read back the same deck")
    return text


def _absolute_files(raw: dict, base: Path | None) -> dict:
    """``raw`` with relative ``packing_state`` files made absolute (the variant deck is
    written elsewhere): found in the working folder, else in the deck's folder."""
    out = json.loads(json.dumps(raw))
    for block in out.get("particles", []):
        f = block.get("file")
        if isinstance(f, str) and not Path(f).is_absolute():
            here = Path(f)
            there = Path(base) / f if base is not None else here
            block["file"] = str((here if here.exists() else there).resolve())
    return out


# -- running tasks -----------------------------------------------------------------------------


class RunFailed(Exception):
    """A run that ended with an error (its message is the row's error)."""


@dataclass(frozen=True)
class Task:
    """One unit of a sweep: ``fn(payload, folder) -> metrics`` run into ``out/<run_id>/``;
    ``params``: the columns that name it (swept keys, seed)."""

    run_id: str
    params: dict[str, Any]
    fn: Callable[[dict, Path], dict]
    payload: dict
    out: str


def finished_row(folder: Path) -> dict | None:
    """The row of a finished run in ``folder`` (its result.json says "ok"), else None."""
    try:
        row = json.loads((Path(folder) / RESULT_NAME).read_text())
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) and row.get("status") == "ok" else None


def execute(task: Task) -> dict:
    """Run one task (on a worker): its outputs go to a fresh folder under ``out/.work/``,
    renamed to ``out/<run_id>`` at the end with ``result.json``; returns the row. A failure
    is a row with status "failed" and its error (one line)."""
    out = Path(task.out)
    final = out / task.run_id
    done = finished_row(final)
    if done is not None:  # another copy of this task got there first
        return done
    work = out / WORK_DIR / f"{task.run_id}-{uuid.uuid4().hex[:8]}"
    work.mkdir(parents=True)
    row: dict[str, Any] = {"run_id": task.run_id, **task.params}
    start = time.perf_counter()
    try:
        metrics = task.fn(task.payload, work)
        row.update(status="ok", error="")
        row.update(metrics)
    except Exception as exc:  # recorded in the row; the other runs go on
        why = str(exc) if isinstance(exc, RunFailed) else f"{type(exc).__name__}: {exc}"
        row.update(status="failed", error=" ".join(why.split()))
    row["wall_s"] = round(time.perf_counter() - start, 3)
    (work / RESULT_NAME).write_text(json.dumps(row, indent=1, sort_keys=True, default=to_json))
    done = finished_row(final)
    if done is not None:
        shutil.rmtree(work, ignore_errors=True)
        return done
    if final.exists():  # a failed earlier attempt
        shutil.rmtree(final, ignore_errors=True)
    try:
        os.rename(work, final)
    except OSError:  # a concurrent copy renamed first
        shutil.rmtree(work, ignore_errors=True)
        return finished_row(final) or row
    return row


@dataclass
class SweepResult:
    """Rows in task order, how many were skipped (finished before) and failed, the files."""

    rows: list[dict]
    skipped: int
    failed: int
    files: list[Path]


def columns(rows: list[dict], params: Sequence[str]) -> list[str]:
    """results.csv columns: run_id, the parameters, status, error, wall_s, then the metrics
    (sorted)."""
    lead = ["run_id", *params, "status", "error", "wall_s"]
    rest = sorted({k for r in rows for k in r} - set(lead))
    return lead + rest


def _cell(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, list | tuple | dict):
        return json.dumps(v, default=to_json)
    if isinstance(v, float):
        return repr(float(v))  # not "np.float64(...)"
    return v


def write_results(out: Path, rows: list[dict], params: Sequence[str]) -> list[Path]:
    """``out/results.csv`` (atomically replaced), and ``results.parquet`` with pyarrow."""
    rows = [r for r in rows if r is not None]
    cols = columns(rows, params)
    tmp = out / f".{RESULTS_CSV}.tmp"
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({c: _cell(r.get(c)) for c in cols})
    os.replace(tmp, out / RESULTS_CSV)
    files = [out / RESULTS_CSV]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return files
    table = pa.Table.from_pylist([{c: _cell(r.get(c)) for c in cols} for r in rows])
    pq.write_table(table, out / RESULTS_PARQUET)
    return files + [out / RESULTS_PARQUET]


def read_results(out: Path) -> list[dict]:
    """Rows of ``out/results.csv`` (values as text)."""
    path = Path(out) / RESULTS_CSV
    try:
        with path.open(newline="") as fh:
            return list(csv.DictReader(fh))
    except OSError as exc:
        raise InputError(f"cannot read {str(path)!r}: {exc.strerror}") from None


def run_tasks(
    tasks: list[Task],
    out: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    label: str = "runs",
) -> SweepResult:
    """Run the tasks not finished before (``out/<run_id>/result.json`` "ok") on Dask (or here,
    serially); results.csv rewritten as each one finishes."""
    out = Path(out)
    params = list(dict.fromkeys(k for t in tasks for k in t.params))
    rows: list[dict | None] = [finished_row(out / t.run_id) for t in tasks]
    skipped = sum(r is not None for r in rows)
    todo = [i for i, r in enumerate(rows) if r is None]
    if not todo:
        files = write_results(out, rows, params)
        failed = sum(1 for r in rows if r.get("status") != "ok")
        return SweepResult(rows, skipped, failed, files)
    with open_client(workers, scheduler) as client:  # a bad address: nothing written yet
        output_folder(out, "--out")
        files = write_results(out, rows, params)
        _run_todo(tasks, todo, rows, params, out, client, progress, label, skipped)
    shutil.rmtree(out / WORK_DIR, ignore_errors=True)
    failed = sum(1 for r in rows if r is not None and r.get("status") != "ok")
    return SweepResult([r for r in rows if r is not None], skipped, failed, files)


def _run_todo(tasks, todo, rows, params, out, client, progress, label, skipped) -> None:
    """Run ``tasks[i]`` for i in ``todo`` on ``client`` (None: here), filling ``rows`` and
    rewriting results.csv as each finishes."""

    def on_done(j: int, result) -> None:
        i = todo[j]
        t = tasks[i]
        if isinstance(result, BaseException):  # the task never returned (worker lost)
            why = " ".join(f"{type(result).__name__}: {result}".split())
            result = {"run_id": t.run_id, **t.params, "status": "failed", "error": why}
        rows[i] = result
        write_results(out, rows, params)

    with TaskProgress(len(tasks), label, progress) as bar:
        map_tasks(
            execute, [tasks[i] for i in todo], client,
            keys=[f"{label}-{tasks[i].run_id}" for i in todo], on_done=on_done,
            on_tick=(lambda d, r, f: bar.update(skipped + d, r, f)) if progress else None,
        )  # fmt: skip


# -- deck runs ---------------------------------------------------------------------------------

#: the command a deck run is: ``mldem run`` in a child process
MLDEM = [sys.executable, "-c", "from mldem.cli import main; main()"]


def run_deck(payload: dict, folder: Path) -> dict:
    """``mldem run deck.toml --out folder`` of one variant (one numba thread) and its metrics."""
    deck = folder / "deck.toml"
    deck.write_text(payload["toml"])
    cmd = [*MLDEM, "run", str(deck), "--out", str(folder), "--no-progress"]
    env = {**os.environ, **WORKER_ENV}
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    (folder / "run.log").write_text(proc.stdout + proc.stderr)
    if proc.returncode != 0:
        lines = [x for x in proc.stderr.splitlines() if x.strip()]
        last = lines[-1].removeprefix("error: ") if lines else "no message"
        raise RunFailed(f"mldem run exited with status {proc.returncode}: {last}")
    return deck_metrics(folder, payload.get("repose", False))


def deck_metrics(folder: Path, repose: bool = False) -> dict:
    """Summary metrics of a finished ``mldem run`` in ``folder``: final energies (J/m),
    particles, steps, final contacts, the run's own wall time (s), and from record.h5 the
    mean coordination number, the bulk packing fraction and (``repose``) the angle of
    repose (deg) of the last frame."""
    s = json.loads((folder / "summary.json").read_text())
    m: dict[str, Any] = {
        "particles": s["particles"],
        "steps": s["steps"],
        "simulated_time_s": s["simulated_time_s"],
        "final_contacts": s["final_contacts"],
        "run_wall_s": round(s["wall_clock_s"], 3),
    }
    for k, v in sorted(s["final_energy_J_per_m"].items()):
        m[f"energy_{k}_J_per_m"] = v
    record = folder / "record.h5"
    if not record.is_file():
        return m
    from ..engine.recorders import read_hdf5

    rec = read_hdf5(record)
    m.update(record_metrics(rec, repose))
    return m


def record_metrics(rec, repose: bool = False) -> dict:
    """Mean coordination, bulk packing fraction and (``repose``) angle of repose of the
    last frame of a Record."""
    import numpy as np

    from ..analysis import coordination
    from ..analysis import packing as packing_analysis
    from . import packing
    from . import repose as repose_exp

    pos = rec.position[-1]
    r = np.array([s.bounding_radius for s in rec.shapes])[rec.shape_id] * rec.size
    box = (
        float(np.min(pos[:, 0] - r)), float(np.min(pos[:, 1] - r)),
        float(np.max(pos[:, 0] + r)), float(np.max(pos[:, 1] + r)),
    )  # fmt: skip
    region = packing.bulk_region(rec, box)
    m = {
        "mean_coordination": coordination.mean_coordination(coordination.coordination_at(rec, -1)),
        "packing_fraction": (
            float("nan")
            if region is None
            else packing_analysis.packing_fraction_at(rec, -1, region)
        ),
    }
    if repose:  # a heap that has not spread yet has no slope to fit: NaN and the reason
        try:
            r_m = repose_exp.measure(rec)
        except InputError as exc:
            r_m = {"angle_of_repose_deg": float("nan"), "angle_uncertainty_deg": float("nan")}
            m["metric_notes"] = f"angle of repose: {exc}"
        m["angle_of_repose_deg"] = r_m["angle_of_repose_deg"]
        m["angle_uncertainty_deg"] = r_m["angle_uncertainty_deg"]
    return m


def deck_tasks(deck_path: Path, variants_: list[Variant], out: Path) -> list[Task]:
    """One :func:`run_deck` task per variant."""
    base = Path(deck_path).parent
    repose = Path(deck_path).stem.startswith("repose")
    return [
        Task(
            v.run_id,
            v.params,
            run_deck,
            {"toml": to_toml(_absolute_files(v.raw, base)), "repose": repose},
            str(out),
        )  # fmt: skip
        for v in variants_
    ]


def load_raw(deck_path: Path) -> dict:
    """The deck file as TOML data (after ``load_deck`` checked it, so with its messages)."""
    from ..deck import load_deck

    load_deck(deck_path)
    return tomllib.loads(Path(deck_path).read_text())


def sweep(
    deck_path: str | Path,
    sets: Sequence[str],
    out: str | Path,
    seeds: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> SweepResult:
    """``mldem sweep``: validate every variant, then run those not finished in ``out``."""
    from ..cluster import check_options

    deck_path = Path(deck_path)
    check_options(workers, scheduler)
    parsed = parse_sets(sets)
    seed_list = parse_seeds(seeds) if seeds is not None else None
    if not parsed and seed_list is None:
        raise InputError("sweep: give at least one --set KEY=V1,V2 or --seeds")
    raw = load_raw(deck_path)
    vs = variants(raw, parsed, seed_list, deck_path.parent)
    out = output_folder(out, "--out", create=False)  # created once the cluster is there
    tasks = deck_tasks(deck_path, vs, out)
    return run_tasks(tasks, out, workers, scheduler, progress)
