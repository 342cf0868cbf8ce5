"""What a run returns: time series of the particle state, energies, contacts and walls."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..shapes import Shape
from .buffers import LAW_OUT_FN, LAW_OUT_FS, LAW_OUT_TOUCH

ENERGY_KEYS = (
    "kinetic",
    "rotational",
    "gravitational",
    "strain",
    "friction_dissipated",
    "damping_dissipated",
    "wall_work",
)


@dataclass
class ContactSnapshot:
    """Touching contacts at one record, k of them.

    pairs[k,2] int: (i, j) particle indices, or (i, -1 - wall_index) for a
    wall contact; point[k,2] contact point M (m); normal[k,2] unit normal
    toward particle i; normal_force[k] (N/m, >= 0 unless the law allows
    tension); shear_force[k] (N/m) along the tangent (normal rotated
    anticlockwise by 90 deg), acting on particle i.
    """

    pairs: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    normal_force: np.ndarray
    shear_force: np.ndarray

    def __len__(self) -> int:
        return len(self.pairs)

    @classmethod
    def from_buffers(cls, pb, wb, n_active: int, n_wall_rows: int) -> ContactSnapshot:
        """The touching rows of the engine's pair and wall buffers (copies)."""
        tp = pb.out[:n_active, LAW_OUT_TOUCH] > 0.5
        tw = wb.out[:n_wall_rows, LAW_OUT_TOUCH] > 0.5
        pp = pb.pairs[pb.act[:n_active][tp]]
        pw = wb.idx[:n_wall_rows][tw].copy()
        pw[:, 1] = -1 - pw[:, 1]
        pgeo, wgeo = pb.geo[:n_active][tp], wb.geo[:n_wall_rows][tw]
        pout, wout = pb.out[:n_active][tp], wb.out[:n_wall_rows][tw]
        return cls(
            np.concatenate([pp, pw]),
            np.concatenate([pgeo[:, 2:4], wgeo[:, 2:4]]),
            np.concatenate([pgeo[:, 4:6], wgeo[:, 4:6]]),
            np.concatenate([pout[:, LAW_OUT_FN], wout[:, LAW_OUT_FN]]),
            np.concatenate([pout[:, LAW_OUT_FS], wout[:, LAW_OUT_FS]]),
        )


@dataclass
class Record:
    """Frames of one :meth:`Simulation.run`, T records of N particles and W walls.

    time[T] (s); position[T,N,2] (m); angle[T,N] (rad); velocity[T,N,2] (m/s);
    omega[T,N] (rad/s); size[N] (m, equivalent diameter); shape_id[N];
    shapes (list of Shape, index = shape_id); density[N] (kg/m^3);
    energy: dict of [T] arrays (J per m of thickness) with keys ENERGY_KEYS;
    ``friction_dissipated``, ``damping_dissipated`` and ``wall_work`` are
    cumulative since t = 0 of the simulation, so kinetic + rotational +
    gravitational + strain + friction_dissipated + damping_dissipated -
    wall_work stays constant; contacts: list of T ContactSnapshot; walls:
    list of T arrays [W,2,2] of end points (line walls clipped to
    +-1000 m along the line from their foot point; removed walls NaN);
    wall_force[T,W,2] total contact force exerted by the particles on each
    wall (N/m; zero for removed walls); config: Simulation.config().
    """

    time: np.ndarray
    position: np.ndarray
    angle: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    size: np.ndarray
    shape_id: np.ndarray
    shapes: list[Shape]
    density: np.ndarray
    energy: dict[str, np.ndarray]
    contacts: list[ContactSnapshot] = field(default_factory=list)
    walls: list[np.ndarray] = field(default_factory=list)
    wall_force: np.ndarray | None = None
    config: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.time)

    def total_energy(self) -> np.ndarray:
        """kinetic + rotational + gravitational + strain (J/m), [T]."""
        e = self.energy
        return e["kinetic"] + e["rotational"] + e["gravitational"] + e["strain"]

    def energy_balance(self) -> np.ndarray:
        """Total mechanical energy plus dissipation minus wall work, [T]; constant if consistent."""
        e = self.energy
        return (
            self.total_energy()
            + e["friction_dissipated"]
            + e["damping_dissipated"]
            - e["wall_work"]
        )


class Frame(NamedTuple):
    """The state at one record: time (s); position (N, 2) m; angle (N,) rad; velocity
    (N, 2) m/s; omega (N,) rad/s; energy (dict of ENERGY_KEYS, J/m); contacts
    (ContactSnapshot); walls (W, 2, 2) end points m; wall_force (W, 2) N/m."""

    time: float
    position: np.ndarray
    angle: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    energy: dict[str, float]
    contacts: ContactSnapshot
    walls: np.ndarray
    wall_force: np.ndarray


def _padded(a: np.ndarray, shape: tuple) -> np.ndarray:
    """``a`` with rows added as NaN up to ``shape`` (particles added during a run)."""
    if a.shape[0] == shape[0]:
        return a
    out = np.full(shape, np.nan)
    out[: a.shape[0]] = a
    return out


def record_from_frames(
    frames: list[Frame], size, shape_id, shapes, density, n_walls: int, config: dict
) -> Record:
    """A Record of ``frames``; the particle arrays (size, shape_id, density (N,)) are those
    at the end, earlier frames padded with NaN for particles added since."""
    n = len(size)
    keys = frames[0].energy.keys()
    return Record(
        time=np.array([f.time for f in frames]),
        position=np.stack([_padded(f.position, (n, 2)) for f in frames]),
        angle=np.stack([_padded(f.angle, (n,)) for f in frames]),
        velocity=np.stack([_padded(f.velocity, (n, 2)) for f in frames]),
        omega=np.stack([_padded(f.omega, (n,)) for f in frames]),
        size=np.array(size, copy=True),
        shape_id=np.array(shape_id, copy=True),
        shapes=list(shapes),
        density=np.array(density, copy=True),
        energy={k: np.array([f.energy[k] for f in frames]) for k in keys},
        contacts=[f.contacts for f in frames],
        walls=[f.walls for f in frames],
        wall_force=np.stack([_padded(f.wall_force, (n_walls, 2)) for f in frames]),
        config=config,
    )
