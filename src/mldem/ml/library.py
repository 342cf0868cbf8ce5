"""NetDEM for many shapes: one support table per template, any pair of them.

A library model (``mldem train --shapes DIR``) holds, for every template of a shape
folder, the tables of ``support_pairs`` (smooth templates: ellipses and Fourier
grains) and of ``wall_table``. A pair of two smooth templates is resolved by the
support-table kernels with one table each (``_support_pair_kernels``: exact status,
the chord construction's features to leading order in the depth; pairs deeper than
the band or near a grain's pockets by exact geometry in the same call). A pair with
a polygon goes to exact geometry (``GeometricResolver``): a polygon's support function
has corners, where the table's features would not be the chord construction's
(models/README.md, "Many shapes"). Walls: convex smooth templates from their wall
tables; polygons and non-convex grains by exact geometry (a resting side or bridge is a
jump of the table's support point, and a kink of h that its linear interpolation
misses by up to ~3e-5 of a size on the gravel grains).
Every pair sent to exact geometry is counted as a fallback.

Why per-shape tables and not per-pair models or one conditioned net: the tables grow
with the number of shapes (not its square), build in about a second each without data
or training, and their status is exact; the measured comparison is in
models/README.md.

Layout of a library directory: ``manifest.json`` (format "mldem-netdem-library",
version 1: name, the pp / pw methods, table sizes and band, and per template its id,
descriptor, hash and which pp and pw method it gets) and ``tables.npz``
(``<hash>/table``, ``<hash>/caps``, ``<hash>/wall`` per template, ``levels``).
"""

from __future__ import annotations

import functools
import json
import time
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, StrictInt, StrictStr, ValidationError

from ..errors import InputError
from ..geometry import GeometricResolver
from ..geometry.protocol import PublicFromIntoMixin
from ..shapes import Shape, load_shape, shape_from_descriptor
from ..shapes.io import NOT_SHAPE_FILES
from . import _block_kernels, _net_kernels, _support_pair_kernels, support_pairs, wall_table
from .inference import block_rows, support_pair_args

FORMAT = "mldem-netdem-library"
FORMAT_VERSION = 1


def folder_shapes(folder: str | Path, glob: str = "*.json") -> list[tuple[str, Shape]]:
    """(file stem, shape) of every shape file matching ``glob`` in ``folder`` (sorted by
    name; ``mldem.load_shape``), each distinct template once, less ``NOT_SHAPE_FILES``;
    InputError naming the folder or the file."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"--shapes {str(folder)!r} is not a folder")
    files = sorted(p for p in folder.glob(glob) if p.is_file() and p.name not in NOT_SHAPE_FILES)
    if not files:
        raise InputError(f"--shapes {str(folder)!r} has no shape files matching {glob!r}")
    found: list[tuple[str, Shape]] = []
    for f in files:
        shape = load_shape(f)
        if all(shape != s for _, s in found):
            found.append((f.stem, shape))
    return found


class _Entry(BaseModel):
    model_config = ConfigDict(extra="allow")
    id: StrictStr
    shape: dict
    shape_hash: StrictStr
    pp: Literal["support_table", "exact"]
    pw: Literal["support_table", "exact"]


class _Manifest(BaseModel):
    model_config = ConfigDict(extra="allow")
    format: Literal["mldem-netdem-library"]
    format_version: Literal[1]
    name: StrictStr
    table_size: Annotated[StrictInt, Field(ge=64, le=1 << 16)]
    wall_table_size: Annotated[StrictInt, Field(ge=64, le=1 << 18)]
    band: Annotated[float, Field(gt=0.0, le=1.0)]
    shapes: Annotated[list[_Entry], Field(min_length=1, max_length=100_000)]


def build_library(
    shapes: list[tuple[str, Shape]],
    out: str | Path,
    name: str,
    command: str,
    table_size: int = support_pairs.TABLE_SIZE,
    band: float = support_pairs.BAND,
    progress=None,
) -> Path:
    """Write a library model of ``shapes`` [(id, shape)] to ``out``; ``progress(i, n)``
    after each template. The manifest records the command, the build time and each
    template's table errors."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    arrays: dict[str, np.ndarray] = {"levels": support_pairs.cap_levels(band)}
    entries = []
    for i, (ident, shape) in enumerate(shapes):
        key = shape.shape_hash()
        entry = {"id": ident, "shape": shape.descriptor(), "shape_hash": key}
        entry["pp"] = "support_table" if support_pairs.takes(shape) else "exact"
        entry["pw"] = "support_table" if support_pairs.takes(shape) and shape.is_convex else "exact"
        if entry["pp"] == "support_table":
            tables = support_pairs.pair_tables(shape, table_size, band)
            arrays[f"{key}/table"], arrays[f"{key}/caps"] = tables.table, tables.caps
            entry["pp_table"] = support_pairs.table_error(shape, tables)
        if entry["pw"] == "support_table":
            arrays[f"{key}/wall"] = wall_table.support_table(shape)
        entries.append(entry)
        if progress is not None:
            progress(i + 1, len(shapes))
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "name": name,
        "table_size": int(table_size),
        "wall_table_size": wall_table.TABLE_SIZE,
        "band": float(band),
        "training": {"command": command, "seconds": round(time.perf_counter() - t0, 2)},
        "shapes": entries,
    }
    np.savez_compressed(out / "tables.npz", **arrays)
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return out


def is_library(path: str | Path) -> bool:
    """Whether ``path`` is a folder holding a library model's manifest."""
    manifest = Path(path) / "manifest.json"
    if not manifest.is_file():
        return False
    try:
        return json.loads(manifest.read_text()).get("format") == FORMAT
    except (OSError, ValueError, AttributeError):
        return False


@dataclass(frozen=True)
class _Template:
    shape: Shape  # as rebuilt from the manifest, or the caller's (``LibraryModel.template``)
    tables: support_pairs.PairTables | None  # None: pairs by exact geometry
    wall: np.ndarray | None  # None: walls by exact geometry


class LibraryModel:
    """A library directory, read and checked: its templates by shape hash."""

    def __init__(self, path: str | Path):
        path = Path(path)
        self.path = path
        try:
            raw = json.loads((path / "manifest.json").read_text())
            self.manifest = _Manifest.model_validate(raw)
            arrays = dict(np.load(path / "tables.npz", allow_pickle=False))
        except (
            OSError,
            ValueError,
            ValidationError,
            KeyError,
            zipfile.BadZipFile,
            zlib.error,
        ) as exc:
            why = " ".join(str(exc).split())
            raise InputError(f"library model at {str(path)!r} is unreadable: {why}") from None
        m = self.manifest
        levels = arrays.get("levels")
        if levels is None or not np.array_equal(levels, support_pairs.cap_levels(m.band)):
            raise InputError(
                f"library model {str(path)!r}: tables.npz's cap levels are not those of the "
                f"manifest's band {m.band}"
            )
        self.templates: dict[str, _Template] = {}
        for entry in m.shapes:
            # (a polygon rebuilt from its rounded descriptor is rescaled, so its hash moves
            # in the last digits: templates are found by the hash they were built with)
            shape = shape_from_descriptor(entry.shape)
            key = entry.shape_hash
            tables = wall = None
            try:
                if entry.pp == "support_table":
                    tables = support_pairs.PairTables(
                        arrays[f"{key}/table"], arrays[f"{key}/caps"], levels
                    )
                    self._check(entry.id, tables)
                if entry.pw == "support_table":
                    wall = arrays[f"{key}/wall"]
                    if wall.shape != (3, m.wall_table_size + 1):
                        raise InputError(
                            f"library model {str(path)!r}: the wall table of shape "
                            f"{entry.id!r} does not have the manifest's wall_table_size"
                        )
            except KeyError as exc:
                raise InputError(
                    f"library model {str(path)!r}: tables.npz lacks {exc} of shape {entry.id!r}"
                ) from None
            self.templates[key] = _Template(shape, tables, wall)

    def _check(self, ident: str, t: support_pairs.PairTables) -> None:
        n = self.manifest.table_size
        ok = (
            t.table.shape == (n + 1, 2)
            and t.caps.ndim == 3
            and t.caps.shape[0] == n
            and t.caps.shape[1] in (0, len(t.levels))
            and t.caps.shape[2] == 4
        )
        if not ok:
            raise InputError(
                f"library model {str(self.path)!r}: the tables of shape {ident!r} do not have "
                f"the manifest's table_size {n}"
            )

    @property
    def name(self) -> str:
        return self.manifest.name

    def template(self, shape: Shape) -> _Template:
        """The library's template of ``shape`` (with ``shape`` itself for exact geometry);
        InputError when it has none."""
        t = self.templates.get(shape.shape_hash())
        if t is None:
            raise InputError(
                f"library model {self.name!r} has no template {shape!r} (it holds "
                f"{len(self.templates)} shapes; build one with mldem train --shapes DIR)"
            )
        return _Template(shape, t.tables, t.wall)


class LibraryResolver:
    """The engine's resolver for a library model: ``for_pair`` hands out one
    ``LibraryPair`` per pair of the library's templates (module docstring)."""

    exact_ellipse_kernel = False  #: the engine calls the tables, never its own kernels

    def __init__(self, model: LibraryModel):
        self.model = model
        self.evaluated_count = 0
        self.fallback_count = 0
        self._pairs: dict[tuple[str, str], LibraryPair] = {}
        first = next(iter(model.templates.values()))
        self._first = LibraryPair(self, first, first)

    @classmethod
    def load(cls, path: str | Path) -> LibraryResolver:
        return cls(LibraryModel(path))

    def __repr__(self) -> str:
        return f"LibraryResolver({self.model.name!r}, {len(self.model.templates)} shapes)"

    def for_pair(self, shape1: Shape, shape2: Shape) -> LibraryPair:
        key = (shape1.shape_hash(), shape2.shape_hash())
        if key not in self._pairs:
            t1, t2 = self.model.template(shape1), self.model.template(shape2)
            self._pairs[key] = LibraryPair(self, t1, t2)
        return self._pairs[key]

    def counts(self) -> dict[str, int]:
        """Pairs and walls since the last reset: answered from the tables (evaluated) and
        sent to exact geometry (fallbacks)."""
        return {"evaluated": int(self.evaluated_count), "fallbacks": int(self.fallback_count)}

    def reset_counts(self) -> None:
        self.evaluated_count = 0
        self.fallback_count = 0

    def describe(self) -> dict:
        return {
            "type": "net",
            "model": self.model.name,
            "library_shapes": len(self.model.templates),
            "pp_method": "support_table",
        }

    # the protocol's own pair methods: the first template's pairs
    def particle_particle(self, size1, pose1, size2, pose2):
        return self._first.particle_particle(size1, pose1, size2, pose2)

    def particle_wall(self, size, pose, alpha, d_o):
        return self._first.particle_wall(size, pose, alpha, d_o)

    def particle_particle_into(self, size1, pose1, size2, pose2, out: np.ndarray) -> None:
        self._first.particle_particle_into(size1, pose1, size2, pose2, out)

    def particle_wall_into(self, size, pose, wall, out: np.ndarray) -> None:
        self._first.particle_wall_into(size, pose, wall, out)


class LibraryPair(PublicFromIntoMixin):
    """Contacts of particles of two library templates (a ``geometry.protocol.PairResolver``);
    counts go to the resolver."""

    def __init__(self, owner: LibraryResolver, t1: _Template, t2: _Template):
        self.owner = owner
        self.t1, self.t2 = t1, t2
        self._geo = GeometricResolver((t1.shape, t2.shape))

    @functools.cached_property
    def _kernel_args(self) -> tuple | None:
        """The support-table kernels' arguments, None when a template has no tables."""
        if self.t1.tables is None or self.t2.tables is None:
            return None
        band = self.owner.model.manifest.band
        t1, t2 = self.t1, self.t2
        return support_pair_args(t1.shape, t1.tables, t2.shape, t2.tables, band, self._geo)

    def particle_particle_into(self, size1, pose1, size2, pose2, out: np.ndarray) -> None:
        self._pairs_into(size1, pose1, size2, pose2, out, None, None)

    @property
    def pair_cache_width(self) -> int:
        """Floats of state per candidate pair (``geometry.protocol.CachedPairResolver``):
        the near-node lists of the pairs that go to exact geometry."""
        return self._geo.pair_cache_width

    def particle_particle_cached_into(self, size1, pose1, size2, pose2, out, cache, rows):
        """:meth:`particle_particle_into` with the pairs that go to exact geometry kept in
        their near-node lists cache[rows[i]] (``GeometricResolver``): the same features."""
        self._pairs_into(size1, pose1, size2, pose2, out, cache, rows)

    def _pairs_into(self, size1, pose1, size2, pose2, out, cache, rows) -> None:
        n = len(size1)
        args = self._kernel_args
        if args is None:
            if cache is None:
                self._geo.particle_particle_into(size1, pose1, size2, pose2, out)
            else:
                self._geo.particle_particle_cached_into(
                    size1, pose1, size2, pose2, out, cache, rows
                )
            self.owner.fallback_count += n
            return
        pairs = (size1, pose1, size2, pose2, out)
        coherence = self._geo.cache_args(cache, rows)
        block = block_rows(n)
        if n > block:
            k = _support_pair_kernels.pp_support_blocks(block, *args, *pairs, *coherence)
        else:
            k = _support_pair_kernels.pp_support_contacts(*args, *pairs, *coherence)
        self.owner.evaluated_count += n - k
        self.owner.fallback_count += k

    def particle_wall_into(self, size, pose, wall, out: np.ndarray) -> None:
        table = self.t1.wall
        if table is None:
            self._geo.particle_wall_into(size, pose, wall, out)
            self.owner.fallback_count += len(size)
            return
        rows = block_rows(len(size))
        if len(size) > rows:
            _block_kernels.pw_table_blocks(rows, size, pose, wall, table, out)
        else:
            _net_kernels.pw_table_contacts(size, pose, wall, table, out)
        self.owner.evaluated_count += len(size)
