"""Particle state as a struct of arrays (a particle is an index)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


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
