"""Angle of repose of a heap: free-surface profile and a line fit with its uncertainty.

Method (documented in docs/analysis.md):

1. Profile: the particles' boundaries (``n_boundary`` points each, in world
   coordinates) are binned by x in bins of width ``bin_width`` (default: the
   mean particle size); the profile height of a bin is the highest boundary
   point in it. Empty bins are NaN.
2. Slope part: a heap's profile has a flat crest or a wall-side plateau, the
   slope, and a toe of scattered particles on the floor. The fit keeps the
   bins whose height lies between ``h_min + f_lo (h_max - h_min)`` and
   ``h_min + f_hi (h_max - h_min)`` (``height_band`` = (f_lo, f_hi), default
   (0.15, 0.85)), or the bins inside an explicit ``x_range``.
3. Fit: ordinary least squares h = m x + c (scipy.stats.linregress); the
   angle is atan(|m|) in degrees; its standard error comes from the slope's
   (delta method: se_angle = se_m / (1 + m^2)). A paired bootstrap over the
   kept bins (scipy.stats.bootstrap, percentile) gives a second standard error
   and a 95 % interval. Neighbouring bins can be set by the same particle, so
   both are lower bounds when bins are narrower than a particle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..errors import InputError
from .frame import frame, world_outlines


@dataclass(frozen=True)
class SurfaceProfile:
    """x (B,) m bin centres; height (B,) m highest boundary point (NaN if empty);
    particle (B,) index of the particle that sets it (-1 if empty); bin_width m."""

    x: np.ndarray
    height: np.ndarray
    particle: np.ndarray
    bin_width: float


def surface_profile(
    shapes,
    shape_id,
    sizes,
    positions,
    angles,
    bin_width: float | None = None,
    x_range: tuple[float, float] | None = None,
    n_boundary: int = 64,
) -> SurfaceProfile:
    """Free-surface profile: highest particle boundary point per x bin (see module doc)."""
    d = np.asarray(sizes, dtype=float)
    width = float(np.mean(d)) if bin_width is None else float(bin_width)
    if not width > 0:
        raise InputError(f"bin_width must be positive (m), got {bin_width!r}")
    pts = world_outlines(shapes, shape_id, d, positions, angles, n_boundary)
    owner = np.repeat(np.arange(len(d)), pts.shape[1])
    px, py = pts[..., 0].ravel(), pts[..., 1].ravel()
    lo, hi = (px.min(), px.max()) if x_range is None else (float(v) for v in x_range)
    if not hi > lo:
        raise InputError(f"x_range must be (low, high) with high > low, got {x_range!r}")
    nbins = max(int(np.ceil((hi - lo) / width - 1e-9)), 1)
    k = np.floor((px - lo) / width).astype(np.int64)
    ok = (k >= 0) & (k < nbins) & (px <= hi)
    k, py, owner = k[ok], py[ok], owner[ok]
    order = np.lexsort((py, k))  # within a bin, the highest point comes last
    k, py, owner = k[order], py[order], owner[order]
    last = np.flatnonzero(np.r_[k[1:] != k[:-1], True]) if len(k) else np.zeros(0, np.int64)
    height = np.full(nbins, np.nan)
    particle = np.full(nbins, -1, dtype=np.int64)
    height[k[last]] = py[last]
    particle[k[last]] = owner[last]
    x = lo + width * (np.arange(nbins) + 0.5)
    return SurfaceProfile(x, height, particle, width)


@dataclass(frozen=True)
class ReposeFit:
    """Angle of repose from a profile fit.

    angle_deg: atan(|slope|) in degrees; stderr_deg: from the regression;
    bootstrap_stderr_deg and ci95_deg (2,): paired bootstrap; slope,
    intercept (m): h = slope x + intercept; used (B,) bool: bins in the fit.
    """

    angle_deg: float
    stderr_deg: float
    bootstrap_stderr_deg: float
    ci95_deg: tuple[float, float]
    slope: float
    intercept: float
    used: np.ndarray


def _angle_deg(x, h) -> float:
    return float(np.degrees(np.arctan(abs(np.polyfit(x, h, 1)[0]))))


def fit_angle_of_repose(
    profile: SurfaceProfile,
    height_band: tuple[float, float] = (0.15, 0.85),
    x_range: tuple[float, float] | None = None,
    n_bootstrap: int = 999,
    rng: np.random.Generator | None = None,
) -> ReposeFit:
    """Fit a line to the slope part of ``profile`` (module doc, steps 2-3)."""
    x, h = profile.x, profile.height
    valid = np.isfinite(h)
    if x_range is not None:
        used = valid & (x >= x_range[0]) & (x <= x_range[1])
    else:
        f_lo, f_hi = height_band
        if not 0.0 <= f_lo < f_hi <= 1.0:
            raise InputError(f"height_band must satisfy 0 <= low < high <= 1, got {height_band!r}")
        h_min, h_max = np.nanmin(h), np.nanmax(h)
        band = (h_min + f_lo * (h_max - h_min), h_min + f_hi * (h_max - h_min))
        used = valid & (h >= band[0]) & (h <= band[1])
    if used.sum() < 4:
        raise InputError(f"the slope part holds {used.sum()} profile bins; the fit needs >= 4")
    xs, hs = x[used], h[used]
    reg = stats.linregress(xs, hs)
    slope = float(reg.slope)
    stderr = float(np.degrees(reg.stderr / (1.0 + slope**2)))
    boot = stats.bootstrap(
        (xs, hs), _angle_deg, paired=True, vectorized=False, n_resamples=int(n_bootstrap),
        method="percentile", rng=np.random.default_rng(0) if rng is None else rng,
    )  # fmt: skip
    ci = boot.confidence_interval
    return ReposeFit(
        float(np.degrees(np.arctan(abs(slope)))),
        stderr,
        float(boot.standard_error),
        (float(ci.low), float(ci.high)),
        slope,
        float(reg.intercept),
        used,
    )


def angle_of_repose(
    shapes,
    shape_id,
    sizes,
    positions,
    angles,
    bin_width: float | None = None,
    height_band: tuple[float, float] = (0.15, 0.85),
    x_range: tuple[float, float] | None = None,
    n_bootstrap: int = 999,
    rng: np.random.Generator | None = None,
) -> tuple[ReposeFit, SurfaceProfile]:
    """Angle of repose (degrees, with uncertainty) of a heap, and the profile it used."""
    profile = surface_profile(shapes, shape_id, sizes, positions, angles, bin_width)
    return fit_angle_of_repose(profile, height_band, x_range, n_bootstrap, rng), profile


def angle_of_repose_at(record, index: int = -1, **kwargs) -> tuple[ReposeFit, SurfaceProfile]:
    """:func:`angle_of_repose` of frame ``index`` of a Record (keywords passed on)."""
    f = frame(record, index)
    return angle_of_repose(f.shapes, f.shape_id, f.sizes, f.positions, f.angles, **kwargs)
