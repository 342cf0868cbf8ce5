"""Numba kernel of the broad phase (private; wrapper: broadphase.candidate_pairs)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def build_pairs(pos, radius, skin, cell, x0, y0, nx, ny):
    """Cell-list broad phase: all pairs i < j with |x_i - x_j| < r_i + r_j + skin, (M, 2).

    ``cell`` >= 2 max(radius) + skin; the grid of nx * ny cells starts at (x0, y0)
    (positions outside are clamped into the border cells, which stays exact).
    """
    n = pos.shape[0]
    ncell = nx * ny
    cell_of = np.empty(n, dtype=np.int64)
    count = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        cx = min(max(int((pos[i, 0] - x0) / cell), 0), nx - 1)
        cy = min(max(int((pos[i, 1] - y0) / cell), 0), ny - 1)
        cell_of[i] = cy * nx + cx
        count[cell_of[i] + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    start = count.copy()
    order = np.empty(n, dtype=np.int64)
    fill = count[:-1].copy()
    for i in range(n):
        order[fill[cell_of[i]]] = i
        fill[cell_of[i]] += 1
    per = np.zeros(n + 1, dtype=np.int64)
    for sweep in range(2):
        if sweep == 1:
            for i in range(n):
                per[i + 1] += per[i]
            out = np.empty((per[n], 2), dtype=np.int64)
        else:
            out = np.empty((0, 2), dtype=np.int64)
        for i in range(n):
            ci = cell_of[i]
            cx = ci % nx
            cy = ci // nx
            k = per[i]
            m = 0
            for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                    g = gy * nx + gx
                    for s in range(start[g], start[g + 1]):
                        j = order[s]
                        if j <= i:
                            continue
                        dx = pos[i, 0] - pos[j, 0]
                        dy = pos[i, 1] - pos[j, 1]
                        r = radius[i] + radius[j] + skin
                        if dx * dx + dy * dy < r * r:
                            if sweep == 1:
                                out[k + m, 0] = i
                                out[k + m, 1] = j
                            m += 1
            if sweep == 0:
                per[i + 1] = m
    return out
