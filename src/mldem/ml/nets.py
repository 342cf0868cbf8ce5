"""Small tanh MLPs as flat parameter vectors, with an analytic per-sample Jacobian [torch].

The paper's nets (Table 1) have 3 hidden layers of 15 tanh ("tansig") units
and a linear output (regression) or a softmax over 2 classes (classification).
Parameters live in one flat float64 vector ``theta`` ordered layer by layer as
(W_l row-major, b_l), which is what Levenberg-Marquardt works on. The Jacobian
of the outputs with respect to ``theta`` is computed by explicit backward
passes through the tiny net (one per output), which is much cheaper than
generic autodiff for millions of rows; tests check it against torch.func.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class NetSpec:
    """Architecture: ``n_in`` inputs, ``hidden`` tanh layer widths, ``n_out`` outputs.

    ``output`` is "linear" (regression) or "softmax" (classification, n_out = 2).
    """

    n_in: int
    n_out: int
    hidden: tuple[int, ...] = (15, 15, 15)
    output: str = "linear"

    @property
    def widths(self) -> tuple[int, ...]:
        return (self.n_in, *self.hidden, self.n_out)

    @property
    def n_params(self) -> int:
        w = self.widths
        return sum(w[i + 1] * (w[i] + 1) for i in range(len(w) - 1))


def unflatten(spec: NetSpec, theta: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """Split a flat vector (P,) into [(W (out, in), b (out,)), ...] views."""
    layers, i, w = [], 0, spec.widths
    for k in range(len(w) - 1):
        n_w = w[k + 1] * w[k]
        layers.append(
            (theta[i : i + n_w].view(w[k + 1], w[k]), theta[i + n_w : i + n_w + w[k + 1]])
        )
        i += n_w + w[k + 1]
    return layers


def init_params(spec: NetSpec, generator: torch.Generator) -> torch.Tensor:
    """Nguyen-Widrow initial weights for the tanh layers (as MATLAB's initnw), small output layer.

    Assumes inputs scaled to [-1, 1]. Returns a float64 vector (P,).
    """
    parts, w = [], spec.widths
    for k in range(len(w) - 1):
        n_in, n_out = w[k], w[k + 1]
        if k < len(w) - 2:
            beta = 0.7 * n_out ** (1.0 / n_in)
            W = torch.rand(n_out, n_in, generator=generator, dtype=torch.float64) * 2 - 1
            W = beta * W / W.norm(dim=1, keepdim=True)
            b = beta * torch.linspace(-1, 1, n_out, dtype=torch.float64) * torch.sign(W[:, 0])
        else:
            bound = 1.0 / math.sqrt(n_in)
            W = (torch.rand(n_out, n_in, generator=generator, dtype=torch.float64) * 2 - 1) * bound
            b = torch.zeros(n_out, dtype=torch.float64)
        parts += [W.reshape(-1), b]
    return torch.cat(parts)


def _hidden(spec: NetSpec, layers, x: torch.Tensor) -> list[torch.Tensor]:
    acts = [x]
    for W, b in layers[:-1]:
        acts.append(torch.tanh(acts[-1] @ W.T + b))
    return acts


def forward(spec: NetSpec, theta: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """Net outputs (N, n_out) for scaled inputs x (N, n_in); softmax probabilities if classifier."""
    layers = unflatten(spec, theta)
    W, b = layers[-1]
    z = _hidden(spec, layers, x)[-1] @ W.T + b
    return torch.softmax(z, dim=1) if spec.output == "softmax" else z


def residual_outputs(spec: NetSpec, theta: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """The quantities least squares is taken on, (N, m).

    Regression: all n_out outputs. 2-class softmax: p_1 only, times sqrt(2); the
    squared error of both softmax outputs equals 2 (p_1 - y)^2, so this is the
    same objective as MSE on the full softmax (MATLAB patternnet + trainlm).
    """
    out = forward(spec, theta, x)
    if spec.output == "softmax":
        return math.sqrt(2.0) * out[:, 1:2]
    return out


def jacobian(spec: NetSpec, theta: torch.Tensor, x: torch.Tensor):
    """Residual outputs f (N, m) and their Jacobian J (N, m, P) with respect to theta."""
    layers = unflatten(spec, theta)
    acts = _hidden(spec, layers, x)
    W_out, b_out = layers[-1]
    z = acts[-1] @ W_out.T + b_out
    n = x.shape[0]
    if spec.output == "softmax":
        p1 = torch.softmax(z, dim=1)[:, 1]
        s = math.sqrt(2.0) * p1 * (1.0 - p1)
        seeds = [torch.stack([-s, s], dim=1)]
        f = math.sqrt(2.0) * p1[:, None]
    else:
        eye = torch.eye(spec.n_out, dtype=x.dtype, device=x.device)
        seeds = [eye[k].expand(n, -1) for k in range(spec.n_out)]
        f = z
    rows = []
    for delta in seeds:
        grads = []
        for li in range(len(layers) - 1, -1, -1):
            W, _ = layers[li]
            a_prev = acts[li]
            gW = (delta[:, :, None] * a_prev[:, None, :]).reshape(n, -1)
            grads.append(delta)
            grads.append(gW)
            if li > 0:
                delta = (delta @ W) * (1.0 - a_prev * a_prev)
        rows.append(torch.cat(grads[::-1], dim=1))
    return f, torch.stack(rows, dim=1)
