"""Particle-particle contacts from the template's support function: no nets, no trained range.

A model whose pp method is ``"support_table"`` resolves the pairs of a smooth,
strictly convex template (an ellipse) from a table of its support function h
and h' (``pair_table``), by the separable support function of the two
particles' Minkowski sum (``_support_pair_kernels``). Status is exact up to the
table's interpolation error (``table_error``, about 1e-13 of the size for
ellipse-0.5 at 4096 samples), so the force is continuous at first contact;
overlap, point and normal are the chord construction's to leading order in
the depth delta, with errors measured in docs/contact-geometry.md ("Pairs from
the support function"): overlap ~0.35 delta^2 / size, normal ~0.8 delta / size
rad, point ~0.5 delta. Pairs deeper than ``band`` (object sizes) get the exact
closed-form ellipse kernel in the same numba call and are counted as fallbacks.

Why: the paper's nets (and any regressor of the depth) have errors near zero
overlap larger than the overlaps of a settled bed (models/README.md). In the
support-function coordinates the contact function is separable in the two
particles and linear in their sizes, so a 1-D table covers every size ratio
and rotation exactly.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..shapes import Ellipse, Shape

PP_METHODS = ("nets", "support_table")
TABLE_SIZE = 4096  # samples of h over 2 pi (a power of two); ellipse-0.5 error 1e-13
BAND = 0.01  # deepest pair (object sizes) resolved from the table; deeper: exact kernels
_MIN_CURVATURE_RADIUS = 1e-6  # unit sizes: below this the template has a corner


def check_template(shape: Shape) -> None:
    """InputError unless ``shape`` is a template the support-function method handles:
    smooth and strictly convex, with an exact support function (Ellipse)."""
    if not isinstance(shape, Ellipse):
        raise InputError(
            f"the support-table pp method needs a smooth, strictly convex template with an "
            f"exact support function (an ellipse); {shape!r} is not one"
        )


def pair_table(shape: Shape, n: int = TABLE_SIZE) -> np.ndarray:
    """(n + 1, 2) rows [h, dh/dphi] of the unit template at phi = 2 pi i / n (the last
    row repeats the first); dh/dphi is the support point's component along u_perp."""
    check_template(shape)
    if n < 64 or n & (n - 1):
        raise InputError(f"pp support table_size must be a power of two >= 64, got {n}")
    phi = np.arange(n + 1) * (2.0 * np.pi / n)
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    h, point = shape.support(u)
    dh = point[:, 1] * u[:, 0] - point[:, 0] * u[:, 1]
    table = np.column_stack([h, dh])
    table[-1] = table[0]
    return np.ascontiguousarray(table)


def table_error(shape: Shape, table: np.ndarray) -> dict:
    """Largest errors of the interpolated h and h' (the support point's position along
    the tangent) at four points in each interval between samples, against the template's
    exact support, and the smallest radius of curvature h + h'' (unit sizes)."""
    from ._support_pair_kernels import hermite

    m = len(table) - 1
    phi = (np.arange(4 * m) + 0.5) * (0.5 * np.pi / m)
    u = np.column_stack([np.cos(phi), np.sin(phi)])
    h_exact, point = shape.support(u)
    dh_exact = point[:, 1] * u[:, 0] - point[:, 0] * u[:, 1]
    got = np.array([hermite(table, float(p)) for p in phi])
    rho = got[:, 0] + got[:, 2]
    if float(rho.min()) <= _MIN_CURVATURE_RADIUS:
        raise InputError(f"{shape!r} has a corner (radius of curvature {rho.min():.2e})")
    return {
        "h_max_error": float(np.abs(got[:, 0] - h_exact).max()),
        "dh_max_error": float(np.abs(got[:, 1] - dh_exact).max()),
        "min_curvature_radius": float(rho.min()),
    }
