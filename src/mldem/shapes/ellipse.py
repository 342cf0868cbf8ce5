"""Ellipse template (closed forms throughout)."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .base import Shape


class Ellipse(Shape):
    """Ellipse of unit equivalent diameter, major axis along body x.

    ``aspect`` = minor / major axis, in (0, 1]. Semi-axes a = 1/(2 sqrt(aspect)),
    b = sqrt(aspect)/2, so that pi a b = pi/4.
    """

    family = "ellipse"

    def __init__(self, aspect: float):
        try:
            aspect = float(aspect)
        except (TypeError, ValueError):
            raise InputError(f"Ellipse aspect must be a number in (0, 1], got {aspect!r}") from None
        if not np.isfinite(aspect) or not (0.0 < aspect <= 1.0):
            raise InputError(f"Ellipse aspect (minor/major) must be in (0, 1], got {aspect!r}")
        self.aspect = aspect
        self.a = 0.5 / np.sqrt(aspect)  # semi-major axis of the template
        self.b = 0.5 * np.sqrt(aspect)  # semi-minor axis of the template

    def __repr__(self) -> str:
        return f"Ellipse(aspect={self.aspect:g})"

    @property
    def inertia(self) -> float:
        return float(np.pi * self.a * self.b * (self.a**2 + self.b**2) / 4.0)

    @property
    def bounding_radius(self) -> float:
        return float(self.a)

    @property
    def inner_radius(self) -> float:
        return float(self.b)

    @property
    def is_star_shaped(self) -> bool:
        return True

    is_convex = True

    def boundary(self, n: int = 256) -> np.ndarray:
        t = np.linspace(0.0, 2.0 * np.pi, int(n), endpoint=False)
        return np.column_stack([self.a * np.cos(t), self.b * np.sin(t)])

    def radial(self, theta) -> np.ndarray:
        th = np.asarray(theta, dtype=float)
        return self.a * self.b / np.hypot(self.b * np.cos(th), self.a * np.sin(th))

    def support(self, direction):
        d = np.asarray(direction, dtype=float)
        dd = np.atleast_2d(d)
        p = np.column_stack([self.a**2 * dd[:, 0], self.b**2 * dd[:, 1]])
        h = np.hypot(self.a * dd[:, 0], self.b * dd[:, 1])
        p = p / h[:, None]
        if d.ndim == 1:
            return h[0], p[0]
        return h, p

    def descriptor(self) -> dict:
        return {"family": "ellipse", "aspect": self.aspect}
