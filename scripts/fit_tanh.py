"""Coefficients of NetDEM's float32 tanh (``ml._mlp_kernels.tanh_f32``).

tanh(x) ~ x P(x^2) / Q(x^2) on [0, CLAMP] (odd, so on [-CLAMP, CLAMP]), P of
degree 4 and Q of degree 4 with Q(0) = 1, fitted by linearized least squares
(P(x^2) x - tanh(x) Q(x^2) = 0) on 20000 points, reweighted 30 times by the
square root of the error toward the minimax fit. Prints the coefficients and
the largest error in float64 on the fitting grid. The columns (x^1 .. x^17 up to
x = 9) are scaled to unit norm before each solve: unscaled, a perturbation of
tanh by 1e-16 moved the coefficients by 1e-6 (so they differed between machines'
LAPACK builds); scaled, by 2e-10.

Run: ``.venv/bin/python scripts/fit_tanh.py``.
"""

from __future__ import annotations

import numpy as np

CLAMP = 9.0  # tanh(9) = 1 - 3e-8: 1.0 in float32
N_P, N_Q = 5, 4  # numerator terms x^1..x^9, denominator terms x^2..x^8


def fit(iterations: int = 30):
    x = np.linspace(0.0, CLAMP, 20001)[1:]
    t, x2 = np.tanh(x), x * x
    a = np.column_stack([x * x2**k for k in range(N_P)] + [-t * x2**k for k in range(1, N_Q + 1)])
    w = np.ones_like(x)
    for _ in range(iterations):
        weighted = a * w[:, None]
        norms = np.linalg.norm(weighted, axis=0)
        coef, *_ = np.linalg.lstsq(weighted / norms, t * w, rcond=None)
        coef = coef / norms
        p, q = coef[:N_P], np.concatenate([[1.0], coef[N_P:]])
        err = x * np.polyval(p[::-1], x2) / np.polyval(q[::-1], x2) - t
        w = w * np.sqrt(np.abs(err) + 1e-18)
        w /= w.max()
    return p, q, float(np.abs(err).max())


if __name__ == "__main__":
    p, q, worst = fit()
    print("P =", tuple(float(c) for c in p))
    print("Q =", tuple(float(c) for c in q))
    print(f"largest error on [0, {CLAMP}]: {worst:.2e}")
