"""Coordination numbers: contacts per particle, also with particles expanded (paper Fig. 19).

The paper recounts contacts with every particle size expanded by 1 % to see
through the small oscillations of NetDEM packings; ``detect_contacts`` does
that with any resolver (exact or learned) on bounding-circle candidates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine.walls import line_parameters
from ..errors import InputError
from ..geometry.protocol import Resolver
from ..placement import bounding_circle_pairs
from .frame import frame


def coordination_numbers(pairs, n_particles: int, include_walls: bool = True) -> np.ndarray:
    """Contacts of each particle (N,) int from contact pairs (k, 2).

    A particle-particle row (i, j) counts for both; a wall row (i, -1 - w)
    counts for i when ``include_walls``.
    """
    p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(p) and (p[:, 0].min() < 0 or p.max() >= n_particles):
        raise InputError(f"pairs must index particles in [0, {n_particles - 1}], got {p.max()}")
    particle = p[:, 1] >= 0
    ends = [p[:, 0] if include_walls else p[particle, 0], p[particle, 1]]
    return np.bincount(np.concatenate(ends), minlength=n_particles).astype(np.int64)


def coordination_histogram(counts, max_count: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(values, number of particles) for coordination numbers 0..max_count."""
    c = np.asarray(counts, dtype=np.int64)
    top = int(c.max(initial=0)) if max_count is None else int(max_count)
    hist = np.bincount(np.minimum(c, top), minlength=top + 1)
    return np.arange(top + 1), hist


def mean_coordination(counts, exclude_rattlers: bool = False) -> float:
    """Mean coordination number; ``exclude_rattlers`` drops particles with fewer than 2 contacts."""
    c = np.asarray(counts, dtype=float)
    if exclude_rattlers:
        c = c[c >= 2]
    return float(c.mean()) if len(c) else float("nan")


@dataclass(frozen=True)
class ContactSet:
    """Detected contacts: pairs (k, 2) (wall rows (i, -1 - w)); overlap (k,) m;
    point (k, 2) m; normal (k, 2) unit, toward the first particle of the row."""

    pairs: np.ndarray
    overlap: np.ndarray
    point: np.ndarray
    normal: np.ndarray


def _pair_resolver(resolver, shapes, a: int, b: int):
    if len(shapes) == 1:
        return resolver
    if not isinstance(resolver, Resolver):
        raise InputError(
            "several shapes need a resolver with for_pair(shape1, shape2) "
            "(mldem.geometry.protocol.Resolver)"
        )
    return resolver.for_pair(shapes[a], shapes[b])


def detect_contacts(
    resolver,
    shapes,
    shape_id,
    sizes,
    positions,
    angles,
    walls=None,
    expansion: float = 0.0,
) -> ContactSet:
    """Contacts of particles whose sizes are multiplied by (1 + expansion).

    ``resolver``: any object with batch ``particle_particle`` and
    ``particle_wall`` (GeometricResolver, NetworkResolver); ``for_pair`` is
    used when there are several shapes. ``walls`` (W, 2, 2) segment end points
    (rows with NaN are skipped); a wall contact counts only if its contact
    point projects onto the segment. Walls are not expanded.
    """
    if not np.isfinite(expansion) or not -0.5 < expansion < 1.0:
        raise InputError(f"expansion must be in (-0.5, 1), got {expansion!r}")
    sizes = np.asarray(sizes, dtype=float) * (1.0 + expansion)
    pos = np.asarray(positions, dtype=float)
    ang = np.asarray(angles, dtype=float)
    sid = np.asarray(shape_id, dtype=np.int64)
    bound = np.array([s.bounding_radius for s in shapes])[sid] * sizes
    pose = np.column_stack([pos, ang])
    rows, overlap, point, normal = [], [], [], []

    def keep(idx_pairs, batch, mask=True):
        t = np.asarray(batch.touching, dtype=bool) & mask
        rows.append(idx_pairs[t])
        overlap.append(np.asarray(batch.overlap)[t])
        point.append(np.asarray(batch.point)[t])
        normal.append(np.asarray(batch.normal)[t])

    cand = bounding_circle_pairs(bound, pos)
    for a in np.unique(sid[cand[:, 0]]) if len(cand) else []:
        for b in np.unique(sid[cand[:, 1]]):
            sel = cand[(sid[cand[:, 0]] == a) & (sid[cand[:, 1]] == b)]
            if len(sel):
                i, j = sel[:, 0], sel[:, 1]
                res = _pair_resolver(resolver, shapes, a, b)
                keep(sel, res.particle_particle(sizes[i], pose[i], sizes[j], pose[j]))
    segs = np.zeros((0, 2, 2)) if walls is None else np.asarray(walls, dtype=float)
    for w, (p1, p2) in enumerate(segs):
        if not np.isfinite([p1, p2]).all():
            continue
        alpha, d_o = line_parameters(p1, p2)
        dist = np.abs(pos[:, 0] * np.sin(alpha) - pos[:, 1] * np.cos(alpha) - d_o)
        for a in np.unique(sid):
            near = np.flatnonzero((dist < bound) & (sid == a))
            if not len(near):
                continue
            res = _pair_resolver(resolver, shapes, a, a)
            batch = res.particle_wall(sizes[near], pose[near], alpha, d_o)
            along = (np.nan_to_num(np.asarray(batch.point)) - p1) @ (p2 - p1)
            on_segment = (along >= 0) & (along <= (p2 - p1) @ (p2 - p1))
            keep(np.column_stack([near, np.full(len(near), -1 - w)]), batch, on_segment)
    if not rows:
        return ContactSet(
            np.zeros((0, 2), np.int64), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2))
        )
    return ContactSet(
        np.concatenate(rows).astype(np.int64).reshape(-1, 2),
        np.concatenate(overlap),
        np.concatenate(point).reshape(-1, 2),
        np.concatenate(normal).reshape(-1, 2),
    )


def coordination_at(
    record,
    index: int = -1,
    include_walls: bool = True,
    resolver=None,
    expansion: float = 0.0,
) -> np.ndarray:
    """Coordination numbers (N,) at frame ``index`` of a Record.

    Without ``resolver``: from the recorded contacts. With one: contacts are
    re-detected with sizes multiplied by (1 + expansion) (paper: 1 %).
    """
    f = frame(record, index)
    n = len(f.sizes)
    if resolver is None:
        if expansion != 0.0:
            raise InputError("expansion needs a resolver to re-detect contacts")
        return coordination_numbers(f.pairs, n, include_walls)
    walls = f.walls if include_walls else None
    found = detect_contacts(
        resolver, f.shapes, f.shape_id, f.sizes, f.positions, f.angles, walls, expansion
    )
    return coordination_numbers(found.pairs, n, include_walls)
