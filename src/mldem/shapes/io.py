"""Shape files: ``load_shape(path)`` and ``save_shape(shape, path)``.

Formats (chosen by the file's suffix):

- ``.json``: our shape file, a shape descriptor (``Shape.descriptor()``: ``family``
  and its fields) with optional metadata (``mldem shapes from-image`` writes one per
  grain: pixel size, centroid, fit error, ...); a JSON object with ``vertices`` or
  ``outline`` and no ``family``, or a bare list of [x, y] pairs, is an outline.
- ``.csv`` / ``.txt``: an outline, one ``x, y`` vertex a line (comma, semicolon,
  tab or space separated; a header line and ``#`` comments are skipped).
- ``.npy``: an (n, 2) outline; ``.npz``: the same under ``vertices`` or
  ``outline`` (or its only array).
- ``.svg``: the one closed outline of the file's ``<path>``, ``<polygon>``,
  ``<rect>`` elements (``transform`` attributes applied; curves flattened to
  :data:`SVG_CURVE_POINTS` points a segment; the image's y axis points down, so
  y is negated to keep the outline's handedness).

An outline becomes a :class:`Polygon` with exactly those vertices (consecutive
repeats and a closing repeat of the first vertex dropped); every template is
rescaled to unit equivalent diameter. Every problem (missing file, bad format,
non-simple outline) is an InputError naming the file.

The SVG path parser is ours (about 100 lines): the project takes no SVG
dependency for one reader, and only the commands M L H V C S Q T Z are needed
for an outline (arcs are refused with a message).
"""

from __future__ import annotations

import json
import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .base import Shape
from .descriptor import shape_from_descriptor
from .polygon import Polygon

#: format name and version written into every shape file by :func:`save_shape`
SHAPE_FORMAT = "mldem-shape"
SHAPE_FORMAT_VERSION = 1
#: points per Bezier segment when an SVG curve is flattened
SVG_CURVE_POINTS = 16
#: file suffixes load_shape reads
SUFFIXES = (".json", ".csv", ".txt", ".npy", ".npz", ".svg")
#: files of a shape folder that are not shapes: ``mldem shapes from-image``'s record
NOT_SHAPE_FILES = ("summary.json",)


def shape_record(shape: Shape, **meta: Any) -> dict[str, Any]:
    """The JSON object of a shape file: format tags, the descriptor, then ``meta``."""
    rec: dict[str, Any] = {"format": SHAPE_FORMAT, "format_version": SHAPE_FORMAT_VERSION}
    rec.update(shape.descriptor())
    for key, value in meta.items():
        if key in rec:
            raise ValueError(f"shape file metadata {key!r} would replace a descriptor field")
        rec[key] = value
    return rec


def save_shape(shape: Shape, path: str | Path, **meta: Any) -> Path:
    """Write ``shape`` (and JSON-able ``meta``) to the JSON shape file ``path``."""
    path = Path(path)
    path.write_text(json.dumps(shape_record(shape, **meta), indent=1) + "\n")
    return path


def load_shape(path: str | Path) -> Shape:
    """The shape of a JSON, CSV, NumPy or SVG file (module docstring); InputError naming
    the file when it is missing, unreadable, or its outline is not a simple polygon."""
    path = Path(path)
    where = f"shape file {str(path)!r}"
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(f"{where}: unknown suffix {path.suffix!r}; expected one of {SUFFIXES}")
    if not path.is_file():
        raise InputError(f"{where} does not exist (or is not a file)")
    try:
        if suffix == ".json":
            return _from_json(path)
        if suffix in (".csv", ".txt"):
            return _polygon(_read_csv(path))
        if suffix in (".npy", ".npz"):
            return _polygon(_read_numpy(path))
        return _polygon(read_svg_outline(path))
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    except OSError as exc:
        raise InputError(f"{where} cannot be read: {exc.strerror or exc}") from None


def _polygon(points: np.ndarray) -> Polygon:
    return Polygon(clean_outline(points))


def clean_outline(points) -> np.ndarray:
    """(n, 2) floats without consecutive repeats or a closing repeat; InputError if the
    outline is not (n >= 3, 2) finite numbers."""
    try:
        v = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError("outline must be (n, 2) numbers") from None
    if v.ndim != 2 or v.shape[1] != 2:
        raise InputError(f"outline must have shape (n, 2), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InputError("outline holds a non-finite coordinate")
    if len(v):
        keep = np.ones(len(v), dtype=bool)
        keep[1:] = np.any(v[1:] != v[:-1], axis=1)
        v = v[keep]
    if len(v) > 1 and np.all(v[0] == v[-1]):
        v = v[:-1]
    if len(v) < 3:
        raise InputError(f"outline has {len(v)} distinct vertices; a shape needs at least 3")
    return v


def _from_json(path: Path) -> Shape:
    try:
        data = json.loads(path.read_text())
    except (ValueError, RecursionError) as exc:
        raise InputError(f"not JSON ({' '.join(str(exc).split())})") from None
    if isinstance(data, list):
        return _polygon(data)
    if not isinstance(data, dict):
        raise InputError(f"expected a JSON object or list, got {type(data).__name__}")
    if "family" in data:
        try:
            return shape_from_descriptor(data)
        except InputError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"bad shape descriptor ({type(exc).__name__}: {exc})") from None
    for key in ("vertices", "outline"):
        if key in data:
            return _polygon(data[key])
    raise InputError("a JSON shape file needs 'family' (a descriptor) or 'vertices' / 'outline'")


def _read_csv(path: Path) -> np.ndarray:
    rows = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        parts = [p for p in re.split(r"[,;\s]+", text) if p]
        try:
            values = [float(p) for p in parts]
        except ValueError:
            if not rows:  # a header line
                continue
            raise InputError(f"line {n}: expected two numbers, got {line.strip()!r}") from None
        if len(values) != 2:
            raise InputError(f"line {n}: expected two numbers (x, y), got {len(values)}")
        rows.append(values)
    return np.array(rows, dtype=float).reshape(-1, 2)


def _read_numpy(path: Path) -> np.ndarray:
    try:
        data = np.load(path, allow_pickle=False)
    except ValueError as exc:
        raise InputError(f"not a NumPy file without pickles ({exc})") from None
    if isinstance(data, np.lib.npyio.NpzFile):
        with data:
            for key in ("vertices", "outline"):
                if key in data.files:
                    return np.asarray(data[key])
            if len(data.files) == 1:
                return np.asarray(data[data.files[0]])
            raise InputError(f"npz holds {data.files}; expected 'vertices' or 'outline'")
    return np.asarray(data)


# -- SVG ------------------------------------------------------------------------------------------

_TOKEN = re.compile(r"[MmLlHhVvCcSsQqTtZzAa]|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_ARGS = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "Z": 0}


def _bezier(points: np.ndarray, n: int) -> np.ndarray:
    """n points of the Bezier curve with control ``points`` (k, 2), t in (0, 1]."""
    t = np.linspace(0.0, 1.0, n + 1)[1:, None]
    k = len(points) - 1
    out = np.zeros((n, 2))
    for i, p in enumerate(points):
        out += math.comb(k, i) * (1 - t) ** (k - i) * t**i * p
    return out


def parse_svg_path(d: str) -> list[tuple[np.ndarray, bool]]:
    """Subpaths of an SVG path ``d`` as (points (n, 2), closed) in the path's own
    coordinates, curves flattened; InputError for arcs or malformed data."""
    tokens = _TOKEN.findall(d)
    if "".join(tokens).replace(" ", "") == "" or not d.strip():
        raise InputError("SVG path has no data")
    subpaths: list[tuple[np.ndarray, bool]] = []
    pts: list[np.ndarray] = []
    cur = np.zeros(2)
    start = np.zeros(2)
    last_ctrl: np.ndarray | None = None
    last_cmd = ""
    i, cmd = 0, ""

    def flush(closed: bool) -> None:
        nonlocal pts
        if pts:
            subpaths.append((np.array(pts), closed))
        pts = []

    while i < len(tokens):
        tok = tokens[i]
        if tok.isalpha():
            cmd = tok
            i += 1
            if cmd in "Aa":
                raise InputError("SVG arcs (A commands) are not supported; convert them to curves")
            if cmd in "Zz":
                flush(True)
                cur = start.copy()
                last_cmd, last_ctrl = "Z", None
                continue
        elif not cmd:
            raise InputError(f"SVG path data must start with a command, got {tok!r}")
        up, rel = cmd.upper(), cmd.islower()
        n = _ARGS[up]
        args = tokens[i : i + n]
        if len(args) < n or any(a.isalpha() for a in args):
            raise InputError(f"SVG path command {cmd!r} needs {n} numbers")
        i += n
        a = np.array([float(x) for x in args])
        base = cur if rel else np.zeros(2)
        if up == "M":
            flush(False)
            cur = base + a
            start = cur.copy()
            pts = [cur.copy()]
            cmd = "l" if rel else "L"  # further pairs are line-tos
            last_ctrl = None
        elif up in "LHV":
            if up == "H":
                cur = np.array([a[0] + (cur[0] if rel else 0.0), cur[1]])
            elif up == "V":
                cur = np.array([cur[0], a[0] + (cur[1] if rel else 0.0)])
            else:
                cur = base + a
            pts.append(cur.copy())
            last_ctrl = None
        else:
            if not pts:
                pts = [cur.copy()]
            if up == "C":
                c1, c2, end = base + a[0:2], base + a[2:4], base + a[4:6]
            elif up == "S":
                c1 = 2 * cur - last_ctrl if last_cmd in "CS" and last_ctrl is not None else cur
                c2, end = base + a[0:2], base + a[2:4]
            elif up == "Q":
                c1, end = base + a[0:2], base + a[2:4]
                c2 = None
            else:  # T
                c1 = 2 * cur - last_ctrl if last_cmd in "QT" and last_ctrl is not None else cur
                end, c2 = base + a[0:2], None
            ctrl = [cur, c1, end] if c2 is None else [cur, c1, c2, end]
            pts.extend(_bezier(np.array(ctrl), SVG_CURVE_POINTS))
            last_ctrl = c1 if c2 is None else c2
            cur = end
        last_cmd = up
    flush(False)
    return subpaths


_TRANSFORM = re.compile(r"(matrix|translate|scale|rotate|skewX|skewY)\s*\(([^)]*)\)")


def _transform(text: str | None) -> np.ndarray:
    """The 3x3 affine matrix of an SVG ``transform`` attribute."""
    m = np.eye(3)
    if not text:
        return m
    for name, args in _TRANSFORM.findall(text):
        v = [float(x) for x in re.split(r"[,\s]+", args.strip()) if x]
        t = np.eye(3)
        if name == "matrix" and len(v) == 6:
            t[:2] = [[v[0], v[2], v[4]], [v[1], v[3], v[5]]]
        elif name == "translate" and len(v) in (1, 2):
            t[:2, 2] = [v[0], v[1] if len(v) == 2 else 0.0]
        elif name == "scale" and len(v) in (1, 2):
            t[0, 0], t[1, 1] = v[0], v[1] if len(v) == 2 else v[0]
        elif name == "rotate" and len(v) in (1, 3):
            c, s = math.cos(math.radians(v[0])), math.sin(math.radians(v[0]))
            t[:2, :2] = [[c, -s], [s, c]]
            if len(v) == 3:
                pre, post = np.eye(3), np.eye(3)
                pre[:2, 2], post[:2, 2] = [v[1], v[2]], [-v[1], -v[2]]
                t = pre @ t @ post
        elif name in ("skewX", "skewY") and len(v) == 1:
            t[0 if name == "skewX" else 1, 1 if name == "skewX" else 0] = math.tan(
                math.radians(v[0])
            )
        else:
            raise InputError(f"SVG transform {name}({args}) has the wrong number of values")
        m = m @ t
    return m


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def read_svg_outline(path: str | Path) -> np.ndarray:
    """The one closed outline of an SVG file, (n, 2), y up (SVG's y negated)."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputError(f"not an SVG (XML) file: {exc}") from None
    outlines: list[np.ndarray] = []
    open_paths = 0

    def walk(node, m: np.ndarray) -> None:
        nonlocal open_paths
        m = m @ _transform(node.get("transform"))
        tag = _local(node.tag)
        found: list[tuple[np.ndarray, bool]] = []
        if tag == "path":
            found = parse_svg_path(node.get("d", ""))
        elif tag == "polygon":
            nums = [float(x) for x in re.split(r"[,\s]+", node.get("points", "").strip()) if x]
            found = [(np.array(nums[: len(nums) // 2 * 2]).reshape(-1, 2), True)]
        elif tag == "rect":
            x, y = float(node.get("x", 0)), float(node.get("y", 0))
            w, h = float(node.get("width", 0)), float(node.get("height", 0))
            found = [(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]]), True)]
        for pts, closed in found:
            if not closed:
                open_paths += 1
                continue
            xy = (np.column_stack([pts, np.ones(len(pts))]) @ m.T)[:, :2]
            outlines.append(xy * [1.0, -1.0])
        for child in node:
            walk(child, m)

    walk(root, np.eye(3))
    if len(outlines) != 1:
        extra = f" ({open_paths} open paths ignored: close them with Z)" if open_paths else ""
        raise InputError(
            f"SVG holds {len(outlines)} closed outlines{extra}; a shape file holds exactly one"
        )
    return outlines[0]
