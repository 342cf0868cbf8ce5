"""The resolver contract: what the engine, the analysis and the experiments may ask
of a contact resolver (GeoDEM's :class:`GeometricResolver`, NetDEM's
``NetworkResolver``, a test double).

A :class:`Resolver` hands out one :class:`PairResolver` per (shape_1, shape_2)
combination (``for_pair``); a pair resolver answers two questions:

- ``particle_particle(size1, pose1, size2, pose2)``: sizes (n,) m, poses (n, 3)
  = (x, y, angle); a Contact / None for scalars, a ContactBatch for arrays;
- ``particle_wall(size, pose, alpha, d_o)``: the wall line
  x sin(alpha) - y cos(alpha) - d_o = 0.

and has ``_into`` twins that fill the engine's (n, 6) feature rows
[touching, overlap, px, py, nx, ny] (``records.FEATURE_COLUMNS``) from trusted,
C-contiguous float64 input without building records. :class:`BatchIntoMixin`
derives them from the public methods for a resolver that has no faster way.

The engine also asks two things of the top-level resolver:

- ``exact_ellipse_kernel``: whether the engine may compute ellipse-ellipse and
  ellipse-wall features itself with the closed-form kernels of
  :mod:`mldem.geometry.kernels` (fused into its own narrow phase, the same
  numbers bit for bit). Only exact geometry says yes.
- ``counts()`` / ``reset_counts()``: the resolver's own counters (NetDEM: pairs
  evaluated, sent to exact geometry, refined), for summaries; ``describe()``: a
  JSON-able description (type, model, options) for records and summaries.

A pair resolver may also keep state per candidate pair between steps
(:class:`CachedPairResolver`); the engine then holds that state for it.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class PairResolver(Protocol):
    """Contact features of particles of one shape pair (see the module docstring)."""

    def particle_particle(self, size1, pose1, size2, pose2) -> Any: ...

    def particle_wall(self, size, pose, alpha, d_o) -> Any: ...

    def particle_particle_into(
        self,
        size1: np.ndarray,
        pose1: np.ndarray,
        size2: np.ndarray,
        pose2: np.ndarray,
        out: np.ndarray,
    ) -> None:
        """Fill ``out`` (n, 6) for n trusted pairs."""
        ...

    def particle_wall_into(
        self, size: np.ndarray, pose: np.ndarray, wall: np.ndarray, out: np.ndarray
    ) -> None:
        """Fill ``out`` (n, 6) for n trusted cases, ``wall`` (n, 2) = (alpha, d_o)."""
        ...


@runtime_checkable
class Resolver(PairResolver, Protocol):
    """A resolver the engine can run on (see the module docstring)."""

    @property
    def exact_ellipse_kernel(self) -> bool:
        """True when ellipse features may come from geometry.kernels' closed forms."""
        ...

    def for_pair(self, shape1, shape2) -> PairResolver: ...

    def counts(self) -> dict[str, int]:
        """Counters since the last reset (empty for exact geometry)."""
        ...

    def reset_counts(self) -> None: ...

    def describe(self) -> dict[str, Any]:
        """JSON-able description: at least {"type": "geo" | "net" | ...}."""
        ...


@runtime_checkable
class AreaPairResolver(Protocol):
    """Area features for the area-potential law (``engine.AreaSpring``): rows (n, 6) =
    [touching, area, px, py, gx, gy] (``geometry/_area_kernels.AREA_COLUMNS``: overlap
    area S (m^2), the resultant's point P, the chord vector G (m) whose direction is the
    normal toward particle 1). GeometricResolver provides them; a resolver without them
    cannot run the area law."""

    def particle_particle_area_into(
        self, size1: np.ndarray, pose1: np.ndarray, size2: np.ndarray, pose2: np.ndarray,
        out: np.ndarray,
    ) -> None: ...  # fmt: skip

    def particle_wall_area_into(
        self, size: np.ndarray, pose: np.ndarray, wall: np.ndarray, out: np.ndarray
    ) -> None: ...


@runtime_checkable
class CachedPairResolver(Protocol):
    """A pair resolver that keeps state per candidate pair from one call to the next
    (temporal coherence; GeoDEM's near-node lists, ``geometry/_coherent_kernels``).

    The engine holds the state: a float64 array ``cache`` (M, ``pair_cache_width``), one
    row per Verlet candidate, zero when the candidate is new, carried over when the list
    is rebuilt, and dropped (zeroed) on a checkpoint restart. ``rows`` (n,) int64 gives
    the cache row of each of the n pairs of a call (no row twice). The state is a speed-up
    only: the features are those of ``particle_particle_into`` for the same poses,
    whatever the rows hold.
    """

    @property
    def pair_cache_width(self) -> int:
        """Floats per candidate row; 0 when this shape pair keeps no state."""
        ...

    def particle_particle_cached_into(
        self, size1: np.ndarray, pose1: np.ndarray, size2: np.ndarray, pose2: np.ndarray,
        out: np.ndarray, cache: np.ndarray, rows: np.ndarray,
    ) -> None: ...  # fmt: skip


def _store(batch, out: np.ndarray) -> None:
    out[:, 0] = batch.touching
    out[:, 1] = batch.overlap
    out[:, 2:4] = batch.point
    out[:, 4:6] = batch.normal


class BatchIntoMixin:
    """``_into`` methods from the public batch methods, for resolvers without a fast path."""

    def particle_particle_into(self, size1, pose1, size2, pose2, out: np.ndarray) -> None:
        _store(self.particle_particle(size1, pose1, size2, pose2), out)

    def particle_wall_into(self, size, pose, wall, out: np.ndarray) -> None:
        _store(self.particle_wall(size, pose, wall[:, 0], wall[:, 1]), out)


class PublicFromIntoMixin:
    """The public methods from the ``_into`` methods, for resolvers whose fast path is the
    engine's (the inverse of :class:`BatchIntoMixin`): inputs validated and broadcast by
    ``resolver.pair_inputs`` / ``wall_inputs``, a Contact / None for scalars, a
    ContactBatch for arrays."""

    def particle_particle(self, size1, pose1, size2, pose2):
        """Contact between particle 1 and particle 2 (sizes in metres, poses (x, y, angle))."""
        from .records import FEATURE_WIDTH, ContactBatch
        from .resolver import pair_inputs

        s1, p1, s2, p2, scalar = pair_inputs(size1, pose1, size2, pose2)
        out = np.empty((len(s1), FEATURE_WIDTH))
        self.particle_particle_into(s1, p1, s2, p2, out)
        batch = ContactBatch.from_kernel_output(out, p1[:, :2], p2[:, :2])
        return batch[0] if scalar else batch

    def particle_wall(self, size, pose, alpha, d_o):
        """Contact between a particle and the wall x sin(alpha) - y cos(alpha) - d_o = 0."""
        from .records import FEATURE_WIDTH, ContactBatch
        from .resolver import wall_inputs

        s, p, wall, scalar = wall_inputs(size, pose, alpha, d_o)
        out = np.empty((len(s), FEATURE_WIDTH))
        self.particle_wall_into(s, p, wall, out)
        batch = ContactBatch.from_kernel_output(out, p[:, :2], None)
        return batch[0] if scalar else batch


def check_resolver(resolver: object) -> Resolver:
    """``resolver`` if it satisfies :class:`Resolver`; InputError naming what is missing."""
    from ..errors import InputError

    if isinstance(resolver, Resolver):
        return resolver
    needed = [
        "exact_ellipse_kernel", "for_pair", "counts", "reset_counts", "describe",
        "particle_particle", "particle_wall", "particle_particle_into", "particle_wall_into",
    ]  # fmt: skip
    missing = [m for m in needed if not hasattr(resolver, m)]
    raise InputError(
        f"resolver must satisfy mldem.geometry.protocol.Resolver; {resolver!r} lacks "
        f"{', '.join(missing)}"
    )
