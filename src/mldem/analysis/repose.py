"""Angle of repose of a heap: free-surface profile and a line fit with its uncertainty.

Method (documented in docs/analysis.md):

1. Profile: the particles' boundaries (``n_boundary`` points each, in world
   coordinates) are binned by x in bins of width ``bin_width`` (default: a
   quarter of the mean particle size); the profile height of a bin is the
   highest boundary point in it. Empty bins are NaN. Bins much narrower than
   a particle trace the scalloped upper envelope of the grains; bins as wide as
   a grain alias with the grain spacing and bias the slope (we measured about
   1 deg on a hand-built 37.5 deg slope).
2. Slope part: a heap's profile has a flat crest or a wall-side plateau, the
   slope, and a toe of scattered particles on the floor. The fit keeps the
   bins whose height lies between ``h_min + f_lo (h_max - h_min)`` and
   ``h_min + f_hi (h_max - h_min)`` (``height_band`` = (f_lo, f_hi), default
   (0.15, 0.85)), or the bins inside an explicit ``x_range``.
3. Fit: ordinary least squares h = m x + c (scipy.stats.linregress); the
   angle is atan(|m|) in degrees. Neighbouring bins are set by the same grain,
   so they are not independent: with ``block`` = round(mean size / bin_width)
   bins per grain, the regression standard error is multiplied by
   sqrt(block) (delta method to degrees: se_m / (1 + m^2)), and a moving-block
   bootstrap (blocks of ``block`` consecutive fitted bins, written here since
   scipy.stats.bootstrap resamples single observations) gives a second
   standard error and a 95 % percentile interval.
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
    particle (B,) index of the particle that sets it (-1 if empty); bin_width m;
    grain_size: mean particle size m (sets the bootstrap block length)."""

    x: np.ndarray
    height: np.ndarray
    particle: np.ndarray
    bin_width: float
    grain_size: float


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
    width = 0.25 * float(np.mean(d)) if bin_width is None else float(bin_width)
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
    return SurfaceProfile(x, height, particle, width, float(np.mean(d)))


@dataclass(frozen=True)
class ReposeFit:
    """Angle of repose from a profile fit.

    angle_deg: atan(|slope|) in degrees; stderr_deg: from the regression
    (block-corrected); bootstrap_stderr_deg and ci95_deg (2,): moving-block
    bootstrap; slope,
    intercept (m): h = slope x + intercept; used (B,) bool: bins in the fit.
    """

    angle_deg: float
    stderr_deg: float
    bootstrap_stderr_deg: float
    ci95_deg: tuple[float, float]
    slope: float
    intercept: float
    used: np.ndarray


def _block_bootstrap(x, h, block: int, n: int, rng: np.random.Generator) -> np.ndarray:
    """Angles (n,) deg of line fits to moving-block resamples of the points (x, h)."""
    m = len(x)
    starts = np.arange(max(m - block + 1, 1))
    n_blocks = int(np.ceil(m / block))
    out = np.empty(n)
    for k in range(n):
        idx = (rng.choice(starts, n_blocks)[:, None] + np.arange(block)).ravel()[:m]
        idx = np.minimum(idx, m - 1)
        out[k] = np.degrees(np.arctan(abs(np.polyfit(x[idx], h[idx], 1)[0])))
    return out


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
    block = max(int(round(profile.grain_size / profile.bin_width)), 1)
    reg = stats.linregress(xs, hs)
    slope = float(reg.slope)
    stderr = float(np.degrees(reg.stderr * np.sqrt(block) / (1.0 + slope**2)))
    rng = np.random.default_rng(0) if rng is None else rng
    boot = _block_bootstrap(xs, hs, block, int(n_bootstrap), rng)
    ci = np.percentile(boot, [2.5, 97.5])
    return ReposeFit(
        float(np.degrees(np.arctan(abs(slope)))),
        stderr,
        float(np.std(boot, ddof=1)),
        (float(ci[0]), float(ci[1])),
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
