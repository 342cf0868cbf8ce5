"""Wall stresses (paper Fig. 24) and the average (Love-Weber) stress of an assembly.

2D with unit thickness: a force per metre of thickness (N/m) on a wall of
length L (m) gives a stress (N/m^2 = Pa). Compression is positive.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .frame import frame


def wall_geometry(segments) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lengths (..., W) m, unit tangents and unit normals (..., W, 2) of segments (..., W, 2, 2).

    The tangent runs from the first to the second end point; the normal is
    the tangent rotated clockwise (the sign of a normal does not matter below).
    """
    s = np.asarray(segments, dtype=float)
    d = s[..., 1, :] - s[..., 0, :]
    length = np.hypot(d[..., 0], d[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        tangent = d / length[..., None]
    normal = np.stack([tangent[..., 1], -tangent[..., 0]], axis=-1)
    return length, tangent, normal


def wall_stress(wall_force, segments) -> tuple[np.ndarray, np.ndarray]:
    """Normal and shear stress (..., W) Pa on walls from the particles' force (..., W, 2) N/m.

    sigma = |F . n| / L (compressive, >= 0), tau = F . t / L (sign along the
    segment's first-to-second direction). NaN for removed (NaN) walls.
    """
    f = np.asarray(wall_force, dtype=float)
    length, tangent, normal = wall_geometry(segments)
    if f.shape != length.shape + (2,):
        raise InputError(f"wall_force shape {f.shape} does not match walls {length.shape} + (2,)")
    with np.errstate(invalid="ignore", divide="ignore"):
        sigma = np.abs(np.sum(f * normal, axis=-1)) / length
        tau = np.sum(f * tangent, axis=-1) / length
    return sigma, tau


def wall_orientation(segments, tol_deg: float = 1.0) -> list[str]:
    """'horizontal', 'vertical' or 'inclined' for each segment (W, 2, 2), within ``tol_deg``."""
    _, tangent, _ = wall_geometry(segments)
    out = []
    for tx, ty in np.asarray(tangent).reshape(-1, 2):
        ang = np.degrees(np.arctan2(abs(ty), abs(tx))) if np.isfinite(tx) else np.nan
        out.append("horizontal" if ang <= tol_deg else "vertical" if ang >= 90 - tol_deg else
                   "inclined")  # fmt: skip
    return out


def wall_stress_history(record) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time (T,), sigma (T, W), tau (T, W)) from a Record's wall forces and wall segments."""
    segs = np.stack([np.asarray(w, dtype=float).reshape(-1, 2, 2) for w in record.walls])
    sigma, tau = wall_stress(np.asarray(record.wall_force, dtype=float), segs)
    return np.asarray(record.time), sigma, tau


def axial_lateral_stress(record, axial=None, lateral=None) -> tuple[np.ndarray, ...]:
    """(time (T,), axial (T,), lateral (T,)) mean normal stress (Pa) of two groups of walls.

    Defaults, from the walls at the first frame: axial = the horizontal walls
    (oedometer top and bottom), lateral = the vertical walls.
    """
    t, sigma, _ = wall_stress_history(record)
    kind = wall_orientation(np.asarray(record.walls[0]).reshape(-1, 2, 2))
    axial = [w for w, k in enumerate(kind) if k == "horizontal"] if axial is None else axial
    lateral = [w for w, k in enumerate(kind) if k == "vertical"] if lateral is None else lateral
    if not len(axial) or not len(lateral):
        raise InputError(f"need axial and lateral walls, got {list(axial)} and {list(lateral)}")
    return t, np.nanmean(sigma[:, axial], axis=1), np.nanmean(sigma[:, lateral], axis=1)


def love_stress(pairs, point, force, positions, area: float) -> np.ndarray:
    """Average stress (2, 2) Pa of an assembly, compression positive (Love-Weber).

    sigma = (1/A) sum over particles p and their contacts c of f_c (x_p - x_c)^T,
    with f_c the force (k, 2) N/m on the first particle of each row of
    ``pairs`` (k, 2) at contact point x_c (k, 2); the second particle gets
    -f_c. Wall rows (i, -1 - w) contribute for particle i only. ``area`` m^2.
    """
    if not area > 0:
        raise InputError(f"area must be positive, got {area!r}")
    p = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    f = np.asarray(force, dtype=float).reshape(-1, 2)
    xc = np.asarray(point, dtype=float).reshape(-1, 2)
    pos = np.asarray(positions, dtype=float)
    s = np.einsum("ki,kj->ij", f, pos[p[:, 0]] - xc)
    other = p[:, 1] >= 0
    s -= np.einsum("ki,kj->ij", f[other], pos[p[other, 1]] - xc[other])
    return s / area


def love_stress_at(record, index: int, area: float) -> np.ndarray:
    """Love-Weber stress (2, 2) Pa of a Record frame over ``area`` m^2 (all its contacts)."""
    from .forces import contact_force_vectors

    fr = frame(record, index)
    force = contact_force_vectors(fr.normal, fr.normal_force, fr.shear_force)
    return love_stress(fr.pairs, fr.point, force, fr.positions, area)
