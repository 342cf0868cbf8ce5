"""The schema of a model's ``manifest.json`` (pydantic v2), checked before anything is allocated.

``check_manifest(data, prefix)`` validates the parsed JSON and raises a one-line
InputError: ``prefix`` (naming the file), the field and its value. It checks the
types, that every number is finite, the bounds on everything that sizes an
allocation (layer widths and depth, support table size), the symmetry order,
the scalers, the trained ranges and the nets' output columns. What needs the
weights (their shapes and values) is ``export.load_model``'s.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
    model_validator,
)

from ..errors import InputError

MAX_WIDTH = 1024  # units per layer
MAX_LAYERS = 16  # weight layers per net
MAX_NETS = 16  # nets per kind
MAX_SYMMETRY = 64  # rotation-encoding symmetry order
MIN_TABLE, MAX_TABLE = 64, 1 << 20  # support table directions
#: pp / pw methods without nets: "support_table" (support_pairs, wall_table) and, pp only,
#: "tangency_table" (tangency_table)
TABLE_METHODS = ("support_table", "tangency_table")

Finite = Annotated[float, Field(allow_inf_nan=False)]  # strict: ints pass, not strings
Width = Annotated[StrictInt, Field(ge=1, le=MAX_WIDTH)]
Interval = Annotated[list[Finite], Field(min_length=2, max_length=2)]


class _Open(BaseModel):
    model_config = ConfigDict(extra="allow", strict=True)


class Scaler(_Open):
    """mapminmax bounds per column: finite, ``max >= min``."""

    min: Annotated[list[Finite], Field(min_length=1, max_length=MAX_WIDTH)]
    max: Annotated[list[Finite], Field(min_length=1, max_length=MAX_WIDTH)]

    @model_validator(mode="after")
    def _ordered(self):
        if len(self.min) != len(self.max):
            raise ValueError(f"min has {len(self.min)} columns, max {len(self.max)}")
        if any(hi < lo for lo, hi in zip(self.min, self.max, strict=True)):
            raise ValueError("max must be >= min in every column")
        return self


class Net(_Open):
    """One net: name, layer widths, output type, feature columns and output scaler."""

    name: StrictStr
    widths: Annotated[list[Width], Field(min_length=2, max_length=MAX_LAYERS + 1)]
    output: Literal["softmax", "linear"]
    columns: list[Annotated[StrictInt, Field(ge=0)]] | None = None
    output_scaler: Scaler | None = None

    @model_validator(mode="after")
    def _outputs(self):
        n_out = self.widths[-1]
        if self.name == "status":
            if n_out != 2:
                raise ValueError(f"the status net needs 2 outputs, widths say {n_out}")
            return self
        if self.columns is None or len(self.columns) != n_out:
            raise ValueError(f"a regressor needs {n_out} columns (its last width)")
        if self.output_scaler is None or len(self.output_scaler.min) != n_out:
            raise ValueError(f"a regressor needs an output_scaler of {n_out} columns")
        return self


class Kind(_Open):
    """The pp or pw section."""

    inputs: list[StrictStr]
    outputs: list[StrictStr]
    nets: Annotated[list[Net], Field(max_length=MAX_NETS)]
    input_scaler: Scaler | None = None
    method: StrictStr = "nets"
    table_size: StrictInt | None = None
    band: Annotated[float, Field(gt=0.0, le=1.0)] | None = None  # pp tables only
    hull_rule: StrictBool = False
    normal_sign: Literal["centroid", "chord"] = "centroid"

    @model_validator(mode="after")
    def _nets(self):
        if self.method in TABLE_METHODS:
            return self
        if self.input_scaler is None:
            raise ValueError("input_scaler is missing")
        names = [net.name for net in self.nets]
        if len(set(names)) != len(names):
            raise ValueError(f"net names repeat: {names}")
        n_out = len(self.outputs)
        columns = sorted(c for net in self.nets if net.name != "status" for c in net.columns)
        if columns != list(range(n_out)):
            raise ValueError(
                f"the regressors' columns {columns} must cover the {n_out} outputs once each"
            )
        return self


class PairRanges(_Open):
    rel_size: Interval
    r_lower: Interval
    r_upper: Interval

    @model_validator(mode="after")
    def _ordered(self):
        lo, hi = self.rel_size
        if not 1.0 <= lo <= hi:
            raise ValueError(f"rel_size must be [lo, hi] with 1 <= lo <= hi, got {self.rel_size}")
        return self


class WallRanges(_Open):
    distance: Interval

    @model_validator(mode="after")
    def _ordered(self):
        lo, hi = self.distance
        if not 0.0 <= lo <= hi:
            raise ValueError(f"distance must be [lo, hi] with 0 <= lo <= hi, got {self.distance}")
        return self


class Ranges(_Open):
    pp: PairRanges | None = None
    pw: WallRanges | None = None


class Manifest(_Open):
    """The fields of manifest.json that inference reads (others pass through)."""

    format: StrictStr
    format_version: StrictInt
    name: StrictStr | None = None
    shape: dict
    shape_hash: StrictStr
    symmetry_order: Annotated[StrictInt, Field(ge=1, le=MAX_SYMMETRY)]
    ranges: Ranges
    pp: Kind
    pw: Kind
    training: dict = Field(default_factory=dict)
    metrics: dict = Field(default_factory=dict)

    @model_validator(mode="after")
    def _pw_range(self):
        if self.pw.method not in TABLE_METHODS and self.ranges.pw is None:
            raise ValueError("field ranges.pw is missing (the pw nets need their trained range)")
        if self.pp.method not in TABLE_METHODS and self.ranges.pp is None:
            raise ValueError("field ranges.pp is missing (the pp nets need their trained range)")
        if self.pp.method in TABLE_METHODS and self.pp.band is None:
            raise ValueError("field pp.band is missing (the table's deepest pair)")
        return self


def _where(loc: tuple) -> str:
    return ".".join(str(part) for part in loc)


def _value(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def check_manifest(data, prefix: str) -> Manifest:
    """The validated manifest; InputError "<prefix>field <f> = <value>: <why>" otherwise
    (``prefix`` names the file)."""
    if not isinstance(data, dict):
        raise InputError(f"{prefix}must be a JSON object, got {_value(data)}")
    try:
        return Manifest.model_validate(data)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        loc, why = _where(err["loc"]), err["msg"].removeprefix("Value error, ")
        if err["type"] == "missing":
            raise InputError(f"{prefix}field {loc} is missing") from None
        if err["type"] == "value_error" and not err["loc"]:  # the message names the field
            raise InputError(f"{prefix}{why}") from None
        if err["type"] == "value_error":  # the message names the values
            raise InputError(f"{prefix}field {loc}: {why}") from None
        raise InputError(f"{prefix}field {loc} = {_value(err['input'])}: {why}") from None
