"""Closed-form contacts of disks: an obviously-correct stand-in for a Resolver in tests.

Same batch interface and conventions as GeometricResolver (normal toward
particle 1, overlap > 0 when touching, M = middle of the overlap segment).
Sizes are diameters; angles are ignored (a disk looks the same at any rotation).
"""

import numpy as np

from mldem.geometry.records import OUT_WIDTH, ContactBatch


class DiskResolver:
    """Contacts between disks (any rotation) and against wall lines."""

    def particle_particle(self, size1, pose1, size2, pose2) -> ContactBatch:
        s1, s2 = np.atleast_1d(size1).astype(float), np.atleast_1d(size2).astype(float)
        p1, p2 = np.atleast_2d(pose1).astype(float), np.atleast_2d(pose2).astype(float)
        n = max(len(s1), len(s2), len(p1), len(p2))
        s1, s2 = np.broadcast_to(s1, (n,)), np.broadcast_to(s2, (n,))
        p1, p2 = np.broadcast_to(p1, (n, 3)), np.broadcast_to(p2, (n, 3))
        out = np.zeros((n, OUT_WIDTH))
        for k in range(n):
            d = p1[k, :2] - p2[k, :2]
            dist = np.hypot(*d)
            overlap = 0.5 * (s1[k] + s2[k]) - dist
            if overlap > 0 and dist > 0:
                normal = d / dist
                point = p2[k, :2] + normal * (0.5 * s2[k] - 0.5 * overlap)
                out[k] = [1.0, overlap, point[0], point[1], normal[0], normal[1]]
        return ContactBatch.from_kernel_output(out, p1[:, :2], p2[:, :2])

    def particle_wall(self, size, pose, alpha, d_o) -> ContactBatch:
        s = np.atleast_1d(size).astype(float)
        p = np.atleast_2d(pose).astype(float)
        n = max(len(s), len(p))
        s, p = np.broadcast_to(s, (n,)), np.broadcast_to(p, (n, 3))
        al = np.broadcast_to(np.atleast_1d(alpha).astype(float), (n,))
        do = np.broadcast_to(np.atleast_1d(d_o).astype(float), (n,))
        out = np.zeros((n, OUT_WIDTH))
        for k in range(n):
            g = p[k, 0] * np.sin(al[k]) - p[k, 1] * np.cos(al[k]) - do[k]
            overlap = 0.5 * s[k] - abs(g)
            if overlap > 0:
                normal = np.sign(g) * np.array([np.sin(al[k]), -np.cos(al[k])])
                point = p[k, :2] - normal * 0.5 * (0.5 * s[k] + abs(g))
                out[k] = [1.0, overlap, point[0], point[1], normal[0], normal[1]]
        return ContactBatch.from_kernel_output(out, p[:, :2], None)
