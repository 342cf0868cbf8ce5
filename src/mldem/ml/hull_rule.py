"""The hull rule of centre-line models: exact status for the pairs their hulls decide.

Two particles whose convex hulls are disjoint are apart; two convex particles whose
hulls overlap touch. ``HullRule`` decides this for pp cues in the standardized
frame with GJK on the support table of ``wall_table``
(``_net_kernels.hull_test``): a separating axis certifies apart, a triangle of
support points around the origin certifies overlap. Pairs within the table's
tolerance of touching hulls (``wall_table.hull_tolerance``, about 1e-8 object
sizes) stay undecided. For a non-convex (star-shaped) template overlapping hulls
are not enough: there the pair touches when one of 2 x 8 outline probes near the
line of centres, boundary points of either particle, lies inside the other
(``_net_kernels.outlines_cross``, margin ``features.radial_tolerance``).

A model trained with ``TrainConfig.hull_rule`` applies it to the pairs the
centre-line gaps leave open (``features.centre_line_rules``). Its classifier
trains on the pairs left after both (for a convex template next to none are
left, so there it trains on the gaps' band) and runs on the pairs left.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..shapes import Shape
from . import _net_kernels, features, wall_table


@dataclass(frozen=True)
class HullRule:
    """Support table (3, m + 1) and tolerance of a template, whether it is convex (then
    overlapping hulls mean touching), the symmetry order k of the rotation inputs, and
    the radial table and its tolerance for the outline probes."""

    table: np.ndarray
    tol: float
    convex: bool
    k: int
    radial: np.ndarray  # features.centre_line_tables, for the outline probes
    radial_tol: float

    @classmethod
    def for_shape(
        cls, shape: Shape, k: int, table: np.ndarray | None = None, radial: np.ndarray | None = None
    ) -> HullRule:
        """The rule of ``shape`` (star-shaped); ``table`` / ``radial`` reuse computed tables."""
        table = wall_table.support_table(shape) if table is None else table
        radial = features.centre_line_tables(shape) if radial is None else radial
        tol, radial_tol = wall_table.hull_tolerance(table), features.radial_tolerance(radial)
        return cls(table, tol, bool(shape.is_convex), int(k), radial, radial_tol)

    @property
    def probes(self) -> np.ndarray:
        """The outline probes (k, 3) of the numba kernels; none for a convex template."""
        return np.empty((0, 3)) if self.convex else _net_kernels.PROBES

    def decide(self, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(touching, apart) (n,) bool for pp model inputs (n, >= 5) [rel, x, y, cos k theta,
        sin k theta, ...]: apart where the hulls are disjoint, touching where they overlap
        and the template is convex or an outline probe is inside the other particle."""
        inputs = np.asarray(inputs, dtype=float)
        # a k-fold symmetric template looks the same at theta and theta + 2 pi / k
        theta = np.arctan2(inputs[:, 4], inputs[:, 3]) / self.k
        out = np.empty(len(inputs), dtype=np.int8)
        _net_kernels.hull_tests(
            self.table, inputs[:, 0].copy(), inputs[:, 1].copy(), inputs[:, 2].copy(), theta,
            self.tol, out,
        )  # fmt: skip
        apart = out == _net_kernels.HULLS_APART
        touching = out == _net_kernels.HULLS_OVERLAP
        if not self.convex:
            rows = np.flatnonzero(touching)
            crossed = np.empty(len(rows), dtype=np.bool_)
            _net_kernels.outlines_cross_all(
                self.radial, inputs[rows, 0], inputs[rows, 1], inputs[rows, 2], theta[rows],
                self.probes, self.radial_tol, crossed,
            )  # fmt: skip
            touching[rows] = crossed
        return touching, apart
