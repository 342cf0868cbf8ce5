"""Particle-wall contacts from a support table: exact up to interpolation, no nets.

In the standardized frame (particle at the origin, unit size, zero rotation)
a wall case is its foot direction phi and distance D >= 0, the pw inputs
``[cos phi, sin phi, D]`` (``features``). Its contact depends on the template
only through the support value h(phi) and the support point A(phi), the
boundary point furthest toward the wall (docs/contact-geometry.md,
"Particle-wall features"):

- touching iff h(phi) > D, and then overlap = h(phi) - D;
- contact point M = (A + N) / 2, where N = A D / h(phi) is where the line
  from the centroid through A meets the wall.

A model trained with the pw method ``"support_table"`` keeps no pw nets: at
load it samples h and A at ``TABLE_SIZE`` directions with the
GeometricResolver (the deepest point of a wall just off the centroid) and
interpolates them linearly. The status and the overlap follow h, which is
continuous; the point follows A, which jumps where a flat piece of the convex
hull faces the wall (a polygon side, a bridged concavity), so the point is
off there in one table interval per jump.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..geometry import GeometricResolver
from ..geometry.records import FEATURE_WIDTH
from ..shapes import Shape
from .features import periodic_lookup

TABLE_SIZE = 16384  # point MAE on grain-1 test walls: 3.4e-5 at 8192, 1.8e-5 here
PW_METHODS = ("nets", "support_table")
_PROBE = 1e-3  # distance of the labelling wall from the centroid (object sizes)


def support_table(shape: Shape, n: int = TABLE_SIZE) -> np.ndarray:
    """(3, n + 1) rows [h, A_x, A_y] of the unit-size template at phi = 2 pi i / n,
    i = 0..n (the last column repeats the first), labelled by the GeometricResolver."""
    phi = np.arange(n) * (2.0 * np.pi / n)
    # the wall x sin(a) - y cos(a) = d has its foot point d (sin a, -cos a): a = phi + pi / 2
    wall = np.column_stack([phi + 0.5 * np.pi, np.full(n, _PROBE)])
    rec = np.empty((n, FEATURE_WIDTH))
    GeometricResolver(shape).particle_wall_into(np.ones(n), np.zeros((n, 3)), wall, rec)
    if not np.all(rec[:, 0] > 0.0):
        raise InputError(
            f"{shape!r} reaches less than {_PROBE} of its size past its centroid in some "
            "direction; a support table needs the centroid inside the convex hull"
        )
    h = rec[:, 1] + _PROBE
    point = 2.0 * rec[:, 2:4] / (1.0 + _PROBE / h)[:, None]  # M = A (1 + D / h) / 2
    table = np.vstack([h, point.T])
    return np.hstack([table, table[:, :1]])


def hull_tolerance(table: np.ndarray, sample_error: float = 1e-9) -> float:
    """Bound (object sizes, per unit of size) on how far h read from ``table`` by linear
    interpolation may fall below the true support value: between samples u_i, u_j
    the direction is a u_i + b u_j with a, b >= 0 and a + b <= 1 / cos(step / 2), and h is
    sublinear, so h <= the interpolated value + (1 / cos(step / 2) - 1) max h;
    ``sample_error`` covers the samples themselves."""
    step = 2.0 * np.pi / (table.shape[1] - 1)
    return float((1.0 / np.cos(0.5 * step) - 1.0) * np.max(table[0]) + sample_error)


def pw_contacts(table: np.ndarray, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Status (n,) bool and features (n, 3) [px, py, overlap] (NaN where apart) for pw
    inputs (n, 3) [cos phi, sin phi, D]."""
    inputs = np.asarray(inputs, dtype=float)
    phi = np.arctan2(inputs[:, 1], inputs[:, 0])
    dist = inputs[:, 2]
    h = periodic_lookup(table[0], phi)
    status = h > dist
    feats = np.full((len(inputs), 3), np.nan)
    t = 0.5 * (1.0 + dist[status] / h[status])
    feats[status, 0] = t * periodic_lookup(table[1], phi[status])
    feats[status, 1] = t * periodic_lookup(table[2], phi[status])
    feats[status, 2] = h[status] - dist[status]
    return status, feats
