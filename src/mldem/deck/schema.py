"""The deck schema (pydantic v2) and its validation: ``parse_deck`` / ``load_deck``.

Every error names the field and the value, e.g. ``walls[2].p0: expected 2 numbers, got [1]``.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from ..errors import InputError
from ..shapes import Ellipse, FourierShape, Polygon, Shape, load_shape
from ..shapes.fourier import MAX_HARMONICS, template_names
from ..shapes.io import NOT_SHAPE_FILES
from ..shapes.polygon import MAX_VERTICES
from .generators import ExplicitParticles, GeneratorBase, generator
from .state_file import StateParticles
from .types import (
    MAX_DECK_PARTICLES,
    MAX_RECORDS,
    MAX_STEPS,
    DeckModel,
    Real,
    Vec2,
    short_repr,
)

# -- run, contact law, damping --------------------------------------------------------------------


class RunSpec(DeckModel):
    dt: Real = Field(gt=0, description="time step, s")
    duration: Real = Field(gt=0, description="simulated time, s")
    record_every: Real = Field(gt=0, description="interval between records, s")
    gravity: Vec2 = (0.0, -9.81)
    seed: int = Field(0, ge=0, description="base seed of the particle generators")

    @field_validator("record_every")
    @classmethod
    def _record_after_dt(cls, v: float, info: ValidationInfo) -> float:
        dt = info.data.get("dt")
        if dt is not None and v < dt:
            raise ValueError(f"must be >= dt ({dt!r} s), got {v!r}")
        return v

    @model_validator(mode="after")
    def _bounded_run(self):
        if not self.duration / self.dt <= MAX_STEPS:
            raise ValueError(
                f"duration / dt = {self.duration / self.dt:.3g} steps; at most {MAX_STEPS:.0e}"
            )
        if not self.duration / self.record_every <= MAX_RECORDS:
            raise ValueError(
                f"duration / record_every = {self.duration / self.record_every:.3g} records; "
                f"at most {MAX_RECORDS:.0e}"
            )
        return self


#: ``[contact] type``: the contact law's class in the engine (engine/contact_law.py)
CONTACT_LAWS = {"linear": "LinearSpring", "area": "AreaSpring"}


class ContactSpec(DeckModel):
    """``[contact]``: ``type = "linear"`` (the default: LinearSpring on the overlap depth,
    the paper's Appendix A law) or ``"area"`` (AreaSpring: the energy-conserving potential
    of the overlap area; exact geometry only, ``[resolver] type = "geo"``), both with kn,
    kt, friction and damping_ratio. ``law = "linear_spring"`` is the older spelling of
    ``type = "linear"``."""

    type: Literal["linear", "area"] = "linear"
    law: Literal["linear_spring"] | None = Field(
        None, description="older key: 'linear_spring' is type = 'linear'"
    )
    kn: Real = Field(gt=0, description="normal stiffness, N/m")
    kt: Real = Field(ge=0, description="tangential stiffness, N/m")
    friction: Real = Field(0.0, ge=0, description="Coulomb friction coefficient")
    damping_ratio: Real = Field(
        0.0, ge=0, lt=1, description="viscous damping, fraction of critical"
    )

    @field_validator("law")
    @classmethod
    def _law_is_linear(cls, v: str | None, info: ValidationInfo) -> str | None:
        kind = info.data.get("type")
        if v is not None and kind not in (None, "linear"):  # None: type itself is wrong
            raise ValueError(
                f"law = {v!r} is the older key for type = 'linear', so it cannot go with "
                f"type = {kind!r}; drop law"
            )
        return v

    @field_validator("damping_ratio")
    @classmethod
    def _engine_bound(cls, v: float) -> float:
        if v > 0.999999:  # the laws' bound (engine/contact_law.py)
            raise ValueError(f"must be <= 0.999999, got {v!r}")
        return v


class ResolverSpec(DeckModel):
    """``[resolver]``: exact geometry (``type = "geo"``, the default) or a trained model
    (``type = "net"``, ``model`` = shipped name or directory with optional ``+refine`` /
    ``+exact-band`` suffixes; ``strict`` makes pairs outside the trained ranges an error)."""

    type: Literal["geo", "net"] = "geo"
    model: str | None = Field(None, min_length=1)
    strict: bool = False

    @model_validator(mode="after")
    def _model_for_net(self):
        if self.type == "net" and self.model is None:
            raise ValueError("type = 'net' needs model = '<shipped name or directory>'")
        if self.type == "geo" and (self.model is not None or self.strict):
            raise ValueError("model and strict are options of type = 'net'")
        return self


class NoDamping(DeckModel):
    type: Literal["none"]


class LocalDampingSpec(DeckModel):
    type: Literal["local"]
    alpha: Real = Field(ge=0, lt=1, description="PFC local damping coefficient")

    @field_validator("alpha")
    @classmethod
    def _engine_bound(cls, v: float) -> float:
        if v > 0.999999:  # LocalDamping's bound (engine/contact_law.py)
            raise ValueError(f"must be <= 0.999999, got {v!r}")
        return v


DampingSpec = Annotated[NoDamping | LocalDampingSpec, Field(discriminator="type")]

# -- shapes ---------------------------------------------------------------------------------------


class EllipseSpec(DeckModel):
    type: Literal["ellipse"]
    aspect: Real = Field(gt=0, le=1, description="minor / major axis")

    def build(self) -> Shape:
        return Ellipse(self.aspect)


class FourierSpec(DeckModel):
    """A shipped template by name, or a grain from morphology descriptors and a seed."""

    type: Literal["fourier"]
    template: str | None = None
    elongation: Real | None = None
    irregularity: Real | None = None
    roughness: Real | None = None
    seed: int | None = Field(None, ge=0)
    n_harmonics: int = Field(32, ge=8, le=MAX_HARMONICS)
    _shape: Shape | None = PrivateAttr(default=None)

    @field_validator("template")
    @classmethod
    def _shipped_template(cls, v: str | None) -> str | None:
        if v is not None and v not in template_names():
            raise ValueError(
                f"expected a shipped template name, one of {template_names()}, got {short_repr(v)}"
            )
        return v

    @model_validator(mode="after")
    def _template_or_morphology(self):
        morph = (self.elongation, self.irregularity, self.roughness, self.seed)
        if self.template is not None and any(m is not None for m in morph):
            raise ValueError("give either template or elongation/irregularity/roughness/seed")
        if self.template is None and any(m is None for m in morph):
            raise ValueError(
                "needs template (e.g. 'grain-1') or all of elongation, irregularity, "
                f"roughness, seed; got {morph} for those four"
            )
        if self.template is not None:
            shape = FourierShape.template(self.template)
        else:
            try:
                shape = FourierShape.from_morphology(
                    self.elongation, self.irregularity, self.roughness, self.seed, self.n_harmonics
                )
            except InputError as exc:
                raise ValueError(str(exc)) from None
        self._shape = shape
        return self

    def build(self) -> Shape:
        """The grain, built (and checked) once at validation."""
        return self._shape


class PolygonSpec(DeckModel):
    type: Literal["polygon"]
    vertices: list[Vec2] = Field(min_length=3, max_length=MAX_VERTICES)
    _shape: Shape | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _simple(self):
        try:
            self._shape = Polygon(np.asarray(self.vertices, dtype=float))
        except InputError as exc:
            raise ValueError(str(exc)) from None
        return self

    def build(self) -> Shape:
        """The polygon, built (and checked) once at validation."""
        return self._shape


def deck_relative(path: str, info: ValidationInfo) -> Path:
    """``path`` as given if absolute; else relative to the deck file's folder (the
    ``base`` of ``parse_deck``), or to the working folder when it is not there (or
    for a deck given as a dict)."""
    p = Path(path)
    base = (info.context or {}).get("base")
    if p.is_absolute() or base is None:
        return p
    q = Path(base) / p
    return p if not q.exists() and p.exists() else q


class FileShapeSpec(DeckModel):
    """``type = "file"``: one shape from a shape file (``mldem.load_shape``: our JSON,
    CSV / NumPy outlines, SVG), ``path`` relative to the deck file (else to the working
    folder)."""

    type: Literal["file"]
    path: str = Field(min_length=1)
    _shape: Shape | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _load(self, info: ValidationInfo):
        try:
            self._shape = load_shape(deck_relative(self.path, info))
        except InputError as exc:
            raise ValueError(str(exc)) from None
        return self

    def build(self) -> Shape:
        """The shape, read (and checked) once at validation."""
        return self._shape


class LibraryShapeSpec(DeckModel):
    """``type = "library"``: the shape files matching ``glob`` in ``dir`` (relative
    to the deck file, else to the working folder; sorted by name), all of them
    (``pick = "all"``, less from-image's ``summary.json``: ``shapes.io.NOT_SHAPE_FILES``)
    or ``pick = N`` drawn without replacement with ``seed``.

    A particle block of a library shape gives its particles the library's shapes in
    turn, shuffled (each shape count // n or one more times); its particles are then
    ordered by shape. Generators place them as if all were the library's shape of
    largest bounding radius (exact for ``random`` and ``grid``, which only use
    bounding circles; ``cvt`` checks initial overlaps on that shape only)."""

    type: Literal["library"]
    dir: str = Field(min_length=1)
    pick: Literal["all"] | int = "all"
    glob: str = Field("*.json", min_length=1)
    seed: int = Field(0, ge=0, description="which shapes pick = N draws")
    _shapes: list[Shape] = PrivateAttr(default_factory=list)
    _files: list[str] = PrivateAttr(default_factory=list)

    @model_validator(mode="after")
    def _load(self, info: ValidationInfo):
        folder = deck_relative(self.dir, info)
        if not folder.is_dir():
            raise ValueError(f"shape library {str(folder)!r} is not a folder")
        files = sorted(p for p in folder.glob(self.glob) if p.is_file())
        if self.pick == "all":  # (pick = N draws from every file, as it always did)
            files = [p for p in files if p.name not in NOT_SHAPE_FILES]
        if not files:
            raise ValueError(f"shape library {str(folder)!r} has no files matching {self.glob!r}")
        if isinstance(self.pick, int):
            if not 1 <= self.pick <= len(files):
                raise ValueError(
                    f"pick = {self.pick}: the library {str(folder)!r} holds {len(files)} shape "
                    f"files; pick 1 to {len(files)} or 'all'"
                )
            chosen = np.random.default_rng(self.seed).choice(len(files), self.pick, replace=False)
            files = [files[k] for k in sorted(chosen)]
        shapes = []
        for f in files:
            try:
                shape = load_shape(f)
            except InputError as exc:
                raise ValueError(str(exc)) from None
            if shape not in shapes:
                shapes.append(shape)
        self._shapes, self._files = shapes, [str(f) for f in files]
        return self

    def shapes(self) -> list[Shape]:
        """The library's distinct shapes, in file order."""
        return list(self._shapes)

    def build(self) -> Shape:
        """The library's shape of largest bounding radius (what generators place)."""
        return max(self._shapes, key=lambda s: s.bounding_radius)


ShapeSpec = Annotated[
    EllipseSpec | FourierSpec | PolygonSpec | FileShapeSpec | LibraryShapeSpec,
    Field(discriminator="type"),
]


def spec_shapes(spec) -> list[Shape]:
    """Every shape a ``[shapes.<name>]`` table stands for (a library: several)."""
    return spec.shapes() if isinstance(spec, LibraryShapeSpec) else [spec.build()]


# -- walls and tethers ----------------------------------------------------------------------


class WallEvent(DeckModel):
    """From time ``at`` (s): move with ``velocity`` (m/s) and ``omega`` (rad/s) about
    ``center`` (default: the wall's own reference point), or ``remove`` the wall."""

    at: Real = Field(ge=0)
    velocity: Vec2 | None = None
    omega: Real | None = None
    center: Vec2 | None = None
    remove: bool = False

    @model_validator(mode="after")
    def _remove_alone(self):
        moving = (self.velocity, self.omega, self.center)
        if self.remove and any(m is not None for m in moving):
            raise ValueError("an event with remove = true takes no velocity, omega or center")
        if not self.remove and self.velocity is None and self.omega is None:
            raise ValueError("an event needs velocity and/or omega, or remove = true")
        return self


class _WallBase(DeckModel):
    motion: list[WallEvent] = Field(default_factory=list)

    @model_validator(mode="after")
    def _events_in_order(self):
        times = [e.at for e in self.motion]
        if times != sorted(times):
            raise ValueError(f"motion events must be in increasing 'at' order, got {times}")
        if any(e.remove for e in self.motion[:-1]):
            raise ValueError("remove = true must be the last motion event")
        return self


class SegmentWallSpec(_WallBase):
    type: Literal["segment"]
    p0: Vec2
    p1: Vec2

    @model_validator(mode="after")
    def _distinct(self):
        if self.p0 == self.p1:
            raise ValueError(f"p0 and p1 must differ, both are {list(self.p0)}")
        return self


class LineWallSpec(_WallBase):
    type: Literal["line"]
    alpha: Real = Field(ge=0, lt=math.pi, description="rad; x sin(alpha) - y cos(alpha) = d_o")
    d_o: Real


WallSpec = Annotated[SegmentWallSpec | LineWallSpec, Field(discriminator="type")]


class TetherSpec(DeckModel):
    particle: int = Field(ge=0, description="particle index in deck order")
    anchor: Vec2
    length: Real = Field(gt=0, description="m")
    stiffness: Real = Field(gt=0, description="N/m")


class OutputSpec(DeckModel):
    hdf5: bool = True
    vtk_every: int = Field(0, ge=0, description="VTK files every n-th record; 0: none")
    checkpoint: bool = True
    checkpoint_every: Real = Field(
        0.0, ge=0, description="checkpoint every this much simulated time, s; 0: at the end only"
    )


# -- the deck -------------------------------------------------------------------------------------


class Deck(DeckModel):
    """A validated input deck. ``particles`` holds the validated generator blocks."""

    run: RunSpec
    contact: ContactSpec
    resolver: ResolverSpec = ResolverSpec()
    damping: DampingSpec = NoDamping(type="none")
    shapes: dict[str, ShapeSpec] = Field(min_length=1)
    particles: list[dict[str, Any]] = Field(min_length=1)
    walls: list[WallSpec] = Field(default_factory=list)
    tethers: list[TetherSpec] = Field(default_factory=list)
    output: OutputSpec = OutputSpec()
    _blocks: list[GeneratorBase] = PrivateAttr(default_factory=list)

    _model_option: str | None = PrivateAttr(default=None)

    @property
    def blocks(self) -> list[GeneratorBase]:
        """Validated ``[[particles]]`` blocks, one generator model each."""
        return self._blocks

    @property
    def model_option(self) -> str | None:
        """The option that replaced the deck's resolver (e.g. "--model"), else None."""
        return self._model_option

    def with_model(self, model: str, option: str = "--model") -> Deck:
        """This deck on NetDEM with ``model`` (a name or path with +suffixes), keeping
        ``[resolver] strict``; ``option`` names the override in error messages."""
        if not isinstance(model, str) or not model:
            raise InputError(f"{option}: expected a model name or directory, got {model!r}")
        if self.contact.type == "area":
            raise InputError(area_on_netdem(option, f"drop {option}"))
        spec = ResolverSpec(type="net", model=model, strict=self.resolver.strict)
        deck = self.model_copy(update={"resolver": spec})
        deck._blocks = self._blocks
        deck._model_option = option
        return deck


def _loc_str(loc: tuple, raw: Any) -> str:
    """Dotted path of a pydantic error location, without discriminator tags."""
    out, node = "", raw
    for part in loc:
        if isinstance(part, int) and isinstance(node, list):
            out += f"[{part}]"
            node = node[part] if part < len(node) else None
        elif isinstance(part, str) and isinstance(node, list | tuple | str | int | float):
            continue  # tag of a union member (e.g. "float" in `Real | list[Real]`)
        elif isinstance(node, dict) and part in node:
            out += f".{part}" if out else str(part)
            node = node[part]
        elif isinstance(node, dict) and part not in node and node.get("type") == part:
            continue  # tag of a discriminated union
        else:
            out += f".{part}" if out else str(part)
            node = None
    return out


def _message(err: dict) -> str:
    kind, inp = err["type"], err.get("input")
    if kind == "value_error":
        return str(err["ctx"]["error"])
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        return f"unknown field (value {short_repr(inp)})"
    if kind == "union_tag_invalid":
        return f"expected one of {err['ctx']['expected_tags']}, got {err['ctx']['tag']!r}"
    if kind == "union_tag_not_found":
        return f"missing {err['ctx']['discriminator']} field"
    return f"{err['msg'][0].lower()}{err['msg'][1:]}, got {short_repr(inp)}"


def _format(exc: ValidationError, raw: Any, prefix: str = "") -> str:
    lines = []
    for err in exc.errors():
        loc = _loc_str(tuple(err["loc"]), raw)
        if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
            loc += ".type"
        loc = f"{prefix}.{loc}" if prefix and loc else (prefix or loc)
        lines.append(f"{loc or 'deck'}: {_message(err)}")
    return "; ".join(lines)


def parse_deck(raw: dict[str, Any], base: str | Path | None = None) -> Deck:
    """Validate a deck given as a dict (parsed TOML); raises InputError naming the field.

    ``base``: the folder of the deck file (``load_deck`` passes it); a relative
    ``packing_state`` file is looked up there when it is not in the working folder, and
    shape ``path`` / ``dir`` (types "file", "library") are relative to it."""
    try:
        deck = Deck.model_validate(raw, context={"base": base})
    except ValidationError as exc:
        raise InputError(_format(exc, raw)) from None
    blocks = []
    for i, block in enumerate(deck.particles):
        loc = f"particles[{i}]"
        gen = generator(block.get("generator", "explicit"), loc)
        try:
            spec = gen.model.model_validate(block)
        except ValidationError as exc:
            raise InputError(_format(exc, block, loc)) from None
        if spec.shape not in deck.shapes:
            raise InputError(
                f"{loc}.shape: unknown shape {spec.shape!r}; defined: {sorted(deck.shapes)}"
            )
        if base is not None and isinstance(spec, StateParticles):
            spec._deck_dir = Path(base)
        blocks.append(spec)
    deck._blocks = blocks
    _check_cross_fields(deck)
    return deck


def area_on_netdem(what: str, fix: str) -> str:
    """The message of an area-law deck run on NetDEM (``what``: the key or option that
    chose NetDEM; ``fix``: how to choose exact geometry instead)."""
    return (
        "contact.type: 'area' (AreaSpring) needs overlap areas, which only exact geometry "
        f"provides; {what} runs NetDEM ({fix}, or use contact type = 'linear')"
    )


def _check_cross_fields(deck: Deck) -> None:
    if deck.contact.type == "area" and deck.resolver.type == "net":
        raise InputError(area_on_netdem("[resolver] type = 'net'", "use type = 'geo'"))
    for i, wall in enumerate(deck.walls):
        for j, ev in enumerate(wall.motion):
            if ev.at > deck.run.duration:
                raise InputError(
                    f"walls[{i}].motion[{j}].at: {ev.at!r} s is after run.duration "
                    f"({deck.run.duration!r} s)"
                )
    n = _count_known(deck)
    if n is not None and n > MAX_DECK_PARTICLES:
        raise InputError(f"particles: the deck defines {n} particles; at most {MAX_DECK_PARTICLES}")
    for i, tether in enumerate(deck.tethers):
        if n is not None and tether.particle >= n:
            raise InputError(
                f"tethers[{i}].particle: {tether.particle} is not a particle index; the deck "
                f"defines {n} particles (0..{n - 1})"
            )


def _count_known(deck: Deck) -> int | None:
    """Number of particles if every block states it (explicit lists, count), else None."""
    total = 0
    for b in deck.blocks:
        if isinstance(b, ExplicitParticles):
            total += len(b.positions)
        elif isinstance(getattr(b, "count", None), int):
            total += b.count
        else:
            return None
    return total


def load_deck(path: str | Path) -> Deck:
    """Read and validate a TOML deck file."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read deck {str(path)!r}: {exc.strerror}") from None
    try:
        text = data.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")  # as read_text
    except UnicodeDecodeError as exc:
        raise InputError(
            f"deck {str(path)!r} is not UTF-8 text (byte {data[exc.start]:#04x} at offset "
            f"{exc.start})"
        ) from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"deck {str(path)!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise InputError(f"deck {str(path)!r} is not valid TOML: nested too deeply") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise InputError(f"deck {str(path)!r} is not valid TOML: {exc}") from None
    return parse_deck(raw, base=path.parent)
