"""Mean particle velocity and the relative kinetic energy (paper Figs. 20 and 25).

The relative kinetic energy is the ratio of the kinetic energy to the contact
potential (strain) energy stored in the springs; it goes to ~0 at
quasi-static equilibrium.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def mean_speed(velocity) -> np.ndarray:
    """Mean translational speed (...) m/s over particles of velocity (..., N, 2)."""
    v = np.asarray(velocity, dtype=float)
    return np.mean(np.hypot(v[..., 0], v[..., 1]), axis=-1)


def mean_velocity(velocity) -> np.ndarray:
    """Mean velocity vector (..., 2) m/s over particles of velocity (..., N, 2)."""
    return np.mean(np.asarray(velocity, dtype=float), axis=-2)


def mass_and_inertia(shapes, shape_id, sizes, density) -> tuple[np.ndarray, np.ndarray]:
    """Mass (N,) kg/m and moment of inertia (N,) kg m: rho A D^2 and rho J D^4 (unit thickness)."""
    sid = np.asarray(shape_id, dtype=np.int64)
    d = np.asarray(sizes, dtype=float)
    rho = np.asarray(density, dtype=float)
    area = np.array([s.area for s in shapes])[sid]
    polar = np.array([s.inertia for s in shapes])[sid]
    return rho * area * d**2, rho * polar * d**4


def kinetic_energy(mass, velocity, inertia=None, omega=None) -> np.ndarray:
    """Kinetic energy (...) J/m: sum 1/2 m |v|^2 (+ 1/2 I w^2 when inertia and omega given).

    mass (N,), velocity (..., N, 2), inertia (N,), omega (..., N).
    """
    v = np.asarray(velocity, dtype=float)
    e = 0.5 * np.sum(np.asarray(mass) * np.sum(v * v, axis=-1), axis=-1)
    if inertia is not None and omega is not None:
        w = np.asarray(omega, dtype=float)
        e = e + 0.5 * np.sum(np.asarray(inertia) * w * w, axis=-1)
    return e


def contact_potential_energy(normal_force, shear_force, kn: float, kt: float) -> float:
    """Strain energy J/m of linear springs: sum fn^2 / (2 kn) + fs^2 / (2 kt)."""
    if not (kn > 0 and kt > 0):
        raise InputError(f"kn and kt must be positive, got kn={kn!r}, kt={kt!r}")
    fn = np.asarray(normal_force, dtype=float)
    fs = np.asarray(shear_force, dtype=float)
    return float(np.sum(fn * fn) / (2 * kn) + np.sum(fs * fs) / (2 * kt))


def relative_kinetic_energy(kinetic, potential) -> np.ndarray:
    """kinetic / potential elementwise; inf where potential is 0 < kinetic, NaN at 0/0."""
    k = np.asarray(kinetic, dtype=float)
    p = np.asarray(potential, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return k / p


def motion_history(record, include_rotational: bool = True) -> dict[str, np.ndarray]:
    """Time series of a Record: time, mean_speed (m/s), relative_kinetic_energy.

    The kinetic energy is translational plus (by default) rotational; the
    potential is the record's ``strain`` energy.
    """
    e = record.energy
    kinetic = np.asarray(e["kinetic"], dtype=float)
    if include_rotational:
        kinetic = kinetic + np.asarray(e["rotational"], dtype=float)
    return {
        "time": np.asarray(record.time),
        "mean_speed": mean_speed(record.velocity),
        "relative_kinetic_energy": relative_kinetic_energy(kinetic, e["strain"]),
    }
