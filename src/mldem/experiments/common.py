"""Shared helpers of the paper's experiments: decks, resolver choice, timed runs,
contact events, output folders, summary.json and the figure style.

Every experiment builds its runs from a committed deck under ``examples/``
(the single source of its parameters) and takes ``resolver = "geo" | "net" |
"both"``: GeoDEM (exact geometry), NetDEM (a shipped trained model) or both,
NetDEM overlaid on GeoDEM in every figure. When no trained model is shipped
yet, "both" runs GeoDEM alone and says so; "net" raises InputError.

The contact law (``--contact``) is chosen for a block of runs with
:func:`contact_law`: "depth" runs the decks as committed (LinearSpring on the
overlap depth, the paper's Appendix A law), "area" gives every deck ``[contact]
type = "area"`` (AreaSpring, same kn, kt, friction, damping_ratio) as it is read
(:func:`raw_deck`), runs GeoDEM only (NetDEM has no overlap areas yet), writes to
``results/area/<experiment>`` by default and records ``contact_law`` in each summary.
"""

from __future__ import annotations

import contextlib
import importlib.resources
import json
import time
import tomllib
import zipfile
import zlib
from collections.abc import Iterator
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..deck import Deck, build_simulation, parse_deck
from ..errors import InputError, MldemError
from ..geometry import GeometricResolver
from ..jsonenc import to_json
from ..outputs import output_folder
from ..shapes import Shape

Resolver = Literal["geo", "net", "both"]
RESOLVER_CHOICES: tuple[str, ...] = ("geo", "net", "both")
#: shipped model used for NetDEM when none is named (ellipses of aspect 0.5)
DEFAULT_MODEL = "ellipse-0.5"
#: committed decks of the experiments: the package data ``mldem/examples`` (importlib.resources;
#: a folder on disk in a checkout, where ``examples/`` links to it, and in an installed wheel)
EXAMPLES_DIR = Path(str(importlib.resources.files("mldem") / "examples"))
RESULTS_DIR = Path("results")
LABELS = {
    "geo": "GeoDEM",
    "net": "NetDEM",
    "net-paper": "NetDEM, paper's nets",
    "analytical": "analytical",
}
#: the paper-design nets of the default model, shown beside it where a figure compares them
PAPER_MODEL = "ellipse-0.5-paper"
#: the label of NetDEM's runs inside :func:`net_label` (None: LABELS["net"])
_NET_LABEL: ContextVar[str | None] = ContextVar("net_label", default=None)


def label(key: str) -> str:
    """The label of resolver ``key`` in summaries and figures: LABELS, with NetDEM's
    replaced inside :func:`net_label`."""
    if key == "net" and _NET_LABEL.get() is not None:
        return _NET_LABEL.get()
    return LABELS[key]


@contextlib.contextmanager
def net_label(text: str) -> Iterator[None]:
    """Label NetDEM's runs ``text`` inside the block (``mldem paper``'s run of the paper's
    nets, whose summaries then merge beside ours)."""
    token = _NET_LABEL.set(text)
    try:
        yield
    finally:
        _NET_LABEL.reset(token)


#: line styles: NetDEM dashed over solid GeoDEM, analytical dotted black
STYLE: dict[str, dict[str, Any]] = {
    "geo": {"color": "tab:blue", "linestyle": "-", "linewidth": 1.6},
    "net": {"color": "tab:red", "linestyle": "--", "linewidth": 1.2},
    "net-paper": {"color": "tab:green", "linestyle": "-.", "linewidth": 1.0},
    "analytical": {"color": "k", "linestyle": ":", "linewidth": 1.4},
}


# -- decks ------------------------------------------------------------------------------------


def deck_path(name: str) -> Path:
    """The committed deck ``examples/<name>.toml`` (in the package data, ``EXAMPLES_DIR``);
    InputError if it is missing."""
    path = EXAMPLES_DIR / f"{name}.toml"
    if not path.is_file():
        raise InputError(f"deck {name!r}: {path} does not exist (expected a committed deck)")
    return path


def raw_deck(name: str) -> dict[str, Any]:
    """The committed deck ``examples/<name>.toml`` as a plain dict, on the contact law of
    :func:`contact_choice` (:func:`with_contact`)."""
    return with_contact(tomllib.loads(deck_path(name).read_text()))


def load_experiment_deck(name: str) -> Deck:
    """Load and validate the committed deck ``examples/<name>.toml`` (on the contact law
    of :func:`contact_choice`)."""
    return parse_deck(raw_deck(name), base=deck_path(name).parent)


# -- contact law ------------------------------------------------------------------------------

#: --contact: "depth" (the decks' LinearSpring, the paper's Appendix A law) or "area"
CONTACT_CHOICES: tuple[str, ...] = ("depth", "area")
#: the engine's law of each choice, for summaries and the report
CONTACT_LAWS = {"depth": "LinearSpring", "area": "AreaSpring"}
#: the note of an experiment whose NetDEM run was skipped under --contact area
AREA_NETDEM_NOTE = (
    "NetDEM skipped under --contact area: the area law needs overlap areas, which NetDEM "
    "does not provide yet"
)
_CONTACT: ContextVar[str] = ContextVar("mldem_experiments_contact", default="depth")


def check_contact(choice: str) -> str:
    """``choice`` if it is one of CONTACT_CHOICES, else InputError."""
    if choice not in CONTACT_CHOICES:
        raise InputError(f"contact: expected one of {list(CONTACT_CHOICES)}, got {choice!r}")
    return choice


@contextlib.contextmanager
def contact_law(choice: str) -> Iterator[None]:
    """Run the experiments inside the block on contact law ``choice`` ("depth" / "area")."""
    token = _CONTACT.set(check_contact(choice))
    try:
        yield
    finally:
        _CONTACT.reset(token)


def contact_choice() -> str:
    """The contact law the experiments run on now: "depth" (default) or "area"."""
    return _CONTACT.get()


def with_contact(raw: dict[str, Any], choice: str | None = None) -> dict[str, Any]:
    """The raw deck ``raw`` (changed in place) on contact law ``choice`` (default
    :func:`contact_choice`): "depth" leaves it as committed, "area" sets ``[contact] type =
    "area"`` (dropping the older ``law`` key), keeping kn, kt, friction and damping_ratio."""
    if check_contact(choice or contact_choice()) == "area":
        contact = raw.setdefault("contact", {})
        contact.pop("law", None)
        contact["type"] = "area"
    return raw


def build(deck: Deck, resolver=None):
    """``(Simulation, run_kwargs)`` for ``deck`` on ``resolver`` (default: the deck's
    ``[resolver]``, GeoDEM unless it names a model)."""
    return build_simulation(deck, resolver=resolver)


# -- resolvers --------------------------------------------------------------------------------


def load_network(shape: Shape, model: str = DEFAULT_MODEL):
    """``(NetworkResolver, None)``, or ``(None, reason)`` when the model is not available."""
    try:
        from ..ml.inference import NetworkResolver
    except ImportError as exc:  # the ml package is optional at this point of the project
        return None, f"mldem.ml.inference cannot be imported ({exc})"
    try:
        return NetworkResolver.load(model, shape=shape), None
    except _BROKEN_MODEL as exc:  # load_model validates; this covers what it may miss
        kind = "" if isinstance(exc, InputError) else f"{type(exc).__name__}: "
        why = " ".join(str(exc).split())
        return None, f"NetDEM model {model!r} not available: {kind}{why}"


#: what loading a damaged model directory may raise (zipfile.BadZipFile and zlib.error
#: derive from Exception only)
_BROKEN_MODEL = (
    MldemError, OSError, ValueError, KeyError, TypeError, AttributeError, IndexError,
    ArithmeticError, EOFError, RecursionError, zipfile.BadZipFile, zlib.error,
)  # fmt: skip


def select_resolvers(
    choice: str, shape: Shape, model: str = DEFAULT_MODEL
) -> tuple[dict[str, Any], list[str]]:
    """Resolvers to run, keyed "geo" / "net", and notes on what was skipped and why.

    choice "geo": GeoDEM only; "net": NetDEM only (InputError if the model is not
    available); "both": GeoDEM, plus NetDEM when the model is available. Under
    ``--contact area`` (:func:`contact_choice`) NetDEM is not run: "both" is GeoDEM with
    :data:`AREA_NETDEM_NOTE`, "net" an InputError.
    """
    if choice not in RESOLVER_CHOICES:
        raise InputError(f"resolver: expected one of {list(RESOLVER_CHOICES)}, got {choice!r}")
    out: dict[str, Any] = {}
    notes: list[str] = []
    if contact_choice() == "area":
        if choice == "net":
            raise InputError(area_without_netdem())
        if choice == "both":
            notes.append(AREA_NETDEM_NOTE)
        return {"geo": GeometricResolver(shape)}, notes
    if choice in ("geo", "both"):
        out["geo"] = GeometricResolver(shape)
    if choice in ("net", "both"):
        net, reason = load_network(shape, model)
        if net is None:
            if choice == "net":
                raise InputError(
                    f"resolver 'net': {reason}; train and ship it first (mldem train) "
                    "or use --resolver geo"
                )
            notes.append(f"NetDEM skipped, GeoDEM only: {reason}")
        else:
            out["net"] = net
    return out, notes


def area_without_netdem() -> str:
    """The message of ``--resolver net`` under ``--contact area``."""
    return (
        "--contact area: the area law needs overlap areas, which NetDEM does not provide "
        "yet; use --resolver geo (or both: GeoDEM alone)"
    )


# -- runs -------------------------------------------------------------------------------------


@contextlib.contextmanager
def single_thread() -> Iterator[None]:
    """Run numba kernels on one thread inside the block (restored after).

    The experiments of Section 5.1-5.2 have one or two particles; waking a
    thread pool for kernels of one row costs more than the work itself.
    """
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


@dataclass
class RunResult:
    """One timed run: record (mldem Record), wall_s (s), steps, steps_per_s,
    fallbacks (NetDEM pairs resolved exactly because outside the trained ranges),
    refined, refine_exact (NetDEM with refine or exact_band: the pairs given exact
    features, and how many of them needed the exact kernel; None without), netdem
    (the NetworkResolver's repr: model, shape and options; None for GeoDEM), evaluated
    (NetDEM's pairs and walls not sent to exact geometry; None for GeoDEM), pp_method
    (NetDEM's: "nets", the paper's design, or "support_table"; None for GeoDEM)."""

    record: Any
    wall_s: float
    steps: int
    steps_per_s: float
    fallbacks: int | None = None
    refined: int | None = None
    refine_exact: int | None = None
    netdem: str | None = None
    evaluated: int | None = None
    pp_method: str | None = None


def _refines(resolver) -> bool:
    """Whether a resolver is a NetDEM one that gives some pairs exact features."""
    spec = resolver.describe()
    return bool(spec.get("refine") or spec.get("exact_band"))


def timed_run(sim, duration: float, record_every: float, progress: bool = False) -> RunResult:
    """Run ``sim`` for ``duration`` s on one thread and time it."""
    resolver = sim.resolver
    resolver.reset_counts()
    steps0 = sim.step_count
    with single_thread():
        start = time.perf_counter()
        record = sim.run(duration=duration, record_every=record_every, progress=progress)
        wall = time.perf_counter() - start
    steps = sim.step_count - steps0
    counts = resolver.counts()
    net = resolver.describe()["type"] == "net"
    return RunResult(
        record=record,
        wall_s=wall,
        steps=steps,
        steps_per_s=steps / wall if wall > 0 else float("nan"),
        fallbacks=counts.get("fallbacks"),
        refined=counts["refined"] if _refines(resolver) else None,
        refine_exact=counts["refine_exact"] if _refines(resolver) else None,
        netdem=repr(resolver) if net else None,
        evaluated=counts.get("evaluated") if net else None,
        pp_method=resolver.describe().get("pp_method") if net else None,
    )


def run_info(result: RunResult) -> dict[str, Any]:
    """The timing part of a summary for one run."""
    info = {
        "wall_s": round(result.wall_s, 3),
        "steps": result.steps,
        "steps_per_s": round(result.steps_per_s, 1),
    }
    if result.fallbacks is not None:
        info["netdem_fallbacks"] = int(result.fallbacks)
    if result.netdem is not None:
        info["netdem"] = result.netdem
    if result.pp_method is not None:
        info["netdem_pp_method"] = result.pp_method
    if result.evaluated is not None and result.fallbacks is not None:
        total = result.evaluated + result.fallbacks  # candidate pairs and walls resolved
        info["netdem_fallback_percent"] = round(100.0 * result.fallbacks / max(total, 1), 4)
    if result.refined is not None:
        info["netdem_refined"] = int(result.refined)
        info["netdem_refine_exact"] = int(result.refine_exact)
    return info


# -- contact events ---------------------------------------------------------------------------


def contact_flags(record, particle: int, other: str | int = "wall") -> np.ndarray:
    """Per record (T,), whether ``particle`` touches ``other``: "wall" (any wall) or a
    particle index."""
    flags = np.zeros(len(record.time), dtype=bool)
    for k, snap in enumerate(record.contacts):
        if not len(snap):
            continue
        i, j = snap.pairs[:, 0], snap.pairs[:, 1]
        if other == "wall":
            hit = (i == particle) & (j < 0)
        else:
            hit = ((i == particle) & (j == other)) | ((i == other) & (j == particle))
        flags[k] = bool(np.any(hit))
    return flags


def onsets(flags: np.ndarray) -> np.ndarray:
    """Record indices where ``flags`` turns from False to True (a new contact)."""
    f = np.asarray(flags, dtype=bool)
    return np.flatnonzero(f[1:] & ~f[:-1]) + 1


# -- outputs ----------------------------------------------------------------------------------


def output_dir(experiment: str, out: str | Path | None = None) -> Path:
    """``out`` or ``results/<experiment>`` (``results/area/<experiment>`` under ``--contact
    area``), created; InputError if it cannot be (a file there, a read-only parent)."""
    default = RESULTS_DIR / "area" if contact_choice() == "area" else RESULTS_DIR
    folder = Path(out) if out is not None else default / experiment
    return output_folder(folder, "output folder")


def write_summary(folder: Path, data: dict[str, Any]) -> Path:
    """Write ``data`` to ``folder/summary.json`` (sorted keys, numpy values as numbers),
    with ``contact_law`` ("depth" / "area", :func:`contact_choice`) unless it has one."""
    data.setdefault("contact_law", contact_choice())
    path = Path(folder) / "summary.json"
    path.write_text(json.dumps(data, indent=2, sort_keys=True, default=to_json) + "\n")
    return path


def style(kind: str) -> dict[str, Any]:
    """Line style for "geo", "net", "net-paper" or "analytical" (a fresh dict, safe to
    update)."""
    return dict(STYLE[kind])
