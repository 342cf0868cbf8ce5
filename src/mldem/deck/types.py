"""Value types of deck fields (pydantic): numbers that are finite, 2-vectors, ranges, boxes."""

from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict

# -- value types -------------------------------------------------------------------------------


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _vec2(v: Any) -> tuple[float, float]:
    if isinstance(v, (list, tuple)) and len(v) == 2 and all(_is_number(x) for x in v):
        return (float(v[0]), float(v[1]))
    raise ValueError(f"expected 2 numbers, got {v!r}")


def _range(v: Any) -> tuple[float, float]:
    """One number (a fixed value) or [min, max] with min <= max."""
    if _is_number(v):
        return (float(v), float(v))
    if isinstance(v, (list, tuple)) and len(v) == 2 and all(_is_number(x) for x in v):
        if v[0] <= v[1]:
            return (float(v[0]), float(v[1]))
    raise ValueError(f"expected a number or [min, max] with min <= max, got {v!r}")


def _box(v: Any) -> tuple[float, float, float, float]:
    if isinstance(v, (list, tuple)) and len(v) == 4 and all(_is_number(x) for x in v):
        if v[0] < v[2] and v[1] < v[3]:
            return tuple(float(x) for x in v)  # type: ignore[return-value]
    raise ValueError(f"expected [xmin, ymin, xmax, ymax] with xmin < xmax, ymin < ymax, got {v!r}")


def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError(f"expected a finite number, got {v!r}")
    return v


Vec2 = Annotated[tuple[float, float], BeforeValidator(_vec2)]
Range = Annotated[tuple[float, float], BeforeValidator(_range)]
Box = Annotated[tuple[float, float, float, float], BeforeValidator(_box)]
Real = Annotated[float, BeforeValidator(_finite)]


class DeckModel(BaseModel):
    """Base of every deck table: unknown fields are errors; validated values are frozen."""

    model_config = ConfigDict(extra="forbid", frozen=True)
