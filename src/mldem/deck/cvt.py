"""The ``cvt`` particle generator of input decks (paper experiment 3).

Centroids at the generators of a centroidal Voronoi tessellation of ``box``
(:func:`mldem.placement.cvt_positions`, Lloyd iterations on scipy's Voronoi),
sizes and rotations uniform in their ranges, then initial overlaps (particle
pairs and, with ``walls = true``, particles crossing the box edges) detected
with the exact resolver and removed by redrawing rotations
(:func:`mldem.placement.resolve_initial_overlaps`; our reading of the paper).
A deck block::

    [[particles]]
    shape = "ell"
    generator = "cvt"
    box = [0.0, 0.0, 1.0, 3.0]   # m
    count = 500
    size = [0.04, 0.06]          # m, uniform
    angle = [0.0, 3.14159]       # rad, uniform

The overlap report of the last placement is kept for the caller
(:func:`last_report`) and logged on the ``mldem`` logger.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from pydantic import Field, model_validator

from ..errors import InputError
from ..geometry import GeometricResolver
from ..placement import OverlapReport, box_walls, cvt_positions, resolve_initial_overlaps
from ..shapes import Shape
from .generators import GeneratorBase, Placement, check_count, register_generator
from .types import MAX_CVT_PARTICLES, Box, Range, Real, check_sizes

log = logging.getLogger("mldem")

_LAST: list[OverlapReport] = []


class CVTParticles(GeneratorBase):
    """Deck model of ``generator = "cvt"`` (see module docstring)."""

    generator: str = "cvt"
    box: Box = Field(description="[xmin, ymin, xmax, ymax], m")
    count: int = Field(gt=0, le=MAX_CVT_PARTICLES)
    size: Range = Field(description="equivalent diameter or [min, max] (uniform), m")
    angle: Range = (0.0, math.pi)
    seed: int | None = Field(None, ge=0, description="default: derived from run.seed")
    iterations: int = Field(100, ge=0, le=100_000, description="Lloyd iterations at most")
    tol: Real = Field(1e-4, gt=0, description="Lloyd stop: max shift / mean spacing")
    walls: bool = Field(True, description="treat the box edges as walls for overlaps")
    tries: int = Field(8, ge=1, le=64, description="rotations tried per redraw (count x tries)")
    max_rounds: int = Field(200, ge=1, le=100_000, description="overlap-removal rounds at most")

    @model_validator(mode="after")
    def _check(self):
        if self.generator != "cvt":
            raise ValueError(f"generator must be 'cvt', got {self.generator!r}")
        check_sizes("size", self.size[0], self.size[1], list(self.size))
        if self.angle[1] <= self.angle[0]:
            raise ValueError(f"angle must be [min, max] with max > min, got {list(self.angle)}")
        return self


def place_cvt(
    spec: CVTParticles, shape: Shape, rng: np.random.Generator
) -> tuple[Placement, OverlapReport]:
    """CVT placement of ``spec`` and the report of the overlaps removed."""
    check_count(spec.count, MAX_CVT_PARTICLES)
    positions = cvt_positions(spec.count, spec.box, rng, spec.iterations, spec.tol)
    sizes = rng.uniform(spec.size[0], spec.size[1], spec.count)
    angles = rng.uniform(spec.angle[0], spec.angle[1], spec.count)
    walls = box_walls(spec.box) if spec.walls else ()
    angles, report = resolve_initial_overlaps(
        shape,
        sizes,
        positions,
        angles,
        GeometricResolver(shape),
        rng,
        walls=walls,
        max_rounds=spec.max_rounds,
        angle_range=spec.angle,
        tries=spec.tries,
    )
    if report.remaining:
        raise InputError(
            f"count: {report.remaining} initial overlaps of {spec.count} particles in box "
            f"{list(spec.box)} remain after {report.rounds} rounds of redrawn rotations; "
            "lower count or size"
        )
    return Placement(sizes, positions, angles), report


def _place(spec: CVTParticles, shape: Shape, rng: np.random.Generator) -> Placement:
    placement, report = place_cvt(spec, shape, rng)
    _LAST[:] = [report]
    log.info(
        "cvt: %d particles, %d initial overlaps found and removed (%d rotations redrawn)",
        spec.count,
        report.found,
        report.redrawn,
    )
    return placement


def last_report() -> OverlapReport | None:
    """Overlap report of the most recent ``cvt`` placement in this process, or None."""
    return _LAST[0] if _LAST else None


register_generator("cvt", CVTParticles, _place)
