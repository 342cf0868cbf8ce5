"""Tanh MLPs, the analytic Jacobian and the LM / Adam / L-BFGS trainers (torch)."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from mldem.errors import InputError  # noqa: E402
from mldem.ml.nets import NetSpec, init_params, jacobian, residual_outputs  # noqa: E402
from mldem.ml.train import TrainConfig, fit_net, predict  # noqa: E402


@pytest.fixture(autouse=True)
def _one_thread():
    """The machine is shared: keep torch on one thread."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


@pytest.mark.parametrize(
    "spec",
    [NetSpec(5, 1), NetSpec(5, 2, output="softmax"), NetSpec(3, 3, (7, 4)), NetSpec(2, 1, (6,))],
)
def test_analytic_jacobian_matches_autodiff(spec):
    from torch.func import jacrev, vmap

    theta = init_params(spec, torch.Generator().manual_seed(0))
    x = torch.rand(17, spec.n_in, dtype=torch.float64) * 2 - 1
    f, J = jacobian(spec, theta, x)
    ref = vmap(jacrev(lambda t, xi: residual_outputs(spec, t, xi[None])[0]), in_dims=(None, 0))(
        theta, x
    )
    assert J.shape == (17, f.shape[1], spec.n_params)
    torch.testing.assert_close(J, ref, atol=1e-12, rtol=1e-10)
    torch.testing.assert_close(f, residual_outputs(spec, theta, x))


def _smooth_problem(n=600, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, 3))
    y = (np.sin(2 * x[:, 0]) * x[:, 1] + 0.5 * x[:, 2] ** 2)[:, None]
    return x, y


def test_lm_loss_falls_and_is_deterministic():
    x, y = _smooth_problem()
    cfg = TrainConfig(max_epochs=25)
    spec = NetSpec(3, 1, (10, 10))
    a = fit_net(spec, x, y, cfg, seed=4)
    b = fit_net(spec, x, y, cfg, seed=4)
    first, last = a.history[0]["train_mse"], a.history[-1]["train_mse"]
    assert last < 1e-3 * first
    assert a.val_mse < 1e-4  # the target's variance is ~0.1
    torch.testing.assert_close(a.theta, b.theta, rtol=0, atol=0)
    # mu adapts by powers of 10 (x10 per rejected trial step, /10 after an accepted one)
    mus = np.array([TrainConfig().mu] + [h["mu"] for h in a.history])
    steps = np.log10(mus[1:] / mus[:-1])
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.any(np.isclose(steps, -1.0)) and np.all(steps >= -1.0 - 1e-9)


def test_lm_classifier_learns_a_disk():
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, (1000, 2))
    lab = x[:, 0] ** 2 + x[:, 1] ** 2 < 0.5
    y = np.column_stack([~lab, lab]).astype(float)
    spec = NetSpec(2, 2, (10, 10), "softmax")
    res = fit_net(spec, x, y, TrainConfig(max_epochs=60), seed=0)
    p = predict(spec, res.theta, x)
    np.testing.assert_allclose(p.sum(axis=1), 1.0)
    assert np.mean((p[:, 1] > 0.5) == lab) > 0.98


def test_early_stop_on_validation_failures():
    """Pure-noise targets: validation cannot improve for long, training stops early."""
    rng = np.random.default_rng(2)
    x = rng.uniform(-1, 1, (300, 3))
    y = rng.normal(size=(300, 1))
    res = fit_net(NetSpec(3, 1), x, y, TrainConfig(max_epochs=500, max_fail=5), seed=0)
    assert res.stop in ("validation", "mu_max")
    assert res.epochs < 500
    assert res.best_epoch <= res.epochs - (5 if res.stop == "validation" else 0)


@pytest.mark.parametrize("optimizer", ["adam", "lbfgs"])
def test_alternative_optimizers_lower_the_loss(optimizer):
    x, y = _smooth_problem(400)
    spec = NetSpec(3, 1, (8, 8))
    theta0 = init_params(spec, torch.Generator().manual_seed(0))  # what fit_net starts from
    cfg = TrainConfig(optimizer=optimizer, max_epochs=15, lr=1e-2, batch_size=32)
    res = fit_net(spec, x, y, cfg, seed=0)
    mse0 = np.mean((predict(spec, theta0, x) - y) ** 2)
    mse = np.mean((predict(spec, res.theta, x) - y) ** 2)
    assert mse < 0.1 * mse0


def test_bad_training_config_is_refused():
    with pytest.raises(InputError, match="optimizer"):
        TrainConfig(optimizer="sgd").validate()
    with pytest.raises(InputError, match="classifier_loss"):
        TrainConfig(optimizer="lm", classifier_loss="ce").validate()
