"""Rebuilding a template from its descriptor (the inverse of ``Shape.descriptor``).

Kept apart from ``base`` so that the base class does not import its own
subclasses: this module imports base, ellipse, fourier and polygon, and no
module of the package imports it but ``__init__``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .base import Shape
from .ellipse import Ellipse
from .fourier import FourierShape
from .polygon import Polygon


def shape_from_descriptor(desc: dict) -> Shape:
    """Rebuild a template from :meth:`Shape.descriptor` output."""
    family = desc.get("family")
    if family == "ellipse":
        return Ellipse(desc["aspect"])
    if family == "fourier":
        return FourierShape(np.asarray(desc["coeffs"], dtype=float))
    if family == "polygon":
        return Polygon(np.asarray(desc["vertices"], dtype=float))
    raise InputError(f"shape descriptor family must be ellipse, fourier or polygon, got {family!r}")
