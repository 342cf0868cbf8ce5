"""Experiment 1 (pendulum): the analytical solution against a numerical ODE solution,
the deck against closed forms, and the DEM run against both."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

from mldem import cli
from mldem.experiments import common, pendulum

G = 9.81
THETA0 = math.radians(20.0)


def _ode_angle(t, theta0, length, g=G):
    """theta(t) of theta'' = -(g / L) sin(theta), released from rest (independent reference)."""
    sol = solve_ivp(
        lambda _, y: [y[1], -(g / length) * math.sin(y[0])],
        (0.0, float(np.max(t))),
        [theta0, 0.0],
        t_eval=t,
        rtol=1e-11,
        atol=1e-13,
        method="DOP853",
    )
    return sol.y[0]


def test_free_angle_matches_ode_over_one_period():
    T = pendulum.period(THETA0, 1.0, G)
    t = np.linspace(0.0, T, 801)
    ref = _ode_angle(t, THETA0, 1.0)
    assert np.abs(pendulum.free_angle(t, THETA0, 1.0, G) - ref).max() < 1e-8
    assert pendulum.free_angle(np.array([T]), THETA0, 1.0, G)[0] == pytest.approx(THETA0, abs=1e-10)


def test_period_matches_large_amplitude_series():
    T0 = 2.0 * math.pi * math.sqrt(1.0 / G)
    series = T0 * (1.0 + THETA0**2 / 16.0 + 11.0 * THETA0**4 / 3072.0)
    assert pendulum.period(THETA0, 1.0, G) == pytest.approx(series, rel=1e-6)


def test_wall_angle_is_the_reflected_free_swing_when_instantaneous():
    T = pendulum.period(THETA0, 1.0, G)
    t = np.linspace(0.0, 2.0 * T, 1001)
    bounced = pendulum.wall_angle(t, THETA0, 1.0, G)
    assert np.allclose(bounced, np.abs(pendulum.free_angle(t, THETA0, 1.0, G)), atol=1e-12)


def test_pair_angles_exchange_the_swing():
    T = pendulum.period(THETA0, 1.0, G)
    t = np.linspace(0.0, T, 1001)
    left, right = pendulum.pair_angles(t, THETA0, 1.0, G)
    free = pendulum.free_angle(t, THETA0, 1.0, G)
    first, middle, last = t < T / 4, (t > T / 4) & (t < 3 * T / 4), t > 3 * T / 4
    assert np.allclose(left[first], -free[first]) and np.all(right[first] == 0.0)
    assert np.all(left[middle] == 0.0) and np.allclose(right[middle], -free[middle])
    assert np.allclose(left[last], -free[last]) and np.all(right[last] == 0.0)


def test_decks_give_the_paper_setup():
    mass = 2700.0 * math.pi * 0.05 * 0.025  # ellipse of semi-axes 0.05 m, 0.025 m
    for name, n in (("pendulum_a", 1), ("pendulum_b", 2)):
        s = pendulum.setup_from_deck(common.load_experiment_deck(name))
        assert len(s.theta0) == n
        assert abs(s.theta0[0]) == pytest.approx(THETA0, abs=1e-12)
        assert np.allclose(s.mass, mass, rtol=1e-12)
        assert np.allclose(s.rope_length, 1.0) and np.allclose(s.rope_stiffness, 1e8)
        assert s.kn == 1e7
    b = pendulum.setup_from_deck(common.load_experiment_deck("pendulum_b"))
    assert b.theta0[1] == 0.0
    assert b.anchors[1, 0] - b.anchors[0, 0] == pytest.approx(0.1)  # two semi-major axes


def _run(name, duration):
    deck = common.load_experiment_deck(name)
    setup = pendulum.setup_from_deck(deck)
    sim, kw = common.build(deck)
    rec = common.timed_run(sim, duration, kw["record_every"]).record
    return setup, rec, pendulum.rope_angles(rec, setup.anchors)


def test_swing_before_the_wall_matches_ode():
    """Release to impact (T/4 = 0.505 s): measured error 2.4e-6 deg, tolerance 1e-3 deg."""
    setup, rec, theta = _run("pendulum_a", 0.5)
    ref = _ode_angle(rec.time, THETA0, float(setup.effective_length[0]))
    assert np.degrees(np.abs(theta[:, 0] - ref).max()) < 1e-3
    assert np.abs(rec.angle).max() < 1e-9  # the rope pulls through the centroid: no rotation


def test_bounce_off_the_wall_matches_lagged_reflection():
    """Through the first impact (0.6 s): 0.0053 deg measured (tolerance 0.02 deg) from the
    reflection lagged by the contact duration pi sqrt(m / kn); 0.20 deg from the
    instantaneous one."""
    setup, rec, theta = _run("pendulum_a", pendulum.QUICK_DURATION)
    err = np.degrees(np.abs(theta - pendulum.analytical("a", setup, rec.time)).max())
    ideal = np.degrees(np.abs(theta - pendulum.analytical("a", setup, rec.time, True)).max())
    assert err < 0.02
    assert ideal > 5 * err  # the lag is what the DEM shows, not a free parameter
    t_cross = pendulum.first_zero_crossing(rec.time, theta[:, 0])
    T = pendulum.period(THETA0, float(setup.effective_length[0]), G)
    assert 4.0 * t_cross == pytest.approx(T, rel=1e-4)


def test_pendulums_exchange_momentum():
    setup, rec, theta = _run("pendulum_b", pendulum.QUICK_DURATION)
    exact = pendulum.analytical("b", setup, rec.time)
    assert np.degrees(np.abs(theta - exact).max()) < 0.1  # measured 0.071 deg (rest offset)
    after = rec.time > 0.52
    speed = np.hypot(*rec.velocity[after].transpose(2, 0, 1))
    assert speed[:, 0].max() < 0.01 * speed[:, 1].max()  # the striker stops


runner = CliRunner()


@pytest.fixture(scope="module")
def quick_cli(tmp_path_factory):
    out = tmp_path_factory.mktemp("pendulum")
    result = runner.invoke(
        cli.get_app(), ["experiment", "pendulum", "--quick", "--resolver", "geo", "--out", str(out)]
    )
    return result, out


def test_cli_quick_writes_summary_and_figures(quick_cli):
    result, out = quick_cli
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    for case in ("a", "b"):
        assert (out / f"pendulum_{case}.png").stat().st_size > 10_000
        geo = summary[f"case_{case}"]["runs"]["GeoDEM"]
        assert geo["steps"] == round(pendulum.QUICK_DURATION / 1e-4)
        assert geo["max_angle_error_before_impact_deg"] < 1e-3
    assert summary["case_a"]["period_analytical_s"] == pytest.approx(
        pendulum.period(THETA0, 1.0, G), rel=1e-5
    )


def test_cli_net_without_model_is_a_clear_error(tmp_path):
    args = ["experiment", "pendulum", "--quick", "--resolver", "net", "--model", "no-such-model"]
    result = runner.invoke(cli.get_app(), [*args, "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "no-such-model" in result.output and "Traceback" not in result.output


def test_both_without_model_runs_geo_and_says_so():
    from mldem import Ellipse

    resolvers, notes = common.select_resolvers("both", Ellipse(0.5), model="no-such-model")
    assert list(resolvers) == ["geo"]
    assert len(notes) == 1 and "no-such-model" in notes[0]


@pytest.mark.slow
def test_full_period_of_the_free_swing(tmp_path):
    summary = pendulum.run("geo", tmp_path, quick=False)
    a = summary["case_a"]
    assert a["period_measured_free_swing_s"] == pytest.approx(a["period_analytical_s"], rel=1e-5)
    assert a["runs"]["GeoDEM"]["max_angle_error_deg"] < 0.05
    assert summary["case_b"]["runs"]["GeoDEM"]["max_angle_error_deg"] < 0.2


def test_both_overlays_a_second_resolver(tmp_path, monkeypatch):
    """The NetDEM overlay path with a stand-in (exact) resolver: identical numbers."""
    from mldem import GeometricResolver

    monkeypatch.setattr(
        common, "load_network", lambda shape, model: (GeometricResolver(shape), None)
    )
    summary = pendulum.run("both", tmp_path, quick=True)
    runs = summary["case_b"]["runs"]
    assert runs["NetDEM"]["max_angle_error_deg"] == runs["GeoDEM"]["max_angle_error_deg"]
    assert (tmp_path / "pendulum_b.png").is_file()
