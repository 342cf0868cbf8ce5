"""Exact contact detection and resolution (GeoDEM), paper Appendix A.

The public methods validate and broadcast inputs, then call numba kernels:
closed forms for ellipse pairs (``_ellipse_kernels``) and a boundary-sampling
kernel with exact refinement for Fourier grains, polygons and mixed pairs
(``_generic_kernels``). Scalars in give a Contact or None; arrays in give a
ContactBatch.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from ..errors import InputError
from ..shapes import Ellipse, Polygon, Shape
from .records import FEATURE_WIDTH, Contact, ContactBatch


def _as_pairs(size, pose, name: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """Validate sizes (n,) and poses (n, 3); return float arrays and whether input was scalar."""
    s = np.asarray(size, dtype=float)
    p = np.asarray(pose, dtype=float)
    scalar = s.ndim == 0 and p.ndim == 1
    s = np.atleast_1d(s)
    p = np.atleast_2d(p)
    if p.shape[-1] != 3:
        raise InputError(f"{name} pose must be (x, y, angle) or (n, 3), got shape {p.shape}")
    if not np.all(np.isfinite(s)) or not np.all(np.isfinite(p)):
        raise InputError(f"{name} size and pose must be finite (no NaN or infinity)")
    if np.any(s <= 0.0):
        raise InputError(f"{name} size must be positive, got min {s.min()!r}")
    return s, p, scalar


def _broadcast(n: int, *arrays: np.ndarray) -> list[np.ndarray]:
    out = []
    for a in arrays:
        if len(a) not in (1, n):
            raise InputError(f"batch lengths differ: {len(a)} vs {n}")
        out.append(np.ascontiguousarray(np.broadcast_to(a, (n,) + a.shape[1:])))
    return out


def pair_inputs(size1, pose1, size2, pose2):
    """Validated, broadcast pair inputs: (s1 (n,), p1 (n, 3), s2, p2, scalar)."""
    s1, p1, scalar1 = _as_pairs(size1, pose1, "particle 1")
    s2, p2, scalar2 = _as_pairs(size2, pose2, "particle 2")
    n = max(len(s1), len(s2), len(p1), len(p2))
    s1, p1, s2, p2 = _broadcast(n, s1, p1, s2, p2)
    return s1, p1, s2, p2, scalar1 and scalar2


def wall_inputs(size, pose, alpha, d_o):
    """Validated, broadcast wall inputs: (s (n,), p (n, 3), wall (n, 2) = [alpha, d_o], scalar)."""
    s, p, scalar = _as_pairs(size, pose, "particle")
    al = np.atleast_1d(np.asarray(alpha, dtype=float))
    do = np.atleast_1d(np.asarray(d_o, dtype=float))
    if not (np.all(np.isfinite(al)) and np.all(np.isfinite(do))):
        raise InputError("wall alpha and d_o must be finite")
    n = max(len(s), len(p), len(al), len(do))
    s, p, al, do = _broadcast(n, s, p, al, do)
    wall = np.ascontiguousarray(np.column_stack([al, do]))
    return s, p, wall, scalar and np.ndim(alpha) == 0 and np.ndim(d_o) == 0


class GeometricResolver:
    """Exact contact features for one shape, or a (shape_1, shape_2) pair.

    ``particle_particle(size1, pose1, size2, pose2)``: particle 1 has shape_1.
    ``particle_wall(size, pose, alpha, d_o)``: the particle has shape_1; the wall
    is the line x sin(alpha) - y cos(alpha) - d_o = 0.
    """

    def __init__(
        self,
        shape: Shape | tuple[Shape, Shape],
        *,
        coherent: bool = True,
        tracking: bool = True,
    ):
        shapes = tuple(shape) if isinstance(shape, (tuple, list)) else (shape, shape)
        if len(shapes) != 2 or not all(isinstance(s, Shape) for s in shapes):
            raise InputError(f"GeometricResolver needs a Shape or a pair of Shapes, got {shape!r}")
        self.shapes: tuple[Shape, Shape] = shapes
        #: keep near-node lists per candidate pair in the engine (pair_cache_width); False
        #: runs the full descent at every step (the same features, for comparisons)
        self.coherent = bool(coherent)
        #: with coherent, also track smooth pairs' crossings from step to step
        #: (``_tracked_kernels``: the same features to about 1e-11 of a size, not bit for
        #: bit); False keeps the lists alone, which give the plain features bit for bit
        self.tracking = bool(tracking)
        self._pairs: dict[tuple[str, str], GeometricResolver] = {}

    def __repr__(self) -> str:
        return f"GeometricResolver({self.shapes[0]!r}, {self.shapes[1]!r})"

    def for_pair(self, shape1: Shape, shape2: Shape) -> GeometricResolver:
        """Resolver for particles of ``shape1`` against ``shape2`` (cached)."""
        if (shape1, shape2) == self.shapes:
            return self
        key = (shape1.shape_hash(), shape2.shape_hash())
        if key not in self._pairs:
            self._pairs[key] = GeometricResolver(
                (shape1, shape2), coherent=self.coherent, tracking=self.tracking
            )
        return self._pairs[key]

    #: the engine may compute ellipse features with geometry.kernels (the same numbers)
    exact_ellipse_kernel = True

    def counts(self) -> dict[str, int]:
        """No counters: exact geometry resolves every pair the same way."""
        return {}

    def reset_counts(self) -> None:
        """Nothing to reset (see counts)."""

    def describe(self) -> dict:
        """{"type": "geo", "shapes": [descriptor, descriptor]} (JSON-able)."""
        return {"type": "geo", "shapes": [s.descriptor() for s in self.shapes]}

    @cached_property
    def _both_ellipses(self) -> bool:
        return all(isinstance(s, Ellipse) for s in self.shapes)

    @cached_property
    def _packed(self):
        from ._packing import pack_shape

        return tuple(pack_shape(s) for s in self.shapes)

    @property
    def packed_shapes(self) -> tuple[np.ndarray, np.ndarray]:
        """Both shapes packed for the generic kernels (``_packing.pack_shape``),
        for kernels outside this module (NetDEM's refinement)."""
        return self._packed

    def particle_particle(self, size1, pose1, size2, pose2) -> Contact | None | ContactBatch:
        """Contact between particle 1 (shape_1) and particle 2 (shape_2), sizes in metres."""
        s1, p1, s2, p2, scalar = pair_inputs(size1, pose1, size2, pose2)
        n = len(s1)
        out = np.zeros((n, FEATURE_WIDTH))
        self.particle_particle_into(s1, p1, s2, p2, out)
        batch = ContactBatch.from_kernel_output(out, p1[:, :2], p2[:, :2])
        return batch[0] if scalar else batch

    def particle_wall(self, size, pose, alpha, d_o) -> Contact | None | ContactBatch:
        """Contact between a particle of shape_1 and the wall line (alpha, d_o)."""
        s, p, wall, scalar = wall_inputs(size, pose, alpha, d_o)
        n = len(s)
        out = np.zeros((n, FEATURE_WIDTH))
        self.particle_wall_into(s, p, wall, out)
        batch = ContactBatch.from_kernel_output(out, p[:, :2], None)
        return batch[0] if scalar else batch

    # ------------------------------------------------ fast path (trusted input)
    def particle_particle_into(self, size1, pose1, size2, pose2, out) -> None:
        """Fill ``out`` (n, 6) = [touching, overlap, px, py, nx, ny] without validation.

        For callers that already hold validated, C-contiguous float64 arrays of
        equal length (the engine); see records.py for the column layout.
        """
        if self._both_ellipses:
            from . import _ellipse_kernels

            _ellipse_kernels.ellipse_ellipse(
                self._semi[0], self._semi[1], size1, pose1, size2, pose2, out
            )
        else:
            from . import _generic_kernels

            _generic_kernels.pair(self._packed[0], self._packed[1], size1, pose1, size2, pose2, out)

    #: skin of the near-node lists (``_coherent_kernels``): a fraction of particle 2's size
    COHERENCE_SKIN = 1e-3

    @property
    def pair_cache_width(self) -> int:
        """Floats of state per candidate pair (``protocol.CachedPairResolver``): the
        near-node lists of the outline trees, and the track's slots with ``tracking``
        (smooth pairs only: a pair with a polygon keeps the lists alone); none for
        ellipse pairs (closed forms)."""
        if self._both_ellipses or not self.coherent:
            return 0
        from ._coherent_kernels import CACHE_WIDTH
        from ._tracked_kernels import TRACK_WIDTH

        smooth = not any(isinstance(s, Polygon) for s in self.shapes)
        return TRACK_WIDTH if self.tracking and smooth else CACHE_WIDTH

    def cache_args(self, cache, rows) -> tuple:
        """The trailing (cache, rows, skin) arguments of the exact kernels that keep
        near-node lists (``geometry.kernels.exact_rows`` and its callers); () for None."""
        return () if cache is None else (cache, rows, self.COHERENCE_SKIN)

    def particle_particle_cached_into(self, size1, pose1, size2, pose2, out, cache, rows) -> None:
        """:meth:`particle_particle_into` with each pair's near-node list kept in
        cache[rows[i]] (cache (M, pair_cache_width) float64, rows (n,) int64): the same
        features, from the listed node pairs while the pair has moved less than the skin."""
        if self._both_ellipses:
            self.particle_particle_into(size1, pose1, size2, pose2, out)
            return
        from . import _generic_kernels

        _generic_kernels.pair(
            *self._packed, size1, pose1, size2, pose2, out, *self.cache_args(cache, rows)
        )

    def particle_wall_into(self, size, pose, wall, out) -> None:
        """Fill ``out`` (n, 6) for walls ``wall`` (n, 2) = [alpha, d_o], without validation."""
        if isinstance(self.shapes[0], Ellipse):
            from . import _ellipse_kernels

            _ellipse_kernels.ellipse_wall(self._semi[0], size, pose, wall, out)
        else:
            from . import _wall_kernels

            _wall_kernels.wall(self._packed[0], size, pose, wall, out)

    # ------------------------------------------- area features (AreaSpring)
    def particle_particle_area_into(self, size1, pose1, size2, pose2, out) -> None:
        """Fill ``out`` (n, 6) = [touching, area, px, py, gx, gy] (``_area_kernels``:
        overlap area S, the resultant's point P and the chord vector G) without validation."""
        if self._both_ellipses:
            from ._ellipse_area import ellipse_pair_area
            from ._threads import use_threads

            semi = self._semi
            ellipse_pair_area(
                semi[0], semi[1], size1, pose1, size2, pose2, out, use_threads(len(out))
            )
            return
        from . import _area_kernels

        _area_kernels.pair_area(self._packed[0], self._packed[1], size1, pose1, size2, pose2, out)

    def particle_wall_area_into(self, size, pose, wall, out) -> None:
        """Fill ``out`` (n, 6) area rows for walls ``wall`` (n, 2) = [alpha, d_o]."""
        if isinstance(self.shapes[0], Ellipse):
            from ._ellipse_area import ellipse_wall_area
            from ._threads import use_threads

            ellipse_wall_area(self._semi[0], size, pose, wall, out, use_threads(len(out)))
            return
        from . import _area_kernels

        _area_kernels.wall_area(self._packed[0], size, pose, wall, out)

    def overlap_areas(self, size1, pose1, size2, pose2) -> np.ndarray:
        """Area rows (n, 6) = [touching, area, px, py, gx, gy] of n pairs (validated input;
        see ``_area_kernels``)."""
        s1, p1, s2, p2, _ = pair_inputs(size1, pose1, size2, pose2)
        out = np.zeros((len(s1), 6))
        self.particle_particle_area_into(s1, p1, s2, p2, out)
        return out

    def wall_overlap_areas(self, size, pose, alpha, d_o) -> np.ndarray:
        """Area rows (n, 6) of particles of shape_1 against the wall line (alpha, d_o)."""
        s, p, wall, _ = wall_inputs(size, pose, alpha, d_o)
        out = np.zeros((len(s), 6))
        self.particle_wall_area_into(s, p, wall, out)
        return out

    @cached_property
    def _semi(self) -> tuple[np.ndarray, np.ndarray]:
        return tuple(
            np.array([s.a, s.b]) if isinstance(s, Ellipse) else np.zeros(2) for s in self.shapes
        )
