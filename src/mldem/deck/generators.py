"""Particle generators of ``[[particles]]`` blocks: the registry and the built-in
``explicit``, ``grid`` and ``random`` generators. ``cvt`` (``deck/cvt.py``) and
``packing_state`` (``deck/state_file.py``) register themselves the same way when
the deck package is imported; a user's generator calls :func:`register_generator`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple

import numpy as np
from pydantic import Field, model_validator

from ..errors import InputError
from ..shapes import Shape
from .types import (
    MAX_BLOCK_PARTICLES,
    Box,
    DeckModel,
    Range,
    Real,
    Vec2,
    check_sizes,
    short_repr,
)

MAX_ATTEMPTS = 1_000_000  # random placement: tries per particle at most


class Placement(NamedTuple):
    """Particles a generator places: sizes (n,) m, positions (n, 2) m, angles (n,) rad."""

    sizes: np.ndarray
    positions: np.ndarray
    angles: np.ndarray
    velocities: np.ndarray | None = None
    omegas: np.ndarray | None = None


class GeneratorBase(DeckModel):
    """Fields every particle block has; a generator's model subclasses this."""

    generator: str
    shape: str = Field(description="name of a [shapes.<name>] table")
    density: Real = Field(2700.0, gt=0, description="kg/m^3")


class ExplicitParticles(GeneratorBase):
    generator: Literal["explicit"] = "explicit"
    positions: list[Vec2] = Field(min_length=1, max_length=MAX_BLOCK_PARTICLES)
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
        check_sizes("sizes", min(sizes), max(sizes), self.sizes)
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
    count: int = Field(gt=0, le=MAX_BLOCK_PARTICLES)
    size: Range = Field(description="equivalent diameter or [min, max] (uniform), m")
    angle: Range = (0.0, 2 * math.pi)
    seed: int | None = Field(None, ge=0, description="default: derived from run.seed")

    @model_validator(mode="after")
    def _positive_size(self):
        check_sizes("size", self.size[0], self.size[1], list(self.size))
        return self


class GridParticles(_BoxParticles):
    """Rows from the bottom of the box; pitch = largest bounding diameter * (1 + gap)."""

    generator: Literal["grid"] = "grid"
    gap: Real = Field(0.05, ge=0, description="extra spacing, fraction of the bounding diameter")


def check_count(count: int, limit: int = MAX_BLOCK_PARTICLES) -> None:
    """InputError at ``count`` unless 0 < count <= limit: a generator calls it before
    allocating its arrays (models built without validation included)."""
    if not isinstance(count, int) or isinstance(count, bool) or not 0 < count <= limit:
        raise InputError(f"count: expected an integer in [1, {limit}], got {short_repr(count)}")


def _place_grid(spec: GridParticles, shape: Shape, rng: np.random.Generator) -> Placement:
    check_count(spec.count)
    xmin, ymin, xmax, ymax = spec.box
    pitch = 2.0 * shape.bounding_radius * spec.size[1] * (1.0 + spec.gap)
    if not 0.0 < pitch < math.inf:
        raise InputError(f"size: grid pitch {pitch!r} m from size {list(spec.size)} is unusable")
    # cells per row and rows, capped at count (the same positions; no huge or infinite ints)
    cols, rows = (
        int(min((hi - lo) // pitch, spec.count)) for lo, hi in ((xmin, xmax), (ymin, ymax))
    )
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
    attempts: int = Field(
        2000, gt=0, le=MAX_ATTEMPTS, description="tries per particle before giving up"
    )


def _place_random(spec: RandomParticles, shape: Shape, rng: np.random.Generator) -> Placement:
    check_count(spec.count)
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


def register_generator(name: str, model: type[GeneratorBase], place: Callable) -> None:
    """Make ``generator = name`` available in ``[[particles]]`` blocks."""
    GENERATORS[name] = Generator(model, place)


register_generator("explicit", ExplicitParticles, _place_explicit)
register_generator("grid", GridParticles, _place_grid)
register_generator("random", RandomParticles, _place_random)


def generator(name: Any, loc: str) -> Generator:
    """The registered generator ``name``; InputError at ``loc`` naming the known ones."""
    if isinstance(name, str) and name in GENERATORS:
        return GENERATORS[name]
    raise InputError(
        f"{loc}.generator: expected one of {sorted(GENERATORS)}, got {short_repr(name)}"
    )
