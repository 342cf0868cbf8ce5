"""mldem: 2D DEM for irregular particles with exact (GeoDEM) or learned (NetDEM) contacts."""

from .engine import LinearSpring, LocalDamping, Record, Simulation, Wall
from .geometry import Contact, ContactBatch, GeometricResolver
from .ml import NetworkResolver
from .shapes import Ellipse, FourierShape, Polygon, Shape

__version__ = "0.1.0"

__all__ = [
    "Contact",
    "ContactBatch",
    "Ellipse",
    "FourierShape",
    "GeometricResolver",
    "LinearSpring",
    "LocalDamping",
    "NetworkResolver",
    "Polygon",
    "Record",
    "Shape",
    "Simulation",
    "Wall",
    "__version__",
]
