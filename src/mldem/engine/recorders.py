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
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from pathlib import Path

import h5py
import meshio
import numpy as np

from ..errors import InputError
from ..jsonenc import to_json_or_repr
from .record import ENERGY_KEYS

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
#: trailing shape of each contact dataset's rows
CONTACT_WIDTHS = {
    "pairs": (2,),
    "point": (2,),
    "normal": (2,),
    "normal_force": (),
    "shear_force": (),
}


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
        widths = CONTACT_WIDTHS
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


#: what h5py, json and the Record types raise on a damaged record's content
_CORRUPT_RECORD = (OSError, KeyError, ValueError, TypeError, AttributeError, IndexError)


def _corrupt(path: Path, exc: Exception) -> InputError:
    why = " ".join(str(exc).split())
    return InputError(
        f"record file {str(path)!r} is corrupt or incomplete ({type(exc).__name__}: {why})"
    )


def _read_fields(path: str | Path) -> dict:
    """Read an HDF5 record into a dict of Record constructor arguments; InputError naming
    the file if it is missing, not HDF5, or lacks or mangles a dataset or attribute."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"record file {str(path)!r} does not exist")
    try:
        return _read_record_file(path)
    except _CORRUPT_RECORD as exc:
        if isinstance(exc, InputError):
            raise
        raise _corrupt(path, exc) from None


def _read_record_file(path: Path) -> dict:
    from ..shapes import shape_from_descriptor
    from .record import ContactSnapshot

    with _open_for_reading(path) as f:
        if f.attrs.get("format") != FORMAT_NAME:
            raise InputError(f"{str(path)!r} is not an mldem record (format attribute missing)")
        version = int(f.attrs["format_version"])
        if version > FORMAT_VERSION:
            raise InputError(
                f"{str(path)!r} has record format_version {version}; this mldem reads <= "
                f"{FORMAT_VERSION}"
            )
        t = _frame_count(f)  # a streamed record cut off by a kill: its complete frames
        fields = {"time": f["time"][:t]}
        for name in PARTICLE_UNITS:
            ds = f["particles"][name]
            fields[name] = ds[:t] if name in PARTICLE_SERIES else ds[()]
        descriptors = json.loads(f["shapes"].attrs["descriptors"])
        fields["shapes"] = [shape_from_descriptor(d) for d in descriptors]
        fields["energy"] = {name: ds[:t] for name, ds in f["energy"].items()}
        c = f["contacts"]
        off = c["offsets"][: t + 1]
        arrays = {name: c[name][: off[-1]] for name in CONTACT_UNITS}
        fields["contacts"] = [
            ContactSnapshot(**{name: arr[off[i] : off[i + 1]] for name, arr in arrays.items()})
            for i in range(t)
        ]
        w = f["walls"]
        woff = w["offsets"][: t + 1]
        segs = w["segments"][: woff[-1]]
        fields["walls"] = [segs[woff[i] : woff[i + 1]] for i in range(t)]
        fields["wall_force"] = w["force"][:t] if "force" in w else None
        fields["config"] = json.loads(f.attrs["config"])
    return fields


def read_hdf5(path: str | Path):
    """Read a record written by :func:`write_hdf5` or :class:`RecordWriter` back into an
    engine Record; of a streamed record cut off by a kill, the frames flushed before it."""
    from .record import Record

    fields = _read_fields(path)
    try:
        return Record(**fields)
    except _CORRUPT_RECORD as exc:
        if isinstance(exc, InputError):
            raise
        raise _corrupt(Path(path), exc) from None


# -- streaming -------------------------------------------------------------------------------

#: rows per chunk of the growing 1D series and ragged arrays (frames or contact rows)
SERIES_CHUNK = 1024
#: a streaming record writes its buffered frames at least this often (s of wall time)
FLUSH_SECONDS = 1.0
#: per-frame particle series [T,N,...] (the other particle datasets are [N])
PARTICLE_SERIES = ("position", "angle", "velocity", "omega")


def _open_for_reading(path: Path) -> h5py.File:
    """Open a record read-only; a file a live or killed streaming writer holds in SWMR
    mode (consistency flags set) is opened as an SWMR reader. InputError naming the file
    if HDF5 cannot open it (not HDF5, truncated, unreadable)."""
    try:
        return h5py.File(path, "r")
    except OSError:
        pass
    try:
        return h5py.File(path, "r", swmr=True)
    except OSError as exc:
        why = " ".join(str(exc).split())
        raise InputError(f"record file {str(path)!r} cannot be read as HDF5 ({why})") from None


def _frame_count(f: h5py.File) -> int:
    """Complete frames in a record: a file cut off by a kill may have some per-frame
    datasets one frame longer than others (``time`` is appended last)."""
    lengths = [len(f["time"]), len(f["contacts/offsets"]) - 1, len(f["walls/offsets"]) - 1]
    lengths += [len(f["particles"][k]) for k in PARTICLE_SERIES]
    lengths += [len(ds) for ds in f["energy"].values()]
    if "force" in f["walls"]:
        lengths.append(len(f["walls/force"]))
    return max(min(lengths), 0)


def _growing(group, name: str, data: np.ndarray, units: str, chunk_rows: int) -> h5py.Dataset:
    """A chunked, gzip-compressed dataset resizable along every axis but the last."""
    maxshape = (None,) * data.ndim
    chunks = (chunk_rows,) + tuple(max(s, 1) for s in data.shape[1:])
    kwargs = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
    fill = {"fillvalue": np.nan} if data.dtype.kind == "f" else {}
    ds = group.create_dataset(
        name, data=data, maxshape=maxshape, chunks=chunks, dtype=data.dtype, **kwargs, **fill
    )
    ds.attrs["units"] = units
    return ds


class RecordWriter:
    """Streams the frames of a run into an HDF5 record (the layout of :func:`write_hdf5`).

    ``open`` creates the file and switches it to HDF5's SWMR mode (single writer,
    multiple readers: the file stays consistent at every moment, so a process killed
    mid-write leaves a readable record); ``append`` adds one
    :class:`~mldem.engine.record.Frame` and flushes it; ``close`` writes the final
    config. ``resume`` reopens a record to continue a run from a checkpoint.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self.frames = 0  # frames in the file
        self.last_time: float | None = None  # time of its last frame (s)
        self._f: h5py.File | None = None
        self._n = 0
        self._n_shapes = 0
        self._pending: list = []  # frames appended, not yet written
        self._last_flush = time.monotonic()

    # -- creating and reopening
    @classmethod
    def open(
        cls,
        path: str | Path,
        config: dict,
        attrs: dict[str, str] | None = None,
        *,
        size,
        shape_id,
        density,
        shapes,
        n_walls: int,
    ) -> RecordWriter:
        """Create a new record at ``path`` for N particles (size (N,) m, shape_id,
        density kg/m^3), their ``shapes`` and ``n_walls`` walls; no frames yet."""
        n = len(size)
        initial = {
            "time": np.zeros(0),
            "particles": {
                "position": np.zeros((0, n, 2)),
                "angle": np.zeros((0, n)),
                "velocity": np.zeros((0, n, 2)),
                "omega": np.zeros((0, n)),
                "size": np.asarray(size, dtype=float),
                "shape_id": np.asarray(shape_id, dtype=np.int64),
                "density": np.asarray(density, dtype=float),
            },
            "energy": {k: np.zeros(0) for k in ENERGY_KEYS},
            "contacts": {
                "offsets": np.zeros(1, dtype=np.int64),
                **{
                    k: np.zeros((0,) + w, dtype=np.int64 if k == "pairs" else float)
                    for k, w in CONTACT_WIDTHS.items()
                },
            },
            "walls": {
                "offsets": np.zeros(1, dtype=np.int64),
                "segments": np.zeros((0, 2, 2)),
                "force": np.zeros((0, int(n_walls), 2)),
            },
        }
        from .._version import __version__

        root = {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "mldem_version": __version__,
            "config": json.dumps(config or {}, default=to_json_or_repr, sort_keys=True),
        }
        for key, value in (attrs or {}).items():
            if key in root:
                raise InputError(f"RecordWriter attrs: {key!r} is a reserved attribute name")
            root[key] = str(value)
        descriptors = json.dumps([s.descriptor() for s in shapes])
        writer = cls(Path(path))
        writer._create(root, descriptors, initial)
        return writer

    @classmethod
    def resume(cls, path: str | Path, until: float) -> RecordWriter:
        """Reopen the record at ``path`` to continue it after time ``until`` (s): frames
        after it (written by a killed run after its last checkpoint) are dropped, the
        file rewritten atomically (temporary file renamed into place) and reopened."""
        path = Path(path)
        if not path.is_file():
            raise InputError(f"record file {str(path)!r} does not exist")
        with _open_for_reading(path) as f:
            if f.attrs.get("format") != FORMAT_NAME:
                raise InputError(f"{str(path)!r} is not an mldem record (format attribute missing)")
            n_frames = _frame_count(f)
            times = f["time"][:n_frames]
            keep = int(np.searchsorted(times, until, side="right"))
            root = {k: f.attrs[k] for k in f.attrs}
            descriptors = f["shapes"].attrs["descriptors"]
            p = f["particles"]
            c_off = f["contacts/offsets"][: keep + 1]
            w_off = f["walls/offsets"][: keep + 1]
            initial = {
                "time": times[:keep],
                "particles": {
                    k: (p[k][:keep] if k in PARTICLE_SERIES else p[k][()]) for k in PARTICLE_UNITS
                },
                "energy": {k: ds[:keep] for k, ds in f["energy"].items()},
                "contacts": {
                    "offsets": c_off,
                    **{k: f["contacts"][k][: c_off[-1]] for k in CONTACT_UNITS},
                },
                "walls": {"offsets": w_off, "segments": f["walls/segments"][: w_off[-1]]},
            }
            if "force" in f["walls"]:
                initial["walls"]["force"] = f["walls/force"][:keep]
        writer = cls(path)
        writer._create(root, descriptors, initial)
        writer.frames = keep
        writer.last_time = float(times[keep - 1]) if keep else None
        return writer

    def _create(self, root: dict, descriptors: str, initial: dict) -> None:
        """Write a complete file from ``initial`` arrays next to ``path``, rename it into
        place and reopen it as the SWMR writer."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with h5py.File(tmp, "w", libver="latest") as f:
            for key, value in root.items():
                f.attrs[key] = value
            _growing(f, "time", np.asarray(initial["time"], dtype=float), "s", SERIES_CHUNK)
            particles = f.create_group("particles")
            for name, units in PARTICLE_UNITS.items():
                data = np.asarray(initial["particles"][name])
                rows = 1 if data.ndim > 1 else SERIES_CHUNK
                _growing(particles, name, data, units, rows)
            f.create_group("shapes").attrs["descriptors"] = descriptors
            energy = f.create_group("energy")
            for name, values in initial["energy"].items():
                _growing(energy, name, np.asarray(values, dtype=float), ENERGY_UNITS, SERIES_CHUNK)
            contacts = f.create_group("contacts")
            for name, data in initial["contacts"].items():
                _growing(contacts, name, data, CONTACT_UNITS.get(name, "1"), SERIES_CHUNK)
            walls = f.create_group("walls")
            _growing(walls, "offsets", initial["walls"]["offsets"], "1", SERIES_CHUNK)
            _growing(walls, "segments", initial["walls"]["segments"], "m", SERIES_CHUNK)
            if "force" in initial["walls"]:
                _growing(walls, "force", initial["walls"]["force"], "N/m", 1)
        tmp.replace(self.path)
        self._reopen()

    def _reopen(self) -> None:
        f = self._f = h5py.File(self.path, "r+", libver="latest")
        f.swmr_mode = True
        self._n = f["particles/size"].shape[0]
        self._n_shapes = len(json.loads(f["shapes"].attrs["descriptors"]))
        # dataset handles and lengths, looked up once (h5py lookups cost more than writes)
        names = ["time", *(f"particles/{k}" for k in PARTICLE_SERIES)]
        names += [f"energy/{k}" for k in f["energy"]]
        names += [f"contacts/{k}" for k in ("offsets", *CONTACT_WIDTHS)]
        names += [f"walls/{k}" for k in ("offsets", "segments", "force") if k in f["walls"]]
        self._ds = {name: f[name] for name in names}
        self._len = {name: ds.shape[0] for name, ds in self._ds.items()}
        self._k0 = int(self._ds["contacts/offsets"][-1])
        self._s0 = int(self._ds["walls/offsets"][-1])

    def _append(self, name: str, rows: np.ndarray) -> None:
        """Append ``rows`` to dataset ``name`` along axis 0 (rows narrower than the
        dataset along axis 1 leave its NaN fill value)."""
        ds, n = self._ds[name], self._len[name]
        ds.resize(n + len(rows), axis=0)
        if len(rows):
            if ds.ndim > 1 and rows.shape[1] < ds.shape[1]:
                ds[n:, : rows.shape[1]] = rows
            else:
                ds[n:] = rows
        self._len[name] = n + len(rows)

    def _set_attrs(self, root: dict | None = None, descriptors: str | None = None) -> None:
        """Change attributes (not allowed in SWMR mode): close, edit, reopen."""
        self._f.close()
        with h5py.File(self.path, "r+", libver="latest") as f:
            for key, value in (root or {}).items():
                f.attrs[key] = value
            if descriptors is not None:
                f["shapes"].attrs["descriptors"] = descriptors
        self._reopen()

    # -- frames
    def append(self, frame, size=None, shape_id=None, density=None, shapes=None) -> None:
        """Add one Frame. Frames are buffered and written together (one resize and write
        per dataset instead of one per frame and dataset: h5py calls cost more than the
        data) at least every FLUSH_SECONDS of wall time, on :meth:`flush` and on
        :meth:`close`; a killed process loses at most the frames of that interval. When
        the run added particles (or shapes) since the last frame, pass the particle
        arrays size, shape_id, density (N,) and shapes."""
        f = self._f
        if f is None:
            raise InputError(f"record {str(self.path)!r} is closed")
        n = len(frame.position)
        grows = n > self._n or (shapes is not None and len(shapes) > self._n_shapes)
        if grows:
            self.flush()  # the buffered frames at the old particle count first
        if n > self._n:
            if size is None or shape_id is None or density is None:
                raise InputError(
                    f"frame has {n} particles, the record {self._n}: append needs the new "
                    "size, shape_id and density arrays"
                )
            for name, values in (("size", size), ("shape_id", shape_id), ("density", density)):
                ds = f["particles"][name]
                ds.resize(n, axis=0)
                ds[:] = np.asarray(values)[:n]
            for name in PARTICLE_SERIES:
                self._ds[f"particles/{name}"].resize(n, axis=1)
            self._n = n
        if shapes is not None and len(shapes) > self._n_shapes:
            self._set_attrs(descriptors=json.dumps([s.descriptor() for s in shapes]))
        self._pending.append(frame)
        self.frames += 1
        self.last_time = float(frame.time)
        if time.monotonic() - self._last_flush >= FLUSH_SECONDS:
            self.flush()

    def flush(self) -> None:
        """Write the buffered frames and flush the file (a reader then sees them all)."""
        if self._f is None:
            return
        frames, self._pending = self._pending, []
        if frames:
            self._write(frames)
        self._f.flush()
        self._last_flush = time.monotonic()

    def _write(self, frames: list) -> None:
        """Append ``frames`` (all with the record's current particle count), dataset by
        dataset, ``time`` last: a kill in between leaves the frames incomplete, and
        readers count only complete ones (_frame_count)."""
        snaps = [fr.contacts for fr in frames]
        for name, width in CONTACT_WIDTHS.items():
            dtype = np.int64 if name == "pairs" else float
            rows = [np.asarray(getattr(c, name), dtype=dtype).reshape((-1,) + width) for c in snaps]
            self._append(f"contacts/{name}", np.concatenate(rows))
        ends = self._k0 + np.cumsum([len(c) for c in snaps], dtype=np.int64)
        self._append("contacts/offsets", ends)
        self._k0 = int(ends[-1])
        segs = [np.asarray(fr.walls, dtype=float).reshape(-1, 2, 2) for fr in frames]
        self._append("walls/segments", np.concatenate(segs))
        ends = self._s0 + np.cumsum([len(g) for g in segs], dtype=np.int64)
        self._append("walls/offsets", ends)
        self._s0 = int(ends[-1])
        if "walls/force" in self._ds:
            wf = np.stack([np.asarray(fr.wall_force, dtype=float).reshape(-1, 2) for fr in frames])
            self._append("walls/force", wf)
        for name in self._ds:
            if name.startswith("energy/"):
                self._append(name, np.array([fr.energy[name[7:]] for fr in frames], dtype=float))
        for name in PARTICLE_SERIES:
            self._append(
                f"particles/{name}",
                np.stack([np.asarray(getattr(fr, name), float) for fr in frames]),
            )
        self._append("time", np.array([fr.time for fr in frames], dtype=float))  # complete

    def close(self, config: dict | None = None) -> None:
        """Flush and close; ``config`` (the run's final Simulation.config()) replaces the
        one given at open."""
        if self._f is None:
            return
        self.flush()
        if config is not None:
            self._set_attrs({"config": json.dumps(config, default=to_json_or_repr, sort_keys=True)})
        self._f.close()
        self._f = None

    def __enter__(self) -> RecordWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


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
