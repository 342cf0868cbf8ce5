"""Value types of deck fields (pydantic): numbers that are finite, 2-vectors, ranges, boxes;
the size limits every deck is checked against before anything is allocated."""

from __future__ import annotations

import math
import reprlib
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict

# -- limits (generous: far above what a run on one machine can finish) -------------------------

#: particles one [[particles]] block may ask for (count, or entries of explicit lists)
MAX_BLOCK_PARTICLES = 10_000_000
#: particles of the whole deck, all blocks together
MAX_DECK_PARTICLES = 10_000_000
#: particles of one cvt block (a Voronoi tessellation of them per Lloyd iteration)
MAX_CVT_PARTICLES = 1_000_000
#: particle sizes (equivalent diameters), m: masses and inertias stay normal floats
SIZE_RANGE = (1e-9, 1e9)
#: time steps (duration / dt) and records (duration / record_every) of one run
MAX_STEPS = 10**12
MAX_RECORDS = 10**6

_repr = reprlib.Repr()
_repr.maxlist = _repr.maxtuple = 8
_repr.maxstring = _repr.maxother = 80
_repr.maxlong = 40


def short_repr(value: Any) -> str:
    """repr of a deck value, shortened (long lists, strings, deep nesting) for messages."""
    return _repr.repr(value)


# -- value types -------------------------------------------------------------------------------


def _is_number(v: Any) -> bool:
    if not isinstance(v, (int, float)) or isinstance(v, bool):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # an int beyond the float range
        return False


def _vec2(v: Any) -> tuple[float, float]:
    if isinstance(v, (list, tuple)) and len(v) == 2 and all(_is_number(x) for x in v):
        return (float(v[0]), float(v[1]))
    raise ValueError(f"expected 2 numbers, got {short_repr(v)}")


def _range(v: Any) -> tuple[float, float]:
    """One number (a fixed value) or [min, max] with min <= max."""
    if _is_number(v):
        return (float(v), float(v))
    if isinstance(v, (list, tuple)) and len(v) == 2 and all(_is_number(x) for x in v):
        if v[0] <= v[1]:
            return (float(v[0]), float(v[1]))
    raise ValueError(f"expected a number or [min, max] with min <= max, got {short_repr(v)}")


def _box(v: Any) -> tuple[float, float, float, float]:
    if isinstance(v, (list, tuple)) and len(v) == 4 and all(_is_number(x) for x in v):
        box = tuple(float(x) for x in v)
        width, height = box[2] - box[0], box[3] - box[1]
        if 0 < width < math.inf and 0 < height < math.inf:
            return box  # type: ignore[return-value]
    raise ValueError(
        "expected [xmin, ymin, xmax, ymax] with xmin < xmax, ymin < ymax (finite width and "
        f"height), got {short_repr(v)}"
    )


def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError(f"expected a finite number, got {v!r}")
    return v


Vec2 = Annotated[tuple[float, float], BeforeValidator(_vec2)]
Range = Annotated[tuple[float, float], BeforeValidator(_range)]
Box = Annotated[tuple[float, float, float, float], BeforeValidator(_box)]
Real = Annotated[float, BeforeValidator(_finite)]


class DeckModel(BaseModel):
    """Base of every deck table: unknown fields are errors; validated values are frozen.

    Strict types: strings and booleans are not numbers, numbers are not booleans or
    strings, and floats are not integers (``count = 10.0`` is refused); integers are
    accepted where floats are expected (``kn = 10000000``)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


def check_sizes(name: str, low: float, high: float, shown: Any) -> None:
    """ValueError unless every size lies in SIZE_RANGE (``low``, ``high``: the extremes)."""
    if low <= 0:
        raise ValueError(f"{name} must be > 0, got {short_repr(shown)}")
    if low < SIZE_RANGE[0] or high > SIZE_RANGE[1]:
        raise ValueError(
            f"{name} must be in [{SIZE_RANGE[0]:g}, {SIZE_RANGE[1]:g}] m, got {short_repr(shown)}"
        )
