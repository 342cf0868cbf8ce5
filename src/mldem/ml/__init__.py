"""NetDEM: learned contact detection and resolution (paper Sections 3-4).

Importing this package never imports torch; ``nets`` and ``train`` do.
"""

from .inference import NetworkModel, NetworkResolver

__all__ = ["NetworkModel", "NetworkResolver"]
