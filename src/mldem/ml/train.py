"""Training of the NetDEM nets: Levenberg-Marquardt like MATLAB trainlm, Adam, L-BFGS [torch].

``fit_net`` trains one net on scaled inputs/targets with a 90/10 train/validation
split of the training half (Table 1). ``train_model`` trains the paper's ten
nets (1 classifier + 5 regressors particle-particle, 1 + 3 particle-wall) from
a Dataset and writes a model directory through ``export``.

LM (trainlm): per epoch, J^T J and J^T e are accumulated over chunks of rows
(bounded memory), the step solves (J^T J + mu I) dx = -J^T e; a step that
lowers the training MSE is taken and mu /= 10, otherwise mu *= 10 and the
step is retried; training stops at max_epochs, mu > mu_max, gradient below
min_grad, a time limit, or max_fail consecutive epochs without a new best
validation MSE, and returns the weights of the best validation epoch.
The classifier is trained by LM on MSE of the softmax outputs (as patternnet
with trainlm), or with cross-entropy when Adam/L-BFGS is chosen.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..errors import InputError
from . import export, features, wall_table
from .hull_rule import HullRule
from .nets import NetSpec, forward, init_params, jacobian, residual_outputs, unflatten
from .sampling import Dataset, pp_radius_bounds, pw_distance_bounds


def _one_line(exc: ValidationError) -> str:
    """A pydantic ValidationError of TrainConfig as one line: "field: what is allowed, got
    value" per error, "; "-separated."""
    parts = []
    for err in exc.errors():
        field_name = ".".join(str(part) for part in err["loc"])
        if err["type"] == "value_error":  # our own validators' messages name the value
            message = str(err["ctx"]["error"])
        elif err["type"] == "extra_forbidden":
            message = f"unknown training option, got {err['input']!r}"
        else:
            message = f"{err['msg'][0].lower()}{err['msg'][1:]}, got {err['input']!r}"
        parts.append(f"{field_name}: {message}" if field_name else message)
    return "; ".join(parts)


Optimizer = Literal["lm", "adam", "lbfgs"]


class TrainConfig(BaseModel):
    """Training settings; defaults are the paper's Table 1 / MATLAB trainlm defaults.

    Validated on construction (pydantic, unknown fields refused): a bad value raises
    InputError naming the field, the value and what is allowed. Frozen: ``replaced``
    gives a validated copy with other values.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    optimizer: Optimizer = "lm"
    hidden: tuple[int, ...] = (15, 15, 15)
    classifier_hidden: tuple[int, ...] | None = None  # None: same as ``hidden``
    shared_regressor: bool = False  # one multi-output regressor instead of one per feature
    max_epochs: int = Field(5000, ge=1)
    max_fail: int = Field(10, ge=1)  # epochs without a new best validation MSE
    val_fraction: float = Field(0.1, gt=0.0, lt=1.0)
    mu: float = Field(1e-3, gt=0.0)  # initial LM damping, below mu_max
    mu_dec: float = 0.1
    mu_inc: float = 10.0
    mu_max: float = 1e10
    min_grad: float = 1e-7
    chunk: int = Field(16384, ge=1)  # rows of J held at once
    time_limit_s: float | None = None  # per net
    max_train: int | None = None  # cap on training rows per net (None: all)
    lr: float = Field(1e-3, gt=0.0)  # Adam
    batch_size: int = Field(256, ge=1)  # Adam
    classifier_loss: Literal["mse", "ce"] = "mse"  # softmax MSE or cross-entropy (not LM)
    classifier_optimizer: Optimizer | None = None  # None: same as ``optimizer``
    max_train_classifier: int | None = None  # None: same as ``max_train``
    centre_line: bool = False  # pp centre-line gap inputs and rules (features docstring)
    # "nets", or "support_table": walls from a table, no pw nets (wall_table)
    pw_method: Literal[wall_table.PW_METHODS] = "nets"
    hull_rule: bool = False  # with centre_line: the hull rule decides more pairs (hull_rule)
    seed: int = 0
    threads: int | None = None

    def __init__(self, **options: Any) -> None:
        try:
            super().__init__(**options)
        except ValidationError as exc:
            raise InputError(_one_line(exc)) from None

    @field_validator("hidden", "classifier_hidden")
    @classmethod
    def _positive_widths(cls, widths: tuple[int, ...] | None) -> tuple[int, ...] | None:
        if widths is not None and (not widths or any(h < 1 for h in widths)):
            raise ValueError(f"hidden layer widths must be positive integers, got {widths!r}")
        return widths

    @model_validator(mode="after")
    def _consistent(self) -> TrainConfig:
        if self.hull_rule and not self.centre_line:
            raise ValueError("hull_rule needs centre_line (it acts on the pairs the gaps leave)")
        if self.classifier_loss == "ce" and (self.classifier_optimizer or self.optimizer) == "lm":
            raise ValueError(
                "classifier_loss 'ce' needs optimizer adam or lbfgs (LM is least squares)"
            )
        if not self.mu < self.mu_max:
            raise ValueError(
                f"mu (initial LM damping) must be in (0, {self.mu_max}), got {self.mu}"
            )
        return self

    def replaced(self, **changes: Any) -> TrainConfig:
        """A validated copy with ``changes`` applied."""
        return TrainConfig(**{**self.model_dump(), **changes})


@dataclass
class FitResult:
    theta: torch.Tensor
    epochs: int
    stop: str
    best_epoch: int
    train_mse: float
    val_mse: float
    seconds: float
    history: list = field(default_factory=list)


def _mse(spec, theta, x, y, chunk) -> float:
    total = 0.0
    for i in range(0, len(x), chunk):
        e = residual_outputs(spec, theta, x[i : i + chunk]) - y[i : i + chunk]
        total += float((e * e).sum())
    return total / y.numel()


def _targets(spec: NetSpec, y: torch.Tensor) -> torch.Tensor:
    """Least-squares targets matching residual_outputs (sqrt(2) * one-hot[:, 1] for classifiers)."""
    return math.sqrt(2.0) * y[:, 1:2] if spec.output == "softmax" else y


class _EarlyStop:
    """Best-validation tracking, per-epoch log and the stop rules shared by all optimizers
    (trainlm-style: stop after ``max_fail`` epochs without a new best, or past the time limit)."""

    def __init__(self, cfg: TrainConfig, log, t0: float, val0: float, theta0):
        self.cfg, self.log, self.t0 = cfg, log, t0
        self.best = (val0, theta0.clone(), 0)
        self.fails = 0
        self.history: list[dict] = []

    def end_epoch(self, epoch: int, theta, perf: float, val: float, **extra) -> str | None:
        """Record one epoch; return the stop reason, or None to go on."""
        if val < self.best[0]:
            self.best, self.fails = (val, theta.clone(), epoch), 0
        else:
            self.fails += 1
        rec = {"epoch": epoch, "train_mse": perf, "val_mse": val, **extra,
               "seconds": time.perf_counter() - self.t0}  # fmt: skip
        self.history.append(rec)
        if self.log:
            self.log(rec)
        if self.fails >= self.cfg.max_fail:
            return "validation"
        limit = self.cfg.time_limit_s
        if limit is not None and time.perf_counter() - self.t0 > limit:
            return "time_limit"
        return None

    def result(self, epoch: int, stop: str, perf: float) -> FitResult:
        val, theta, best_epoch = self.best
        seconds = time.perf_counter() - self.t0
        return FitResult(theta, epoch, stop, best_epoch, perf, val, seconds, self.history)


def _fit_lm(spec, theta, xt, yt, xv, yv, cfg: TrainConfig, log, t0) -> FitResult:
    P = spec.n_params
    eye = torch.eye(P, dtype=torch.float64)
    mu = cfg.mu
    perf = _mse(spec, theta, xt, yt, cfg.chunk)
    tracker = _EarlyStop(cfg, log, t0, _mse(spec, theta, xv, yv, cfg.chunk), theta)
    stop, epoch = None, 0
    for epoch in range(1, cfg.max_epochs + 1):
        jj = torch.zeros(P, P, dtype=torch.float64)
        je = torch.zeros(P, dtype=torch.float64)
        for i in range(0, len(xt), cfg.chunk):
            f, J = jacobian(spec, theta, xt[i : i + cfg.chunk])
            J = J.reshape(-1, P)
            e = (f - yt[i : i + cfg.chunk]).reshape(-1)
            jj += J.T @ J
            je += J.T @ e
        grad = float(2.0 * je.norm() / yt.numel())
        if grad < cfg.min_grad:
            stop = "min_grad"
            break
        while mu <= cfg.mu_max:
            try:
                step = torch.linalg.solve(jj + mu * eye, je)
            except RuntimeError:
                mu *= cfg.mu_inc
                continue
            trial = theta - step
            perf2 = _mse(spec, trial, xt, yt, cfg.chunk)
            if perf2 < perf:
                theta, perf = trial, perf2
                mu = max(mu * cfg.mu_dec, 1e-20)
                break
            mu *= cfg.mu_inc
        if mu > cfg.mu_max:
            stop = "mu_max"
            break
        val = _mse(spec, theta, xv, yv, cfg.chunk)
        stop = tracker.end_epoch(epoch, theta, perf, val, mu=mu, grad=grad)
        if stop:
            break
    return tracker.result(epoch, stop or "max_epochs", perf)


def _loss_fn(spec: NetSpec, cfg: TrainConfig, theta, x, y):
    if spec.output == "softmax" and cfg.classifier_loss == "ce":
        layers = unflatten(spec, theta)
        a = x
        for W, b in layers[:-1]:
            a = torch.tanh(a @ W.T + b)
        W, b = layers[-1]
        return torch.nn.functional.cross_entropy(a @ W.T + b, y.argmax(dim=1))
    e = residual_outputs(spec, theta, x) - _targets(spec, y)
    return (e * e).mean()


def _fit_torch_opt(spec, theta, xt, yt, xv, yv, cfg: TrainConfig, log, t0, gen) -> FitResult:
    theta = theta.clone().requires_grad_(True)
    lbfgs = cfg.optimizer == "lbfgs"
    opt = (
        torch.optim.LBFGS([theta], max_iter=20, history_size=50, line_search_fn="strong_wolfe")
        if lbfgs
        else torch.optim.Adam([theta], lr=cfg.lr)
    )
    yvt = _targets(spec, yv)
    tracker = _EarlyStop(cfg, log, t0, math.inf, theta.detach())
    stop, epoch = None, 0
    for epoch in range(1, cfg.max_epochs + 1):
        if lbfgs:

            def closure():
                opt.zero_grad()
                loss = _loss_fn(spec, cfg, theta, xt, yt)
                loss.backward()
                return loss

            opt.step(closure)
        else:
            order = torch.randperm(len(xt), generator=gen)
            for i in range(0, len(xt), cfg.batch_size):
                idx = order[i : i + cfg.batch_size]
                opt.zero_grad()
                _loss_fn(spec, cfg, theta, xt[idx], yt[idx]).backward()
                opt.step()
        with torch.no_grad():
            th = theta.detach()
            perf = _mse(spec, th, xt, _targets(spec, yt), cfg.chunk)
            val = _mse(spec, th, xv, yvt, cfg.chunk)
        stop = tracker.end_epoch(epoch, th, perf, val)
        if stop:
            break
    return tracker.result(epoch, stop or "max_epochs", perf)


def classifier_config(cfg: TrainConfig) -> TrainConfig:
    """The settings the status classifier trains with (its own optimizer and row cap)."""
    return cfg.replaced(
        optimizer=cfg.classifier_optimizer or cfg.optimizer,
        max_train=cfg.max_train_classifier if cfg.max_train_classifier else cfg.max_train,
    )


def fit_net(
    spec: NetSpec,
    x: np.ndarray,
    y: np.ndarray,
    cfg: TrainConfig,
    seed: int = 0,
    log: Callable[[dict], None] | None = None,
    theta0: torch.Tensor | None = None,
) -> FitResult:
    """Train one net on scaled inputs x (n, n_in) and targets y (n, n_out), deterministic in seed.

    Classifier targets are one-hot (n, 2). 10 % (val_fraction) of the rows validate.
    """
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(x))
    if cfg.max_train is not None:
        order = order[: cfg.max_train]
    n_val = max(1, int(round(cfg.val_fraction * len(order))))
    xt_ = torch.as_tensor(x, dtype=torch.float64)
    yt_ = torch.as_tensor(y, dtype=torch.float64)
    vi, ti = torch.as_tensor(order[:n_val]), torch.as_tensor(order[n_val:])
    gen = torch.Generator().manual_seed(int(seed))
    theta = init_params(spec, gen)
    if theta0 is not None:  # warm start (resume training)
        if theta0.shape != theta.shape:
            raise InputError(
                f"warm-start weights have {theta0.numel()} values, net needs {len(theta)}"
            )
        theta = theta0.to(torch.float64).clone()
    t0 = time.perf_counter()
    if cfg.optimizer == "lm":
        return _fit_lm(
            spec, theta, xt_[ti], _targets(spec, yt_[ti]), xt_[vi], _targets(spec, yt_[vi]),
            cfg, log, t0,
        )  # fmt: skip
    return _fit_torch_opt(spec, theta, xt_[ti], yt_[ti], xt_[vi], yt_[vi], cfg, log, t0, gen)


def predict(spec: NetSpec, theta: torch.Tensor, x: np.ndarray) -> np.ndarray:
    """Torch forward pass on scaled inputs (n, n_in) -> (n, n_out) numpy (softmax if classifier)."""
    with torch.no_grad():
        return forward(spec, theta, torch.as_tensor(x, dtype=torch.float64)).numpy()


def theta_to_layers(spec: NetSpec, theta: torch.Tensor) -> list[tuple[np.ndarray, np.ndarray]]:
    """Flat parameters -> [(W (out, in), b (out,)), ...] as numpy float64 arrays."""
    return [
        (W.detach().numpy().copy(), b.detach().numpy().copy()) for W, b in unflatten(spec, theta)
    ]


def _one_hot(status: np.ndarray) -> np.ndarray:
    return np.column_stack([~status, status]).astype(float)


def _net_plan(kind: str, cfg: TrainConfig) -> list[tuple[str, list[int]]]:
    names = features.PP_OUTPUTS if kind == "pp" else features.PW_OUTPUTS
    if cfg.shared_regressor:
        return [("features", list(range(len(names))))]
    return [(n, [i]) for i, n in enumerate(names)]


def train_model(
    dataset: Dataset,
    cfg: TrainConfig,
    out: str | Path,
    log_path: str | Path | None = None,
    progress: bool = True,
    name: str | None = None,
    only: set[str] | None = None,
    resume: bool = False,
) -> Path:
    """Train the classifier and regressors for pp and pw (pw only with ``pw_method``
    "nets"), write a model directory ``out``.

    Regressors see only the touching training samples. With ``only`` (e.g.
    {"pp/status"}) the other nets are kept from the model already in ``out``,
    which must have been trained on the same dataset; ``resume`` starts the
    retrained nets from their weights there instead of a fresh initialization
    (same architecture needed). Returns ``out``.
    """
    out = Path(out)
    shape = dataset.shape
    k = features.symmetry_order(shape)
    tables = features.centre_line_tables(shape) if cfg.centre_line else None
    # the classifier trains where it will run: the band the rules leave open. A convex
    # template's hull rule leaves next to none, so its classifier keeps the gaps' band
    hull = (
        HullRule.for_shape(shape, k, radial=tables)
        if cfg.hull_rule and not shape.is_convex
        else None
    )
    old = _previous_model(out, dataset) if only else None
    pp_inputs = features.PP_INPUTS_CENTRE_LINE if cfg.centre_line else features.PP_INPUTS
    kept_pp = [n for n in _net_names("pp", cfg) if old is not None and n not in only]
    if kept_pp and old.manifest["pp"]["inputs"] != list(pp_inputs):
        raise InputError(
            f"the kept nets {kept_pp} take the pp inputs {old.manifest['pp']['inputs']}, "
            f"this training {list(pp_inputs)}; retrain all pp nets"
        )
    kinds = ("pp", "pw") if cfg.pw_method == "nets" else ("pp",)
    if only and cfg.pw_method != "nets" and any(n.startswith("pw/") for n in only):
        raise InputError(f"pw_method {cfg.pw_method!r} trains no pw nets; drop them from only")
    kept_pw = [n for n in _net_names("pw", cfg) if "pw" in kinds and old and n not in only]
    if kept_pw and export.pw_method(old.manifest) != "nets":
        raise InputError(f"the model in {str(out)!r} has no pw nets to keep; retrain {kept_pw}")
    normal_sign = _plan_normal_sign(dataset, cfg, old, only)
    log_file = open(log_path, "a") if log_path else None  # noqa: SIM115
    nets: dict[str, dict] = {}
    summary: dict[str, dict] = {}
    t_all = time.perf_counter()
    try:
        for kind in kinds:
            raw, status, targets = dataset.split(kind, "train")
            x_raw = (
                features.pp_model_inputs(raw, k, tables)
                if kind == "pp"
                else features.pw_inputs(raw[:, 0], raw[:, 1])
            )
            xs = features.MinMaxScaler.fit(x_raw)
            x = xs.forward(x_raw)
            touch = status.astype(bool)
            # with the centre-line rules the classifier only sees the pairs they leave open
            open_rows = slice(None)
            if kind == "pp" and tables is not None:
                ruled_touching, ruled_apart = features.centre_line_rules(x_raw, hull)
                open_rows = ~(ruled_touching | ruled_apart)
            jobs = [("status", None, x[open_rows], _one_hot(status[open_rows]))]
            if kind == "pp":  # continuous normal targets (features module docstring)
                targets = features.pp_training_targets(raw, targets)
            for fname, cols in _net_plan(kind, cfg):
                jobs.append((fname, cols, x[touch], targets[touch][:, cols]))
            for j, (fname, cols, xj, yj) in enumerate(jobs):
                net_name = f"{kind}/{fname}"
                if old is not None and net_name not in only:
                    nets[net_name], summary[net_name] = _kept_net(old, kind, fname)
                    continue
                if cols is None:
                    spec = NetSpec(
                        x.shape[1], 2, tuple(cfg.classifier_hidden or cfg.hidden), "softmax"
                    )
                    ys, y_scaled = None, yj
                else:
                    spec = NetSpec(x.shape[1], len(cols), tuple(cfg.hidden), "linear")
                    ys = features.MinMaxScaler.fit(yj)
                    y_scaled = ys.forward(yj)
                log = _make_log(net_name, log_file, progress)
                net_cfg = classifier_config(cfg) if cols is None else cfg
                seed = cfg.seed * 1000 + 17 * j + (kind == "pw")
                theta0 = _previous_theta(old, kind, fname) if (old and resume) else None
                prev_mu = (
                    _previous_summary(old, net_name).get("mu_final") if theta0 is not None else None
                )
                if prev_mu is not None and net_cfg.optimizer == "lm":
                    # continue at the damping the previous run ended with instead of the
                    # default (on the ellipse-0.5 normals the accepted first step was the
                    # same either way: measured, see models/README.md)
                    net_cfg = net_cfg.replaced(mu=max(net_cfg.mu, prev_mu))
                res = fit_net(spec, xj, y_scaled, net_cfg, seed=seed, log=log, theta0=theta0)
                if progress:
                    print(
                        f"{net_name}: {res.epochs} epochs, stop={res.stop}, "
                        f"best epoch {res.best_epoch}, "
                        f"val mse {res.val_mse:.3e}, {res.seconds:.1f} s",
                        flush=True,
                    )
                nets[net_name] = {
                    "spec": spec,
                    "layers": theta_to_layers(spec, res.theta),
                    "columns": cols,
                    "output_scaler": ys.to_dict() if ys else None,
                    "n_train_rows": int(len(xj)),
                }
                summary[net_name] = {
                    "epochs": res.epochs, "stop": res.stop, "best_epoch": res.best_epoch,
                    "train_mse_scaled": res.train_mse, "val_mse_scaled": res.val_mse,
                    "seconds": res.seconds, "rows": int(len(xj)),
                    "rows_used": int(min(len(xj), net_cfg.max_train or len(xj))),
                }  # fmt: skip
                if res.history and "mu" in res.history[-1]:
                    summary[net_name]["mu_final"] = res.history[-1]["mu"]
                if theta0 is not None:
                    summary[net_name]["resumed_from"] = _resumed_from(old, net_name, summary)
                    summary[net_name]["mu_start"] = net_cfg.mu
            nets[f"{kind}/input_scaler"] = xs.to_dict()
    finally:
        if log_file:
            log_file.close()
    ranges = model_ranges(dataset)
    training = {
        "config": {
            **cfg.model_dump(),
            "hidden": list(cfg.hidden),
            "classifier_hidden": list(cfg.classifier_hidden) if cfg.classifier_hidden else None,
        },
        "nets": summary,
        "wall_seconds": time.perf_counter() - t_all,
        "dataset": dataset.metadata(),
    }
    if old is not None:
        training["retrained_only"] = sorted(only)
        training["resumed"] = bool(resume)
        training["previous_training"] = old.manifest["training"]
    kept_metrics = {}
    if old is not None and "accuracy_vs_size_pw" in old.manifest.get("metrics", {}):
        kept_metrics["accuracy_vs_size_pw"] = old.manifest["metrics"]["accuracy_vs_size_pw"]
    export.save_model(
        out, shape, k, nets, ranges, training, name=name or out.name, metrics=kept_metrics,
        pp_inputs=pp_inputs, pw_method=cfg.pw_method, use_hull_rule=cfg.hull_rule,
    )  # fmt: skip
    if normal_sign is not None:
        manifest_path = out / "manifest.json"
        manifest = json.loads(manifest_path.read_text())
        manifest["pp"]["normal_sign"] = normal_sign
        manifest_path.write_text(json.dumps(manifest, indent=2))
    return out


def _previous_summary(old, net_name: str) -> dict:
    return old.manifest["training"]["nets"].get(net_name, {}) if old is not None else {}


def _resumed_from(old, net_name: str, summary: dict) -> dict:
    """Previous run of a resumed net; warns when resuming can only replay its validation stop.

    Training is deterministic in the seed and the rows, so resuming a net that stopped by
    validation on the same rows retraces its last epochs and stops again (best epoch 0).
    """
    prev = old.manifest["training"]["nets"].get(net_name, {})
    info = {k: prev.get(k) for k in ("epochs", "stop", "best_epoch", "rows_used")}
    if prev.get("stop") == "validation" and prev.get("rows_used") == summary[net_name]["rows_used"]:
        print(f"note: {net_name} had stopped by validation on the same rows; resuming replays it")
    return info


def _net_names(kind: str, cfg: TrainConfig) -> list[str]:
    """All nets of one kind: "<kind>/status" and the regressors."""
    return [f"{kind}/status"] + [f"{kind}/{n}" for n, _ in _net_plan(kind, cfg)]


def _normal_nets(cfg: TrainConfig) -> set[str]:
    """Names of the pp nets that predict a normal component (columns 3 or 4)."""
    return {f"pp/{n}" for n, cols in _net_plan("pp", cfg) if {3, 4} & set(cols)}


def _plan_normal_sign(dataset: Dataset, cfg: TrainConfig, old, only) -> str | None:
    """The manifest's pp "normal_sign": how inference orients the normal the nets predict.

    Normal nets train on centroid-side normals; "chord" tells inference to re-apply
    the labels' n.(O1 - M) > 0 rule, "centroid" that the nets' sign is the labels'.
    Kept normal nets keep their model's value (None: legacy nets of the raw labels).
    """
    normal_nets = _normal_nets(cfg)
    retrained = normal_nets if old is None else normal_nets & set(only)
    old_sign = None if old is None else old.manifest["pp"].get("normal_sign")
    if not retrained:
        return old_sign
    raw, status, targets = dataset.split("pp", "train")
    touch = status.astype(bool)
    t = targets[touch]
    sign = features.pp_normal_sign_rule(raw[touch, 1:3], t[:, 0:2], t[:, 3:5])
    if normal_nets - retrained and old_sign != sign:
        raise InputError(
            f"normal nets trained with normal_sign {old_sign!r} would be kept next to new "
            f"ones ({sign!r}); retrain {sorted(normal_nets)} together"
        )
    return sign


def _previous_model(out: Path, dataset: Dataset):
    """The model in ``out`` whose nets are kept, checked to come from the same dataset."""
    loaded = export.load_model(out)
    prev = loaded.manifest["training"]["dataset"]
    now = dataset.metadata()
    keys = ("shape_hash", "seed", "n_pp", "n_pw", "r_max")
    if any(prev.get(key) != now.get(key) for key in keys):
        raise InputError(f"model in {str(out)!r} was trained on another dataset; retrain all nets")
    return loaded


def _previous_theta(old, kind: str, fname: str) -> torch.Tensor:
    net = next(n for n in old.nets[kind] if n.name == fname)
    return torch.cat([torch.as_tensor(a).reshape(-1) for W, b in net.layers for a in (W, b)])


def _kept_net(old, kind: str, fname: str) -> tuple[dict, dict]:
    net = next(n for n in old.nets[kind] if n.name == fname)
    widths = [net.layers[0][0].shape[1]] + [W.shape[0] for W, _ in net.layers]
    spec = NetSpec(widths[0], widths[-1], tuple(widths[1:-1]), net.output)
    entry = {
        "spec": spec,
        "layers": net.layers,
        "columns": net.columns,
        "output_scaler": net.output_scaler.to_dict() if net.output_scaler else None,
    }
    summary = dict(old.manifest["training"]["nets"][f"{kind}/{fname}"])
    summary["kept_from_previous_training"] = True
    return entry, summary


def _make_log(net_name: str, log_file, progress: bool):
    last = [0.0]

    def log(rec: dict) -> None:
        if log_file:
            log_file.write(json.dumps({"net": net_name, **rec}) + "\n")
            log_file.flush()
        if progress and rec["seconds"] - last[0] > 10.0:
            last[0] = rec["seconds"]
            print(
                f"  {net_name} epoch {rec['epoch']}: train {rec['train_mse']:.3e} "
                f"val {rec['val_mse']:.3e}" + (f" mu {rec['mu']:.1e}" if "mu" in rec else ""),
                flush=True,
            )

    return log


def model_ranges(dataset: Dataset) -> dict:
    """Trained input ranges: rel size, r_lower/r_upper = c0 + c1 rel, wall distance."""
    shape = dataset.shape
    lo, hi = pp_radius_bounds(shape, shape, np.array([0.0, 1.0]))
    return {
        "pp": {
            "rel_size": [1.0, float(dataset.r_max)],
            "r_lower": [float(lo[0]), float(lo[1] - lo[0])],
            "r_upper": [float(hi[0]), float(hi[1] - hi[0])],
        },
        "pw": {"distance": [float(v) for v in pw_distance_bounds(shape)]},
    }
