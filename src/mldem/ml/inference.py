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
The classifier alone decides the status; a predicted overlap below zero on a
pair it calls touching is clipped to 0, and the predicted normal is
normalized to unit length.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import ContactBatch, GeometricResolver
from ..geometry.frame import pair_to_world, to_standard_pair, to_standard_wall, wall_to_world
from ..geometry.records import OUT_WIDTH
from ..geometry.resolver import pair_inputs, wall_inputs
from ..shapes import Shape
from . import export, features

_RANGE_TOL = 1e-9  # relative slack on the trained ranges


def _mlp(layers, x: np.ndarray, softmax: bool) -> np.ndarray:
    """Forward pass of one tanh MLP on scaled inputs (n, n_in) in the dtype of x."""
    h = x
    for W, b in layers[:-1]:
        h = np.tanh(h @ W.T + b)
    W, b = layers[-1]
    z = h @ W.T + b
    if softmax:
        z = z - z.max(axis=1, keepdims=True)
        e = np.exp(z)
        return e / e.sum(axis=1, keepdims=True)
    return z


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
        self._nets = {
            kind: [
                (n, [(W.astype(self.dtype), b.astype(self.dtype)) for W, b in n.layers])
                for n in nets
            ]
            for kind, nets in loaded.nets.items()
        }

    @classmethod
    def load(cls, path: str | Path, dtype=np.float32) -> NetworkModel:
        return cls(export.load_model(path), dtype)

    def predict(self, kind: str, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Status (n,) bool and features (n, m) (NaN where apart) for raw inputs (n, n_in).

        ``inputs`` as built by features.pp_inputs / pw_inputs. Regressors run
        only on the rows the classifier calls touching.
        """
        x = self.loaded.input_scalers[kind].forward(inputs).astype(self.dtype)
        n_out = len(features.PP_OUTPUTS if kind == "pp" else features.PW_OUTPUTS)
        feats = np.full((len(x), n_out), np.nan)
        status_layers = next(la for n, la in self._nets[kind] if n.name == "status")
        status = _mlp(status_layers, x, True)[:, 1] > 0.5
        idx = np.flatnonzero(status)
        if not len(idx):
            return status, feats
        xt = x[idx]
        for net, layers in self._nets[kind]:
            if net.name == "status":
                continue
            y = _mlp(layers, xt, False).astype(float)
            feats[idx[:, None], np.asarray(net.columns)[None, :]] = net.output_scaler.inverse(y)
        if kind == "pp" and self.manifest["pp"].get("normal_sign") == "chord":
            # nets predict the centroid-side normal; re-apply the labels' rule (features.py)
            feats[idx, 3:5] = features.pp_normal_chord_rule(feats[idx, 0:2], feats[idx, 3:5])
        return status, feats

    def predict_pp_raw(self, raw: np.ndarray):
        """Predict from raw standardized descriptors (n, 4) [rel, x, y, theta]."""
        return self.predict(
            "pp", features.pp_inputs(raw[:, 0], raw[:, 1], raw[:, 2], raw[:, 3], self.symmetry)
        )

    def predict_pw_raw(self, raw: np.ndarray):
        """Predict from raw standardized descriptors (n, 2) [alpha, d]."""
        return self.predict("pw", features.pw_inputs(raw[:, 0], raw[:, 1]))


def _shipped_dirs() -> list[Path]:
    dirs = []
    if os.environ.get("MLDEM_MODELS"):
        dirs.append(Path(os.environ["MLDEM_MODELS"]))
    dirs.append(Path(__file__).resolve().parents[3] / "models")  # source checkout
    return dirs


def resolve_model_path(path_or_name: str | Path) -> Path:
    """A model directory from a path, or the name of a shipped model (e.g. "ellipse-0.5")."""
    p = Path(path_or_name)
    if p.is_dir():
        return p
    for d in _shipped_dirs():
        if (d / str(path_or_name)).is_dir():
            return d / str(path_or_name)
    shipped = sorted(
        q.name for d in _shipped_dirs() if d.is_dir() for q in d.iterdir() if q.is_dir()
    )
    raise InputError(
        f"model {str(path_or_name)!r} is neither a directory nor a shipped model "
        f"(shipped: {shipped})"
    )


def _subframe(frame, idx: np.ndarray):
    """The rows ``idx`` of a StandardFrame."""
    return type(frame)(frame.origin[idx], frame.angle[idx], frame.scale[idx], frame.swapped[idx])


def _store_rows(out: np.ndarray, rows, overlap, point, normal) -> None:
    """Write touching contacts into rows of a kernel-layout (n, 6) array (records.py)."""
    out[rows, 0] = 1.0
    out[rows, 1] = overlap
    out[rows, 2:4] = point
    out[rows, 4:6] = normal


class NetworkResolver:
    """Learned contact resolver with the GeometricResolver's interface (paper Sections 3-4).

    ``particle_particle(size1, pose1, size2, pose2)`` and ``particle_wall(size, pose,
    alpha, d_o)`` return a Contact / None for scalar input, a ContactBatch for
    arrays. ``fallback_count`` counts pairs resolved exactly because they fell
    outside the trained ranges; ``strict=True`` raises InputError instead.
    """

    def __init__(self, model: NetworkModel, strict: bool = False, shape: Shape | None = None):
        if shape is not None and shape != model.shape:
            raise InputError(
                f"model {model.manifest.get('name')!r} was trained for {model.shape!r} "
                f"(hash {model.shape.shape_hash()}), not for {shape!r} (hash {shape.shape_hash()})"
            )
        self.model = model
        self.strict = bool(strict)
        self.shapes: tuple[Shape, Shape] = (model.shape, model.shape)
        self.fallback_count = 0
        self.evaluated_count = 0
        self._geo = GeometricResolver(model.shape)

    @classmethod
    def load(
        cls,
        path_or_name: str | Path,
        strict: bool = False,
        shape: Shape | None = None,
        dtype=np.float32,
    ) -> NetworkResolver:
        """Load a model directory or shipped model; ``shape`` (optional) must match the model's."""
        return cls(NetworkModel.load(resolve_model_path(path_or_name), dtype), strict, shape)

    def __repr__(self) -> str:
        return f"NetworkResolver({self.model.manifest.get('name')!r}, {self.model.shape!r})"

    def for_pair(self, shape1: Shape, shape2: Shape) -> NetworkResolver:
        """This resolver when both shapes are the model's; InputError otherwise."""
        if shape1 == self.model.shape and shape2 == self.model.shape:
            return self
        raise InputError(
            f"NetworkResolver model {self.model.manifest.get('name')!r} covers only "
            f"{self.model.shape!r} pairs, not ({shape1!r}, {shape2!r})"
        )

    def reset_counts(self) -> None:
        self.fallback_count = 0
        self.evaluated_count = 0

    def _fallback(self, mask: np.ndarray, what: str) -> None:
        n = int(mask.sum())
        if n and self.strict:
            raise InputError(
                f"{n} {what} outside the trained ranges {self.model.ranges} (strict mode)"
            )
        self.fallback_count += n

    def particle_particle(self, size1, pose1, size2, pose2):
        """Contact between particle 1 and particle 2 (sizes in metres, poses (x, y, angle))."""
        s1, p1, s2, p2, scalar = pair_inputs(size1, pose1, size2, pose2)
        n = len(s1)
        rel, cue, _, frame = to_standard_pair(s1, p1, s2, p2)
        dist = np.hypot(cue[:, 0], cue[:, 1])
        rng = self.model.ranges["pp"]
        r_lower = rng["r_lower"][0] + rng["r_lower"][1] * rel
        r_upper = rng["r_upper"][0] + rng["r_upper"][1] * rel
        outside = (rel > rng["rel_size"][1] * (1 + _RANGE_TOL)) | (
            dist < r_lower * (1 - _RANGE_TOL)
        )
        far = (dist > r_upper) & ~outside
        self._fallback(outside, "particle-particle pairs")
        out = np.zeros((n, OUT_WIDTH))
        use = np.flatnonzero(~outside & ~far)
        self.evaluated_count += len(use)
        if len(use):
            status, f = self.model.predict_pp_raw(np.column_stack([rel[use], cue[use]]))
            i = use[status]
            f = f[status]
            normal = f[:, 3:5] / np.hypot(f[:, 3], f[:, 4])[:, None]
            point, normal, overlap = pair_to_world(
                _subframe(frame, i), f[:, 0:2], normal, np.maximum(f[:, 2], 0.0)
            )
            _store_rows(out, i, overlap, point, normal)
        if outside.any():
            j = np.flatnonzero(outside)
            exact = np.zeros((len(j), OUT_WIDTH))
            self._geo.particle_particle_into(s1[j], p1[j], s2[j], p2[j], exact)
            out[j] = exact
        batch = ContactBatch.from_kernel_output(out, p1[:, :2], p2[:, :2])
        return batch[0] if scalar else batch

    def particle_wall(self, size, pose, alpha, d_o):
        """Contact between a particle and the wall x sin(alpha) - y cos(alpha) - d_o = 0."""
        s, p, wall, scalar = wall_inputs(size, pose, alpha, d_o)
        n, al, do = len(s), wall[:, 0], wall[:, 1]
        a_local, d_local, frame = to_standard_wall(s, p, al, do)
        dist = np.abs(d_local)
        lo, hi = self.model.ranges["pw"]["distance"]
        outside = dist < lo * (1 - _RANGE_TOL)
        far = (dist > hi) & ~outside
        self._fallback(outside, "particle-wall pairs")
        out = np.zeros((n, OUT_WIDTH))
        use = np.flatnonzero(~outside & ~far)
        self.evaluated_count += len(use)
        if len(use):
            status, f = self.model.predict_pw_raw(np.column_stack([a_local[use], d_local[use]]))
            i = use[status]
            f = f[status]
            # normal toward the particle: from the wall's foot point back to the origin
            sign = -np.sign(d_local[i])[:, None]
            normal = sign * np.column_stack([np.sin(a_local[i]), -np.cos(a_local[i])])
            point, normal, overlap = wall_to_world(
                _subframe(frame, i), f[:, 0:2], normal, np.maximum(f[:, 2], 0.0)
            )
            _store_rows(out, i, overlap, point, normal)
        if outside.any():
            j = np.flatnonzero(outside)
            exact = np.zeros((len(j), OUT_WIDTH))
            self._geo.particle_wall_into(s[j], p[j], np.ascontiguousarray(wall[j]), exact)
            out[j] = exact
        batch = ContactBatch.from_kernel_output(out, p[:, :2], None)
        return batch[0] if scalar else batch
