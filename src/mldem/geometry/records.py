"""Contact records returned by every resolver (exact or learned).

Conventions (paper Appendix A): the normal points toward particle 1 (the
object); tangent = normal rotated anticlockwise by 90 deg, i.e. the normal is
the tangent rotated clockwise; overlap is positive when touching; branch
vectors go from the contact point M to the centroids: branch1 = O1 - M,
branch2 = O2 - M. Lengths in the units of the inputs (metres in a simulation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# column layout of the (n, 6) float array that kernels fill
# (names FEATURE_COLUMNS; engine/buffers.py has the LAW_OUT_* columns of the contact law)
OUT_TOUCHING, OUT_OVERLAP, OUT_PX, OUT_PY, OUT_NX, OUT_NY = range(6)
FEATURE_COLUMNS = ("touching", "overlap", "px", "py", "nx", "ny")
FEATURE_WIDTH = 6


def rotate_ccw(v: np.ndarray) -> np.ndarray:
    """Rotate 2-vectors (..., 2) anticlockwise by 90 degrees."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


@dataclass(frozen=True)
class Contact:
    """One contact. ``branch2`` is None for particle-wall contacts."""

    overlap: float
    point: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    branch1: np.ndarray
    branch2: np.ndarray | None = None


@dataclass(frozen=True)
class ContactBatch:
    """Contacts of n candidate pairs, as arrays.

    touching (n,) bool; overlap (n,); point, normal, tangent, branch1, branch2
    (n, 2). Rows that are not touching hold overlap 0 and NaN vectors.
    branch2 is all NaN for particle-wall batches.
    """

    touching: np.ndarray
    overlap: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    branch1: np.ndarray
    branch2: np.ndarray

    def __len__(self) -> int:
        return len(self.touching)

    def __getitem__(self, i: int) -> Contact | None:
        """The i-th pair as a Contact, or None when not touching."""
        if not self.touching[i]:
            return None
        b2 = self.branch2[i]
        return Contact(
            float(self.overlap[i]),
            self.point[i].copy(),
            self.normal[i].copy(),
            self.tangent[i].copy(),
            self.branch1[i].copy(),
            None if np.isnan(b2[0]) else b2.copy(),
        )

    @classmethod
    def from_kernel_output(
        cls, out: np.ndarray, centre1: np.ndarray, centre2: np.ndarray | None
    ) -> ContactBatch:
        """Build from a kernel's (n, 6) output and the centroids (n, 2) of both particles."""
        touching = out[:, OUT_TOUCHING] > 0.5
        nan = np.where(touching[:, None], 1.0, np.nan)
        point = out[:, OUT_PX : OUT_PY + 1] * nan
        normal = out[:, OUT_NX : OUT_NY + 1] * nan
        overlap = np.where(touching, out[:, OUT_OVERLAP], 0.0)
        branch2 = centre2 - point if centre2 is not None else np.full_like(point, np.nan)
        return cls(touching, overlap, point, normal, rotate_ccw(normal), centre1 - point, branch2)
