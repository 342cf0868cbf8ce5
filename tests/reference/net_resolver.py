"""Slow NetDEM reference: world pairs through frame.py, features.py and one float64 MLP
per net, written from the definitions (inference.py's docstring), independent of the
numba kernels and the stacked nets of ``mldem.ml.inference``.

``reference_pairs`` / ``reference_walls`` return (out (n, 6) in the records.py
kernel layout, code (n,) 0 apart / 1 nets / 2 fallback, margin (n,) the
classifier's logit difference z_touch - z_apart, +inf where a model with the
centre-line inputs calls the pair touching by its rule (radial gap < 0), NaN
where not evaluated; its hull-gap rule makes a pair apart, code 0). The hull
rule is decided here by shapely: convex hulls of 4096-point outlines, disjoint
(code 0) or, for a convex template, intersecting (margin +inf).
Fallback rows are left zero (the exact resolver fills them in the package).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon as ShapelyPolygon

from mldem.geometry.frame import pair_to_world, to_standard_pair, to_standard_wall, wall_to_world
from mldem.ml import export, features

TOL = 1e-9


def mlp(layers, x: np.ndarray, softmax: bool = False) -> np.ndarray:
    """One tanh MLP [(W (out, in), b)] on scaled inputs x (n, in), in the dtype of x and
    the layers; softmax probabilities for a classifier, else the linear outputs."""
    h = x
    for W, b in layers[:-1]:
        h = np.tanh(h @ W.T + b)
    W, b = layers[-1]
    z = h @ W.T + b
    if softmax:
        e = np.exp(z - z.max(axis=1, keepdims=True))
        return e / e.sum(axis=1, keepdims=True)
    return z


def _evaluate(model: export.LoadedModel, kind: str, inputs: np.ndarray):
    """(margin (n,), features (n, n_out) raw units) of all nets on raw inputs."""
    x = model.input_scalers[kind].forward(inputs)
    n_out = len(features.PP_OUTPUTS if kind == "pp" else features.PW_OUTPUTS)
    feats = np.zeros((len(x), n_out))
    margin = None
    for net in model.nets[kind]:
        z = mlp(net.layers, x)
        if net.name == "status":
            margin = z[:, 1] - z[:, 0]
        else:
            feats[:, net.columns] = net.output_scaler.inverse(z)
    return margin, feats


def reference_pairs(model: export.LoadedModel, s1, p1, s2, p2):
    n = len(s1)
    rel, cue, _, frame = to_standard_pair(s1, p1, s2, p2)
    rng = model.manifest["ranges"]["pp"]
    dist = np.hypot(cue[:, 0], cue[:, 1])
    outside = (rel > rng["rel_size"][1] * (1 + TOL)) | (
        dist < (rng["r_lower"][0] + rng["r_lower"][1] * rel) * (1 - TOL)
    )
    far = ~outside & (dist > rng["r_upper"][0] + rng["r_upper"][1] * rel)
    code = np.where(outside, 2, np.where(far, 0, 1))
    k = int(model.manifest["symmetry_order"])
    raw = np.column_stack([rel, cue])
    tables = model.centre_line_tables
    margin, f = _evaluate(model, "pp", features.pp_model_inputs(raw, k, tables))
    if tables is not None:  # centre-line rules: no classifier where the gaps decide
        gaps = features.centre_line_gaps(tables, rel, cue[:, 0], cue[:, 1], cue[:, 2])
        margin = np.where(gaps[:, 0] < 0.0, np.inf, margin)
        code = np.where((code == 1) & (gaps[:, 1] > 0.0), 0, code)
        if model.manifest["pp"].get("hull_rule"):
            band = (code == 1) & ~np.isinf(margin)
            overlap = hulls_intersect(model.shape, rel[band], cue[band])
            code[np.flatnonzero(band)[~overlap]] = 0
            if model.shape.is_convex:
                margin[np.flatnonzero(band)[overlap]] = np.inf
    if model.manifest["pp"].get("normal_sign") == "chord":
        f[:, 3:5] = features.pp_normal_chord_rule(f[:, 0:2], f[:, 3:5])
    normal = f[:, 3:5] / np.hypot(f[:, 3], f[:, 4])[:, None]
    point, normal, overlap = pair_to_world(frame, f[:, 0:2], normal, np.maximum(f[:, 2], 0.0))
    return _rows(n, code, margin, overlap, point, normal)


def hulls_intersect(shape, rel, cue) -> np.ndarray:
    """(n,) bool: does the object's convex hull meet that of the cue (size rel (n,),
    [x, y, theta] (n, 3))? shapely, 4096-point outlines."""
    hull = np.asarray(ShapelyPolygon(shape.boundary(4096)).convex_hull.exterior.coords)[:-1]
    cues = []
    for r, (x, y, th) in zip(rel, cue, strict=True):
        c, s = np.cos(th), np.sin(th)
        cues.append(ShapelyPolygon(r * hull @ np.array([[c, s], [-s, c]]) + (x, y)))
    return shapely.intersects(ShapelyPolygon(hull), np.array(cues, dtype=object))


def reference_walls(model: export.LoadedModel, s, p, alpha, d_o):
    n = len(s)
    a, d, frame = to_standard_wall(s, p, alpha, d_o)
    lo, hi = model.manifest["ranges"]["pw"]["distance"]
    outside = np.abs(d) < lo * (1 - TOL)
    code = np.where(outside, 2, np.where(np.abs(d) > hi, 0, 1))
    margin, f = _evaluate(model, "pw", features.pw_inputs(a, d))
    normal = -np.sign(d)[:, None] * np.column_stack([np.sin(a), -np.cos(a)])
    point, normal, overlap = wall_to_world(frame, f[:, 0:2], normal, np.maximum(f[:, 2], 0.0))
    return _rows(n, code, margin, overlap, point, normal)


def _rows(n, code, margin, overlap, point, normal):
    touching = (code == 1) & (margin > 0)
    out = np.zeros((n, 6))
    out[touching] = np.column_stack([np.ones(n), overlap, point, normal])[touching]
    return out, code, np.where(code == 1, margin, np.nan)
