"""The numba kernels of geometry that other packages may call (engine, ml).

Everything else under ``geometry/_*.py`` is private to geometry. Kernels here
are numba dispatchers: call them from njit code or from Python with the
argument types their docstrings give.

- ``use_threads(n)``: whether a batch of n rows should use a threaded kernel.
- ``ellipse_pair_features(a1, b1, x1, y1, c1, s1, a2, b2, x2, y2, c2, s2)``:
  exact ellipse-ellipse features from semi-axes, centres and (cos, sin) of the
  angles; a 6-tuple [touching, overlap, px, py, nx, ny].
- ``ellipse_wall_features(a, b, x, y, c, s, wx, wy, d_o)``: the same for an
  ellipse and the wall line p . (wx, wy) = d_o, (wx, wy) = (sin alpha, -cos alpha).
- ``refine_rows`` / ``exact_rows``: exact features of chosen rows of a
  generic-shape batch, seeded by a learned contact point / from scratch
  (NetDEM's +refine and +exact-band); see ``_seeded_kernels``.
"""

from ._ellipse_kernels import _pair_cs as ellipse_pair_features
from ._ellipse_kernels import _wall_trig as ellipse_wall_features
from ._seeded_kernels import exact_rows, refine_rows
from ._threads import use_threads

__all__ = [
    "ellipse_pair_features",
    "ellipse_wall_features",
    "exact_rows",
    "refine_rows",
    "use_threads",
]
