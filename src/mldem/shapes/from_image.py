"""Grain shapes from an image (scikit-image): segmentation, outlines, shape templates.

Pipeline (:func:`grains_from_image`):

1. grey levels: a colour image is converted with ``rgb2gray`` (alpha dropped),
   then smoothed with a Gaussian of ``sigma`` px;
2. foreground: grey > threshold (``otsu`` by default; ``li``, ``yen``,
   ``triangle``, ``isodata``, ``mean``, ``minimum`` or a number in the image's
   [0, 1] grey scale); ``dark_grains`` takes grey < threshold; holes filled;
3. touching grains split by a watershed of the negated distance transform from
   its regional maxima that rise at least ``split_depth`` px above the saddle to
   any higher one (h-maxima: one marker per such peak or plateau);
4. grains cut by the image border dropped, specks below ``min_area`` px dropped;
5. outline: the sub-pixel iso-contour at 0.5 of the grain's mask
   (``find_contours``), in pixel units with x = column, y = -row (y up, so the
   outline keeps its handedness);
6. shape: a :class:`FourierShape` (radius about the outline's centroid,
   truncated to the fewest harmonics of :data:`HARMONICS` whose largest radial
   error is <= ``fourier_tol`` px) when the outline is star-shaped about its
   centroid and such a fit exists; otherwise a :class:`Polygon` simplified to
   ``polygon_tol`` px (shapely, topology preserved), coarser (x 1.25 steps) where
   that leaves more than ``max_vertices`` (the exact contact kernels' cost grows
   with the vertex count). A grain that can be neither
   is skipped with a reason.

Morphology (per grain, :func:`morphology`; lengths in px):
``aspect`` = minor / major axis of the region's inertia ellipse (regionprops);
``convexity`` = area / convex-hull area of the outline (solidity);
``roundness`` = 4 A / (pi L^2), L = major axis (ImageJ's "round");
``circularity`` = 4 pi A / P^2 of the outline;
``elongation``, ``irregularity``, ``roughness`` = Mollon and Zhao's normalized
amplitudes D_2, D_3, D_8 of the radius about the centroid (the descriptors
``FourierShape.from_morphology`` takes), defined for star-shaped outlines only
(NaN otherwise).
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.validation import explain_validity

from ..errors import InputError
from .base import UNIT_AREA, Shape
from .descriptor import shape_from_descriptor
from .polygon import Polygon

#: threshold methods by name (skimage.filters.threshold_<name>)
THRESHOLDS = ("otsu", "li", "yen", "triangle", "isodata", "mean", "minimum", "local")
#: harmonics tried for the Fourier fit, fewest first
HARMONICS = (8, 12, 16, 24, 32, 48, 64)
#: radius samples of the Fourier fit (a power of two above 2 x the most harmonics)
N_RADIAL = 512
#: a grain needs at least this many pixels (and outline vertices after simplification)
MIN_RESOLVABLE_AREA = 9


@dataclass(frozen=True)
class ImageOptions:
    """Segmentation and representation options (px unless stated)."""

    threshold: str | float = "otsu"
    dark_grains: bool = False
    sigma: float = 1.0
    split_depth: float = 1.0
    block_size: int = 51
    opening: int = 1
    min_area: int = 30
    fourier_tol: float = 0.75
    polygon_tol: float = 0.3
    max_vertices: int = 80
    pixel_size: float | None = None  # m per px
    shape_kind: str = "auto"  # "auto" | "fourier" | "polygon"

    def check(self) -> None:
        """InputError naming the first bad option."""
        t = self.threshold
        if isinstance(t, str):
            if t not in THRESHOLDS:
                raise InputError(
                    f"--threshold: expected one of {THRESHOLDS} or a number, got {t!r}"
                )
        elif not (isinstance(t, (int, float)) and math.isfinite(t)):
            raise InputError(f"--threshold: expected a finite number, got {t!r}")
        checks = (
            ("--sigma", self.sigma, 0.0, False),
            ("--fourier-tol", self.fourier_tol, 0.0, True),
            ("--polygon-tol", self.polygon_tol, 0.0, True),
        )
        for name, v, low, strict in checks:
            if not math.isfinite(v) or v < low or (strict and v == low):
                raise InputError(f"{name} must be {'>' if strict else '>='} {low}, got {v!r}")
        if self.block_size < 3 or self.block_size % 2 == 0:
            raise InputError(f"--block-size must be an odd number >= 3 px, got {self.block_size!r}")
        if self.opening < 0:
            raise InputError(f"--opening must be >= 0 px, got {self.opening!r}")
        if not (math.isfinite(self.split_depth) and self.split_depth > 0):
            raise InputError(f"--split-depth must be > 0 px, got {self.split_depth!r}")
        if self.min_area < MIN_RESOLVABLE_AREA:
            raise InputError(
                f"--min-area must be >= {MIN_RESOLVABLE_AREA} px (smaller grains cannot be "
                f"resolved), got {self.min_area!r}"
            )
        if self.pixel_size is not None and not (0 < self.pixel_size < math.inf):
            raise InputError(f"--pixel-size must be > 0 (m per pixel), got {self.pixel_size!r}")
        if self.max_vertices < 3:
            raise InputError(f"--max-vertices must be >= 3, got {self.max_vertices!r}")
        if self.shape_kind not in ("auto", "fourier", "polygon"):
            raise InputError(
                f"--shape-kind: expected auto, fourier or polygon, got {self.shape_kind!r}"
            )


@dataclass
class Grain:
    """One grain: ``label`` in the segmentation, outline (n, 2) px (x = column, y =
    -row), its template (``descriptor``: a Shape descriptor, ``kind`` its family), where
    the template sits (``centre`` px, ``size`` px: the template's equivalent diameter
    there, rotation 0; Fourier grains: ``pole`` px, the origin of their series) and its
    morphology."""

    id: int
    label: int
    outline: np.ndarray
    kind: str
    descriptor: dict
    centre: np.ndarray
    size: float
    fit_error: float
    n_harmonics: int | None
    morphology: dict[str, float]
    note: str = ""
    pole: np.ndarray | None = None

    @functools.cached_property
    def shape(self) -> Shape:
        """The template (built on first use: a FourierShape takes 0.2 s)."""
        return shape_from_descriptor(self.descriptor)

    def placed_outline(self, n: int = 256) -> np.ndarray:
        """The template's boundary where the grain is, (n, 2) px (x, y up)."""
        if self.kind == "fourier":
            theta = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
            r = series(np.asarray(self.descriptor["coeffs"]), theta)
            return self.pole + r[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
        v = np.asarray(self.descriptor["vertices"])
        return self.centre + self.size * v


@dataclass
class GrainSet:
    """Result of :func:`grains_from_image`: the grains, the label image, the grey image,
    the skipped grains (label, reason), counts of dropped regions and the options."""

    grains: list[Grain]
    labels: np.ndarray
    grey: np.ndarray
    skipped: list[tuple[int, str]]
    dropped_border: int
    dropped_small: int
    threshold: float
    options: ImageOptions
    source: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


# -- reading ----------------------------------------------------------------------------------


#: prefix naming one of scikit-image's sample images instead of a file (``skimage:gravel``)
SAMPLE_PREFIX = "skimage:"


def read_image(path: str | Path) -> np.ndarray:
    """An image file as an array (skimage.io), or ``skimage:<name>``: the sample image
    ``skimage.data.<name>()`` (e.g. ``skimage:gravel``); InputError naming the file
    if unreadable."""
    from skimage import io

    if isinstance(path, str) and path.startswith(SAMPLE_PREFIX):
        return sample_image(path[len(SAMPLE_PREFIX) :])
    path = Path(path)
    if not path.is_file():
        raise InputError(f"image {str(path)!r} does not exist (or is not a file)")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            img = io.imread(path)
    except Exception as exc:  # PIL / imageio / tifffile raise many kinds
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(f"image {str(path)!r} cannot be read as an image: {why}") from None
    return np.asarray(img)


def sample_image(name: str) -> np.ndarray:
    """scikit-image's sample image ``name`` (``skimage.data``); InputError if unknown or
    not available offline."""
    from skimage import data

    skip = ("data_dir", "download_all", "lbp_frontal_face_cascade_filename")
    names = sorted(n for n in data.__all__ if n not in skip)
    if name not in names:
        raise InputError(f"image {SAMPLE_PREFIX}{name}: not a scikit-image sample; one of {names}")
    try:
        return np.asarray(getattr(data, name)())
    except Exception as exc:  # a sample that must be downloaded, on a machine offline
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(f"image {SAMPLE_PREFIX}{name} is not available: {why}") from None


def to_grey(image) -> np.ndarray:
    """A 2D float image in [0, 1] from a grey, RGB or RGBA array; InputError otherwise."""
    from skimage import color, util

    img = np.asarray(image)
    if img.dtype == bool:
        img = img.astype(np.uint8) * 255
    if img.ndim == 3 and img.shape[-1] in (3, 4):
        img = color.rgb2gray(img[..., :3] if img.shape[-1] == 4 else img)
    elif img.ndim == 3 and img.shape[-1] == 1:
        img = img[..., 0]
    if img.ndim != 2:
        raise InputError(f"image must be grey (h, w) or colour (h, w, 3|4), got shape {img.shape}")
    if min(img.shape) < 8:
        raise InputError(f"image of {img.shape[1]} x {img.shape[0]} px is too small to segment")
    if not np.issubdtype(img.dtype, np.number):
        raise InputError(f"image values must be numbers, got {img.dtype}")
    grey = util.img_as_float(img) if img.dtype.kind in "ui" else np.asarray(img, dtype=float)
    if not np.all(np.isfinite(grey)):
        raise InputError("image holds non-finite values")
    return grey


# -- segmentation -----------------------------------------------------------------------------


def threshold_value(grey: np.ndarray, threshold: str | float, block_size: int = 51):
    """The grey level separating grains from background (an image of levels for
    ``local``: skimage's threshold_local over ``block_size`` px blocks)."""
    from skimage import filters

    if not isinstance(threshold, str):
        return float(threshold)
    if np.ptp(grey) == 0:
        raise InputError(
            f"segmentation is empty: the image is uniform (grey {grey.flat[0]:.3g}), "
            "no grains to find"
        )
    if threshold == "local":
        return filters.threshold_local(grey, block_size)
    try:
        return float(getattr(filters, f"threshold_{threshold}")(grey))
    except (RuntimeError, ValueError) as exc:  # e.g. threshold_minimum on a unimodal histogram
        raise InputError(
            f"--threshold {threshold}: {exc}; try another method or a number"
        ) from None


def segment(grey: np.ndarray, opts: ImageOptions) -> tuple[np.ndarray, float, int]:
    """(labels, threshold, border-cut grains dropped): watershed labels of the grains
    after dropping those that touch the border (module docstring, steps 2-4)."""
    from scipy import ndimage as ndi
    from skimage import filters, measure, morphology, segmentation

    smooth = filters.gaussian(grey, sigma=opts.sigma) if opts.sigma > 0 else grey
    level = threshold_value(smooth, opts.threshold, opts.block_size)
    mask = smooth < level if opts.dark_grains else smooth > level
    mask = ndi.binary_fill_holes(mask)
    if opts.opening:
        mask = morphology.opening(mask, morphology.disk(opts.opening))
    level = float(np.mean(level))
    if not mask.any() or mask.all():
        what = "no pixel" if not mask.any() else "every pixel"
        raise InputError(
            f"segmentation is empty: {what} is on the grain side of threshold {level:.4g} "
            f"({opts.threshold}{', dark grains' if opts.dark_grains else ''}); try "
            "--dark-grains or another --threshold"
        )
    dist = ndi.distance_transform_edt(mask)
    # h-maxima as plateaus: peaks joined by a saddle less than split_depth below them
    # share one marker (skimage's h_maxima keeps equal peaks apart)
    dome = morphology.reconstruction(dist - opts.split_depth, dist, method="dilation")
    markers = measure.label(morphology.local_maxima(dome) & mask)
    labels = segmentation.watershed(-dist, markers, mask=mask)
    # a region without a peak (a thin sliver): its own label
    rest = measure.label(mask & (labels == 0))
    labels = np.where(rest > 0, rest + labels.max(), labels)
    before = len(np.unique(labels[labels > 0]))
    labels = segmentation.clear_border(labels)
    labels, _, _ = segmentation.relabel_sequential(labels)
    after = int(labels.max())
    return labels, level, before - after


# -- outlines and shapes ----------------------------------------------------------------------


def region_outline(region_mask: np.ndarray, offset: tuple[int, int]) -> np.ndarray:
    """The sub-pixel outline (n, 2) px (x = column, y = -row), anticlockwise, of the
    largest connected piece of a region's mask (find_contours at level 0.5)."""
    from skimage import measure

    padded = np.pad(region_mask.astype(float), 1)
    contours = measure.find_contours(padded, 0.5)
    if not contours:
        raise InputError("no outline found")
    best = max(contours, key=lambda c: abs(_signed_area(c)))
    rows = best[:, 0] - 1 + offset[0]
    cols = best[:, 1] - 1 + offset[1]
    xy = np.column_stack([cols, -rows])
    if len(xy) > 1 and np.all(xy[0] == xy[-1]):
        xy = xy[:-1]
    if _signed_area(xy) < 0:
        xy = xy[::-1]
    return xy


def _signed_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def is_star_shaped(outline: np.ndarray, centre) -> bool:
    """Whether every edge of the anticlockwise ``outline`` turns anticlockwise about
    ``centre`` (each ray from it then meets the outline once)."""
    a = outline - centre
    b = np.roll(a, -1, axis=0)
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    if not np.all(cross > 0):
        return False
    turn = np.arctan2(cross, np.sum(a * b, axis=1)).sum()
    return abs(turn - 2 * np.pi) < 1e-6


def radial_samples(outline: np.ndarray, centre, n: int = N_RADIAL) -> np.ndarray:
    """Radius of a star-shaped outline about ``centre`` at polar angles 2 pi k / n:
    where each ray meets the outline's edges (exact for the polygon)."""
    a = outline - centre
    phi = np.unwrap(np.arctan2(a[:, 1], a[:, 0]))
    phi = np.append(phi, phi[0] + 2 * np.pi)
    a = np.vstack([a, a[:1]])
    target = 2 * np.pi * np.arange(n) / n
    wrapped = phi[0] + np.mod(target - phi[0], 2 * np.pi)
    k = np.clip(np.searchsorted(phi, wrapped, side="right") - 1, 0, len(a) - 2)
    p, q = a[k], a[k + 1]
    u = np.column_stack([np.cos(target), np.sin(target)])
    d = q - p
    den = u[:, 0] * d[:, 1] - u[:, 1] * d[:, 0]
    r = (p[:, 0] * d[:, 1] - p[:, 1] * d[:, 0]) / den
    return r


def fourier_coefficients(r: np.ndarray) -> np.ndarray:
    """(n // 2 + 1, 2) rows (a_k, b_k) of r(theta) = sum a_k cos k theta + b_k sin k theta
    from samples at theta = 2 pi j / n."""
    n = len(r)
    f = np.fft.rfft(r) / n
    coeffs = np.column_stack([2 * f.real, -2 * f.imag])
    coeffs[0] = (f[0].real, 0.0)
    if n % 2 == 0:
        coeffs[-1] *= 0.5
    return coeffs


def series(coeffs: np.ndarray, theta: np.ndarray) -> np.ndarray:
    k = np.arange(len(coeffs))
    kt = np.multiply.outer(theta, k)
    return np.cos(kt) @ coeffs[:, 0] + np.sin(kt) @ coeffs[:, 1]


def fourier_validity(coeffs: np.ndarray) -> tuple[np.ndarray, float] | str:
    """(centroid offset from the pole px, equivalent diameter px) of the series, or why
    ``FourierShape(coeffs)`` would refuse it: the constructor's own checks (positive
    radius, star-shaped about the series' centroid) on its own 8192-point grid, without
    its 65536-point bounding-radius scan (0.2 s a grain)."""
    from .fourier import _N_QUAD

    theta = np.linspace(0.0, 2.0 * np.pi, _N_QUAD, endpoint=False)
    k = np.arange(len(coeffs))
    kt = np.multiply.outer(theta, k)
    cos, sin = np.cos(kt), np.sin(kt)
    r = cos @ coeffs[:, 0] + sin @ coeffs[:, 1]
    if np.min(r) <= 0:
        return "the fitted radius is not positive everywhere"
    dr = -sin @ (coeffs[:, 0] * k) + cos @ (coeffs[:, 1] * k)
    w = 2.0 * np.pi / _N_QUAD
    area = 0.5 * np.sum(r**2) * w
    off = np.array([np.sum(r**3 * np.cos(theta)), np.sum(r**3 * np.sin(theta))]) * w / (3 * area)
    c, s = np.cos(theta), np.sin(theta)
    p = np.stack([r * c, r * s], axis=-1) - off
    dp = np.stack([dr * c - r * s, dr * s + r * c], axis=-1)
    if np.min(p[:, 0] * dp[:, 1] - p[:, 1] * dp[:, 0]) <= 0:
        return "the fitted series is not star-shaped about its centroid"
    return off, math.sqrt(area / UNIT_AREA)


def fit_fourier(outline: np.ndarray, centre, tol: float, harmonics=HARMONICS):
    """(coeffs (K + 1, 2), K, largest radial error px, pole-to-centroid offset px,
    equivalent diameter px) of the fewest harmonics fitting the star-shaped ``outline``
    about ``centre`` within ``tol`` px; (None, None, smallest error, None, None) when
    none does."""
    r = radial_samples(outline, centre)
    full = fourier_coefficients(r)
    theta = 2 * np.pi * np.arange(len(r)) / len(r)
    best = math.inf
    for k in harmonics:
        c = full[: k + 1].copy()
        c[0, 1] = 0.0
        err = float(np.max(np.abs(series(c, theta) - r)))
        best = min(best, err)
        if err > tol:
            continue
        valid = fourier_validity(c)
        if isinstance(valid, str):
            continue
        return c, k, err, valid[0], valid[1]
    return None, None, best, None, None


def simplify_polygon(outline: np.ndarray, tol: float) -> np.ndarray:
    """The outline simplified to ``tol`` px (shapely, topology preserved), (n, 2)
    anticlockwise; InputError if the result is not a simple polygon."""
    poly = shapely.Polygon(outline)
    if not poly.is_valid:
        raise InputError(f"outline is not a simple polygon ({explain_validity(poly)})")
    simple = poly.simplify(tol, preserve_topology=True)
    if not isinstance(simple, shapely.Polygon) or simple.is_empty or not simple.is_valid:
        raise InputError("outline simplification did not give one simple polygon")
    v = np.asarray(simple.exterior.coords)[:-1]
    if _signed_area(v) < 0:
        v = v[::-1]
    return v


def morphology(outline: np.ndarray, region, coeffs: np.ndarray | None) -> dict[str, float]:
    """Morphology of one grain (module docstring); lengths px, areas px^2."""
    poly = shapely.Polygon(outline)
    area_px = float(region.area)
    major = float(region.axis_major_length)
    minor = float(region.axis_minor_length)
    m = {
        "area_px": area_px,
        "outline_area_px": float(poly.area),
        "equivalent_diameter_px": math.sqrt(4 * area_px / math.pi),
        "perimeter_px": float(poly.length),
        "major_axis_px": major,
        "minor_axis_px": minor,
        "aspect": minor / major if major > 0 else math.nan,
        "convexity": float(poly.area / poly.convex_hull.area),
        "roundness": 4 * area_px / (math.pi * major**2) if major > 0 else math.nan,
        "circularity": float(4 * math.pi * poly.area / poly.length**2),
    }
    if coeffs is not None and coeffs[0, 0] > 0:
        amp = np.hypot(coeffs[:, 0], coeffs[:, 1]) / coeffs[0, 0]
        m["elongation"], m["irregularity"], m["roughness"] = (float(amp[i]) for i in (2, 3, 8))
    else:
        m["elongation"] = m["irregularity"] = m["roughness"] = math.nan
    return m


def represent(outline: np.ndarray, opts: ImageOptions):
    """(descriptor, kind, centre px, size px, fit error px, harmonics, radial
    coefficients, note, pole px) of one outline: Fourier when possible (module
    docstring), else polygon (pole None)."""
    poly = shapely.Polygon(outline)
    if not poly.is_valid:
        raise InputError(f"outline is not a simple polygon ({explain_validity(poly)})")
    centre = np.array(poly.centroid.coords[0])
    star = is_star_shaped(outline, centre)
    coeffs = fourier_coefficients(radial_samples(outline, centre)) if star else None
    note = ""
    if opts.shape_kind != "polygon":
        if star:
            c, k, err, offset, size = fit_fourier(outline, centre, opts.fourier_tol)
            if c is not None:
                desc = {"family": "fourier", "coeffs": c.round(15).tolist()}
                return desc, "fourier", centre + offset, size, err, k, coeffs, "", centre
            note = f"Fourier fit error {err:.3g} px > {opts.fourier_tol:g} px"
        else:
            note = "not star-shaped about its centroid"
        if opts.shape_kind == "fourier":
            raise InputError(f"no Fourier shape: {note} (--shape-kind fourier)")
    tol = opts.polygon_tol
    v = simplify_polygon(outline, tol)
    while len(v) > opts.max_vertices:  # coarser until the polygon is small enough
        tol *= 1.25
        v = simplify_polygon(outline, tol)
    if tol > opts.polygon_tol:
        note = f"{note}; " if note else ""
        note += f"simplified to {tol:.3g} px for at most {opts.max_vertices} vertices"
    if len(v) < 3:
        raise InputError("simplified outline has fewer than 3 vertices")
    shape = Polygon(v)
    sp = shapely.Polygon(v)
    centre = np.array(sp.centroid.coords[0])
    err = float(shapely.hausdorff_distance(sp.exterior, poly.exterior, densify=0.05))
    size = math.sqrt(sp.area / UNIT_AREA)
    return shape.descriptor(), "polygon", centre, size, err, None, coeffs, note, None


def grains_from_image(image, opts: ImageOptions | None = None, source: str = "") -> GrainSet:
    """Segment ``image`` (an array, or a path) into grains (module docstring).

    InputError for an unreadable image, bad options or an empty segmentation; a
    grain that cannot be represented is skipped with a ``warnings.warn`` naming its
    label and the reason (also listed in ``GrainSet.skipped``)."""
    from skimage import measure

    opts = opts or ImageOptions()
    opts.check()
    if isinstance(image, (str, Path)):
        source = source or str(image)
        image = read_image(image if isinstance(image, str) else image)
    grey = to_grey(image)
    labels, level, dropped_border = segment(grey, opts)
    grains: list[Grain] = []
    skipped: list[tuple[int, str]] = []
    small = 0
    for region in measure.regionprops(labels):
        if region.area < opts.min_area:
            small += 1
            continue
        r0, c0, _, _ = region.bbox
        try:
            outline = region_outline(region.image, (r0, c0))
            desc, kind, centre, size, err, k, coeffs, note, pole = represent(outline, opts)
        except InputError as exc:
            skipped.append((int(region.label), str(exc)))
            warnings.warn(f"grain at label {region.label} skipped: {exc}", stacklevel=2)
            continue
        m = morphology(outline, region, coeffs)
        grains.append(
            Grain(len(grains) + 1, int(region.label), outline, kind, desc, centre, size,
                  err, k, m, note, pole)
        )  # fmt: skip
    if not grains:
        why = f"{small} specks below --min-area {opts.min_area} px" if small else "no regions"
        raise InputError(
            f"segmentation is empty: no grain left after dropping {dropped_border} cut by "
            f"the border and {why}{f', {len(skipped)} unrepresentable' if skipped else ''}"
        )
    return GrainSet(grains, labels, grey, skipped, dropped_border, small, level, opts, source)


# -- outputs ----------------------------------------------------------------------------------

#: columns of grains.csv, in order (lengths px unless _m; areas px^2)
CSV_COLUMNS = (
    "id", "file", "kind", "area_px", "equivalent_diameter_px", "equivalent_diameter_m",
    "aspect", "convexity", "roundness", "circularity", "elongation", "irregularity",
    "roughness", "n_harmonics", "n_vertices", "fit_error_px", "centroid_x_px",
    "centroid_y_px", "label",
)  # fmt: skip


def grain_row(g: Grain, pixel_size: float | None) -> dict[str, Any]:
    """One row of grains.csv (:data:`CSV_COLUMNS`)."""
    m = g.morphology
    d = m["equivalent_diameter_px"]
    return {
        "id": g.id,
        "file": f"{g.id:04d}.json",
        "kind": g.kind,
        "area_px": int(m["area_px"]),
        "equivalent_diameter_px": d,
        "equivalent_diameter_m": d * pixel_size if pixel_size else "",
        **{k: m[k] for k in CSV_COLUMNS[6:13]},
        "n_harmonics": g.n_harmonics if g.n_harmonics is not None else "",
        "n_vertices": len(g.descriptor["vertices"]) if g.kind == "polygon" else "",
        "fit_error_px": g.fit_error,
        "centroid_x_px": g.centre[0],
        "centroid_y_px": -g.centre[1],  # image row
        "label": g.label,
    }


def write_grains(gs: GrainSet, out: str | Path, figure: bool = True) -> list[Path]:
    """``out/<id>.json`` per grain (our shape file: the descriptor, sizes, placement,
    morphology), ``out/grains.csv``, ``out/summary.json`` and ``out/outlines.png``."""
    import csv
    import json

    from .io import shape_record

    out = Path(out)
    px = gs.options.pixel_size
    written: list[Path] = []
    rows = []
    for g in gs.grains:
        row = grain_row(g, px)
        rows.append(row)
        meta = {
            "id": g.id,
            "source": gs.source,
            "kind_note": g.note,
            "size_px": g.size,
            "size_m": g.size * px if px else None,
            "pixel_size_m": px,
            "centre_px": [g.centre[0], -g.centre[1]],  # column, row of the template's origin
            "fit_error_px": g.fit_error,
            "n_harmonics": g.n_harmonics,
            "morphology": {k: _finite_or_none(v) for k, v in g.morphology.items()},
        }
        rec = shape_record(_Descriptor(g.descriptor), **meta)
        path = out / row["file"]
        path.write_text(json.dumps(rec, indent=1, allow_nan=False, default=_nan_none) + "\n")
        written.append(path)
    with open(out / "grains.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        w.writeheader()
        for row in rows:
            w.writerow({k: _csv(v) for k, v in row.items()})
    written.append(out / "grains.csv")
    written.append(_write_summary(gs, out))
    if figure:
        written.append(outline_figure(gs, out / "outlines.png"))
    return written


def _write_summary(gs: GrainSet, out: Path) -> Path:
    import json

    d = np.array([g.morphology["equivalent_diameter_px"] for g in gs.grains])
    kinds = [g.kind for g in gs.grains]
    px = gs.options.pixel_size
    summary = {
        "source": gs.source,
        "image_shape_px": list(gs.grey.shape),
        "threshold": gs.threshold,
        "options": {k: getattr(gs.options, k) for k in gs.options.__dataclass_fields__},
        "grains": len(gs.grains),
        "fourier": kinds.count("fourier"),
        "polygon": kinds.count("polygon"),
        "dropped_border": gs.dropped_border,
        "dropped_small": gs.dropped_small,
        "skipped": [{"label": lab, "reason": why} for lab, why in gs.skipped],
        "equivalent_diameter_px_percentiles": {
            str(q): float(np.percentile(d, q)) for q in (5, 10, 25, 50, 75, 90, 95)
        },
        "equivalent_diameter_m_median": float(np.median(d)) * px if px else None,
    }
    path = out / "summary.json"
    path.write_text(json.dumps(summary, indent=2, default=_nan_none) + "\n")
    return path


def _finite_or_none(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _nan_none(v):
    if isinstance(v, np.generic):
        v = v.item()
        return None if isinstance(v, float) and not math.isfinite(v) else v
    if isinstance(v, np.ndarray):
        return v.tolist()
    raise TypeError(f"not JSON-able: {type(v).__name__}")


def _csv(v):
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.6g}"
    return v


class _Descriptor:
    """A descriptor dict standing in for a Shape in :func:`io.shape_record` (the shape
    need not be built to be written)."""

    def __init__(self, desc: dict):
        self._desc = desc

    def descriptor(self) -> dict:
        return self._desc


def outline_figure(gs: GrainSet, path: str | Path, show_skipped: bool = True) -> Path:
    """The image in grey with each grain's template outline (Fourier blue, polygon
    orange) and id; skipped grains' regions in red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h, w = gs.grey.shape
    scale = 8.0 / max(h, w)
    fig, ax = plt.subplots(figsize=(w * scale + 0.2, h * scale + 0.5))
    ax.imshow(gs.grey, cmap="gray", interpolation="nearest")
    colours = {"fourier": "tab:blue", "polygon": "tab:orange"}
    small = len(gs.grains) > 150
    for g in gs.grains:
        p = g.placed_outline(128)
        p = np.vstack([p, p[:1]])
        ax.plot(p[:, 0], -p[:, 1], "-", color=colours[g.kind], lw=0.6 if small else 1.2)
        if not small:
            ax.text(g.centre[0], -g.centre[1], str(g.id), fontsize=6, ha="center", va="center",
                    color="yellow")  # fmt: skip
    if show_skipped and gs.skipped:
        bad = np.isin(gs.labels, [lab for lab, _ in gs.skipped])
        ax.contour(bad, levels=[0.5], colors="red", linewidths=0.8)
    n_f = sum(g.kind == "fourier" for g in gs.grains)
    ax.set_title(
        f"{len(gs.grains)} grains: {n_f} Fourier (blue), {len(gs.grains) - n_f} polygon "
        f"(orange); {gs.dropped_border} cut by the border, {gs.dropped_small} specks dropped"
        + (f", {len(gs.skipped)} skipped (red)" if gs.skipped else ""),
        fontsize=7,
    )
    ax.set_axis_off()
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=200)
    plt.close(fig)
    return path
