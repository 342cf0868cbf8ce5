"""``_sincos.sincos`` against libm's sin and cos (numpy), including hard arguments."""

import math

import numpy as np

from mldem.geometry import _sincos


def _ulps(got, want):
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), 1e-300))


def test_within_two_ulp_of_libm():
    rng = np.random.default_rng(0)
    near_quadrants = np.arange(-2000, 2000) * (math.pi / 2)  # r near 0: the reduction is tested
    x = np.concatenate(
        [
            np.linspace(-10.0, 10.0, 200_001),
            rng.uniform(-1e3, 1e3, 100_000),
            rng.uniform(-3e6, 3e6, 100_000),
            near_quadrants,
            np.nextafter(near_quadrants, np.inf),
            [0.0, -0.0, 1e-300, math.pi / 4, -math.pi / 4],
        ]
    )
    s, c = np.empty_like(x), np.empty_like(x)
    _sincos.sincos_array(x, s, c)
    assert np.abs(s - np.sin(x)).max() <= 2.3e-16
    assert np.abs(c - np.cos(x)).max() <= 2.3e-16
    away = np.abs(np.sin(x)) > 1e-3  # relative error where the value is not tiny
    assert _ulps(s[away], np.sin(x)[away]).max() <= 2.0
    away = np.abs(np.cos(x)) > 1e-3
    assert _ulps(c[away], np.cos(x)[away]).max() <= 2.0


def test_split_of_half_pi_is_exact_enough():
    """The three parts sum to pi/2 to far below an ulp, and the first two have 32 bits."""
    from decimal import Decimal, localcontext

    with localcontext() as ctx:
        ctx.prec = 80
        total = sum(Decimal(p) for p in (_sincos._P1, _sincos._P2, _sincos._P3))
        assert abs(total - _sincos._HALF_PI) < Decimal("1e-35")
    for p in (_sincos._P1, _sincos._P2):
        m, _ = math.frexp(p)
        assert (m * 2.0**32).is_integer()


def test_any_angle_is_libm_beyond_the_reduction_range():
    """``sincos_any``: the fast path below 3e6 rad, libm's values beyond it (where the
    three-part reduction is no longer exact)."""
    x = np.array([1.0, -2.5e6, 2.9e6, 3e6, -4e6, 1e9, 1e15])
    got = np.array([_sincos.sincos_any(v) for v in x])
    np.testing.assert_array_equal(got[3:, 0], np.sin(x[3:]))
    np.testing.assert_array_equal(got[3:, 1], np.cos(x[3:]))
    assert np.abs(got[:3, 0] - np.sin(x[:3])).max() <= 2.3e-16
    assert np.abs(got[:3, 1] - np.cos(x[:3])).max() <= 2.3e-16
