"""TOML input decks: a whole run (shapes, particles, walls, law, damping, outputs) in one file.

``load_deck(path)`` parses and validates a deck (pydantic v2; every error names
the field and the value, e.g. ``walls[2].p0: expected 2 numbers, got [1]``) and
``build_simulation(deck)`` turns it into ``(Simulation, run_kwargs)`` on a
GeometricResolver. Lengths m, times s, angles rad, densities kg/m^3. A deck::

    [run]
    dt = 1e-4            # s
    duration = 0.5       # s
    record_every = 0.01  # s
    gravity = [0.0, -9.81]
    seed = 1             # base seed of the particle generators

    [contact]            # LinearSpring
    kn = 1e7
    kt = 1e7
    friction = 0.2
    damping_ratio = 0.0

    [damping]            # or type = "none" (the default when the table is absent)
    type = "local"
    alpha = 0.7

    [shapes.ell]         # type = "ellipse" | "fourier" | "polygon"
    type = "ellipse"
    aspect = 0.5

    [[particles]]        # generator = "explicit" | "grid" | "random" (| registered ones)
    shape = "ell"
    generator = "random"
    box = [0.0, 0.0, 1.0, 1.0]   # xmin, ymin, xmax, ymax
    count = 40
    size = [0.04, 0.06]          # one value or a [min, max] range (uniform)
    angle = [0.0, 3.14159]       # one value or a [min, max] range (uniform)

    [[walls]]            # type = "segment" (p0, p1) | "line" (alpha, d_o)
    type = "segment"
    p0 = [0.0, 0.0]
    p1 = [1.0, 0.0]
    motion = [{ at = 0.2, velocity = [0.0, -0.1] }, { at = 0.4, remove = true }]

    [output]
    hdf5 = true          # record.h5
    vtk_every = 5        # VTK files every 5th record (0: none)
    checkpoint = true    # checkpoint at the end of the run (and on Ctrl-C)

Particle generators are pluggable: :func:`register_generator` adds one (its
pydantic model and a placement function); ``_GENERATOR_MODULES`` names modules
imported on first use of a generator, the extension point for ``cvt``.
"""

from __future__ import annotations

import importlib
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from .errors import InputError
from .shapes import Ellipse, FourierShape, Polygon, Shape

# -- value types -------------------------------------------------------------------------------


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _vec2(v: Any) -> tuple[float, float]:
    if isinstance(v, (list, tuple)) and len(v) == 2 and all(_is_number(x) for x in v):
        return (float(v[0]), float(v[1]))
    raise ValueError(f"expected 2 numbers, got {v!r}")


def _range(v: Any) -> tuple[float, float]:
    """One number (a fixed value) or [min, max] with min <= max."""
    if _is_number(v):
        return (float(v), float(v))
    if isinstance(v, (list, tuple)) and len(v) == 2 and all(_is_number(x) for x in v):
        if v[0] <= v[1]:
            return (float(v[0]), float(v[1]))
    raise ValueError(f"expected a number or [min, max] with min <= max, got {v!r}")


def _box(v: Any) -> tuple[float, float, float, float]:
    if isinstance(v, (list, tuple)) and len(v) == 4 and all(_is_number(x) for x in v):
        if v[0] < v[2] and v[1] < v[3]:
            return tuple(float(x) for x in v)  # type: ignore[return-value]
    raise ValueError(f"expected [xmin, ymin, xmax, ymax] with xmin < xmax, ymin < ymax, got {v!r}")


def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError(f"expected a finite number, got {v!r}")
    return v


Vec2 = Annotated[tuple[float, float], BeforeValidator(_vec2)]
Range = Annotated[tuple[float, float], BeforeValidator(_range)]
Box = Annotated[tuple[float, float, float, float], BeforeValidator(_box)]
Real = Annotated[float, BeforeValidator(_finite)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# -- run, contact law, damping --------------------------------------------------------------------


class RunSpec(_Model):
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


class ContactSpec(_Model):
    law: Literal["linear_spring"] = "linear_spring"
    kn: Real = Field(gt=0, description="normal stiffness, N/m")
    kt: Real = Field(ge=0, description="tangential stiffness, N/m")
    friction: Real = Field(0.0, ge=0, description="Coulomb friction coefficient")
    damping_ratio: Real = Field(
        0.0, ge=0, lt=1, description="viscous damping, fraction of critical"
    )


class NoDamping(_Model):
    type: Literal["none"]


class LocalDampingSpec(_Model):
    type: Literal["local"]
    alpha: Real = Field(ge=0, lt=1, description="PFC local damping coefficient")


DampingSpec = Annotated[NoDamping | LocalDampingSpec, Field(discriminator="type")]

# -- shapes ---------------------------------------------------------------------------------------


class EllipseSpec(_Model):
    type: Literal["ellipse"]
    aspect: Real = Field(gt=0, le=1, description="minor / major axis")

    def build(self) -> Shape:
        return Ellipse(self.aspect)


class FourierSpec(_Model):
    """A shipped template by name, or a grain from morphology descriptors and a seed."""

    type: Literal["fourier"]
    template: str | None = None
    elongation: Real | None = None
    irregularity: Real | None = None
    roughness: Real | None = None
    seed: int | None = None
    n_harmonics: int = Field(32, ge=8)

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
        return self

    def build(self) -> Shape:
        if self.template is not None:
            return FourierShape.template(self.template)
        return FourierShape.from_morphology(
            self.elongation, self.irregularity, self.roughness, self.seed, self.n_harmonics
        )


class PolygonSpec(_Model):
    type: Literal["polygon"]
    vertices: list[Vec2] = Field(min_length=3)

    def build(self) -> Shape:
        return Polygon(np.asarray(self.vertices, dtype=float))


ShapeSpec = Annotated[EllipseSpec | FourierSpec | PolygonSpec, Field(discriminator="type")]

# -- walls and tethers ----------------------------------------------------------------------


class WallEvent(_Model):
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


class _WallBase(_Model):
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


class TetherSpec(_Model):
    particle: int = Field(ge=0, description="particle index in deck order")
    anchor: Vec2
    length: Real = Field(gt=0, description="m")
    stiffness: Real = Field(gt=0, description="N/m")


class OutputSpec(_Model):
    hdf5: bool = True
    vtk_every: int = Field(0, ge=0, description="VTK files every n-th record; 0: none")
    checkpoint: bool = True


# -- particle generators -------------------------------------------------------------------


class Placement(NamedTuple):
    """Particles a generator places: sizes (n,) m, positions (n, 2) m, angles (n,) rad."""

    sizes: np.ndarray
    positions: np.ndarray
    angles: np.ndarray
    velocities: np.ndarray | None = None
    omegas: np.ndarray | None = None


class GeneratorBase(_Model):
    """Fields every particle block has; a generator's model subclasses this."""

    generator: str
    shape: str = Field(description="name of a [shapes.<name>] table")
    density: Real = Field(2700.0, gt=0, description="kg/m^3")


class ExplicitParticles(GeneratorBase):
    generator: Literal["explicit"] = "explicit"
    positions: list[Vec2] = Field(min_length=1)
    sizes: Real | list[Real]
    angles: Real | list[Real] = 0.0
    velocities: list[Vec2] | None = None
    omegas: list[Real] | None = None

    @model_validator(mode="after")
    def _lengths(self):
        n = len(self.positions)
        for name in ("sizes", "angles", "velocities", "omegas"):
            v = getattr(self, name)
            if isinstance(v, list) and len(v) != n:
                raise ValueError(f"{name} has {len(v)} entries, positions has {n}")
        sizes = self.sizes if isinstance(self.sizes, list) else [self.sizes]
        if any(s <= 0 for s in sizes):
            raise ValueError(f"sizes must be > 0, got {self.sizes!r}")
        return self


def _place_explicit(spec: ExplicitParticles, shape: Shape, rng: np.random.Generator) -> Placement:
    n = len(spec.positions)
    return Placement(
        sizes=np.broadcast_to(np.asarray(spec.sizes, dtype=float), (n,)).copy(),
        positions=np.asarray(spec.positions, dtype=float),
        angles=np.broadcast_to(np.asarray(spec.angles, dtype=float), (n,)).copy(),
        velocities=None if spec.velocities is None else np.asarray(spec.velocities, dtype=float),
        omegas=None if spec.omegas is None else np.asarray(spec.omegas, dtype=float),
    )


class _BoxParticles(GeneratorBase):
    box: Box = Field(description="[xmin, ymin, xmax, ymax], m")
    count: int = Field(gt=0)
    size: Range = Field(description="equivalent diameter or [min, max] (uniform), m")
    angle: Range = (0.0, 2 * math.pi)
    seed: int | None = Field(None, ge=0, description="default: derived from run.seed")

    @model_validator(mode="after")
    def _positive_size(self):
        if self.size[0] <= 0:
            raise ValueError(f"size must be > 0, got {list(self.size)}")
        return self


class GridParticles(_BoxParticles):
    """Rows from the bottom of the box; pitch = largest bounding diameter * (1 + gap)."""

    generator: Literal["grid"] = "grid"
    gap: Real = Field(0.05, ge=0, description="extra spacing, fraction of the bounding diameter")


def _place_grid(spec: GridParticles, shape: Shape, rng: np.random.Generator) -> Placement:
    xmin, ymin, xmax, ymax = spec.box
    pitch = 2.0 * shape.bounding_radius * spec.size[1] * (1.0 + spec.gap)
    cols, rows = int((xmax - xmin) // pitch), int((ymax - ymin) // pitch)
    if cols * rows < spec.count:
        raise InputError(
            f"count: {spec.count} particles at grid pitch {pitch:.4g} m need more room; box "
            f"{list(spec.box)} holds {max(cols, 0) * max(rows, 0)}"
        )
    k = np.arange(spec.count)
    positions = np.column_stack([xmin + pitch * (k % cols + 0.5), ymin + pitch * (k // cols + 0.5)])
    sizes = rng.uniform(spec.size[0], spec.size[1], spec.count)
    angles = rng.uniform(spec.angle[0], spec.angle[1], spec.count)
    return Placement(sizes, positions, angles)


class RandomParticles(_BoxParticles):
    """Random sequential placement, largest first; bounding circles never overlap."""

    generator: Literal["random"] = "random"
    attempts: int = Field(2000, gt=0, description="tries per particle before giving up")


def _place_random(spec: RandomParticles, shape: Shape, rng: np.random.Generator) -> Placement:
    xmin, ymin, xmax, ymax = spec.box
    sizes = np.sort(rng.uniform(spec.size[0], spec.size[1], spec.count))[::-1].copy()
    radii = shape.bounding_radius * sizes
    positions = np.empty((spec.count, 2))
    for i, r in enumerate(radii):
        if 2 * r > min(xmax - xmin, ymax - ymin):
            raise InputError(f"size: a particle of size {sizes[i]:.4g} m does not fit the box")
        for _ in range(spec.attempts):
            p = rng.uniform((xmin + r, ymin + r), (xmax - r, ymax - r))
            d = np.hypot(*(positions[:i] - p).T)
            if np.all(d >= radii[:i] + r):
                positions[i] = p
                break
        else:
            raise InputError(
                f"count: placed only {i} of {spec.count} non-overlapping particles in box "
                f"{list(spec.box)} after {spec.attempts} attempts each; enlarge the box, lower "
                "count or use generator = 'grid'"
            )
    angles = rng.uniform(spec.angle[0], spec.angle[1], spec.count)
    return Placement(sizes, positions, angles)


@dataclass(frozen=True)
class Generator:
    """A particle generator: its deck model and ``place(spec, shape, rng) -> Placement``."""

    model: type[GeneratorBase]
    place: Callable[[Any, Shape, np.random.Generator], Placement]


GENERATORS: dict[str, Generator] = {}

#: modules imported on first use of a generator they provide (each calls register_generator)
_GENERATOR_MODULES: dict[str, str] = {
    "cvt": "mldem.experiments.cvt",
    "packing_state": "mldem.experiments.packing",
}


def register_generator(name: str, model: type[GeneratorBase], place: Callable) -> None:
    """Make ``generator = name`` available in ``[[particles]]`` blocks."""
    GENERATORS[name] = Generator(model, place)


register_generator("explicit", ExplicitParticles, _place_explicit)
register_generator("grid", GridParticles, _place_grid)
register_generator("random", RandomParticles, _place_random)


def _generator(name: Any, loc: str) -> Generator:
    if name in GENERATORS:
        return GENERATORS[name]
    if isinstance(name, str) and name in _GENERATOR_MODULES:
        module = _GENERATOR_MODULES[name]
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name is None or not module.startswith(exc.name):
                raise
            raise InputError(
                f"{loc}.generator: {name!r} is provided by {module}, which is not available"
            ) from None
        if name in GENERATORS:
            return GENERATORS[name]
    known = sorted(set(GENERATORS) | set(_GENERATOR_MODULES))
    raise InputError(f"{loc}.generator: expected one of {known}, got {name!r}")


# -- the deck -------------------------------------------------------------------------------------


class Deck(_Model):
    """A validated input deck. ``particles`` holds the validated generator blocks."""

    run: RunSpec
    contact: ContactSpec
    damping: DampingSpec = NoDamping(type="none")
    shapes: dict[str, ShapeSpec] = Field(min_length=1)
    particles: list[dict[str, Any]] = Field(min_length=1)
    walls: list[WallSpec] = Field(default_factory=list)
    tethers: list[TetherSpec] = Field(default_factory=list)
    output: OutputSpec = OutputSpec()
    _blocks: list[GeneratorBase] = PrivateAttr(default_factory=list)

    @property
    def blocks(self) -> list[GeneratorBase]:
        """Validated ``[[particles]]`` blocks, one generator model each."""
        return self._blocks


def _loc_str(loc: tuple, raw: Any) -> str:
    """Dotted path of a pydantic error location, without discriminator tags."""
    out, node = "", raw
    for part in loc:
        if isinstance(part, int) and isinstance(node, list):
            out += f"[{part}]"
            node = node[part] if part < len(node) else None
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
        return f"unknown field (value {inp!r})"
    if kind == "union_tag_invalid":
        return f"expected one of {err['ctx']['expected_tags']}, got {err['ctx']['tag']!r}"
    if kind == "union_tag_not_found":
        return f"missing {err['ctx']['discriminator']} field"
    return f"{err['msg'][0].lower()}{err['msg'][1:]}, got {inp!r}"


def _format(exc: ValidationError, raw: Any, prefix: str = "") -> str:
    lines = []
    for err in exc.errors():
        loc = _loc_str(tuple(err["loc"]), raw)
        if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
            loc += ".type"
        loc = f"{prefix}.{loc}" if prefix and loc else (prefix or loc)
        lines.append(f"{loc or 'deck'}: {_message(err)}")
    return "; ".join(lines)


def parse_deck(raw: dict[str, Any]) -> Deck:
    """Validate a deck given as a dict (parsed TOML); raises InputError naming the field."""
    try:
        deck = Deck.model_validate(raw)
    except ValidationError as exc:
        raise InputError(_format(exc, raw)) from None
    blocks = []
    for i, block in enumerate(deck.particles):
        loc = f"particles[{i}]"
        gen = _generator(block.get("generator", "explicit"), loc)
        try:
            spec = gen.model.model_validate(block)
        except ValidationError as exc:
            raise InputError(_format(exc, block, loc)) from None
        if spec.shape not in deck.shapes:
            raise InputError(
                f"{loc}.shape: unknown shape {spec.shape!r}; defined: {sorted(deck.shapes)}"
            )
        blocks.append(spec)
    deck._blocks = blocks
    _check_cross_fields(deck)
    return deck


def _check_cross_fields(deck: Deck) -> None:
    for i, wall in enumerate(deck.walls):
        for j, ev in enumerate(wall.motion):
            if ev.at > deck.run.duration:
                raise InputError(
                    f"walls[{i}].motion[{j}].at: {ev.at!r} s is after run.duration "
                    f"({deck.run.duration!r} s)"
                )
    n = _count_known(deck)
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
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read deck {str(path)!r}: {exc.strerror}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"deck {str(path)!r} is not valid TOML: {exc}") from None
    return parse_deck(raw)


# -- building a simulation ------------------------------------------------------------------------


def place_particles(deck: Deck) -> list[tuple[str, Placement]]:
    """Run every particle block's generator: (shape name, Placement) per block, in order.

    Block i draws from ``default_rng(seed)`` if it sets ``seed``, else from
    ``default_rng([run.seed, i])``.
    """
    shapes = {name: spec.build() for name, spec in deck.shapes.items()}
    out = []
    for i, block in enumerate(deck.blocks):
        seed = getattr(block, "seed", None)
        rng = np.random.default_rng(seed if seed is not None else [deck.run.seed, i])
        try:
            placement = GENERATORS[block.generator].place(block, shapes[block.shape], rng)
        except InputError as exc:
            raise InputError(f"particles[{i}].{exc}") from None
        out.append((block.shape, placement))
    return out


def build_simulation(deck: Deck, resolver=None):
    """Build the Simulation a deck describes.

    resolver: any contact resolver with ``for_pair`` (a GeometricResolver or a
    NetworkResolver); None builds a GeometricResolver on the deck's shapes
    (``make_resolver``). Returns ``(sim, run_kwargs)``; ``sim.run(**run_kwargs)``
    runs the deck.
    """
    from . import engine

    shapes = {name: spec.build() for name, spec in deck.shapes.items()}
    damping = (
        engine.LocalDamping(deck.damping.alpha)
        if isinstance(deck.damping, LocalDampingSpec)
        else None
    )
    c = deck.contact
    sim = engine.Simulation(
        resolver=make_resolver(deck) if resolver is None else resolver,
        dt=deck.run.dt,
        gravity=deck.run.gravity,
        contact=engine.LinearSpring(
            kn=c.kn, kt=c.kt, friction=c.friction, damping_ratio=c.damping_ratio
        ),
        damping=damping,
    )
    for block, (name, p) in zip(deck.blocks, place_particles(deck), strict=True):
        sim.add_particles(
            shapes[name],
            p.sizes,
            p.positions,
            p.angles,
            density=block.density,
            velocities=p.velocities,
            omegas=p.omegas,
        )
    for spec in deck.walls:
        wall = (
            engine.Wall.segment(spec.p0, spec.p1)
            if isinstance(spec, SegmentWallSpec)
            else engine.Wall.line(spec.alpha, spec.d_o)
        )
        sim.add_wall(wall)
    schedule_wall_events(sim, deck)
    for t in deck.tethers:
        sim.add_tether(t.particle, anchor=t.anchor, length=t.length, stiffness=t.stiffness)
    return sim, {"duration": deck.run.duration, "record_every": deck.run.record_every}


def make_resolver(deck: Deck):
    """GeometricResolver on the first particle block's shape (others via ``for_pair``)."""
    from .geometry import GeometricResolver

    return GeometricResolver(deck.shapes[deck.blocks[0].shape].build())


def resume_simulation(deck: Deck, checkpoint: str | Path):
    """Continue a run of ``deck`` from a checkpoint: ``(sim, run_kwargs)`` for the rest of it.

    Wall events still ahead of the checkpoint's step are scheduled again (callbacks
    are not part of a checkpoint); run_kwargs cover the remaining duration.
    """
    from .engine import Simulation

    sim = Simulation.load_checkpoint(checkpoint, make_resolver(deck))
    if len(sim.walls) != len(deck.walls):
        raise InputError(
            f"checkpoint {str(checkpoint)!r} has {len(sim.walls)} walls, the deck has "
            f"{len(deck.walls)}: it belongs to another deck"
        )
    remaining = round(deck.run.duration / sim.dt) - sim.step_count
    if remaining <= 0:
        raise InputError(
            f"checkpoint {str(checkpoint)!r} is at t = {sim.time:.6g} s, at or after "
            f"run.duration = {deck.run.duration!r} s: nothing left to run"
        )
    schedule_wall_events(sim, deck)
    return sim, {"duration": remaining * sim.dt, "record_every": deck.run.record_every}


def _apply(sim, wall, event: WallEvent) -> None:
    if event.remove:
        sim.remove_wall(wall)
    else:
        sim.set_wall_motion(
            wall,
            velocity=event.velocity if event.velocity is not None else (0.0, 0.0),
            omega=event.omega if event.omega is not None else 0.0,
            center=event.center,
        )


def schedule_wall_events(sim, deck: Deck) -> None:
    """Schedule every wall's motion events still ahead of ``sim.step_count``.

    An event at time ``at`` acts after step round(at / dt) (from a one-shot callback);
    events at step 0 of a fresh simulation are applied at once. Wall w of the deck is
    wall index w of ``sim``.
    """
    for wall, spec in enumerate(deck.walls):
        for event in spec.motion:
            step = round(event.at / sim.dt)
            if step < sim.step_count or (step == sim.step_count and step > 0):
                continue  # already applied before the checkpoint
            if step == 0:
                _apply(sim, wall, event)
                continue

            def fire(sim_, wall=wall, event=event, step=step) -> None:
                if sim_.step_count == step:
                    _apply(sim_, wall, event)

            sim.add_callback(fire, every_steps=step)
