"""NetDEM's float32 tanh (``_mlp_kernels.tanh_f32``) against numpy's float64 tanh."""

import numpy as np

from mldem.ml import _mlp_kernels


def test_float32_tanh_is_within_a_few_ulps_everywhere():
    x = np.linspace(-30.0, 30.0, 1_200_001).astype(np.float32)
    got = x.copy()
    _mlp_kernels.tanh_f32(got)
    want = np.tanh(x.astype(np.float64))
    assert np.abs(got - want).max() <= 4e-7
    np.testing.assert_array_equal(got[::-1], -got)  # odd
    assert np.all(np.abs(got) <= 1.0)


def test_coefficients_come_from_the_fit_script():
    """scripts/fit_tanh.py reproduces the kernel's coefficients."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scripts" / "fit_tanh.py"
    spec = importlib.util.spec_from_file_location("fit_tanh", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    p, q, worst = module.fit()
    np.testing.assert_allclose(p, _mlp_kernels._TANH_P, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(q[1:], _mlp_kernels._TANH_Q, rtol=1e-9, atol=1e-15)
    assert worst < 3e-8
