"""The candidate pairs of the committed settled beds (``examples/data/*_state_geo.npz``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

BEDS = Path(__file__).resolve().parents[2] / "examples" / "data"


def bed_pairs(name: str, bounding_radius: float):
    """(size1, pose1, size2, pose2) of every pair of the one-shape bed ``name`` (a file of
    ``BEDS``) whose bounding circles (``bounding_radius`` x size) overlap."""
    state = np.load(BEDS / name)
    size, pos, angle = state["sizes"], state["positions"], state["angles"]
    i, j = np.triu_indices(len(size), 1)
    keep = np.hypot(*(pos[i] - pos[j]).T) < bounding_radius * (size[i] + size[j])
    i, j = i[keep], j[keep]
    return (
        size[i],
        np.column_stack([pos[i], angle[i]]),
        size[j],
        np.column_stack([pos[j], angle[j]]),
    )
