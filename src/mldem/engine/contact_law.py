"""Contact law and damping parameters (paper Section 2 and Appendix A).

``LinearSpring``: normal force ``kn * overlap`` (plus an optional viscous
dashpot, a fraction ``damping_ratio`` of critical), incremental tangential
spring of stiffness ``kt`` capped by Coulomb friction ``friction * Fn``.
``LocalDamping``: PFC-style non-viscous damping, per component
``F_damp = -alpha |F_unbalanced| sign(v)`` (same for the moment).

Known energy drift: forces act at the paper's contact point M (midpoint of
the deepest point A and N, Appendix A), whose lever arm is not the gradient
of the overlap energy 0.5 kn delta^2 for elongated particles: the torque falls
short of -dU/dtheta by a fraction proportional to the overlap (1.3 % at
delta = 0.01 D). Frictionless undamped ellipses therefore drift in energy,
independently of dt and less at higher kn (one ellipse: 3.8 % at kn = 1e6,
0.24 % at 1e7, 0.055 % at 1e8). Disks are exact. See docs/engine.md.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import InputError

# layout of the law parameter array handed to the kernels
LAW_KN, LAW_KT, LAW_MU, LAW_Z, LAW_TENSION = range(5)
LAW_WIDTH = 5


def _check(name: str, value: float, low: float, high: float = math.inf, low_open=False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    bad = (v <= low) if low_open else (v < low)
    if not math.isfinite(v) or bad or v > high:
        lo = "(" if low_open else "["
        raise InputError(f"{name} must be in {lo}{low:g}, {high:g}], got {value!r}")
    return v


@dataclass(frozen=True)
class LinearSpring:
    """Linear spring contact law.

    kn, kt: normal and tangential stiffness (N/m per metre of thickness);
    friction: Coulomb coefficient mu >= 0; damping_ratio: viscous normal
    dashpot as a fraction z of critical, c = 2 z sqrt(kn m_eff), in [0, 1);
    allow_tension: when False (default) the total normal force (spring +
    dashpot) is clipped at zero, so a separating contact never pulls; this
    removes the tensile end of the dashpot and makes the restitution slightly
    larger than exp(-pi z / sqrt(1 - z^2)). When True the dashpot may pull
    while the overlap is positive and the closed form holds exactly.
    """

    kn: float
    kt: float
    friction: float = 0.0
    damping_ratio: float = 0.0
    allow_tension: bool = False

    def __post_init__(self):
        object.__setattr__(self, "kn", _check("LinearSpring.kn", self.kn, 0.0, low_open=True))
        object.__setattr__(self, "kt", _check("LinearSpring.kt", self.kt, 0.0))
        object.__setattr__(self, "friction", _check("LinearSpring.friction", self.friction, 0.0))
        z = _check("LinearSpring.damping_ratio", self.damping_ratio, 0.0, 0.999999)
        object.__setattr__(self, "damping_ratio", z)
        object.__setattr__(self, "allow_tension", bool(self.allow_tension))

    def as_array(self) -> np.ndarray:
        """Parameters packed for the kernels (layout LAW_*)."""
        return np.array(
            [self.kn, self.kt, self.friction, self.damping_ratio, float(self.allow_tension)]
        )

    def config(self) -> dict:
        return {"type": "LinearSpring", **asdict(self)}


@dataclass(frozen=True)
class LocalDamping:
    """PFC local non-viscous damping coefficient alpha in [0, 1)."""

    alpha: float = 0.7

    def __post_init__(self):
        object.__setattr__(self, "alpha", _check("LocalDamping.alpha", self.alpha, 0.0, 0.999999))

    def config(self) -> dict:
        return {"type": "LocalDamping", "alpha": self.alpha}


def critical_time_step(mass, inertia, radius, contact: LinearSpring, tethers) -> tuple[float, str]:
    """Smallest of sqrt(m / k) and sqrt(I / (k r^2)) over N particles (mass (N,) kg/m,
    inertia (N,) kg m^2/m, bounding radius (N,) m), with k the largest contact stiffness
    plus the particle's tether stiffnesses (tethers (T, 5) rows, stiffness in column 4);
    returns (dt_crit s, which particle and bound)."""
    n = len(mass)
    if n == 0:
        return math.inf, "no particles"
    k_contact = max(contact.kn, contact.kt)
    k = np.full(n, k_contact)
    np.add.at(k, tethers[:, 0].astype(np.int64), tethers[:, 4])
    trans = np.sqrt(mass / k)
    rot = np.sqrt(inertia / (k_contact * radius**2))
    it, ir = int(np.argmin(trans)), int(np.argmin(rot))
    if trans[it] <= rot[ir]:
        return float(trans[it]), f"sqrt(m/k) of particle {it}"
    return float(rot[ir]), f"sqrt(I/(k r^2)) of particle {ir}"
