"""NetDEM: contact detection and resolution by trained nets (numpy, no torch).

``NetworkModel`` evaluates a model directory's nets in the standardized frame;
``NetworkResolver`` wraps it with the GeometricResolver's interface: pairs are
moved to the standardized frame (object = the smaller particle), the
classifier decides the contact status, the regressors give point, overlap
and normal, and the results are moved back. Inputs outside the trained ranges
(cue/object size ratio above r_max, centroids closer than r_lower, a wall
closer than d_lower) go to the GeometricResolver and are counted in
``fallback_count``, or raise InputError in strict mode. Pairs farther apart
than the sum of bounding radii are reported apart without evaluating nets.
The classifier decides the status; for a model trained with the centre-line
inputs (``features`` docstring) a pair whose outlines cross on the line of
centres is touching, one whose projections on it are disjoint is apart, by
rule, and the classifier runs only on the others.
A predicted overlap below zero on a touching pair is clipped to 0, and the
predicted normal is normalized to unit length. A model whose pw method is
"support_table" resolves walls from its support table (``wall_table``): no
nets, no trained range, no fallback; one whose pp method is "support_table"
resolves pairs from the support function (``support_pairs``): no nets, no
trained range, pairs deeper than the manifest's band go to exact geometry
(counted as fallbacks); one whose pp method is "tangency_table" resolves pairs of
equal sizes from its template's tangency table (``tangency_table``), the others and
those in uncertified cells by exact geometry (counted as fallbacks). ``refine`` and ``exact_band``
(``NetworkResolver``) replace the nets' features, and for -gap models the
classifier's "apart", by exact geometry (``geometry.kernels.refine_rows``).

Speed: the frame changes run in numba kernels (``_net_kernels``), the nets
in float32 numba forward passes (``_mlp_kernels``) that take the rows to
evaluate by index, all regressors in one stack, and the whole call runs in
numba (``_block_kernels``), a few blocks per numba thread.
``tests/reference/net_resolver.py`` is the slow reference.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numba
import numpy as np

from ..errors import InputError
from ..geometry import GeometricResolver
from ..geometry.protocol import PublicFromIntoMixin
from ..geometry.records import FEATURE_WIDTH
from ..shapes import Ellipse, Shape
from . import (
    _block_kernels,
    _mlp_kernels,
    _net_kernels,
    _support_pair_kernels,
    _tangency_kernels,
    export,
    features,
    wall_table,
)

_RANGE_TOL = 1e-9  # relative slack on the trained ranges
# model-name suffixes that load a NetworkResolver with refine=True / exact_band=True
OPTION_SUFFIXES = {"+refine": "refine", "+exact-band": "exact_band"}
BLOCK_ROWS = 2048  # fewest cases per block (a prange iteration of _block_kernels)
BLOCKS_PER_THREAD = 2  # blocks per numba thread in a large call: some balance, little overhead


def block_rows(n: int) -> int:
    """Cases per block of a call of n cases: at least BLOCK_ROWS, about BLOCKS_PER_THREAD
    blocks per numba thread."""
    return max(BLOCK_ROWS, -(-n // (BLOCKS_PER_THREAD * numba.get_num_threads())))


class _NetStack:
    """Nets with the same inputs and depth, evaluated together by
    ``_mlp_kernels.forward_rows``; ``args`` the kernels' _block_kernels.NetStack,
    its ``columns`` the feature column of each of the nets' outputs in turn."""

    def __init__(self, nets, dtype, columns):
        W, b, widths = _mlp_kernels.pack_nets(nets, dtype)
        self.args = _block_kernels.NetStack(W, b, widths, np.asarray(columns, dtype=np.int64))

    def into(self, x: np.ndarray, rows: np.ndarray, y: np.ndarray) -> None:
        """Write the scaled outputs for rows ``rows`` of x (n, n_in) into y[:, columns]."""
        _mlp_kernels.forward_rows(x, rows, *self.args, y)


class _KindNets:
    """The classifier and the regressors of one kind ("pp" or "pw"), ready to evaluate.

    ``in_scaler`` is the input scaler, ``out_scaler`` the regressors' output scalers by
    feature column (n_out,) (mapminmax inverse: (y + 1) half_span + lo)."""

    def __init__(self, loaded: export.LoadedModel, kind: str, dtype):
        self.n_out = len(features.PP_OUTPUTS if kind == "pp" else features.PW_OUTPUTS)
        scaler = loaded.input_scalers[kind]
        self.in_scaler = _net_kernels.InputScaler(
            np.asarray(scaler.lo, dtype=float), np.asarray(scaler.gain, dtype=float)
        )
        nets = loaded.nets[kind]
        self.status = _NetStack([n for n in nets if n.name == "status"], dtype, [0, 1])
        regressors = [n for n in nets if n.name != "status"]
        columns = np.concatenate([np.asarray(n.columns, dtype=np.int64) for n in regressors])
        try:
            self.regressors = _NetStack(regressors, dtype, columns)
        except ValueError as exc:  # a hand-made model: train gives all regressors one depth
            raise InputError(f"{kind} regressors of this model: {exc}") from exc
        out_lo, out_half_span = np.zeros(self.n_out), np.zeros(self.n_out)
        for n in regressors:
            out_lo[n.columns] = n.output_scaler.lo
            out_half_span[n.columns] = 0.5 * (n.output_scaler.hi - n.output_scaler.lo)
        self.out_scaler = _net_kernels.OutputScaler(out_lo, out_half_span)

    def touching(self, x: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Classifier decision on rows ``rows`` (default all) of scaled inputs x:
        softmax p(touching) > 0.5."""
        rows = np.arange(len(x)) if rows is None else rows
        z = np.empty((len(rows), 2), dtype=x.dtype)
        self.status.into(x, rows, z)
        return z[:, 1] > z[:, 0]

    def regress(self, x: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Scaled regressor outputs (m, n_out) in feature-column order for rows ``rows``
        (default all) of scaled inputs x."""
        rows = np.arange(len(x)) if rows is None else rows
        y = np.empty((len(rows), self.n_out), dtype=x.dtype)
        self.regressors.into(x, rows, y)
        return y


class NetworkModel:
    """The nets of one model directory, evaluated in the standardized frame.

    ``dtype`` is the float type of the forward passes (float32 by default).
    """

    def __init__(self, loaded: export.LoadedModel, dtype=np.float32):
        self.loaded = loaded
        self.manifest = loaded.manifest
        self.shape: Shape = loaded.shape
        self.symmetry = int(self.manifest["symmetry_order"])
        self.ranges = self.manifest["ranges"]
        self.dtype = np.dtype(dtype)
        self.nets = {
            kind: _KindNets(loaded, kind, self.dtype) for kind in export.KINDS if loaded.nets[kind]
        }
        pw_by_table = export.pw_method(self.manifest) == "support_table"
        self.pw_table = loaded.support_table if pw_by_table else None  # None: pw nets
        self.pp_tables = loaded.pair_tables  # None: pp nets (else support_pairs.PairTables)
        self.pp_tangency = loaded.tangency_table  # None unless the pp method is tangency_table
        self.pp_band = float(self.manifest["pp"].get("band") or 0.0)
        self.hull_rule = loaded.hull_rule  # None: no hull rule
        self.chord_rule = self.manifest["pp"].get("normal_sign") == "chord"
        self.centre_line_tables = loaded.centre_line_tables  # None: paper inputs
        self.n_inputs = {kind: len(self.manifest[kind]["inputs"]) for kind in export.KINDS}

    @classmethod
    def load(cls, path: str | Path, dtype=np.float32) -> NetworkModel:
        return cls(export.load_model(path), dtype)

    @functools.cached_property
    def pp_nets(self) -> tuple:
        """The pp nets and settings as the kernels take them: a _block_kernels.PairNets as
        plain tuples (``_block_kernels.plain``)."""
        rng, nets = self.ranges["pp"], self.nets["pp"]
        frame = _net_kernels.PairFrame(
            float(self.symmetry), float(rng["rel_size"][1]), np.asarray(rng["r_lower"], float),
            np.asarray(rng["r_upper"], float), _RANGE_TOL,
        )  # fmt: skip
        tables = self.centre_line_tables
        tables = tables if tables is not None else np.empty((0, 2))
        hull = self.hull_rule
        if hull is not None:
            rules = _net_kernels.CentreLineRules(
                tables, hull.table, hull.tol, hull.convex, hull.probes, hull.radial_tol
            )
        else:
            rules = _net_kernels.CentreLineRules(
                tables, np.empty((0, 2)), 0.0, False, np.empty((0, 3)), 0.0
            )
        return _block_kernels.plain(_block_kernels.PairNets(
            frame, nets.in_scaler, rules, nets.status.args, nets.regressors.args,
            nets.out_scaler, self.chord_rule,
        ))  # fmt: skip

    @functools.cached_property
    def pw_nets(self) -> tuple:
        """The pw nets and settings as the kernels take them (a _block_kernels.WallNets as
        plain tuples), for models with pw nets."""
        lo, hi = self.ranges["pw"]["distance"]
        nets = self.nets["pw"]
        frame = _net_kernels.WallFrame(float(lo), float(hi), _RANGE_TOL)
        return _block_kernels.plain(
            _block_kernels.WallNets(
                frame, nets.in_scaler, nets.status.args, nets.regressors.args, nets.out_scaler
            )
        )

    def predict(self, kind: str, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Status (n,) bool and features (n, m) (NaN where apart) for raw inputs (n, n_in).

        ``inputs`` as built by features.pp_model_inputs / pw_inputs. Regressors run
        only on the rows called touching: by the classifier, or by the
        centre-line rules (features.centre_line_rules) for models that have them.
        pw of a support-table model: wall_table.pw_contacts.
        """
        if kind == "pw" and self.pw_table is not None:
            return wall_table.pw_contacts(self.pw_table, inputs)
        if kind == "pp" and self.pp_table_method:  # it has no pp net inputs
            raise InputError("a table model takes raw pp descriptors: predict_pp_raw")
        nets = self.nets[kind]
        x = self.loaded.input_scalers[kind].forward(inputs).astype(self.dtype)
        feats = np.full((len(x), nets.n_out), np.nan)
        status = nets.touching(x)
        if kind == "pp" and self.centre_line_tables is not None:
            ruled_touching, ruled_apart = features.centre_line_rules(inputs, self.hull_rule)
            status = (status | ruled_touching) & ~ruled_apart
        idx = np.flatnonzero(status)
        if len(idx):
            y = nets.regress(x, idx).astype(float)  # rows by index: no gathered copy
            feats[idx] = (y + 1.0) * nets.out_scaler.half_span + nets.out_scaler.lo
        if kind == "pp" and self.chord_rule:
            # nets predict the centroid-side normal; re-apply the labels' rule (features.py)
            feats[idx, 3:5] = features.pp_normal_chord_rule(feats[idx, 0:2], feats[idx, 3:5])
        return status, feats

    def _pp_table(self, raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``predict_pp_raw`` of a table pp model (support or tangency): raw (n, 4) [rel,
        x, y, theta] in the standardized frame; the pairs the table leaves by the exact
        kernels."""
        raw = np.asarray(raw, dtype=float)
        n = len(raw)
        pairs = (np.ones(n), np.zeros((n, 3)), np.ascontiguousarray(raw[:, 0]))
        pairs += (np.ascontiguousarray(raw[:, 1:4]), np.empty((n, FEATURE_WIDTH)))
        if self.pp_tables is not None:
            _support_pair_kernels.pp_support_contacts(*self.pp_support_args, *pairs)
        else:
            exact = GeometricResolver(self.shape).packed_shapes
            _tangency_kernels.pp_tangency_contacts(*self.pp_tangency.kernel_args(), exact, *pairs)
        rec = pairs[-1]
        status = rec[:, 0] > 0.0
        feats = np.full((n, len(features.PP_OUTPUTS)), np.nan)
        feats[status] = rec[status][:, [2, 3, 1, 4, 5]]
        return status, feats

    @property
    def pp_table_method(self) -> bool:
        """Whether the pairs come from a table (support or tangency), not from nets."""
        return self.pp_tables is not None or self.pp_tangency is not None

    @functools.cached_property
    def pp_support_args(self) -> tuple:
        """(table1, table2, reach, band, exact) of the support-table kernels
        (``_support_pair_kernels.pp_support_contacts``) for pairs of the model's shape."""
        tables = self.pp_tables
        return support_pair_args(self.shape, tables, self.shape, tables, self.pp_band)

    def predict_pp_raw(self, raw: np.ndarray):
        """Predict from raw standardized descriptors (n, 4) [rel, x, y, theta]."""
        if self.pp_table_method:
            return self._pp_table(raw)
        return self.predict(
            "pp", features.pp_model_inputs(raw, self.symmetry, self.centre_line_tables)
        )

    def predict_pw_raw(self, raw: np.ndarray):
        """Predict from raw standardized descriptors (n, 2) [alpha, d]."""
        return self.predict("pw", features.pw_inputs(raw[:, 0], raw[:, 1]))


def support_pair_args(
    shape1: Shape, tables1, shape2: Shape, tables2, band: float, geo=None
) -> tuple:
    """The support-table kernels' arguments (pair, reach (2,), band, exact) for pairs of
    ``shape1`` and ``shape2`` with their ``support_pairs.PairTables`` (built for ``band``):
    exact rows by the closed-form kernel when both are ellipses, else by the generic
    kernels (``_support_pair_kernels.pp_support_contacts``) on the shapes packed by
    ``geo`` (a GeometricResolver of the two; default a new one)."""
    levels = tables1.levels if len(tables1.levels) else tables2.levels
    if len(tables1.levels) and len(tables2.levels) and not np.array_equal(*(
        t.levels for t in (tables1, tables2)
    )):  # fmt: skip
        raise InputError("support tables of one pair need the same cap levels (one band)")
    pair = (tables1.table, tables1.caps, tables2.table, tables2.caps, levels)
    reach = np.array([shape1.bounding_radius, shape2.bounding_radius], dtype=float)
    if isinstance(shape1, Ellipse) and isinstance(shape2, Ellipse):
        semi = np.array([[shape1.a, shape1.b], [shape2.a, shape2.b]], dtype=float)
        exact = (semi, np.empty(0), np.empty(0))
    else:
        geo = GeometricResolver((shape1, shape2)) if geo is None else geo
        exact = (np.empty((0, 2)), *geo.packed_shapes)
    return (pair, reach, float(band), exact)


def _shipped_dirs() -> list[Path]:
    """Folders holding the shipped models, searched in order: ``$MLDEM_MODELS`` when set,
    then the package data ``mldem/models`` (read with ``importlib.resources``; a real
    folder in a checkout, an editable install and an installed wheel alike)."""
    from importlib.resources import files

    dirs = []
    if os.environ.get("MLDEM_MODELS"):
        dirs.append(Path(os.environ["MLDEM_MODELS"]))
    shipped = files("mldem") / "models"  # a pathlib.Path: mldem is a folder on disk
    if isinstance(shipped, Path):  # (a zip import would have no model folders to read)
        dirs.append(shipped)
    return dirs


def resolve_model_path(path_or_name: str | Path) -> Path:
    """A model directory from a path, or the name of a shipped model (e.g. "ellipse-0.5")."""
    p = Path(path_or_name)
    if p.is_dir():
        return p
    for d in _shipped_dirs():
        if (d / str(path_or_name)).is_dir():
            return d / str(path_or_name)
    dirs = _shipped_dirs()
    shipped = sorted(q.name for d in dirs if d.is_dir() for q in d.iterdir() if q.is_dir())
    raise InputError(
        f"model {str(path_or_name)!r} is neither a directory nor a shipped model "
        f"(shipped: {shipped}, in {', '.join(str(d) for d in dirs)})"
    )


class NetworkResolver(PublicFromIntoMixin):
    """Learned contact resolver with the GeometricResolver's interface (paper Sections 3-4).

    ``particle_particle(size1, pose1, size2, pose2)`` and ``particle_wall(size, pose,
    alpha, d_o)`` return a Contact / None for scalar input, a ContactBatch for
    arrays. ``fallback_count`` counts pairs resolved exactly because they fell
    outside the trained ranges, ``invalid_count`` those resolved exactly because the
    nets gave NaN or infinity for them; ``strict=True`` raises InputError instead.

    ``refine=True``: the nets decide the status and give the contact point; the
    features of every pair they call touching are then computed by the exact
    geometry, searched locally from that point (``geometry.kernels.refine_rows``),
    or by the exact kernel where the local search cannot start or finish;
    ``refined_count`` counts the refined pairs, ``refine_exact_count`` those of
    them that needed the exact kernel. A pair the nets wrongly call touching
    thus comes out apart; one they wrongly call apart stays apart.

    ``exact_band=True`` (models with centre-line rules only): the pairs that no
    rule decides and that the classifier calls apart get the exact kernel too
    (counted in both counts), so that no contact is missed: with the rules'
    exact decisions, the status is then exact for every pair.
    """

    def __init__(
        self,
        model: NetworkModel,
        strict: bool = False,
        shape: Shape | None = None,
        refine: bool = False,
        exact_band: bool = False,
    ):
        if exact_band and model.centre_line_tables is None:
            raise InputError(
                f"exact_band needs a model with centre-line rules (the -gap models); "
                f"{model.manifest.get('name')!r} has the paper's inputs, for which every "
                "candidate pair is left to the classifier"
            )
        if (refine or exact_band) and model.pp_table_method:
            raise InputError(
                f"refine and exact_band refine nets; {model.manifest.get('name')!r} resolves "
                f"pairs from its {export.pp_method(model.manifest).replace('_', ' ')} "
                "(no nets to refine)"
            )
        if shape is not None and shape != model.shape:
            raise InputError(
                f"model {model.manifest.get('name')!r} was trained for {model.shape!r} "
                f"(hash {model.shape.shape_hash()}), not for {shape!r} (hash {shape.shape_hash()})"
            )
        self.model = model
        self.strict = bool(strict)
        self.shapes: tuple[Shape, Shape] = (model.shape, model.shape)
        self.refine = bool(refine)
        self.exact_band = bool(exact_band)
        self.fallback_count = 0
        self.evaluated_count = 0
        self.refined_count = 0
        self.refine_exact_count = 0
        self.invalid_count = 0
        self._geo = GeometricResolver(model.shape)

    @classmethod
    def load(
        cls,
        path_or_name: str | Path,
        strict: bool = False,
        shape: Shape | None = None,
        dtype=np.float32,
        refine: bool = False,
        exact_band: bool = False,
    ) -> NetworkResolver:
        """Load a model directory or shipped model; ``shape`` (optional) must match the model's.

        A name or path ending in ``+refine`` and/or ``+exact-band`` (e.g.
        "grain-1-gap+refine+exact-band") sets those options, so that every option that
        takes a model name can ask for them.
        """
        spec, options = str(path_or_name), {"refine": refine, "exact_band": exact_band}
        while not Path(spec).is_dir():
            suffix = next((x for x in OPTION_SUFFIXES if spec.endswith(x)), None)
            if suffix is None:
                break
            spec, options[OPTION_SUFFIXES[suffix]] = spec[: -len(suffix)], True
        model = NetworkModel.load(resolve_model_path(spec), dtype)
        return cls(model, strict, shape, **options)

    def __repr__(self) -> str:
        extra = "".join(f", {o}=True" for o in ("refine", "exact_band") if getattr(self, o))
        return f"NetworkResolver({self.model.manifest.get('name')!r}, {self.model.shape!r}{extra})"

    def for_pair(self, shape1: Shape, shape2: Shape) -> NetworkResolver:
        """This resolver when both shapes are the model's; InputError otherwise."""
        if shape1 == self.model.shape and shape2 == self.model.shape:
            return self
        raise InputError(
            f"NetworkResolver model {self.model.manifest.get('name')!r} covers only "
            f"{self.model.shape!r} pairs, not ({shape1!r}, {shape2!r})"
        )

    #: the engine must call the nets, never its own closed-form ellipse kernels
    exact_ellipse_kernel = False

    def counts(self) -> dict[str, int]:
        """Pairs since the last reset: evaluated by the nets, sent to exact geometry as
        outside the trained ranges (fallbacks), refined, refined by the exact kernel, and
        sent to exact geometry because the nets gave NaN or infinity (invalid_outputs)."""
        return {
            "evaluated": int(self.evaluated_count),
            "fallbacks": int(self.fallback_count),
            "refined": int(self.refined_count),
            "refine_exact": int(self.refine_exact_count),
            "invalid_outputs": int(self.invalid_count),
        }

    def describe(self) -> dict:
        """{"type": "net", "model": name, "shape": descriptor, "strict", "refine",
        "exact_band", "pp_method": "nets", "support_table" or "tangency_table"} (JSON-able)."""
        return {
            "type": "net",
            "model": self.model.manifest.get("name"),
            "shape": self.model.shape.descriptor(),
            "strict": self.strict,
            "refine": self.refine,
            "exact_band": self.exact_band,
            "pp_method": export.pp_method(self.model.manifest),
        }

    def reset_counts(self) -> None:
        self.fallback_count = 0
        self.evaluated_count = 0
        self.refined_count = 0
        self.refine_exact_count = 0
        self.invalid_count = 0

    def particle_particle_into(self, size1, pose1, size2, pose2, out: np.ndarray) -> None:
        """Fill ``out`` (n, 6) = [touching, overlap, px, py, nx, ny] without validation.

        For callers holding validated C-contiguous float64 arrays of equal
        length (the engine, records.py layout), as GeometricResolver's.
        """
        self._pairs_into(size1, pose1, size2, pose2, out, None, None)

    @property
    def pair_cache_width(self) -> int:
        """Floats of state per candidate pair (``geometry.protocol.CachedPairResolver``):
        the near-node lists of the pairs that go to exact geometry (fallbacks, the
        support tables' exact rows); none for ellipses (closed forms)."""
        return self._geo.pair_cache_width

    def particle_particle_cached_into(self, size1, pose1, size2, pose2, out, cache, rows):
        """:meth:`particle_particle_into` with the pairs that go to exact geometry kept in
        their near-node lists cache[rows[i]] (``GeometricResolver``): the same features.
        (``exact_band`` rows use them too; ``refine``'s exact retries run the full descent.)"""
        self._pairs_into(size1, pose1, size2, pose2, out, cache, rows)

    def _pairs_into(self, size1, pose1, size2, pose2, out, cache, rows) -> None:
        if self.model.pp_tables is not None:
            self._pp_support_into(size1, pose1, size2, pose2, out, cache, rows)
            return
        if self.model.pp_tangency is not None:
            self._pp_tangency_into(size1, pose1, size2, pose2, out, cache, rows)
            return
        block = block_rows(len(size1))
        kernel = _block_kernels.pp_blocks if len(size1) > block else _block_kernels.pp_one_block
        refinement = tuple(
            _block_kernels.Refinement(self.refine, self.exact_band, *self._geo.packed_shapes)
        )
        pairs = (size1, pose1, size2, pose2)
        coherence = self._geo.cache_args(cache, rows)
        totals, j = kernel(block, pairs, *self.model.pp_nets, refinement, out, *coherence)
        self._count(totals, "particle-particle pairs")
        if len(j):
            exact = np.empty((len(j), FEATURE_WIDTH))
            pairs = (size1[j], pose1[j], size2[j], pose2[j], exact)
            if cache is None:
                self._geo.particle_particle_into(*pairs)
            else:
                self._geo.particle_particle_cached_into(*pairs, cache, rows[j])
            out[j] = exact

    def _pp_support_into(self, size1, pose1, size2, pose2, out, cache=None, rows=None) -> None:
        """``particle_particle_into`` of a support-table pp model (``support_pairs``); the
        pairs beyond its band get the exact kernel in the same call (fallbacks), through
        their near-node lists cache[rows[i]] when a cache is given."""
        n, block = len(size1), block_rows(len(size1))
        pairs = (size1, pose1, size2, pose2, out)
        coherence = self._geo.cache_args(cache, rows)
        args = self.model.pp_support_args
        if n > block:
            k = _support_pair_kernels.pp_support_blocks(block, *args, *pairs, *coherence)
        else:
            k = _support_pair_kernels.pp_support_contacts(*args, *pairs, *coherence)
        self._count(np.array([n - k, 0, 0, k, 0]), "particle-particle pairs")

    def _pp_tangency_into(self, size1, pose1, size2, pose2, out, cache=None, rows=None) -> None:
        """``particle_particle_into`` of a tangency-table pp model (``tangency_table``); the
        pairs it leaves (uncertified cells, deeper than its band, unequal sizes) get the
        exact kernels in the same call (fallbacks), through their near-node lists
        cache[rows[i]] when a cache is given."""
        n, block = len(size1), block_rows(len(size1))
        pairs = (size1, pose1, size2, pose2, out)
        coherence = self._geo.cache_args(cache, rows)
        args = (*self.model.pp_tangency.kernel_args(), self._geo.packed_shapes)
        if n > block:
            k = _tangency_kernels.pp_tangency_blocks(block, *args, *pairs, *coherence)
        else:
            k = _tangency_kernels.pp_tangency_contacts(*args, *pairs, *coherence)
        self._count(np.array([n - k, 0, 0, k, 0]), "particle-particle pairs")

    def particle_wall_into(self, size, pose, wall, out: np.ndarray) -> None:
        """Fill ``out`` (n, 6) for walls ``wall`` (n, 2) = [alpha, d_o], without validation."""
        rows = block_rows(len(size))
        if self.model.pw_table is not None:
            if len(size) > rows:
                _block_kernels.pw_table_blocks(rows, size, pose, wall, self.model.pw_table, out)
            else:
                _net_kernels.pw_table_contacts(size, pose, wall, self.model.pw_table, out)
            self.evaluated_count += len(size)
            return
        kernel = _block_kernels.pw_blocks if len(size) > rows else _block_kernels.pw_one_block
        totals, j = kernel(rows, (size, pose, wall), *self.model.pw_nets, out)
        self._count(totals, "particle-wall pairs")
        if len(j):
            exact = np.empty((len(j), FEATURE_WIDTH))
            self._geo.particle_wall_into(size[j], pose[j], np.ascontiguousarray(wall[j]), exact)
            out[j] = exact

    def _count(self, totals: np.ndarray, what: str) -> None:
        """Add a call's totals (evaluated, refined, refined by the exact kernel, fallback,
        invalid outputs) to the resolver's counts; in strict mode, refuse fallback cases
        and NaN or infinite outputs."""
        evaluated, refined, exact, fallback, invalid = totals.tolist()
        if fallback and self.strict:
            raise InputError(
                f"{fallback} {what} outside the trained ranges {self.model.ranges} (strict mode)"
            )
        if invalid and self.strict:
            raise InputError(
                f"{invalid} {what} got NaN or infinite outputs from the nets of model "
                f"{self.model.manifest.get('name')!r} (strict mode)"
            )
        self.evaluated_count += evaluated
        self.refined_count += refined
        self.refine_exact_count += exact
        self.fallback_count += fallback
        self.invalid_count += invalid
