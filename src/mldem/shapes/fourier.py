"""Star-shaped grains whose radius is a Fourier series in the polar angle.

The series is given about a pole: r(theta) = a_0 + sum_k (a_k cos k theta +
b_k sin k theta). On construction the grain is scaled to unit equivalent
diameter and translated so its centroid is the origin; the boundary is then
p(theta) = s (r(theta) u(theta) - c) with u = (cos, sin), s the scale and c the
centroid of the unscaled series. Integrals (area, centroid, inertia) use the
trapezoidal rule on a periodic grid finer than the series degree, which is
exact for trigonometric polynomials.
"""

from __future__ import annotations

import json
import math
import operator
import re
from importlib import resources
from numbers import Real

import numpy as np

from ..errors import InputError
from .base import UNIT_AREA, Shape

_N_QUAD = 8192  # periodic quadrature points; exact for degree < _N_QUAD / 4
MAX_HARMONICS = _N_QUAD // 4 - 1  # 2047: the quadrature is exact below this degree
_CHUNK = 1 << 24  # series evaluated in blocks of at most this many (point, harmonic) terms
_TEMPLATE_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]*")


def template_names() -> list[str]:
    """Names of the shipped grain templates (``mldem/data/<name>.json``)."""
    files = resources.files("mldem.data").iterdir()
    return sorted(f.name[: -len(".json")] for f in files if f.name.endswith(".json"))


def _integer(name: str, value, low: int, high: int | None = None) -> int:
    """``value`` as an int in [low, high]; InputError naming ``name`` otherwise."""
    try:
        n = None if isinstance(value, bool) else operator.index(value)
    except TypeError:
        n = None
    if n is None or n < low or (high is not None and n > high):
        bounds = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise InputError(f"FourierShape {name} must be an integer {bounds}, got {value!r}")
    return n


class FourierShape(Shape):
    """Grain with radius r(theta) = a_0 + sum_k a_k cos(k theta) + b_k sin(k theta).

    ``coeffs`` is (K + 1, 2): row k holds (a_k, b_k); b_0 is ignored. The
    radius must be positive everywhere and the grain star-shaped about its
    centroid, otherwise InputError says where it fails.
    """

    family = "fourier"

    def __init__(self, coeffs):
        try:
            c = np.array(coeffs, dtype=float)
        except (TypeError, ValueError):
            raise InputError("FourierShape coeffs must be a (K+1, 2) array of numbers") from None
        if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] < 1:
            raise InputError(f"FourierShape coeffs must have shape (K+1, 2), got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise InputError("FourierShape coeffs must be finite")
        c[0, 1] = 0.0
        self.coeffs = c
        self.n_harmonics = c.shape[0] - 1
        if self.n_harmonics > MAX_HARMONICS:
            raise InputError(f"FourierShape supports at most {MAX_HARMONICS} harmonics")
        theta = np.linspace(0.0, 2.0 * np.pi, _N_QUAD, endpoint=False)
        r = self._series(theta)
        if np.min(r) <= 0.0:
            k = int(np.argmin(r))
            raise InputError(
                f"FourierShape radius must be positive, got r = {r[k]:.4g} "
                f"at theta = {theta[k]:.4f} rad"
            )
        w = 2.0 * np.pi / _N_QUAD
        area = 0.5 * np.sum(r**2) * w
        cen = (
            np.array([np.sum(r**3 * np.cos(theta)), np.sum(r**3 * np.sin(theta))]) * w / (3 * area)
        )
        self._pole_offset = cen  # centroid of the unscaled series, relative to the pole
        self.scale = float(np.sqrt(UNIT_AREA / area))
        polar_pole = 0.25 * np.sum(r**4) * w
        self._inertia = float((polar_pole - area * cen @ cen) * self.scale**4)
        # star-shaped about the centroid: polar angle of p(theta) strictly increasing
        p, dp = self._point_and_derivative(theta)
        cross = p[:, 0] * dp[:, 1] - p[:, 1] * dp[:, 0]
        if np.min(cross) <= 0.0:
            k = int(np.argmin(cross))
            raise InputError(
                "FourierShape must be star-shaped about its centroid; the boundary turns back "
                f"at theta = {theta[k]:.4f} rad"
            )
        fine = np.linspace(0.0, 2.0 * np.pi, 1 << 16, endpoint=False)
        self._bounding = float(
            np.max(np.hypot(*self._point_and_derivative(fine)[0].T)) * (1 + 1e-8)
        )
        phi = np.unwrap(np.arctan2(p[:, 1], p[:, 0]))
        self._phi_table = phi
        self._theta_table = theta

    # -- construction from morphology ------------------------------------------------
    @classmethod
    def from_morphology(
        cls,
        elongation: float,
        irregularity: float,
        roughness: float,
        seed: int,
        n_harmonics: int = 32,
    ) -> FourierShape:
        """Grain from Mollon & Zhao's normalized amplitude spectrum, random phases.

        Normalized amplitudes D_n of r(theta) = 1 + sum D_n cos(n theta + phi_n):
        D_1 = 0, D_2 = ``elongation``, D_3 = ``irregularity``, log-linear from D_3
        to D_8 = ``roughness`` for n = 4..7, and D_n = D_8 (n / 8)^-2 above 8
        (ours: the decay beyond 8 is a modelling choice). Phases uniform from ``seed``.
        """
        for name, val in (
            ("elongation", elongation),
            ("irregularity", irregularity),
            ("roughness", roughness),
        ):
            ok = isinstance(val, Real) and not isinstance(val, bool)
            if not ok or not math.isfinite(val) or not 0.0 <= val < 0.5:
                raise InputError(f"FourierShape {name} must be in [0, 0.5), got {val!r}")
        n_harmonics = _integer("n_harmonics", n_harmonics, 8, MAX_HARMONICS)
        seed = _integer("seed", seed, 0)
        n = np.arange(n_harmonics + 1)
        amp = np.zeros(len(n))
        amp[2] = elongation
        amp[3] = irregularity
        if irregularity > 0 and roughness > 0:
            amp[4:8] = np.exp(np.interp(n[4:8], [3, 8], np.log([irregularity, roughness])))
        amp[8] = roughness
        amp[9:] = roughness * (n[9:] / 8.0) ** -2.0
        rng = np.random.default_rng(seed)
        phase = rng.uniform(0.0, 2.0 * np.pi, len(n))
        coeffs = np.column_stack([amp * np.cos(phase), -amp * np.sin(phase)])
        coeffs[0] = (1.0, 0.0)
        coeffs[1] = (0.0, 0.0)
        return cls(coeffs)

    @classmethod
    def template(cls, name: str) -> FourierShape:
        """A shipped grain template by name (e.g. ``"grain-1"``; names only, no paths)."""
        names = template_names()
        if not isinstance(name, str) or not _TEMPLATE_NAME.fullmatch(name) or ".." in name:
            raise InputError(
                f"grain template must be a shipped template name (one of {names}), got {name!r}"
            )
        try:
            text = resources.files("mldem.data").joinpath(f"{name}.json").read_text()
        except FileNotFoundError:
            raise InputError(
                f"no shipped grain template named {name!r}; shipped: {names}"
            ) from None
        return cls(np.asarray(json.loads(text)["coeffs"], dtype=float))

    # -- geometry -------------------------------------------------------------------
    def _series(self, theta, derivative: int = 0) -> np.ndarray:
        th = np.asarray(theta, dtype=float)
        rows = max(_CHUNK // (self.n_harmonics + 1), 1)
        if th.ndim == 1 and len(th) > rows:  # bound the (points, harmonics) temporaries
            parts = [self._series(th[i : i + rows], derivative) for i in range(0, len(th), rows)]
            return np.concatenate(parts)
        k = np.arange(self.n_harmonics + 1)
        kt = np.multiply.outer(th, k)
        a, b = self.coeffs[:, 0], self.coeffs[:, 1]
        if derivative == 0:
            return np.cos(kt) @ a + np.sin(kt) @ b
        if derivative == 1:
            return (-np.sin(kt) @ (a * k)) + np.cos(kt) @ (b * k)
        return -(np.cos(kt) @ (a * k * k) + np.sin(kt) @ (b * k * k))  # derivative 2

    def _point_and_derivative(self, theta):
        th = np.asarray(theta, dtype=float)
        r = self._series(th)
        dr = self._series(th, derivative=1)
        c, s = np.cos(th), np.sin(th)
        p = self.scale * (np.stack([r * c, r * s], axis=-1) - self._pole_offset)
        dp = self.scale * np.stack([dr * c - r * s, dr * s + r * c], axis=-1)
        return p, dp

    def curve(self, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Boundary point p, dp / dtheta and d2p / dtheta2 (each (..., 2), body frame, unit
        size) at pole angle ``theta`` (the series parameter), exact from the series."""
        th = np.asarray(theta, dtype=float)
        r, dr, ddr = (self._series(th, derivative=k) for k in range(3))
        c, s = np.cos(th), np.sin(th)
        p = self.scale * (np.stack([r * c, r * s], axis=-1) - self._pole_offset)
        dp = self.scale * np.stack([dr * c - r * s, dr * s + r * c], axis=-1)
        ddp = self.scale * np.stack(
            [(ddr - r) * c - 2.0 * dr * s, (ddr - r) * s + 2.0 * dr * c], axis=-1
        )
        return p, dp, ddp

    def point(self, theta) -> np.ndarray:
        """Boundary point(s) at pole angle ``theta`` (the series parameter), body frame."""
        return self._point_and_derivative(theta)[0]

    def __repr__(self) -> str:
        return f"FourierShape(n_harmonics={self.n_harmonics}, hash={self.shape_hash()})"

    @property
    def inertia(self) -> float:
        return self._inertia

    @property
    def bounding_radius(self) -> float:
        return self._bounding

    @property
    def is_star_shaped(self) -> bool:
        return True

    def boundary(self, n: int = 256) -> np.ndarray:
        theta = np.linspace(0.0, 2.0 * np.pi, int(n), endpoint=False)
        return self.point(theta)

    def parameter_of_angle(self, phi) -> np.ndarray:
        """Series parameter theta whose boundary point has polar angle ``phi`` (rad)."""
        ph = np.asarray(phi, dtype=float)
        base = self._phi_table[0]
        wrapped = base + np.mod(ph - base, 2.0 * np.pi)
        th = np.interp(
            wrapped,
            np.append(self._phi_table, base + 2 * np.pi),
            np.append(self._theta_table, 2 * np.pi),
        )
        for _ in range(4):  # Newton on angle(p(theta)) = phi
            p, dp = self._point_and_derivative(th)
            ang = np.arctan2(p[..., 1], p[..., 0])
            err = np.angle(np.exp(1j * (ang - ph)))
            rate = (p[..., 0] * dp[..., 1] - p[..., 1] * dp[..., 0]) / np.sum(p * p, axis=-1)
            th = th - err / rate
        return th

    def radial(self, theta) -> np.ndarray:
        p = self.point(self.parameter_of_angle(theta))
        return np.hypot(p[..., 0], p[..., 1])

    def descriptor(self) -> dict:
        return {"family": "fourier", "coeffs": self.coeffs.round(15).tolist()}
