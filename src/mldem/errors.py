"""Exceptions raised by mldem. Each message names the bad field, its value and what is allowed."""


class MldemError(Exception):
    """Base class of every error mldem raises on purpose."""


class InputError(MldemError, ValueError):
    """A user-supplied value (shape, pose, config field, model file) is invalid."""


class NumericalError(MldemError, ArithmeticError):
    """A run went wrong numerically: a non-finite state, or a particle or wall moving
    so far in one time step that contacts could be missed (engine/guards.py)."""


def require_finite(name: str, value) -> None:
    """Raise InputError if ``value`` (scalar or array) holds NaN or infinity."""
    import numpy as np

    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got {value!r}")
