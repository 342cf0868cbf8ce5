"""Contact forces: vectors, histograms (paper Fig. 23) and force chains (Fig. 22)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


def contact_force_vectors(normal, normal_force, shear_force) -> np.ndarray:
    """Force (k, 2) N/m on the first particle of each contact: fn n + fs t.

    normal (k, 2) unit toward that particle; tangent t = normal rotated
    anticlockwise by 90 deg.
    """
    n = np.asarray(normal, dtype=float).reshape(-1, 2)
    fn = np.asarray(normal_force, dtype=float).ravel()
    fs = np.asarray(shear_force, dtype=float).ravel()
    t = np.column_stack([-n[:, 1], n[:, 0]])
    return fn[:, None] * n + fs[:, None] * t


def force_histogram(values, bins=30, range=None, density: bool = False):  # noqa: A002
    """(edges (bins+1,), counts (bins,)) of force magnitudes |values| (N/m).

    ``density`` True gives a probability density (integral 1) instead of counts.
    """
    v = np.abs(np.asarray(values, dtype=float).ravel())
    if not np.all(np.isfinite(v)):
        raise InputError("force values must be finite")
    counts, edges = np.histogram(v, bins=bins, range=range, density=density)
    return edges, counts


@dataclass(frozen=True)
class ForceChains:
    """Segments of transmitted force.

    segments (k, 2, 2) m: centroid to centroid for particle pairs, centroid to
    contact point for wall contacts; force (k,) N/m (the measure chosen);
    pairs (k, 2) the contact rows kept.
    """

    segments: np.ndarray
    force: np.ndarray
    pairs: np.ndarray


def force_chains(
    pairs,
    positions,
    point,
    normal_force,
    shear_force=None,
    measure: str = "normal",
    threshold: float = 0.0,
    include_walls: bool = True,
) -> ForceChains:
    """Force-chain segments of the contacts whose force exceeds ``threshold`` (N/m).

    ``measure``: "normal" (|fn|) or "total" (sqrt(fn^2 + fs^2)). Draw with line
    width proportional to ``force`` (plotting.draw_force_chains). A common
    choice of ``threshold`` is the mean force (strong-force network).
    """
    p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    pos = np.asarray(positions, dtype=float)
    pt = np.asarray(point, dtype=float).reshape(-1, 2)
    fn = np.abs(np.asarray(normal_force, dtype=float).ravel())
    if measure == "normal":
        f = fn
    elif measure == "total":
        if shear_force is None:
            raise InputError("measure 'total' needs shear_force")
        f = np.hypot(fn, np.asarray(shear_force, dtype=float).ravel())
    else:
        raise InputError(f"measure must be 'normal' or 'total', got {measure!r}")
    wall = p[:, 1] < 0
    end = np.where(wall[:, None], pt, pos[np.where(wall, 0, p[:, 1])])
    seg = np.stack([pos[p[:, 0]], end], axis=1)
    keep = (f > threshold) & (include_walls | ~wall)
    return ForceChains(seg[keep], f[keep], p[keep])
