"""Particle state as a struct of arrays (a particle is an index)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .buffers import ACC_WIDTH, LEDGER_WIDTH, TETHER_WIDTH, PairBuffers, WallBuffers
from .walls import WALL_WIDTH


class ParticleState(NamedTuple):
    """Per-particle arrays, N particles, SI units, unit thickness (2D).

    pos[N,2] centroid (m); angle[N] rotation (rad, anticlockwise); vel[N,2]
    (m/s) and omega[N] (rad/s) at the same time as pos; size[N] equivalent
    diameter (m); shape_id[N] index into the simulation's shape list;
    density[N] (kg/m^3); mass[N] (kg per m of thickness); inertia[N] moment
    of inertia about the centroid (kg m^2 per m); radius[N] bounding-circle
    radius (m); force[N,2] (N/m) and torque[N] (N m/m) last evaluated at pos;
    ref_pos[N,2] positions at the last broad-phase rebuild (m); nc[N,6] the
    non-conservative parts of force and torque (x, y, torque of local damping +
    contact dashpots, then of the tangential contact forces; N/m, N m/m), kept
    so both half kicks that apply them can book their work.
    """

    pos: np.ndarray
    angle: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    size: np.ndarray
    shape_id: np.ndarray
    density: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    radius: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    ref_pos: np.ndarray
    nc: np.ndarray

    @property
    def n(self) -> int:
        return len(self.mass)

    @classmethod
    def of_shape(cls, shape, shape_id: int, size, pos, angle, vel, omega, density) -> ParticleState:
        """n new particles of one shape (validated (n,) / (n, 2) float arrays), at rest
        forces; mass = density * area * size^2, inertia = density * inertia * size^4."""
        n = len(size)
        return cls(
            pos, angle, vel, omega, size, np.full(n, shape_id, dtype=np.int64), density,
            density * shape.area * size**2, density * shape.inertia * size**4,
            shape.bounding_radius * size, np.zeros((n, 2)), np.zeros(n), pos.copy(),
            np.zeros((n, 6)),
        )  # fmt: skip

    @classmethod
    def empty(cls) -> ParticleState:
        z1 = np.zeros(0)
        z2 = np.zeros((0, 2))
        return cls(
            z2, z1, z2.copy(), z1.copy(), z1.copy(), np.zeros(0, dtype=np.int64), z1.copy(),
            z1.copy(), z1.copy(), z1.copy(), z2.copy(), z1.copy(), z2.copy(), np.zeros((0, 6)),
        )  # fmt: skip

    def appended(self, other: ParticleState) -> ParticleState:
        """A new state holding these particles followed by ``other``'s (contiguous copies)."""
        return ParticleState(
            *(
                np.ascontiguousarray(np.concatenate([a, b]))
                for a, b in zip(self, other, strict=True)
            )
        )

    def to_dict(self) -> dict[str, np.ndarray]:
        return {k: v for k, v in self._asdict().items()}


@dataclass
class DynamicState:
    """Everything a step reads and writes besides the configuration: what a checkpoint
    holds. N particles, W walls, T tethers.

    particles: ParticleState; walls (W, WALL_WIDTH) wall rows (walls.W_* layout);
    wall_hist (N, W) tangential spring force of each particle-wall contact (N/m);
    tethers (T, 5) rows (particle, anchor x, anchor y, length m, stiffness N/m);
    acc (ACC_WIDTH,) energy accumulators (buffers.ACC_*, J/m); ledger
    (LEDGER_WIDTH,) the energy terms of the step in progress (buffers.LEDGER_*);
    pairs: Verlet list and pair buffers, walls_buf: wall candidate buffers (None
    until the first step prepares them); n_active / n_wall_rows: rows the last
    narrow phase filled; step_count; skin_used (m) of the current Verlet list;
    rebuilds: Verlet-list builds so far.
    """

    particles: ParticleState = field(default_factory=ParticleState.empty)
    walls: np.ndarray = field(default_factory=lambda: np.zeros((0, WALL_WIDTH)))
    wall_hist: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    tethers: np.ndarray = field(default_factory=lambda: np.zeros((0, TETHER_WIDTH)))
    acc: np.ndarray = field(default_factory=lambda: np.zeros(ACC_WIDTH))
    ledger: np.ndarray = field(default_factory=lambda: np.zeros(LEDGER_WIDTH))
    pairs: PairBuffers | None = None
    walls_buf: WallBuffers | None = None
    n_active: int = 0
    n_wall_rows: int = 0
    step_count: int = 0
    skin_used: float = 0.0
    rebuilds: int = 0

    #: scalar fields saved in a checkpoint's metadata
    COUNTERS = ("n_active", "n_wall_rows", "step_count", "skin_used", "rebuilds")

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array, by a flat name ("state.pos", "walls", "pb.hist", "wb.geo", ...)."""
        out = {f"state.{k}": v for k, v in self.particles._asdict().items()}
        out.update(walls=self.walls, wall_hist=self.wall_hist, tethers=self.tethers, acc=self.acc)
        if self.pairs is not None:
            # the resolver's cache is a speed-up that it rebuilds, not state
            out.update({f"pb.{k}": v for k, v in self.pairs._asdict().items() if k != "cache"})
        if self.walls_buf is not None:
            # the first two fields are self.walls and self.wall_hist
            out.update({f"wb.{k}": v for k, v in self.walls_buf._asdict().items()
                        if k not in ("walls", "hist")})  # fmt: skip
        return out

    def counters(self) -> dict[str, int | float]:
        return {k: getattr(self, k) for k in self.COUNTERS}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], counters: dict) -> DynamicState:
        """Inverse of :meth:`arrays` / :meth:`counters` (contiguous copies)."""

        def get(name: str) -> np.ndarray:
            return np.ascontiguousarray(arrays[name])

        n = len(arrays["state.mass"])
        if "state.nc" not in arrays:  # checkpoints from before the nc field
            arrays = {**arrays, "state.nc": np.zeros((n, 6))}
        particles = ParticleState(**{k: get(f"state.{k}") for k in ParticleState._fields})
        walls = get("walls").reshape(-1, WALL_WIDTH)
        hist = get("wall_hist").reshape(n, len(walls))
        acc = get("acc")
        acc = np.concatenate([acc, np.zeros(ACC_WIDTH - len(acc))])
        state = cls(
            particles, walls, hist, get("tethers").reshape(-1, TETHER_WIDTH), acc,
            **{k: counters[k] for k in cls.COUNTERS},
        )  # fmt: skip
        if "pb.pairs" in arrays:
            for key, length in (("pb.energy", "pb.hist"), ("wb.energy", "wb.size")):
                if key not in arrays:  # checkpoints from before the area law
                    arrays = {**arrays, key: np.zeros(len(arrays[length]))}
            m = len(arrays["pb.pairs"])
            state.pairs = PairBuffers(
                *(get(f"pb.{k}") for k in PairBuffers._fields if k != "cache"), np.zeros((m, 0))
            )
            wb = {k: get(f"wb.{k}") for k in WallBuffers._fields[2:]}
            state.walls_buf = WallBuffers(walls, hist, **wb)
        return state
