"""Calls from the engine into a resolver, filling the engine's (n, 6) buffers.

A resolver may offer ``particle_particle_into`` / ``particle_wall_into`` (the
GeometricResolver does): they write [touching, overlap, px, py, nx, ny] rows
straight into the buffer, skipping the validation and ContactBatch building
of the public methods, which cost more than the kernels at N ~ 500. Any other
resolver is called through its public batch methods.
"""

from __future__ import annotations

import numpy as np


def _store(batch, out: np.ndarray) -> None:
    out[:, 0] = batch.touching
    out[:, 1] = batch.overlap
    out[:, 2:4] = batch.point
    out[:, 4:6] = batch.normal


def resolve_pairs_into(resolver, size1, pose1, size2, pose2, out: np.ndarray) -> None:
    """Particle-particle features of n gathered pairs into ``out`` (n, 6)."""
    fast = getattr(resolver, "particle_particle_into", None)
    if fast is not None:
        fast(size1, pose1, size2, pose2, out)
    else:
        _store(resolver.particle_particle(size1, pose1, size2, pose2), out)


def resolve_walls_into(resolver, size, pose, line, out: np.ndarray) -> None:
    """Particle-wall features of n cases into ``out`` (n, 6); line (n, 2) = (alpha, d_o)."""
    fast = getattr(resolver, "particle_wall_into", None)
    if fast is not None:
        fast(size, pose, line, out)
    else:
        _store(resolver.particle_wall(size, pose, line[:, 0], line[:, 1]), out)
