"""Particle shape templates of unit equivalent diameter, centroid at the origin."""

from .base import Shape
from .descriptor import shape_from_descriptor
from .ellipse import Ellipse
from .fourier import FourierShape
from .io import load_shape, save_shape
from .polygon import Polygon

__all__ = [
    "Ellipse",
    "FourierShape",
    "Polygon",
    "Shape",
    "load_shape",
    "save_shape",
    "shape_from_descriptor",
]
