"""Training and testing samples drawn as in the paper's Section 3.3, labelled exactly.

Everything is in the standardized frame: the object particle (particle 1) is
at the origin with zero rotation and unit size. Particle-particle samples draw
the cue's relative size uniformly in [1, r_max], its rotation and the polar
angle of its centroid uniformly in [0, 2 pi), and the centroid distance
uniformly in [r_lower, r_upper]:

* r_upper = R1 + rel R2, the sum of the bounding-circle radii;
* r_lower = 0.9 (r1 + rel r2) with r the inner (largest inscribed
  origin-centred) radius: the closest centroid distance at which the two
  particles, each scaled to 90 %, can touch. This is exact for convex shapes
  and an approximation (**ours**) for non-convex star-shaped grains.

Particle-wall samples draw alpha uniformly in [0, pi), the sign of d at random
and |d| uniformly in [0.9 r1, R1]. Labels come from a GeometricResolver.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import GeometricResolver
from ..shapes import Shape, shape_from_descriptor

SCALE_LOWER = 0.9  # particles scaled to 90 % give r_lower / d_lower (Section 3.3 (d))
DATASET_VERSION = 1


def pp_radius_bounds(shape1: Shape, shape2: Shape, rel) -> tuple[np.ndarray, np.ndarray]:
    """(r_lower, r_upper) of the cue centroid distance for cue relative size ``rel``."""
    rel = np.asarray(rel, dtype=float)
    lower = SCALE_LOWER * (shape1.inner_radius + rel * shape2.inner_radius)
    upper = shape1.bounding_radius + rel * shape2.bounding_radius
    return lower, upper


def pw_distance_bounds(shape: Shape) -> tuple[float, float]:
    """(d_lower, d_upper) of the wall distance from a unit-size particle's centroid."""
    return SCALE_LOWER * shape.inner_radius, shape.bounding_radius


def sample_pp(shape1: Shape, shape2: Shape, n: int, r_max: float, rng: np.random.Generator):
    """Raw particle-particle descriptors (n, 4): cue [rel, x, y, theta] (Section 3.3.1)."""
    rel = rng.uniform(1.0, r_max, n)
    theta = rng.uniform(0.0, 2.0 * np.pi, n)
    polar = rng.uniform(0.0, 2.0 * np.pi, n)
    lower, upper = pp_radius_bounds(shape1, shape2, rel)
    r = lower + (upper - lower) * rng.uniform(0.0, 1.0, n)
    return np.column_stack([rel, r * np.cos(polar), r * np.sin(polar), theta])


def sample_pw(shape: Shape, n: int, rng: np.random.Generator) -> np.ndarray:
    """Raw particle-wall descriptors (n, 2): [alpha, d] (Section 3.3.2)."""
    alpha = rng.uniform(0.0, np.pi, n)
    sign = rng.choice(np.array([-1.0, 1.0]), n)
    lo, hi = pw_distance_bounds(shape)
    return np.column_stack([alpha, sign * rng.uniform(lo, hi, n)])


def _chunks(n: int, chunk: int, progress: bool, label: str):
    """Yield slices of range(n), with a rich progress bar when asked."""
    slices = [slice(i, min(i + chunk, n)) for i in range(0, n, chunk)]
    if not progress:
        yield from slices
        return
    from rich.progress import Progress

    with Progress(transient=False) as bar:
        task = bar.add_task(label, total=n)
        for s in slices:
            yield s
            bar.advance(task, s.stop - s.start)


def label_pp(resolver: GeometricResolver, raw: np.ndarray, progress: bool = False, chunk=4096):
    """Exact status (n,) bool and targets (n, 5) [px, py, overlap, nx, ny] (NaN if apart)."""
    n = len(raw)
    status = np.zeros(n, dtype=bool)
    targets = np.full((n, 5), np.nan)
    for s in _chunks(n, chunk, progress, "labelling particle-particle"):
        r = raw[s]
        b = resolver.particle_particle(1.0, np.zeros(3), r[:, 0], r[:, 1:4])
        status[s] = b.touching
        targets[s] = np.column_stack([b.point, b.overlap, b.normal])
    targets[~status] = np.nan
    return status, targets


def label_pw(resolver: GeometricResolver, raw: np.ndarray, progress: bool = False, chunk=4096):
    """Exact status (n,) bool and targets (n, 3) [px, py, overlap] (NaN if apart)."""
    n = len(raw)
    status = np.zeros(n, dtype=bool)
    targets = np.full((n, 3), np.nan)
    for s in _chunks(n, chunk, progress, "labelling particle-wall"):
        r = raw[s]
        b = resolver.particle_wall(np.ones(len(r)), np.zeros((len(r), 3)), r[:, 0], r[:, 1])
        status[s] = b.touching
        targets[s] = np.column_stack([b.point, b.overlap])
    targets[~status] = np.nan
    return status, targets


@dataclass
class Dataset:
    """Labelled samples of one shape. First half of each set is training, second half testing.

    pp_raw (n, 4) [rel, x, y, theta]; pp_status (n,); pp_targets (n, 5).
    pw_raw (m, 2) [alpha, d]; pw_status (m,); pw_targets (m, 3). NaN targets when apart.
    """

    shape: Shape
    r_max: float
    seed: int
    pp_raw: np.ndarray
    pp_status: np.ndarray
    pp_targets: np.ndarray
    pw_raw: np.ndarray
    pw_status: np.ndarray
    pw_targets: np.ndarray
    meta: dict = field(default_factory=dict)

    def split(self, kind: str, part: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(raw, status, targets) of ``kind`` in {"pp", "pw"} for ``part`` in {"train", "test"}."""
        raw, status, targets = (getattr(self, f"{kind}_{f}") for f in ("raw", "status", "targets"))
        half = len(raw) // 2
        s = slice(0, half) if part == "train" else slice(half, None)
        return raw[s], status[s], targets[s]

    def save(self, out: str | Path) -> Path:
        """Write ``dataset.npz`` (arrays) and ``dataset.json`` (metadata) under ``out``."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        np.savez_compressed(out / "dataset.npz", **arrays)
        (out / "dataset.json").write_text(json.dumps(self.metadata(), indent=2))
        return out

    def metadata(self) -> dict:
        lo, hi = pw_distance_bounds(self.shape)
        return {
            "format": "mldem-dataset",
            "version": DATASET_VERSION,
            "shape": self.shape.descriptor(),
            "shape_hash": self.shape.shape_hash(),
            "r_max": self.r_max,
            "seed": self.seed,
            "n_pp": int(len(self.pp_raw)),
            "n_pw": int(len(self.pw_raw)),
            "split": "first half of each set trains, second half tests",
            "sampling": {
                "scale_lower": SCALE_LOWER,
                "pp": "rel~U[1,r_max], theta~U[0,2pi), polar~U[0,2pi), r~U[r_lower,r_upper]",
                "pw": "alpha~U[0,pi), sign(d)=+-1, |d|~U[d_lower,d_upper]",
                "d_lower": lo,
                "d_upper": hi,
                "inner_radius": self.shape.inner_radius,
                "bounding_radius": self.shape.bounding_radius,
            },
            "touching_fraction": {
                "pp": float(np.mean(self.pp_status)) if len(self.pp_status) else None,
                "pw": float(np.mean(self.pw_status)) if len(self.pw_status) else None,
            },
            **self.meta,
        }

    @classmethod
    def load(cls, path: str | Path) -> Dataset:
        """Read a dataset directory written by :meth:`save`; InputError naming it if it is
        missing, corrupt or inconsistent."""
        path = Path(path)
        where = f"dataset at {str(path)!r} is missing or corrupt"
        try:
            meta = json.loads((path / "dataset.json").read_text())
            with np.load(path / "dataset.npz", allow_pickle=False) as data:
                arrays = {k: data[k] for k in _ARRAYS}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            why = " ".join(str(exc).split())
            raise InputError(f"{where}: {type(exc).__name__}: {why}") from None
        if not isinstance(meta, dict) or meta.get("format") != "mldem-dataset":
            raise InputError(f"{str(path)!r} is not an mldem dataset (format field)")
        for kind, widths in (("pp", (4, 5)), ("pw", (2, 3))):
            raw, status, targets = (arrays[f"{kind}_{f}"] for f in ("raw", "status", "targets"))
            n = len(raw)
            shapes = (raw.shape, status.shape, targets.shape)
            if shapes != ((n, widths[0]), (n,), (n, widths[1])):
                raise InputError(f"{where}: {kind} arrays of shapes {shapes} do not match")
        try:
            shape = shape_from_descriptor(meta["shape"])
            r_max, seed = float(meta["r_max"]), meta["seed"]
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            if isinstance(exc, InputError):
                raise InputError(f"{where}: {exc}") from None
            raise InputError(f"{where}: dataset.json {type(exc).__name__}: {exc}") from None
        extra = {k: v for k, v in meta.items() if k in ("label_seconds", "config")}
        return cls(shape, r_max, seed, meta=extra, **arrays)


_ARRAYS = tuple(f"{k}_{f}" for k in ("pp", "pw") for f in ("raw", "status", "targets"))


MAX_SAMPLES = 20_000_000  # per kind: about 2 GB of labelled samples


@dataclass
class SamplingConfig:
    """How many samples to draw and from where (Section 4.1 defaults)."""

    n_pp: int = 400_000
    n_pw: int = 100_000
    r_max: float = 2.0
    seed: int = 0

    def validate(self) -> None:
        for name in ("n_pp", "n_pw"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or not 0 <= v <= MAX_SAMPLES:
                raise InputError(f"{name} must be an integer in [0, {MAX_SAMPLES}], got {v!r}")
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise InputError(f"seed must be a non-negative integer, got {self.seed!r}")
        if not isinstance(self.r_max, (int, float)) or isinstance(self.r_max, bool):
            raise InputError(f"r_max must be a number, got {self.r_max!r}")
        if not np.isfinite(self.r_max) or self.r_max < 1.0:
            raise InputError(
                f"r_max (largest cue/object size ratio) must be >= 1, got {self.r_max}"
            )


#: rows of one labelling task on a cluster
CLUSTER_CHUNK = 25_000


def _label_chunk(item: tuple[Shape, str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(status, targets) of one chunk of raw samples (a Dask task; one numba thread)."""
    import numba

    shape, kind, raw = item
    numba.set_num_threads(1)
    resolver = GeometricResolver(shape)
    return (label_pp if kind == "pp" else label_pw)(resolver, raw)


def label_on_cluster(
    client, shape: Shape, kind: str, raw: np.ndarray, chunk: int | None = None,
    progress: bool = False,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """``label_pp`` / ``label_pw`` (``kind`` "pp" / "pw") of ``raw`` in chunks of ``chunk``
    rows (default :data:`CLUSTER_CHUNK`) as tasks on ``client``'s cluster; each row's
    label depends on that row alone, so the result is the serial one bit for bit."""
    from ..cluster import map_tasks
    from ..progress import TaskProgress

    chunk = chunk or CLUSTER_CHUNK
    items = [(shape, kind, raw[i : i + chunk]) for i in range(0, len(raw), chunk)]
    label = f"labelling {'particle-particle' if kind == 'pp' else 'particle-wall'} chunks"
    with TaskProgress(len(items), label, progress) as bar:
        parts = map_tasks(_label_chunk, items, client, on_tick=bar.update)
    for p in parts:
        if isinstance(p, BaseException):
            raise InputError(f"dataset: a labelling task failed: {type(p).__name__}: {p}")
    width = 5 if kind == "pp" else 3
    if not parts:
        return np.zeros(0, dtype=bool), np.zeros((0, width))
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def make_dataset(
    shape: Shape, config: SamplingConfig, progress: bool = False, client=None
) -> Dataset:
    """Draw and label a dataset for one shape (object and cue share it). ``client``: a
    ``distributed.Client`` to label in chunks on its cluster (the same dataset, bit for
    bit: the samples are drawn here, from the one seeded generator)."""
    import time

    config.validate()
    rng = np.random.default_rng(config.seed)
    resolver = GeometricResolver(shape)
    t0 = time.perf_counter()
    pp_raw = sample_pp(shape, shape, config.n_pp, config.r_max, rng)
    pw_raw = sample_pw(shape, config.n_pw, rng)
    if client is None:
        pp_status, pp_targets = label_pp(resolver, pp_raw, progress)
        pw_status, pw_targets = label_pw(resolver, pw_raw, progress)
    else:
        pp_status, pp_targets = label_on_cluster(client, shape, "pp", pp_raw, progress=progress)
        pw_status, pw_targets = label_on_cluster(client, shape, "pw", pw_raw, progress=progress)
    meta = {"label_seconds": time.perf_counter() - t0, "config": asdict(config)}
    return Dataset(
        shape, config.r_max, config.seed, pp_raw, pp_status, pp_targets, pw_raw, pw_status,
        pw_targets, meta,
    )  # fmt: skip
