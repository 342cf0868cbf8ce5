"""Write a run's Record to HDF5 (and read it back) and to VTK files for ParaView.

HDF5 layout (units in each dataset's ``units`` attribute; 2D, so forces are
N/m and energies J/m, per metre of thickness)::

    /                 attrs: format, format_version, mldem_version, config (JSON),
                      plus any extra ones given (the CLI stores the deck text as deck)
    /time             [T]            s
    /particles/       position [T,N,2] m, angle [T,N] rad, velocity [T,N,2] m/s,
                      omega [T,N] rad/s, size [N] m, shape_id [N], density [N] kg/m^3
    /shapes           attrs: descriptors (JSON list; index = shape_id)
    /energy/<name>    [T]            J/m
    /contacts/        offsets [T+1]; frame t is rows offsets[t]:offsets[t+1] of
                      pairs [K,2] (wall contacts: second index -1 - wall_index),
                      point [K,2] m, normal [K,2], normal_force [K] N/m, shear_force [K] N/m
    /walls/           offsets [T+1]; segments [S,2,2] m (frame t: rows offsets[t]:offsets[t+1]);
                      force [T,W,2] N/m (absent when the record has no wall_force);
                      removed walls have NaN end points

VTK: one ``.vtu`` per frame and kind (particles, contacts, walls) written by
meshio, indexed by time in ``particles.pvd``, ``contacts.pvd``, ``walls.pvd``.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

import h5py
import meshio
import numpy as np

from ..errors import InputError
from ..jsonenc import to_json_or_repr

FORMAT_NAME = "mldem-record"
FORMAT_VERSION = 1
OUTLINE_POINTS = 64  # boundary points per particle outline in VTK output

PARTICLE_UNITS = {
    "position": "m",
    "angle": "rad",
    "velocity": "m/s",
    "omega": "rad/s",
    "size": "m",
    "shape_id": "1",
    "density": "kg/m^3",
}
CONTACT_UNITS = {
    "pairs": "1",
    "point": "m",
    "normal": "1",
    "normal_force": "N/m",
    "shear_force": "N/m",
}
ENERGY_UNITS = "J/m"


def _dataset(group: h5py.Group, name: str, data, units: str) -> h5py.Dataset:
    """Create a dataset (gzip-compressed when non-empty) with a ``units`` attribute."""
    arr = np.asarray(data)
    kwargs = {"compression": "gzip", "compression_opts": 4, "shuffle": True} if arr.size else {}
    ds = group.create_dataset(name, data=arr, **kwargs)
    ds.attrs["units"] = units
    return ds


def _ragged_offsets(lengths: Iterable[int]) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(np.fromiter(lengths, dtype=np.int64))]).astype(np.int64)


def write_hdf5(record, path: str | Path, attrs: dict[str, str] | None = None) -> Path:
    """Write ``record`` (an engine Record) to the HDF5 file ``path``; returns the path.

    ``attrs``: extra root attributes (strings), e.g. ``{"deck": toml_text}``.
    """
    from .._version import __version__

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n_frames = len(record.time)
    with h5py.File(path, "w") as f:
        f.attrs["format"] = FORMAT_NAME
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["mldem_version"] = __version__
        f.attrs["config"] = json.dumps(record.config or {}, default=to_json_or_repr, sort_keys=True)
        for key, value in (attrs or {}).items():
            if key in f.attrs:
                raise InputError(f"write_hdf5 attrs: {key!r} is a reserved attribute name")
            f.attrs[key] = str(value)
        _dataset(f, "time", np.asarray(record.time, dtype=float), "s")

        particles = f.create_group("particles")
        for name, units in PARTICLE_UNITS.items():
            _dataset(particles, name, getattr(record, name), units)

        shapes = f.create_group("shapes")
        shapes.attrs["descriptors"] = json.dumps([s.descriptor() for s in record.shapes])

        energy = f.create_group("energy")
        for name, values in (record.energy or {}).items():
            _dataset(energy, name, np.asarray(values, dtype=float), ENERGY_UNITS)

        contacts = f.create_group("contacts")
        snaps = list(record.contacts or [])
        if len(snaps) != n_frames:
            raise InputError(f"record.contacts has {len(snaps)} frames, record.time has {n_frames}")
        _dataset(contacts, "offsets", _ragged_offsets(len(s.pairs) for s in snaps), "1")
        widths = {
            "pairs": (2,),
            "point": (2,),
            "normal": (2,),
            "normal_force": (),
            "shear_force": (),
        }
        for name, units in CONTACT_UNITS.items():
            dtype = np.int64 if name == "pairs" else float
            parts = [
                np.asarray(getattr(s, name), dtype=dtype).reshape((-1,) + widths[name])
                for s in snaps
            ]
            data = np.concatenate(parts) if parts else np.zeros((0,) + widths[name], dtype=dtype)
            _dataset(contacts, name, data, units)

        walls = f.create_group("walls")
        segs = [np.asarray(w, dtype=float).reshape(-1, 2, 2) for w in (record.walls or [])]
        _dataset(walls, "offsets", _ragged_offsets(len(s) for s in segs), "1")
        _dataset(walls, "segments", np.concatenate(segs) if segs else np.zeros((0, 2, 2)), "m")
        if record.wall_force is not None:
            _dataset(walls, "force", np.asarray(record.wall_force, dtype=float), "N/m")
    return path


def _read_fields(path: str | Path) -> dict:
    """Read an HDF5 record into a dict of Record constructor arguments."""
    from ..shapes import shape_from_descriptor
    from .record import ContactSnapshot

    path = Path(path)
    if not path.is_file():
        raise InputError(f"record file {str(path)!r} does not exist")
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT_NAME:
            raise InputError(f"{str(path)!r} is not an mldem record (format attribute missing)")
        version = int(f.attrs["format_version"])
        if version > FORMAT_VERSION:
            raise InputError(
                f"{str(path)!r} has record format_version {version}; this mldem reads <= "
                f"{FORMAT_VERSION}"
            )
        fields = {"time": f["time"][()]}
        for name in PARTICLE_UNITS:
            fields[name] = f["particles"][name][()]
        descriptors = json.loads(f["shapes"].attrs["descriptors"])
        fields["shapes"] = [shape_from_descriptor(d) for d in descriptors]
        fields["energy"] = {name: ds[()] for name, ds in f["energy"].items()}
        c = f["contacts"]
        off = c["offsets"][()]
        arrays = {name: c[name][()] for name in CONTACT_UNITS}
        fields["contacts"] = [
            ContactSnapshot(**{name: arr[off[t] : off[t + 1]] for name, arr in arrays.items()})
            for t in range(len(off) - 1)
        ]
        w = f["walls"]
        woff, segs = w["offsets"][()], w["segments"][()]
        fields["walls"] = [segs[woff[t] : woff[t + 1]] for t in range(len(woff) - 1)]
        fields["wall_force"] = w["force"][()] if "force" in w else None
        fields["config"] = json.loads(f.attrs["config"])
    return fields


def read_hdf5(path: str | Path):
    """Read a record written by :func:`write_hdf5` back into an engine Record."""
    from .record import Record

    return Record(**_read_fields(path))


# -- VTK -------------------------------------------------------------------------------------


def _xyz(v: np.ndarray) -> np.ndarray:
    """(n, 2) -> (n, 3) with z = 0 (ParaView wants 3-component points and vectors)."""
    v = np.asarray(v, dtype=float).reshape(-1, 2)
    return np.column_stack([v, np.zeros(len(v))])


def particle_outlines(record, frame: int, n_points: int = OUTLINE_POINTS) -> np.ndarray:
    """World-coordinate outlines (N, n_points, 2) in m of every particle at ``frame``."""
    templates = np.stack([s.boundary(n_points) for s in record.shapes])  # (S, n, 2)
    body = (
        templates[np.asarray(record.shape_id, dtype=int)] * np.asarray(record.size)[:, None, None]
    )
    ang = np.asarray(record.angle[frame], dtype=float)
    c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
    x = c * body[..., 0] - s * body[..., 1]
    y = s * body[..., 0] + c * body[..., 1]
    return np.stack([x, y], axis=-1) + np.asarray(record.position[frame])[:, None, :]


def _write_mesh(path: Path, points: np.ndarray, cell_type: str, cells: np.ndarray, data: dict):
    mesh = meshio.Mesh(points, [(cell_type, cells)], cell_data={k: [v] for k, v in data.items()})
    mesh.write(path, file_format="vtu")


def _particles_vtu(record, frame: int, path: Path) -> None:
    outlines = particle_outlines(record, frame)
    n, k = outlines.shape[:2]
    data = {
        "velocity": _xyz(record.velocity[frame]),
        "omega": np.asarray(record.omega[frame], dtype=float),
        "angle": np.asarray(record.angle[frame], dtype=float),
        "size": np.asarray(record.size, dtype=float),
        "shape_id": np.asarray(record.shape_id, dtype=np.int64),
        "particle_id": np.arange(n, dtype=np.int64),
    }
    cells = np.arange(n * k, dtype=np.int64).reshape(n, k)
    _write_mesh(path, _xyz(outlines.reshape(-1, 2)), "polygon", cells, data)


def _contacts_vtu(record, frame: int, path: Path) -> None:
    """Contacts as line cells: centroid to centroid, or centroid to contact point for walls."""
    snap = record.contacts[frame]
    pairs = np.asarray(snap.pairs, dtype=np.int64).reshape(-1, 2)
    point = np.asarray(snap.point, dtype=float).reshape(-1, 2)
    normal = np.asarray(snap.normal, dtype=float).reshape(-1, 2)
    fn = np.asarray(snap.normal_force, dtype=float).reshape(-1)
    fs = np.asarray(snap.shear_force, dtype=float).reshape(-1)
    pos = np.asarray(record.position[frame], dtype=float)
    is_wall = pairs[:, 1] < 0
    start = pos[pairs[:, 0]]
    end = np.where(is_wall[:, None], point, pos[np.where(is_wall, 0, pairs[:, 1])])
    tangent = np.column_stack([-normal[:, 1], normal[:, 0]])
    data = {
        "normal_force": fn,
        "shear_force": fs,
        "force": _xyz(fn[:, None] * normal + fs[:, None] * tangent),
        "normal": _xyz(normal),
        "is_wall": is_wall.astype(np.int64),
    }
    points = _xyz(np.stack([start, end], axis=1).reshape(-1, 2))
    cells = np.arange(2 * len(pairs), dtype=np.int64).reshape(-1, 2)
    _write_mesh(path, points, "line", cells, data)


def _walls_vtu(record, frame: int, path: Path) -> None:
    """Walls as line cells with wall_id and force (N/m); removed (NaN) walls are left out."""
    segs = np.asarray(record.walls[frame], dtype=float).reshape(-1, 2, 2)
    keep = np.all(np.isfinite(segs), axis=(1, 2))
    data = {"wall_id": np.flatnonzero(keep).astype(np.int64)}
    if record.wall_force is not None:
        wf = np.asarray(record.wall_force[frame], dtype=float).reshape(-1, 2)
        if len(wf) == len(segs):
            data["force"] = _xyz(wf[keep])
    lines = _line_walls(record, len(segs))
    if lines.any():
        segs[lines & keep] = _clip_lines(segs[lines & keep], _view_box(record))
    segs = segs[keep]
    cells = np.arange(2 * len(segs), dtype=np.int64).reshape(-1, 2)
    _write_mesh(path, _xyz(segs.reshape(-1, 2)), "line", cells, data)


def _line_walls(record, n_walls: int) -> np.ndarray:
    """Mask (W,) of infinite line walls, from ``record.config["walls"][w]["type"]``."""
    walls = (record.config or {}).get("walls", [])
    mask = np.zeros(n_walls, dtype=bool)
    for w, cfg in enumerate(walls[:n_walls]):
        mask[w] = isinstance(cfg, dict) and cfg.get("type") == "line"
    return mask


def _view_box(record) -> np.ndarray:
    """[xmin, ymin, xmax, ymax] (m) around all recorded particles, padded by 25 %."""
    pos = np.asarray(record.position, dtype=float).reshape(-1, 2)
    pos = pos[np.all(np.isfinite(pos), axis=1)]
    if len(pos) == 0:
        return np.array([-1.0, -1.0, 1.0, 1.0])
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    pad = 0.25 * np.max(hi - lo) + 2.0 * float(np.max(record.size, initial=0.0))
    return np.concatenate([lo - pad, hi + pad])


def _clip_lines(segs: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Shorten (k, 2, 2) segments of infinite lines to the span of ``box``'s corners on them."""
    mid = segs.mean(axis=1)
    direction = segs[:, 1] - segs[:, 0]
    direction /= np.hypot(direction[:, 0], direction[:, 1])[:, None]
    corners = box[[[0, 1], [2, 1], [2, 3], [0, 3]]]  # (4, 2)
    s = np.einsum("kcj,kj->kc", corners[None] - mid[:, None], direction)  # (k, 4)
    return np.stack(
        [mid + s.min(axis=1)[:, None] * direction, mid + s.max(axis=1)[:, None] * direction],
        axis=1,
    )


def _write_pvd(path: Path, entries: list[tuple[float, str]]) -> None:
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, name in entries:
        ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="", part="0", file=name)
    ET.indent(root)
    ET.ElementTree(root).write(path, xml_declaration=True, encoding="utf-8")


VTK_KINDS = {"particles": _particles_vtu, "contacts": _contacts_vtu, "walls": _walls_vtu}


def write_vtk(record, out_dir: str | Path, frames: Iterable[int] | None = None) -> dict[str, Path]:
    """Write ParaView files of ``frames`` (record indices; all when None) under ``out_dir``.

    Per frame k: ``particles_k.vtu`` (outline polygons with velocity, omega, angle,
    size, shape_id), ``contacts_k.vtu`` (lines carrying normal/shear force) and
    ``walls_k.vtu`` (infinite line walls shortened to the particles' padded bounding
    box, so ParaView's camera frames the particles). Returns the ``<kind>.pvd`` paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    n_frames = len(record.time)
    idx = list(range(n_frames)) if frames is None else [int(i) for i in frames]
    bad = [i for i in idx if not 0 <= i < n_frames]
    if bad:
        raise InputError(f"write_vtk frames must be in [0, {n_frames - 1}], got {bad[:5]}")
    entries: dict[str, list[tuple[float, str]]] = {kind: [] for kind in VTK_KINDS}
    for i in idx:
        for kind, writer in VTK_KINDS.items():
            name = f"{kind}_{i:05d}.vtu"
            writer(record, i, out / name)
            entries[kind].append((float(record.time[i]), name))
    paths = {}
    for kind, items in entries.items():
        paths[kind] = out / f"{kind}.pvd"
        _write_pvd(paths[kind], items)
    return paths
