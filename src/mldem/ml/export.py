"""Portable NetDEM model directories: ``weights.npz`` + ``manifest.json``, no pickles, no torch.

Layout of ``manifest.json`` (format "mldem-netdem-model", version 1): the
shape descriptor and hash, the symmetry order of the rotation encoding, the
input/output feature order, per kind ("pp", "pw") the input mapminmax scaler
and the nets (name, layer widths, output type, columns of the feature vector
it predicts, output scaler), the trained input ranges, training summary,
metrics (filled by ``mldem evaluate``) and the mldem version. ``weights.npz``
holds ``<kind>/<net>/W<i>`` (out, in) and ``<kind>/<net>/b<i>`` (out,) float64.
A pw section with ``"method": "support_table"`` has no scaler and no nets, only
its ``table_size``: its contacts come from ``wall_table``. A pp section with
``"method": "support_table"`` likewise, with its ``table_size`` and ``band``: its
contacts come from ``support_pairs`` (and ``ranges.pp`` may be absent). A pp section with
``"method": "tangency_table"`` has its ``table_size``, ``band`` and ``file``
(``tangency.npz`` beside the manifest, ``tangency_table``). A pp section of the
centre-line inputs with ``"hull_rule": true`` also applies ``hull_rule``.
"""

from __future__ import annotations

import functools
import json
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..shapes import Shape, shape_from_descriptor
from . import features, support_pairs, tangency_table, wall_table
from .hull_rule import HullRule
from .manifest import MAX_TABLE, MIN_TABLE, TABLE_METHODS, Manifest, check_manifest

PP_METHODS = ("nets", *TABLE_METHODS)

FORMAT = "mldem-netdem-model"
FORMAT_VERSION = 1
KINDS = ("pp", "pw")


def _version() -> str:
    from .._version import __version__

    return __version__


def save_model(
    out: str | Path,
    shape: Shape,
    symmetry: int,
    nets: dict,
    ranges: dict,
    training: dict,
    name: str,
    metrics: dict | None = None,
    pp_inputs: tuple[str, ...] = features.PP_INPUTS,
    pw_method: str = "nets",
    use_hull_rule: bool = False,
    pp_method: str = "nets",
    tangency: tangency_table.TangencyTable | None = None,
) -> Path:
    """Write a model directory. ``nets`` maps "<kind>/<net>" to dicts with spec, layers,
    columns, output_scaler, and "<kind>/input_scaler" to a scaler dict; ``pp_inputs`` is
    features.PP_INPUTS or PP_INPUTS_CENTRE_LINE; ``pw_method`` "support_table" writes a
    pw section without nets, ``use_hull_rule`` the pp "hull_rule" flag, ``pp_method``
    "support_table" a pp section without nets (module docstring), "tangency_table" with
    the table ``tangency`` written beside the manifest (``tangency_table.FILE``)."""
    if (pp_method == "tangency_table") != (tangency is not None):
        raise ValueError("pp_method 'tangency_table' and a tangency table go together")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "name": name,
        "mldem_version": _version(),
        "shape": shape.descriptor(),
        "shape_hash": shape.shape_hash(),
        "symmetry_order": int(symmetry),
        "frame": "object (smaller) particle at origin, zero rotation, unit size",
        "ranges": ranges,
        "training": training,
        "metrics": metrics or {},
    }
    for kind in KINDS:
        entry = {
            "inputs": list(pp_inputs if kind == "pp" else features.PW_INPUTS),
            "outputs": list(features.PP_OUTPUTS if kind == "pp" else features.PW_OUTPUTS),
            "nets": [],
        }
        if kind == "pw" and pw_method == "support_table":
            manifest[kind] = {**entry, "method": pw_method, "table_size": wall_table.TABLE_SIZE}
            continue
        if kind == "pp" and pp_method == "support_table":
            entry["inputs"] = []
            size, band = support_pairs.TABLE_SIZE, support_pairs.BAND
            manifest[kind] = {**entry, "method": pp_method, "table_size": size, "band": band}
            continue
        if kind == "pp" and pp_method == "tangency_table":
            entry["inputs"] = []
            manifest[kind] = {
                **entry, "method": pp_method, "table_size": tangency.size, "band": tangency.band,
                "file": tangency_table.FILE,
            }  # fmt: skip
            continue
        entry["input_scaler"] = nets[f"{kind}/input_scaler"]
        if kind == "pp" and use_hull_rule:
            entry["hull_rule"] = True
        for key, net in nets.items():
            if not key.startswith(kind + "/") or key.endswith("input_scaler"):
                continue
            net_name = key.split("/", 1)[1]
            spec = net["spec"]
            for i, (W, b) in enumerate(net["layers"]):
                arrays[f"{key}/W{i}"] = np.asarray(W, dtype=np.float64)
                arrays[f"{key}/b{i}"] = np.asarray(b, dtype=np.float64)
            entry["nets"].append(
                {
                    "name": net_name,
                    "widths": list(spec.widths),
                    "output": spec.output,
                    "columns": net["columns"],
                    "output_scaler": net["output_scaler"],
                }
            )
        manifest[kind] = entry
    np.savez(out / "weights.npz", **arrays)
    if tangency is not None:
        tangency_table.save(out / tangency_table.FILE, tangency)
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2))
    return out


def save_support_model(out: str | Path, shape: Shape, name: str, training: dict) -> Path:
    """Write a model without nets: pp and pw from the template's support function
    (``support_pairs``, ``wall_table``); its metrics are the pair table's
    interpolation error (``support_pairs.table_error``)."""
    tables = support_pairs.pair_tables(shape)
    metrics = {"pp_table": support_pairs.table_error(shape, tables)}
    return save_model(
        out, shape, features.symmetry_order(shape), {}, {}, training, name, metrics,
        pw_method="support_table", pp_method="support_table",
    )  # fmt: skip


def save_tangency_model(
    out: str | Path, shape: Shape, name: str, training: dict, table: tangency_table.TangencyTable
) -> Path:
    """Write a model without nets whose pairs come from the tangency table ``table``
    (``tangency_table``) and whose walls come from the support table (``wall_table``);
    its metrics are the table's size, band and certified fraction of cells."""
    metrics = {
        "pp_tangency": {
            "table_size": table.size, "band": table.band,
            "tolerance": tangency_table.TOLERANCE, "safe_fraction": table.safe_fraction,
        }
    }  # fmt: skip
    return save_model(
        out, shape, features.symmetry_order(shape), {}, {}, training, name, metrics,
        pw_method="support_table", pp_method="tangency_table", tangency=table,
    )  # fmt: skip


@dataclass
class LoadedNet:
    """One net: layers [(W, b)], output type, feature columns and output scaler."""

    name: str
    layers: list[tuple[np.ndarray, np.ndarray]]
    output: str
    columns: list[int] | None
    output_scaler: features.MinMaxScaler | None


@dataclass
class LoadedModel:
    """A model directory read back: manifest dict, shape, and per kind the scaler and nets."""

    path: Path
    manifest: dict
    shape: Shape
    input_scalers: dict[str, features.MinMaxScaler]
    nets: dict[str, list[LoadedNet]]

    @functools.cached_property
    def centre_line_tables(self) -> np.ndarray | None:
        """features.centre_line_tables of the shape when the pp nets take the gap inputs."""
        if features.RADIAL_GAP not in self.manifest["pp"]["inputs"]:
            return None
        return features.centre_line_tables(self.shape)

    @functools.cached_property
    def support_table(self) -> np.ndarray | None:
        """wall_table.support_table of the shape when the walls or the hull rule use it."""
        if pw_method(self.manifest) == "support_table":
            return wall_table.support_table(self.shape, int(self.manifest["pw"]["table_size"]))
        if self.manifest["pp"].get("hull_rule"):
            return wall_table.support_table(self.shape)
        return None

    @functools.cached_property
    def pair_tables(self) -> support_pairs.PairTables | None:
        """support_pairs.pair_tables of the shape when the pp method is "support_table"."""
        if pp_method(self.manifest) != "support_table":
            return None
        pp = self.manifest["pp"]
        return support_pairs.pair_tables(self.shape, int(pp["table_size"]), float(pp["band"]))

    @functools.cached_property
    def tangency_table(self) -> tangency_table.TangencyTable | None:
        """The model's tangency table (``tangency_table.load``) when the pp method is
        "tangency_table"; InputError when its file is missing, corrupt or of another size."""
        if pp_method(self.manifest) != "tangency_table":
            return None
        table = tangency_table.load(self.path / tangency_table.FILE)
        if table.size != int(self.manifest["pp"]["table_size"]):
            _fail(self.path, f"{tangency_table.FILE} is not of the manifest's table_size")
        return table

    @functools.cached_property
    def hull_rule(self) -> HullRule | None:
        """The pp hull rule when the manifest asks for it, else None."""
        if not self.manifest["pp"].get("hull_rule"):
            return None
        k = int(self.manifest["symmetry_order"])
        return HullRule.for_shape(self.shape, k, self.support_table, self.centre_line_tables)


def pp_method(manifest: dict) -> str:
    """How a model resolves pp contacts: "nets", "support_table" (support_pairs) or
    "tangency_table" (tangency_table)."""
    return manifest["pp"].get("method", "nets")


def pw_method(manifest: dict) -> str:
    """How a model resolves pw contacts: "nets" or "support_table" (wall_table)."""
    return manifest["pw"].get("method", "nets")


def _fail(path: Path, why: str):
    why = " ".join(str(why).split())  # one line
    raise InputError(f"model at {str(path)!r} is corrupt or incompatible: {why}")


def load_model(path: str | Path) -> LoadedModel:
    """Read and check a model directory; InputError says what is wrong with it.

    The manifest is validated (``manifest.check_manifest``) before anything is
    allocated from it; weights are read member by member, their shapes checked
    against the manifest's widths from the array headers before their data."""
    path = Path(path)
    if not (path / "manifest.json").is_file() or not (path / "weights.npz").is_file():
        _fail(path, "it needs manifest.json and weights.npz")
    try:
        manifest = json.loads((path / "manifest.json").read_text())
    except (OSError, ValueError, RecursionError) as exc:
        _fail(path, f"manifest.json is not valid JSON ({exc})")
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        _fail(path, f"manifest format must be {FORMAT!r}")
    if manifest.get("format_version") != FORMAT_VERSION:
        _fail(
            path, f"format_version must be {FORMAT_VERSION}, got {manifest.get('format_version')!r}"
        )
    for kind in KINDS:
        if kind == "pw" and isinstance(manifest.get("pw"), dict) and "method" in manifest["pw"]:
            _check_pw_method(path, manifest["pw"])
        if kind == "pp" and isinstance(manifest.get("pp"), dict) and "method" in manifest["pp"]:
            _check_pp_method(path, manifest["pp"])
    prefix = f"model at {str(path)!r} is corrupt or incompatible: manifest.json "
    schema = check_manifest(manifest, prefix)
    try:
        shape = shape_from_descriptor(manifest["shape"])
    except (KeyError, TypeError, ValueError, AttributeError, InputError) as exc:
        _fail(path, f"shape descriptor unreadable ({exc})")
    if shape.shape_hash() != manifest.get("shape_hash"):
        _fail(path, "shape_hash does not match the shape descriptor")
    arrays = _read_weights(path, schema)
    scalers, nets = {}, {}
    for kind in KINDS:
        entry, spec = manifest[kind], getattr(schema, kind)
        if spec.method in TABLE_METHODS:
            nets[kind] = []
            continue
        scalers[kind] = features.MinMaxScaler.from_dict(entry["input_scaler"])
        known = (
            [list(features.PP_INPUTS), list(features.PP_INPUTS_CENTRE_LINE)]
            if kind == "pp"
            else [list(features.PW_INPUTS)]
        )
        if entry["inputs"] not in known:
            _fail(path, f"{kind} inputs {entry['inputs']} are none of this version's {known}")
        outputs = list(features.PP_OUTPUTS if kind == "pp" else features.PW_OUTPUTS)
        if entry["outputs"] != outputs:
            _fail(path, f"{kind} outputs {entry['outputs']} must be {outputs}")
        if spec.hull_rule and entry["inputs"] != list(features.PP_INPUTS_CENTRE_LINE):
            _fail(path, "the pp hull rule needs the centre-line inputs")
        if len(scalers[kind].lo) != len(entry["inputs"]):
            _fail(path, f"{kind} input scaler does not have {len(entry['inputs'])} columns")
        nets[kind] = [_load_net(path, kind, net, arrays) for net in entry["nets"]]
        for net in nets[kind]:
            if net.layers[0][0].shape[1] != len(entry["inputs"]):
                _fail(path, f"{kind}/{net.name} does not take the {kind} inputs")
        names = [n.name for n in nets[kind]]
        if "status" not in names or len(names) < 2:
            _fail(path, f"{kind} needs a status classifier and regressors, has {names}")
        depths = {n.name: len(n.layers) for n in nets[kind] if n.name != "status"}
        if len(set(depths.values())) != 1:
            _fail(path, f"{kind} regressors must all have one depth, have {depths} layers")
    if pp_method(manifest) == "support_table":
        try:
            support_pairs.check_template(shape)
        except InputError as exc:
            _fail(path, str(exc))
    if pp_method(manifest) == "tangency_table":
        if not tangency_table.takes(shape):
            _fail(path, f"the tangency-table pp method needs a Fourier grain, not {shape!r}")
        if not (path / tangency_table.FILE).is_file():
            _fail(path, f"its pp method needs {tangency_table.FILE}")
    return LoadedModel(path, manifest, shape, scalers, nets)


def _check_pp_method(path: Path, entry: dict) -> None:
    if entry["method"] not in PP_METHODS:
        _fail(path, f"pp method {entry['method']!r} is none of {PP_METHODS}")
    size = entry.get("table_size")
    ok = type(size) is int and MIN_TABLE <= size <= MAX_TABLE and not size & (size - 1)
    if entry["method"] in TABLE_METHODS and not ok:
        _fail(
            path,
            f"pp {entry['method']} table_size must be a power of two in "
            f"[{MIN_TABLE}, {MAX_TABLE}], got {size!r}",
        )


def _check_pw_method(path: Path, entry: dict) -> None:
    if entry["method"] not in wall_table.PW_METHODS:
        _fail(path, f"pw method {entry['method']!r} is none of {wall_table.PW_METHODS}")
    size = entry.get("table_size")
    ok = type(size) is int and MIN_TABLE <= size <= MAX_TABLE
    if entry["method"] == "support_table" and not ok:
        _fail(
            path,
            f"pw support table_size must be an integer in [{MIN_TABLE}, {MAX_TABLE}], got {size!r}",
        )


def _read_weights(path: Path, schema: Manifest) -> dict[str, np.ndarray]:
    """The arrays of weights.npz the manifest's nets name, each checked against its
    widths from the array header before its data is read."""
    wanted = {}
    for kind in KINDS:
        for net in getattr(schema, kind).nets:
            w = net.widths
            for i in range(len(w) - 1):
                wanted[f"{kind}/{net.name}/W{i}"] = (w[i + 1], w[i])
                wanted[f"{kind}/{net.name}/b{i}"] = (w[i + 1],)
    arrays = {}
    try:
        with zipfile.ZipFile(path / "weights.npz") as archive:
            members = set(archive.namelist())
            for key, expected in wanted.items():
                if key + ".npy" not in members:
                    layer = key.rsplit("/", 1)
                    _fail(path, f"weights for {layer[0]} layer {layer[1][1:]} missing")
                with archive.open(key + ".npy") as fp:
                    arrays[key] = _read_array(path, fp, key, expected)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        if isinstance(exc, InputError):
            raise
        _fail(path, f"weights.npz unreadable ({type(exc).__name__}: {exc})")
    return arrays


def _read_array(path: Path, fp, key: str, expected: tuple) -> np.ndarray:
    """One .npy member: float, of shape ``expected`` (from its header), finite."""
    version = np.lib.format.read_magic(fp)
    read_header = {
        (1, 0): np.lib.format.read_array_header_1_0,
        (2, 0): np.lib.format.read_array_header_2_0,
    }.get(version)
    if read_header is None:
        _fail(path, f"weights.npz member {key} has .npy version {version}")
    shape, fortran, dtype = read_header(fp)
    if dtype.kind != "f" or dtype.itemsize not in (4, 8):
        _fail(path, f"weights {key} are {dtype}, not float64")
    if tuple(shape) != expected:
        _fail(path, f"{key} has shape {tuple(shape)}, manifest says {expected}")
    size = int(np.prod(expected)) * dtype.itemsize
    data = fp.read(size)
    if len(data) != size:
        _fail(path, f"weights {key} are truncated ({len(data)} of {size} bytes)")
    order = "F" if fortran else "C"
    array = np.frombuffer(data, dtype=dtype).reshape(expected, order=order).astype(np.float64)
    if not np.all(np.isfinite(array)):
        _fail(path, f"{key} holds NaN or infinity")
    if np.any(np.abs(array) > _FLOAT32_MAX):
        _fail(path, f"{key} holds values beyond float32 (|w| > {_FLOAT32_MAX:.3g})")
    return array


_FLOAT32_MAX = float(np.finfo(np.float32).max)


def _load_net(path: Path, kind: str, spec: dict, arrays: dict) -> LoadedNet:
    key = f"{kind}/{spec['name']}"
    layers = [
        (arrays[f"{key}/W{i}"], arrays[f"{key}/b{i}"]) for i in range(len(spec["widths"]) - 1)
    ]
    scaler = spec.get("output_scaler")
    return LoadedNet(
        spec["name"],
        layers,
        spec["output"],
        spec.get("columns"),
        features.MinMaxScaler.from_dict(scaler) if scaler else None,
    )


def update_metrics(path: str | Path, metrics: dict) -> None:
    """Store evaluation metrics in an existing model's manifest."""
    path = Path(path)
    manifest = json.loads((path / "manifest.json").read_text())
    manifest["metrics"] = metrics
    (path / "manifest.json").write_text(json.dumps(manifest, indent=2))
