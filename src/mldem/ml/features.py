"""Network inputs and outputs in the standardized frame (paper Section 3.2, Fig. 6).

Particle-particle: the object (particle 1, the smaller one) is at the origin
with zero rotation and unit size; the cue has relative size ``rel`` in
[1, r_max], centroid (x, y) and rotation ``theta``. The net input is
``[rel, x, y, cos(k theta), sin(k theta)]`` where ``k`` is the rotational
symmetry order of the cue template (2 for ellipses, which are pi-symmetric,
else 1), so that the input is continuous in the rotation.

Optional centre-line inputs (a model trained with ``TrainConfig.centre_line``):
with d = |(x, y)|, phi its polar angle and u the unit vector from the object
to the cue,

- ``radial_gap`` g_r = d - r(phi) - rel r(phi + pi - theta), the gap between
  the two outlines along the line of centres (r the template's
  centroid-to-boundary distance). For star-shaped templates g_r < 0 means the
  outlines cross on the segment between the centroids: the particles touch.
- ``hull_gap`` g_h = d - h(phi) - rel h(phi + pi - theta), with h the
  template's support function: the gap between the particles' projections
  on the line of centres. g_h > 0 separates their convex hulls on that axis:
  the particles are apart. h >= r, so g_h <= g_r.

Such models decide both cases by these rules, and train and run the
classifier only in the band g_r >= 0 >= g_h (with the hull rule,
``hull_rule``, only where that does not decide either). r and h are read from periodic
tables of ``CENTRE_LINE_TABLE_SIZE`` samples with linear interpolation
(:func:`centre_line_tables`), so the rules are exact up to the tables'
interpolation error (about 1e-6 of the size for smooth templates).

Particle-wall: the particle is at the origin with zero rotation and unit size,
the wall is the line x sin(alpha) - y cos(alpha) = d. The input is
``[cos(phi), sin(phi), |d|]`` where phi is the polar angle of the wall's foot
point d (sin alpha, -cos alpha); this is continuous where (alpha, d) jumps at
alpha = pi.

Outputs (Appendix A), all in the standardized frame: pp
``[px, py, overlap, nx, ny]``; pw ``[px, py, overlap]``.

Normal sign. The exact labels orient n by n . (O1 - O2) > 0 ("centroid" rule,
docs/contact-geometry.md). Datasets labelled by earlier versions used
n . (O1 - M) > 0 ("chord" rule), which flips n where the object's centroid O1
lies beyond the chord I1 I2 (about 1.4 % of the touching ellipse-0.5 samples),
a jump a small tanh net cannot fit. The normal nets always train on the
centroid-side normal; a model whose manifest says "chord" has inference
re-apply that rule from the predicted contact point (:func:`pp_normal_chord_rule`).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..shapes import Ellipse, Shape

PP_INPUTS = ("rel_size", "x", "y", "cos_k_theta", "sin_k_theta")
PW_INPUTS = ("cos_phi", "sin_phi", "distance")
RADIAL_GAP, HULL_GAP = "radial_gap", "hull_gap"
PP_INPUTS_CENTRE_LINE = (*PP_INPUTS, RADIAL_GAP, HULL_GAP)
CENTRE_LINE_TABLE_SIZE = 4096
PP_OUTPUTS = ("point_x", "point_y", "overlap", "normal_x", "normal_y")
PW_OUTPUTS = ("point_x", "point_y", "overlap")


def symmetry_order(shape: Shape) -> int:
    """Rotational symmetry order used to encode the cue rotation (2 for ellipses, else 1)."""
    return 2 if isinstance(shape, Ellipse) else 1


def pp_inputs(rel, x, y, theta, k: int) -> np.ndarray:
    """Net inputs (n, 5) from cue relative size, centroid and rotation (rad), arrays (n,)."""
    kt = k * np.asarray(theta, dtype=float)
    return np.column_stack([rel, x, y, np.cos(kt), np.sin(kt)]).astype(float)


def centre_line_tables(shape: Shape, n: int = CENTRE_LINE_TABLE_SIZE) -> np.ndarray:
    """(2, n + 1): r(phi) and h(phi) of the unit-size template at phi = 2 pi i / n,
    i = 0..n (the last column repeats the first); InputError unless star-shaped."""
    if not shape.is_star_shaped:
        raise InputError(f"the centre-line inputs need a star-shaped template, {shape!r} is not")
    phi = np.arange(n + 1) * (2.0 * np.pi / n)
    r = np.asarray(shape.radial(phi), dtype=float)
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    # in chunks: the generic support maximizes over 8192 boundary points per direction
    h = np.concatenate([shape.support(u[i : i + 256])[0] for i in range(0, n + 1, 256)])
    tables = np.vstack([r, h])
    tables[:, -1] = tables[:, 0]
    return tables


def radial_tolerance(tables: np.ndarray) -> float:
    """Bound (object sizes) on the error of r read from ``tables`` by linear interpolation:
    half the largest second difference (|r''| h^2 / 8 for smooth r is a quarter of it;
    at a corner the second difference spans the kink), plus 1e-9."""
    r = np.concatenate([tables[0, -2:-1], tables[0], tables[0, 1:2]])  # periodic
    return float(np.abs(np.diff(r, 2)).max() / 2.0 + 1e-9)


def periodic_lookup(table: np.ndarray, phi) -> np.ndarray:
    """Linear interpolation of one table row (n + 1,) over [0, 2 pi] at angles phi (rad)."""
    n = len(table) - 1
    u = np.mod(np.asarray(phi, dtype=float), 2.0 * np.pi) * (n / (2.0 * np.pi))
    i = np.minimum(u.astype(np.int64), n - 1)
    f = u - i
    return table[i] + f * (table[i + 1] - table[i])


def centre_line_gaps(tables: np.ndarray, rel, x, y, theta) -> np.ndarray:
    """(n, 2) [radial_gap, hull_gap] in object sizes (module docstring)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    phi = np.arctan2(y, x)
    back = phi + np.pi - np.asarray(theta, dtype=float)
    d, rel = np.hypot(x, y), np.asarray(rel, dtype=float)
    return np.column_stack(
        [d - periodic_lookup(t, phi) - rel * periodic_lookup(t, back) for t in tables]
    )


def pp_model_inputs(raw: np.ndarray, k: int, tables: np.ndarray | None = None) -> np.ndarray:
    """A model's pp inputs from raw (n, 4) [rel, x, y, theta]: :func:`pp_inputs`, plus the
    two centre-line gaps when the model's ``tables`` (:func:`centre_line_tables`) are given."""
    raw = np.asarray(raw, dtype=float)
    x = pp_inputs(raw[:, 0], raw[:, 1], raw[:, 2], raw[:, 3], k)
    if tables is None:
        return x
    return np.column_stack([x, centre_line_gaps(tables, *raw.T)])


def centre_line_rules(inputs: np.ndarray, hull=None) -> tuple[np.ndarray, np.ndarray]:
    """(touching, apart) (n,) bool decided by the gaps, the last two columns of ``inputs``,
    and on the pairs they leave open by ``hull`` (a hull_rule.HullRule) when given."""
    inputs = np.asarray(inputs)
    touching, apart = inputs[:, -2] < 0.0, inputs[:, -1] > 0.0
    if hull is not None:
        band = np.flatnonzero(~(touching | apart))
        touching[band], apart[band] = hull.decide(inputs[band])
    return touching, apart


def pp_normal_centroid_side(cue_xy: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Normals (n, 2) flipped so that n . (O1 - O2) >= 0, O1 = origin, O2 = cue_xy (n, 2)."""
    normal = np.asarray(normal, dtype=float)
    flip = np.einsum("ij,ij->i", normal, np.asarray(cue_xy, dtype=float)) > 0.0
    return np.where(flip[:, None], -normal, normal)


def pp_training_targets(raw: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """The pp targets (n, 5) the regressors train on: labels with centroid-side normals.

    raw (n, 4) [rel, x, y, theta]; rows of NaN targets (apart) stay NaN.
    """
    out = np.array(targets, dtype=float)
    out[:, 3:5] = pp_normal_centroid_side(np.asarray(raw)[:, 1:3], out[:, 3:5])
    return out


def pp_normal_chord_rule(point: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Normals (n, 2) flipped so that n . (O1 - M) >= 0 (paper rule), O1 = origin, M = point."""
    normal = np.asarray(normal, dtype=float)
    flip = np.einsum("ij,ij->i", normal, np.asarray(point, dtype=float)) > 0.0
    return np.where(flip[:, None], -normal, normal)


def pp_normal_sign_rule(cue_xy, point, normal, tol: float = 1e-9) -> str:
    """Which rule orients the labelled normals (n, 2): "centroid" if all n . (O1 - O2) > 0,
    else "chord" if all n . (O1 - M) >= -tol; raises InputError if neither holds."""
    normal = np.asarray(normal, dtype=float)
    if np.all(np.einsum("ij,ij->i", normal, np.asarray(cue_xy, dtype=float)) < 0.0):
        return "centroid"
    if np.all(np.einsum("ij,ij->i", normal, np.asarray(point, dtype=float)) <= tol):
        return "chord"
    raise InputError(
        "pp normal labels follow neither n.(O1-O2) > 0 nor n.(O1-M) > 0; cannot train normals"
    )


def pw_inputs(alpha, d) -> np.ndarray:
    """Net inputs (n, 3) from the wall angle alpha (rad) and offset d of the standardized frame."""
    alpha = np.asarray(alpha, dtype=float)
    d = np.asarray(d, dtype=float)
    sign = np.where(d >= 0.0, 1.0, -1.0)
    return np.column_stack([sign * np.sin(alpha), -sign * np.cos(alpha), np.abs(d)])


def pw_wall_from_inputs(inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`pw_inputs`: (alpha in [0, pi), d) from inputs (n, 3)."""
    u = np.asarray(inputs, dtype=float)
    phi = np.arctan2(u[:, 1], u[:, 0])  # foot direction = sign * (sin a, -cos a)
    alpha = np.mod(phi + 0.5 * np.pi, 2.0 * np.pi)
    flip = alpha >= np.pi
    alpha = np.where(flip, alpha - np.pi, alpha)
    d = np.where(flip, -u[:, 2], u[:, 2])
    return alpha, d


class MinMaxScaler:
    """Affine map of each column from [lo, hi] to [-1, 1], like MATLAB's mapminmax.

    Columns with hi == lo map to 0 (mapminmax does the same).
    """

    def __init__(self, lo: np.ndarray, hi: np.ndarray):
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        span = self.hi - self.lo
        self.gain = np.where(span > 0, 2.0 / np.where(span > 0, span, 1.0), 0.0)

    @classmethod
    def fit(cls, data: np.ndarray) -> MinMaxScaler:
        """Fit to the column ranges of ``data`` (n, m)."""
        data = np.asarray(data, dtype=float)
        return cls(data.min(axis=0), data.max(axis=0))

    def forward(self, data: np.ndarray) -> np.ndarray:
        """Map raw values (n, m) to the scaled range."""
        return np.where(self.gain > 0, (np.asarray(data) - self.lo) * self.gain - 1.0, 0.0)

    def inverse(self, scaled: np.ndarray) -> np.ndarray:
        """Map scaled values (n, m) back to raw units."""
        span = self.hi - self.lo
        return (np.asarray(scaled) + 1.0) * 0.5 * span + self.lo

    def to_dict(self) -> dict:
        return {"min": self.lo.tolist(), "max": self.hi.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> MinMaxScaler:
        return cls(np.asarray(d["min"], dtype=float), np.asarray(d["max"], dtype=float))
