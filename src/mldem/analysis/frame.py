"""One frame of a Record as plain arrays, so analyses need not know the Record type."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Frame:
    """Particle state, contacts and walls at one recorded instant.

    positions (N, 2) m; angles (N,) rad; velocities (N, 2) m/s; omega (N,) rad/s;
    sizes (N,) m; shape_id (N,) int; shapes list of Shape; density (N,) kg/m^3;
    pairs (k, 2) int (second index -1 - w for wall w); point, normal (k, 2);
    normal_force, shear_force (k,) N/m; walls (W, 2, 2) m end points (NaN when
    removed); wall_force (W, 2) N/m, force of the particles on each wall.
    """

    time: float
    positions: np.ndarray
    angles: np.ndarray
    velocities: np.ndarray
    omega: np.ndarray
    sizes: np.ndarray
    shape_id: np.ndarray
    shapes: list
    density: np.ndarray
    pairs: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    normal_force: np.ndarray
    shear_force: np.ndarray
    walls: np.ndarray
    wall_force: np.ndarray


def frame(record, index: int = -1) -> Frame:
    """Frame ``index`` (negative counts from the end) of an engine Record (duck-typed)."""
    n_frames = len(record.time)
    if not -n_frames <= index < n_frames:
        raise InputError(f"frame index must be in [{-n_frames}, {n_frames - 1}], got {index!r}")
    contacts = record.contacts[index] if len(record.contacts) else None
    walls = record.walls[index] if len(record.walls) else np.zeros((0, 2, 2))
    wall_force = record.wall_force[index] if record.wall_force is not None else np.zeros((0, 2))

    def field(name, width):
        if contacts is None:
            return np.zeros((0, width)) if width else np.zeros(0)
        return np.asarray(getattr(contacts, name))

    return Frame(
        time=float(record.time[index]),
        positions=np.asarray(record.position[index]),
        angles=np.asarray(record.angle[index]),
        velocities=np.asarray(record.velocity[index]),
        omega=np.asarray(record.omega[index]),
        sizes=np.asarray(record.size),
        shape_id=np.asarray(record.shape_id),
        shapes=list(record.shapes),
        density=np.asarray(record.density),
        pairs=field("pairs", 2).astype(np.int64).reshape(-1, 2),
        point=field("point", 2).reshape(-1, 2),
        normal=field("normal", 2).reshape(-1, 2),
        normal_force=field("normal_force", 0).ravel(),
        shear_force=field("shear_force", 0).ravel(),
        walls=np.asarray(walls, dtype=float).reshape(-1, 2, 2),
        wall_force=np.asarray(wall_force, dtype=float).reshape(-1, 2),
    )


def world_outlines(shapes, shape_id, sizes, positions, angles, n: int = 128) -> np.ndarray:
    """Boundary polygons (N, m, 2) m of the particles, anticlockwise, in world coordinates;
    m = n, or more when a polygon has more than n vertices (every vertex is kept)."""
    sizes = np.asarray(sizes, dtype=float)
    positions = np.asarray(positions, dtype=float)
    angles = np.asarray(angles, dtype=float)
    shape_id = np.asarray(shape_id, dtype=np.int64)
    m = max(len(s.boundary(n)) for s in shapes)  # a polygon gives max(n, its vertices)
    templates = np.stack([s.boundary(m) for s in shapes])  # (S, m, 2)
    body = templates[shape_id] * sizes[:, None, None]
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    x = c * body[..., 0] - s * body[..., 1] + positions[:, None, 0]
    y = s * body[..., 0] + c * body[..., 1] + positions[:, None, 1]
    return np.stack([x, y], axis=-1)
