"""Preallocated arrays the step kernels read and write, grouped in a few NamedTuples."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# geometry columns copied from a ContactBatch: touching, overlap, px, py, nx, ny
GEO_WIDTH = 6
# per-contact outputs: touching (after the segment-extent check), normal force, shear force
LAW_OUT_TOUCH, LAW_OUT_FN, LAW_OUT_FS = range(3)
LAW_OUT_WIDTH = 3
# per-contact force buffer of the parallel pair loop: Fx, Fy, torque on i, torque on j
FBUF_WIDTH = 4


class PairBuffers(NamedTuple):
    """Particle-particle candidates (Verlet list, M pairs in G shape groups).

    pairs[M,2] (i < j, particle 1 = i), sorted by group then i*N + j;
    hist[M] tangential spring force along the tangent (N/m), the contact
    history; group_off[G+1] candidate offsets of each group; group_cnt[G]
    active (bounding circles overlapping) count per group this step; act[M]
    candidate index of each active row; size1/size2[M], pose1/pose2[M,3]
    gathered resolver inputs; geo[M,6] resolver outputs; out[M,3] forces;
    fbuf[M,4] per-contact force and torques; energy[M] elastic energy of each
    row under the area law (J/m; ``_kernels.area_pair_rows``); cache[M,W] the state a
    coherent resolver keeps per candidate (``geometry.protocol.CachedPairResolver``;
    W = 0 when none does), zero when new, carried over like hist, not checkpointed.
    """

    pairs: np.ndarray
    hist: np.ndarray
    group_off: np.ndarray
    group_cnt: np.ndarray
    act: np.ndarray
    size1: np.ndarray
    pose1: np.ndarray
    size2: np.ndarray
    pose2: np.ndarray
    geo: np.ndarray
    out: np.ndarray
    fbuf: np.ndarray
    energy: np.ndarray
    cache: np.ndarray

    @classmethod
    def allocate(
        cls, pairs: np.ndarray, hist: np.ndarray, group_off: np.ndarray, cache=None
    ) -> PairBuffers:
        m = len(pairs)
        return cls(
            np.ascontiguousarray(pairs, dtype=np.int64),
            np.ascontiguousarray(hist, dtype=float),
            np.ascontiguousarray(group_off, dtype=np.int64),
            np.zeros(len(group_off) - 1, dtype=np.int64),
            np.zeros(m, dtype=np.int64),
            np.zeros(m),
            np.zeros((m, 3)),
            np.zeros(m),
            np.zeros((m, 3)),
            np.zeros((m, GEO_WIDTH)),
            np.zeros((m, LAW_OUT_WIDTH)),
            np.zeros((m, FBUF_WIDTH)),
            np.zeros(m),
            np.zeros((m, 0)) if cache is None else np.ascontiguousarray(cache, dtype=float),
        )


class WallBuffers(NamedTuple):
    """Particle-wall candidates, rebuilt every step (N particles, W walls, S shapes).

    walls[W,13] wall rows (walls.W_* layout); hist[N,W] tangential history;
    idx[N*W,2] (particle, wall) of each candidate, grouped by shape;
    group_cnt[S]; size[N*W], pose[N*W,3], line[N*W,2] (alpha, d_o) resolver
    inputs; geo[N*W,6] outputs; out[N*W,3] forces; force[W,2] total contact
    force exerted by the particles on each wall (N/m); energy[N*W] elastic energy
    of each row under the area law (J/m).
    """

    walls: np.ndarray
    hist: np.ndarray
    idx: np.ndarray
    group_cnt: np.ndarray
    size: np.ndarray
    pose: np.ndarray
    line: np.ndarray
    geo: np.ndarray
    out: np.ndarray
    force: np.ndarray
    energy: np.ndarray

    @classmethod
    def allocate(cls, walls: np.ndarray, hist: np.ndarray, n_shapes: int) -> WallBuffers:
        n, w = hist.shape
        m = max(n * w, 1)
        return cls(
            walls,
            hist,
            np.zeros((m, 2), dtype=np.int64),
            np.zeros(max(n_shapes, 1), dtype=np.int64),
            np.zeros(m),
            np.zeros((m, 3)),
            np.zeros((m, 2)),
            np.zeros((m, GEO_WIDTH)),
            np.zeros((m, LAW_OUT_WIDTH)),
            np.zeros((w, 2)),
            np.zeros(m),
        )


# layout of the scalar parameter array of the force kernel
PRM_DT, PRM_GX, PRM_GY, PRM_ALPHA, PRM_INC = range(5)
PRM_WIDTH = 5
# energy accumulators: cumulative friction / damping dissipation, wall work; current strain
# (normal + tangential + tethers) and current tangential strain alone
ACC_FRICTION, ACC_DAMPING, ACC_WALL_WORK, ACC_STRAIN, ACC_TSTRAIN = range(5)
ACC_WIDTH = 5
# one step's energy terms, left by the force phase for the second half kick to book:
# friction and damping work of the contacts with moving walls, wall work, strain
# (normal + tethers) and tangential strain now (J/m)
LEDGER_FRICTION, LEDGER_DAMPING, LEDGER_WALL_WORK, LEDGER_STRAIN, LEDGER_TSTRAIN = range(5)
LEDGER_WIDTH = 5
# tether rows: particle, anchor x, anchor y, rest length, stiffness
TETHER_WIDTH = 5
