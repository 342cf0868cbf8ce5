"""The rule before overlap regions, for comparisons: the farthest pair over all crossings.

The generic kernel groups more than two boundary crossings into overlap regions
and reports the region of the largest overlap (docs/contact-geometry.md); the
previous rule took I1 I2 as the farthest pair over all crossings at once. This
reference rebuilds that rule from the kernel's own pieces: each row is the
kernel's, except for pairs with more than two crossings, whose features are
recomputed with every crossing in one group.
"""

from __future__ import annotations

import numba
import numpy as np

from mldem.geometry._features import _region_features
from mldem.geometry._generic_kernels import _pair_crossings, _pair_one, _pair_scratch
from mldem.geometry._regions import _LABEL
from mldem.geometry._sincos import sincos_any


@numba.njit
def _rows(s1, s2, size1, pose1, size2, pose2, out):
    scratch = _pair_scratch()
    for i in range(len(size1)):
        row = out[i]
        _pair_one(s1, s2, size1[i], pose1[i], size2[i], pose2[i], row, scratch)
        ox, oy = pose1[i, 0], pose1[i, 1]
        n1, c1 = sincos_any(pose1[i, 2])  # the kernel's frames, bit for bit
        n2, c2 = sincos_any(pose2[i, 2])
        f1 = np.array([0.0, 0.0, c1, n1, size1[i]])
        f2 = np.array([pose2[i, 0] - ox, pose2[i, 1] - oy, c2, n2, size2[i]])
        ncross = _pair_crossings(s1, s2, f1, f2, scratch)
        if ncross <= 2:
            continue  # both rules agree
        cross = scratch.cross
        for k in range(ncross):
            cross[k, _LABEL] = 0.0
        ok, ov, mx, my, nx, ny = _region_features(s1, s2, f1, f2, cross, ncross, 0, scratch.roots)
        row[:] = 0.0
        if ok:
            row[0], row[1] = 1.0, ov
            row[2], row[3] = mx + ox, my + oy
            row[4], row[5] = nx, ny


def pair_all_crossings(data1, data2, size1, pose1, size2, pose2, out) -> None:
    """Features of n pairs into out (n, 6) by the farthest pair over all crossings.

    Arguments as ``mldem.geometry._generic_kernels.pair`` (packed shapes, size (n,),
    pose (n, 3), float64 contiguous).
    """
    _rows(data1, data2, size1, pose1, size2, pose2, out)
