"""Contact geometry: records, the exact GeometricResolver, the standardized frame."""

from .records import Contact, ContactBatch
from .resolver import GeometricResolver

__all__ = ["Contact", "ContactBatch", "GeometricResolver"]
