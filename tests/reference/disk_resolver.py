"""Closed-form contact resolver for disks (and ellipse-wall), test reference.

Satisfies the resolver contract (``mldem.geometry.protocol.Resolver``: ``for_pair``,
``particle_particle``, ``particle_wall``, their ``_into`` twins from
``BatchIntoMixin``, no closed-form ellipse fusion, no counters), written in plain
numpy from the definitions of paper Appendix A, independent of the package's kernels:

* disk-disk: I1, I2 are the intersections of the two circles, so M (midpoint of
  I1 I2) lies on the centre line at distance (d^2 + r1^2 - r2^2) / (2 d) from
  O1; n = (O1 - O2) / d; overlap = |N1 N2| = r1 + r2 - d.
* particle-wall (any Ellipse, disks included): A = deepest surface point
  (support point in the direction away from the particle's side), overlap =
  distance of A past the line, N = where line A-O1 meets the wall, M = (A+N)/2.
"""

from __future__ import annotations

import numpy as np

from mldem.geometry import ContactBatch
from mldem.geometry.protocol import BatchIntoMixin
from mldem.shapes import Ellipse


class DiskResolver(BatchIntoMixin):
    """Reference resolver: disk-disk pairs and ellipse (or disk) - wall contacts."""

    #: the engine must call this resolver, never its own ellipse kernels
    exact_ellipse_kernel = False

    def counts(self) -> dict[str, int]:
        return {}

    def reset_counts(self) -> None:
        pass

    def describe(self) -> dict:
        return {"type": "disk-reference"}

    def __init__(self, shape=None):
        shape = Ellipse(1.0) if shape is None else shape
        self.shapes = (shape, shape)

    def for_pair(self, shape1, shape2) -> DiskResolver:
        if not (isinstance(shape1, Ellipse) and isinstance(shape2, Ellipse)):
            raise ValueError("DiskResolver handles ellipses (and disks) only")
        r = DiskResolver(shape1)
        r.shapes = (shape1, shape2)
        return r

    @staticmethod
    def _batch(touching, overlap, point, normal, c1, c2):
        nan = np.where(touching[:, None], 1.0, np.nan)
        point = point * nan
        normal = normal * nan
        tangent = np.column_stack([-normal[:, 1], normal[:, 0]])
        branch2 = c2 - point if c2 is not None else np.full_like(point, np.nan)
        return ContactBatch(
            touching, np.where(touching, overlap, 0.0), point, normal, tangent, c1 - point, branch2
        )

    def particle_particle(self, size1, pose1, size2, pose2) -> ContactBatch:
        for s in self.shapes:
            if s.aspect != 1.0:
                raise ValueError("DiskResolver.particle_particle needs disks (Ellipse(1.0))")
        s1 = np.atleast_1d(np.asarray(size1, dtype=float))
        s2 = np.atleast_1d(np.asarray(size2, dtype=float))
        p1 = np.atleast_2d(np.asarray(pose1, dtype=float))
        p2 = np.atleast_2d(np.asarray(pose2, dtype=float))
        r1, r2 = 0.5 * s1, 0.5 * s2
        d_vec = p1[:, :2] - p2[:, :2]
        d = np.hypot(d_vec[:, 0], d_vec[:, 1])
        overlap = r1 + r2 - d
        touching = (overlap > 0.0) & (d > np.abs(r1 - r2))
        with np.errstate(invalid="ignore", divide="ignore"):
            n = d_vec / d[:, None]
            a = (d**2 + r1**2 - r2**2) / (2.0 * d)
        point = p1[:, :2] - a[:, None] * n
        return self._batch(touching, overlap, point, n, p1[:, :2], p2[:, :2])

    def particle_wall(self, size, pose, alpha, d_o) -> ContactBatch:
        shape = self.shapes[0]
        s = np.atleast_1d(np.asarray(size, dtype=float))
        p = np.atleast_2d(np.asarray(pose, dtype=float))
        al = np.atleast_1d(np.asarray(alpha, dtype=float))
        do = np.atleast_1d(np.asarray(d_o, dtype=float))
        n = max(len(s), len(p), len(al), len(do))
        s, al, do = (np.broadcast_to(v, (n,)) for v in (s, al, do))
        p = np.broadcast_to(p, (n, 3))
        w = np.column_stack([np.sin(al), -np.cos(al)])  # line normal: w.x = d_o on the wall
        signed = np.sum(p[:, :2] * w, axis=1) - do
        normal = np.where(signed[:, None] >= 0.0, w, -w)  # toward the particle's centre
        c, sn = np.cos(p[:, 2]), np.sin(p[:, 2])
        # body-frame direction of -normal; support point of the scaled ellipse
        bx = c * -normal[:, 0] + sn * -normal[:, 1]
        by = -sn * -normal[:, 0] + c * -normal[:, 1]
        a, b = shape.a * s, shape.b * s
        h = np.hypot(a * bx, b * by)
        qx, qy = a**2 * bx / h, b**2 * by / h
        deep = p[:, :2] + np.column_stack([c * qx - sn * qy, sn * qx + c * qy])
        overlap = h - np.abs(signed)
        touching = overlap > 0.0
        # N: line from A through O1 meets the wall: A + t (O1 - A), w.(.) = d_o
        ao = p[:, :2] - deep
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (do - np.sum(deep * w, axis=1)) / np.sum(ao * w, axis=1)
        foot = deep + t[:, None] * ao
        point = 0.5 * (deep + foot)
        return self._batch(touching, overlap, point, normal, p[:, :2], None)
