"""Evaluation of a trained model (paper Section 4): accuracy, MAE, figures 9-12 and 32.

Metrics follow the paper: status accuracy is the share of samples whose
contact status is predicted correctly; feature MAEs are taken over samples
that are touching and predicted touching, in the standardized frame (object of
unit size). ``pp_refined`` scores the refined resolver (exact features searched
from the nets' contact point) the same way. Fig. 9 (accuracy vs training-set
size) retrains the particle-wall classifier on subsets and needs torch;
everything else is numpy + matplotlib.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import export, features
from .inference import NetworkModel, NetworkResolver
from .sampling import Dataset, SamplingConfig, make_dataset


def _names(kind: str) -> tuple[str, ...]:
    return features.PP_OUTPUTS if kind == "pp" else features.PW_OUTPUTS


def predict_split(model: NetworkModel, dataset: Dataset, kind: str, part: str):
    """(raw, true status, true targets, predicted status, predicted targets) of one split."""
    raw, status, targets = dataset.split(kind, part)
    pred = model.predict_pp_raw(raw) if kind == "pp" else model.predict_pw_raw(raw)
    return raw, status.astype(bool), targets, pred[0], pred[1]


def split_metrics(status, targets, pstatus, ptargets, kind: str) -> dict:
    """Accuracy (%), confusion counts and per-feature MAE of one split."""
    both = status & pstatus
    err = np.abs(ptargets[both] - targets[both])
    m = {
        "n": int(len(status)),
        "status_accuracy_percent": float(100.0 * np.mean(status == pstatus))
        if len(status)
        else None,
        "false_contacts": int(np.sum(~status & pstatus)),
        "missed_contacts": int(np.sum(status & ~pstatus)),
        "n_regression": int(both.sum()),
        "mae": {
            n: float(err[:, i].mean()) if len(err) else None for i, n in enumerate(_names(kind))
        },
        "max_abs_error": {
            n: float(err[:, i].max()) if len(err) else None for i, n in enumerate(_names(kind))
        },
    }
    if kind == "pp" and len(err):
        m["mae"]["point"] = float(err[:, 0:2].mean())
        m["mae"]["normal"] = float(err[:, 3:5].mean())
    elif len(err):
        m["mae"]["point"] = float(err[:, 0:2].mean())
    return m


def feature_errors(got, want, size: np.ndarray) -> dict:
    """Feature errors of ``got`` against ``want`` (ContactBatch) on the pairs touching in
    both, lengths in units of ``size`` (n,) (the smaller particle's size): mean absolute
    errors of overlap, point (per coordinate) and normal (per component), and the fraction
    of those pairs whose features all agree within 1e-9."""
    both = got.touching & want.touching
    if not np.any(both):
        return {"overlap_mae": None, "point_mae": None, "normal_mae": None,
                "features_within_1e-9": None}  # fmt: skip
    scale = size[both]
    d_overlap = np.abs(got.overlap[both] - want.overlap[both]) / scale
    d_point = np.abs(got.point[both] - want.point[both]) / scale[:, None]
    d_normal = np.abs(got.normal[both] - want.normal[both])
    worst = np.maximum(d_overlap, np.maximum(d_point.max(axis=1), d_normal.max(axis=1)))
    return {
        "overlap_mae": float(d_overlap.mean()),
        "point_mae": float(d_point.mean()),
        "normal_mae": float(d_normal.mean()),
        "features_within_1e-9": float(np.mean(worst <= 1e-9)),
    }


def compute_metrics(model: NetworkModel, dataset: Dataset) -> dict:
    """Metrics for pp and pw, train and test."""
    out = {}
    for kind in ("pp", "pw"):
        out[kind] = {}
        for part in ("train", "test"):
            raw, s, t, ps, pt = predict_split(model, dataset, kind, part)
            out[kind][part] = split_metrics(s, t, ps, pt, kind)
            if kind == "pp" and model.centre_line_tables is not None:
                out[kind][part].update(_rule_metrics(model, raw, s, ps))
    return out


def refined_metrics(model: NetworkModel, dataset: Dataset, part: str = "test") -> dict:
    """pp metrics of the refined resolver (``NetworkResolver(refine=True)``: the nets'
    status, exact features searched from their contact point) on one split, in the
    standardized frame, plus the share of the refined pairs (those the nets call touching)
    that needed the exact kernel."""
    raw, status, targets = dataset.split("pp", part)
    resolver = NetworkResolver(model, refine=True)
    got = resolver.particle_particle(1.0, np.zeros(3), raw[:, 0], raw[:, 1:4])
    predicted = np.column_stack([got.point, got.overlap, got.normal])
    m = split_metrics(status.astype(bool), targets, got.touching, predicted, "pp")
    m["refine_exact_percent"] = float(
        100.0 * resolver.refine_exact_count / max(resolver.refined_count, 1)
    )
    return {part: m}


def _rule_metrics(model: NetworkModel, raw, status, pstatus) -> dict:
    """Shares of pairs the centre-line (and hull) rules decide, and the classifier's accuracy
    on the rest."""
    inputs = features.pp_model_inputs(raw, model.symmetry, model.centre_line_tables)
    ruled_touching, ruled_apart = features.centre_line_rules(inputs, model.hull_rule)
    band = ~(ruled_touching | ruled_apart)
    return {
        "ruled_touching_percent": float(100.0 * ruled_touching.mean()),
        "ruled_apart_percent": float(100.0 * ruled_apart.mean()),
        "band_percent": float(100.0 * band.mean()),
        "classifier_accuracy_percent_in_band": (
            float(100.0 * np.mean(status[band] == pstatus[band])) if band.any() else None
        ),
    }


def dataset_for(model: NetworkModel, data: str | Path | None, progress: bool = True) -> Dataset:
    """The model's dataset: from ``data`` if given, else regenerated from the manifest's seed."""
    if data is not None and Path(data).exists():
        ds = Dataset.load(data)
        if ds.shape != model.shape:
            from ..errors import InputError

            raise InputError(
                f"dataset {str(data)!r} is for {ds.shape!r}, model for {model.shape!r}"
            )
        return ds
    cfg = model.manifest.get("training", {}).get("dataset", {}).get("config")
    try:
        config = SamplingConfig(**cfg)
    except TypeError:  # None or other fields: a hand-made or damaged manifest
        from ..errors import InputError

        raise InputError(
            f"model {model.manifest.get('name')!r}: its manifest's training.dataset.config "
            f"= {cfg!r} is no sampling config; pass --data DIR"
        ) from None
    return make_dataset(model.shape, config, progress=progress)


# -- figures ---------------------------------------------------------------------------


def _outline(shape, size, pose, n=300):
    c, s = np.cos(pose[2]), np.sin(pose[2])
    pts = shape.boundary(n) * size
    pts = pts @ np.array([[c, s], [-s, c]]) + np.asarray(pose[:2])
    return np.vstack([pts, pts[:1]])


def fig_parity(model, dataset, out: Path, max_points: int = 20000) -> list[Path]:
    """Figs. 11-12: predicted vs true features, training and testing sets."""
    import matplotlib.pyplot as plt

    paths = []
    for kind in ("pp", "pw"):
        names = _names(kind)
        fig, axes = plt.subplots(2, len(names), figsize=(3.0 * len(names), 6.0), squeeze=False)
        for row, part in enumerate(("train", "test")):
            _, s, t, ps, pt = predict_split(model, dataset, kind, part)
            both = np.flatnonzero(s & ps)[:max_points]
            for i, n in enumerate(names):
                ax = axes[row, i]
                ax.plot(t[both, i], pt[both, i], ".", ms=1.0, alpha=0.5)
                lim = [np.nanmin(t[both, i]), np.nanmax(t[both, i])] if len(both) else [0, 1]
                ax.plot(lim, lim, "k-", lw=0.6)
                ax.set_title(f"{part}: {n}", fontsize=9)
                ax.set_xlabel("ground truth", fontsize=8)
                ax.set_ylabel("predicted", fontsize=8)
        source = "support table" if kind == "pw" and model.pw_table is not None else "nets"
        fig.suptitle(f"{kind} regression by {source} ({'Fig. 12' if kind == 'pp' else 'Fig. 11'})")
        fig.tight_layout()
        p = out / f"parity_{kind}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def fig_misclassified(model, dataset, out: Path) -> Path:
    """Fig. 10: a missed and a false contact for pp and pw (test set), when there are any."""
    import matplotlib.pyplot as plt

    shape = model.shape
    fig, axes = plt.subplots(2, 2, figsize=(8, 8))
    for row, kind in enumerate(("pw", "pp")):
        raw, s, _, ps, _ = predict_split(model, dataset, kind, "test")
        for col, (label, mask) in enumerate(
            (("true contact predicted apart", s & ~ps), ("apart predicted in contact", ~s & ps))
        ):
            ax = axes[row, col]
            ax.set_aspect("equal")
            ax.set_title(f"{kind}: {label} ({int(mask.sum())} cases)", fontsize=9)
            idx = np.flatnonzero(mask)
            ax.plot(*_outline(shape, 1.0, (0, 0, 0)).T, "b-")
            if not len(idx):
                continue
            r = raw[idx[0]]
            if kind == "pp":
                ax.plot(*_outline(shape, r[0], (r[1], r[2], r[3])).T, "r-")
            else:
                a, d = r
                t = np.linspace(-1.5, 1.5, 2)
                foot = d * np.array([np.sin(a), -np.cos(a)])
                along = np.array([np.cos(a), np.sin(a)])
                ax.plot(foot[0] + t * along[0], foot[1] + t * along[1], "k-")
                ax.set_xlim(-1.2, 1.2)
                ax.set_ylim(-1.2, 1.2)
    fig.tight_layout()
    p = out / "misclassified.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def fig_relative_overlap_error(model, dataset, out: Path) -> Path:
    """Fig. 32: relative overlap error vs true overlap, testing set."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for kind, col in (("pw", 2), ("pp", 2)):
        _, s, t, ps, pt = predict_split(model, dataset, kind, "test")
        both = s & ps & (t[:, col] > 0)
        rel = np.abs(pt[both, col] - t[both, col]) / t[both, col]
        ax.loglog(t[both, col], rel, ".", ms=1.0, alpha=0.4, label=kind)
    ax.set_xlabel("true overlap (object of unit size)")
    ax.set_ylabel("relative overlap error")
    ax.legend()
    fig.tight_layout()
    p = out / "overlap_relative_error.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def size_study(dataset: Dataset, sizes, max_epochs: int = 200, seed: int = 0) -> list[dict]:
    """Fig. 9 data: pw classifier accuracy (test set) when trained on the first n samples. torch."""
    from .nets import NetSpec
    from .train import TrainConfig, fit_net, predict

    raw, status, _ = dataset.split("pw", "train")
    traw, tstatus, _ = dataset.split("pw", "test")
    x_all = features.pw_inputs(raw[:, 0], raw[:, 1])
    scaler = features.MinMaxScaler.fit(x_all)
    xt = scaler.forward(features.pw_inputs(traw[:, 0], traw[:, 1]))
    spec = NetSpec(3, 2, (15, 15, 15), "softmax")
    rows = []
    for n in sizes:
        n = int(min(n, len(raw)))
        y = np.column_stack([~status[:n], status[:n]]).astype(float)
        res = fit_net(spec, scaler.forward(x_all[:n]), y, TrainConfig(max_epochs=max_epochs), seed)
        acc = float(100.0 * np.mean((predict(spec, res.theta, xt)[:, 1] > 0.5) == tstatus))
        rows.append({"n_train": n, "test_accuracy_percent": acc, "epochs": res.epochs})
    return rows


def fig_size_study(rows: list[dict], out: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    ax.semilogx([r["n_train"] for r in rows], [r["test_accuracy_percent"] for r in rows], "o-")
    ax.set_xlabel("training samples (particle-wall)")
    ax.set_ylabel("test accuracy of contact status (%)")
    ax.set_title("Fig. 9")
    fig.tight_layout()
    p = out / "accuracy_vs_size.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def evaluate_model(
    model_path: str | Path,
    out: str | Path,
    data: str | Path | None = None,
    figures: bool = True,
    sizes: list[int] | None = None,
    size_epochs: int = 200,
    store_in_manifest: bool = True,
    progress: bool = True,
) -> dict:
    """Write metrics.json (and figures) under ``out``; optionally copy metrics into the manifest."""
    model = NetworkModel.load(model_path, dtype=np.float32)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dataset = dataset_for(model, data, progress)
    metrics = compute_metrics(model, dataset)
    if model.pp_tables is None:  # a support-table model has no nets to refine
        metrics["pp_refined"] = refined_metrics(model, dataset)
    else:
        metrics["pp_table"] = model.manifest.get("metrics", {}).get("pp_table")
    metrics["dtype"] = "float32"
    if figures:
        fig_parity(model, dataset, out)
        fig_misclassified(model, dataset, out)
        fig_relative_overlap_error(model, dataset, out)
    if sizes:
        rows = size_study(dataset, sizes, size_epochs)
        metrics["accuracy_vs_size_pw"] = rows
        if figures:
            fig_size_study(rows, out)
    elif "accuracy_vs_size_pw" in model.manifest.get("metrics", {}):
        # the size study retrains classifiers from scratch on the same dataset, so it does
        # not depend on the shipped nets: keep an earlier one
        metrics["accuracy_vs_size_pw"] = model.manifest["metrics"]["accuracy_vs_size_pw"]
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    if store_in_manifest:
        export.update_metrics(model_path, metrics)
    return metrics
