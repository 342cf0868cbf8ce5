"""Checkpoint files: a Simulation's configuration and DynamicState in one .npz file.

``Simulation.save_checkpoint`` / ``load_checkpoint`` decide what goes in (every
array a step reads, so a restarted run continues bit-for-bit; not the resolver
and not callbacks); this module only writes and reads the file: a JSON metadata
string and named arrays, written to a temporary file and renamed into place.
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ..errors import InputError

FORMAT = "mldem-checkpoint-1"
#: metadata key of each DynamicState counter (the names of the first format version)
COUNTER_KEYS = {
    "n_active": "n_act",
    "n_wall_rows": "n_w",
    "step_count": "step_count",
    "skin_used": "skin_used",
    "rebuilds": "rebuilds",
}


def write(path: Path, meta: dict, arrays: dict[str, np.ndarray]) -> None:
    """Write ``meta`` (JSON-able, "format" added) and ``arrays`` to ``path`` atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, meta=np.array(json.dumps({"format": FORMAT, **meta})), **arrays)
    tmp.replace(path)


def read(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, arrays) of a checkpoint file; one-line InputError naming the file if it
    cannot be read (not a zip, truncated, corrupt members) or lacks what
    ``Simulation.load_checkpoint`` needs (``check``)."""
    try:
        with _open(path) as data:
            meta = _meta(path, data)
            arrays = {k: data[k] for k in data.files if k != "meta"}
    except _READ_ERRORS as exc:
        if isinstance(exc, InputError):
            raise
        _fail(path, f"cannot be read ({type(exc).__name__}: {exc})")
    check(path, meta, arrays)
    return meta, arrays


def read_meta(path: Path) -> dict:
    """The metadata of a checkpoint file only (engine entries and ``meta_extra``)."""
    try:
        with _open(path) as data:
            return _meta(path, data)
    except _READ_ERRORS as exc:
        if isinstance(exc, InputError):
            raise
        _fail(path, f"cannot be read ({type(exc).__name__}: {exc})")


#: what reading a broken .npz raises (BadZipFile and zlib.error are not OSErrors)
_READ_ERRORS = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)


def _open(path: Path):
    """np.load of a checkpoint, which must be a zip (.npz) file."""
    with open(path, "rb") as f:
        if f.read(4) != b"PK\x03\x04":
            _fail(path, "is not a checkpoint (.npz) file")
    return np.load(path, allow_pickle=False)


def _fail(path: Path, why: str):
    why = " ".join(str(why).split())  # one line
    raise InputError(f"checkpoint {str(path)!r} {why}")


def _meta(path: Path, data) -> dict:
    if "meta" not in data.files:
        _fail(path, "has no metadata (not a checkpoint)")
    try:
        meta = json.loads(str(data["meta"]))
    except (ValueError, RecursionError) as exc:
        _fail(path, f"has unreadable metadata ({exc})")
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else meta
        _fail(path, f"format must be {FORMAT!r}, got {got!r}")
    return meta


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def check(path: Path, meta: dict, arrays: dict[str, np.ndarray]) -> None:
    """InputError naming the file, the entry and the value if ``meta`` / ``arrays`` lack
    an entry ``Simulation.load_checkpoint`` reads, or hold one of the wrong type or shape."""
    numbers = ["dt", "dt_safety", COUNTER_KEYS["skin_used"]]
    optional = ["skin", "damping"]  # numbers or None
    ints = [COUNTER_KEYS[k] for k in ("n_active", "n_wall_rows", "step_count", "rebuilds")]
    for key in (*numbers, *optional, *ints, "gravity", "contact", "parallel", "shapes", "walls"):
        if key not in meta:
            _fail(path, f"metadata has no {key!r} (not written by save_checkpoint?)")
    if "ready" not in meta:
        _fail(path, "metadata has no 'ready' (not written by save_checkpoint?)")
    bad = [k for k in numbers if not _is_number(meta[k])]
    bad += [k for k in optional if not (meta[k] is None or _is_number(meta[k]))]
    bad += [k for k in ints if type(meta[k]) is not int or meta[k] < 0]
    bad += [k for k in ("parallel", "ready") if not isinstance(meta[k], bool | None)]
    g = meta["gravity"]
    if not (isinstance(g, list) and len(g) == 2 and all(map(_is_number, g))):
        bad.append("gravity")
    if bad:
        _fail(path, f"metadata entry {bad[0]!r} = {meta[bad[0]]!r} is not valid")
    _check_config(path, meta)
    _check_arrays(path, arrays, meta["shapes"])


def _check_config(path: Path, meta: dict) -> None:
    """The contact law, shapes and walls of the metadata can be rebuilt."""
    from ..shapes import shape_from_descriptor
    from .contact_law import contact_law_from_config

    contact = meta["contact"]
    try:
        contact_law_from_config(contact)
    except InputError as exc:
        _fail(path, f"metadata entry 'contact' = {contact!r} is not valid ({exc})")
    shapes = meta["shapes"]
    if not isinstance(shapes, list) or not shapes:
        _fail(path, f"metadata entry 'shapes' = {shapes!r} is not valid")
    for d in shapes:
        try:
            shape_from_descriptor(d)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            if isinstance(exc, InputError):
                _fail(path, f"metadata shape {d!r}: {exc}")
            _fail(path, f"metadata shape {d!r} is not valid ({type(exc).__name__}: {exc})")
    walls = meta["walls"]
    ok = isinstance(walls, list) and all(
        isinstance(w, list) and len(w) == 3 and isinstance(w[2], bool)
        and all(isinstance(p, list) and len(p) == 2 and all(map(_is_number, p)) for p in w[:2])
        for w in walls
    )  # fmt: skip
    if not ok:
        _fail(path, f"metadata entry 'walls' = {walls!r} is not valid")


def _check_arrays(path: Path, arrays: dict[str, np.ndarray], meta_shapes: list) -> None:
    """The arrays DynamicState.from_arrays reads are there, numeric, of consistent shapes."""
    from .buffers import ACC_WIDTH, TETHER_WIDTH, PairBuffers, WallBuffers
    from .state import ParticleState
    from .walls import WALL_WIDTH

    needed = [f"state.{k}" for k in ParticleState._fields if k != "nc"]
    needed += ["walls", "wall_hist", "tethers", "acc"]
    if any(k.startswith(("pb.", "wb.")) for k in arrays):
        needed += [f"pb.{k}" for k in PairBuffers._fields if k != "cache"]
        needed += [f"wb.{k}" for k in WallBuffers._fields[2:]]
    missing = [k for k in needed if k not in arrays]
    if missing:
        _fail(path, f"lacks the array {missing[0]!r} ({len(missing)} missing)")
    for key, value in arrays.items():
        if value.dtype.kind not in "biuf":
            _fail(path, f"array {key!r} has dtype {value.dtype}, not a number type")
    n = len(arrays["state.mass"]) if arrays["state.mass"].ndim == 1 else -1
    for key in (k for k in arrays if k.startswith("state.")):
        if arrays[key].ndim not in (1, 2) or len(arrays[key]) != n:
            _fail(path, f"array {key!r} has shape {arrays[key].shape}, not ({n}, ...)")
    n_walls, rest = divmod(arrays["walls"].size, WALL_WIDTH)
    sizes = {
        "walls": (rest == 0, f"a multiple of {WALL_WIDTH}"),
        "wall_hist": (arrays["wall_hist"].size == n * n_walls, f"{n} x {n_walls}"),
        "tethers": (arrays["tethers"].size % TETHER_WIDTH == 0, f"a multiple of {TETHER_WIDTH}"),
        "acc": (arrays["acc"].ndim == 1 and arrays["acc"].size <= ACC_WIDTH, f"<= {ACC_WIDTH}"),
    }
    if "pb.pairs" in arrays:
        m = len(arrays["pb.pairs"])
        n_groups = len(arrays["pb.group_cnt"])
        offsets = arrays["pb.group_off"]
        sizes["pb.pairs"] = (
            arrays["pb.pairs"].shape == (m, 2) and _within(arrays["pb.pairs"], n),
            f"(M, 2) particle indices < {n}",
        )
        sizes["pb.group_off"] = (
            offsets.shape == (n_groups + 1,) and _within(offsets, m + 1)
            and bool(np.all(np.diff(offsets) >= 0)),
            f"{n_groups + 1} ascending offsets <= {m}",
        )  # fmt: skip
        for k in ("hist", "act", "size1", "pose1", "size2", "pose2", "geo", "out", "fbuf"):
            sizes[f"pb.{k}"] = (len(arrays[f"pb.{k}"]) == m, f"{m} rows")
        rows = max(n * n_walls, 1)
        for k in ("idx", "size", "pose", "line", "geo", "out"):
            sizes[f"wb.{k}"] = (len(arrays[f"wb.{k}"]) == rows, f"{rows} rows")
        sizes["wb.force"] = (arrays["wb.force"].size == 2 * n_walls, f"{n_walls} x 2")
    for key, (ok, want) in sizes.items():
        if not ok:
            _fail(path, f"array {key!r} of shape {arrays[key].shape} is not {want}")
    n_shapes = len(meta_shapes)
    if not _within(arrays["state.shape_id"], n_shapes):
        _fail(path, f"array 'state.shape_id' holds indices outside the {n_shapes} shapes")


def _within(a: np.ndarray, n: int) -> bool:
    """All values of ``a`` integers in [0, n)."""
    return a.dtype.kind in "iu" and (a.size == 0 or (int(a.min()) >= 0 and int(a.max()) < n))
