"""Experiment 2 (rockfall): free fall to the first collision against the closed form,
energy conservation in case 1, dissipation in case 2, and the CLI outputs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from mldem import cli
from mldem.deck import LocalDampingSpec, place_particles
from mldem.experiments import common, rockfall


@pytest.fixture(scope="module")
def deck():
    return common.load_experiment_deck(rockfall.DECK)


@pytest.fixture(scope="module")
def quick_runs(deck):
    out = {}
    for case in rockfall.CASES:
        sim, kw = common.build(rockfall.case_deck(deck, case))
        out[case] = common.timed_run(sim, rockfall.QUICK_DURATION, kw["record_every"]).record
    return out


def test_deck_is_the_paper_setup(deck):
    _, p = place_particles(deck)[0]
    mass = 2700.0 * math.pi * 0.15 * 0.075  # ellipse of semi-axes 0.15 m, 0.075 m
    shape = deck.shapes["rock"].build()
    assert 2700.0 * shape.area * p.sizes[0] ** 2 == pytest.approx(mass, rel=1e-12)
    assert deck.contact.kn == deck.contact.kt == pytest.approx(1e6 * mass, rel=0.01)
    assert len(deck.walls) == 3 and deck.run.duration == 2.0


def test_case2_changes_only_friction_and_damping(deck):
    d1, d2 = (rockfall.case_deck(deck, c).model_dump() for c in ("case1", "case2"))
    assert d1 == deck.model_dump()
    assert d2["contact"]["friction"] == 0.2
    assert rockfall.case_deck(deck, "case2").damping == LocalDampingSpec(type="local", alpha=0.2)
    for key in ("contact", "damping"):
        d1.pop(key), d2.pop(key)
    assert d1 == d2


def test_first_collision_at_free_fall_time(deck, quick_runs):
    """The ellipse falls vertically until its support point in the wall's inward normal
    direction reaches wall 0: t = sqrt(2 dy / g), dy from the support function."""
    _, p = place_particles(deck)[0]
    (x, y), th, size = p.positions[0], p.angles[0], p.sizes[0]
    w = deck.walls[0]
    t_hat = np.subtract(w.p1, w.p0) / np.hypot(*np.subtract(w.p1, w.p0))
    n = np.array([-t_hat[1], t_hat[0]])  # upward normal of the descending segment
    dist = float(np.dot([x, y] - np.asarray(w.p0), n))
    a, b = 0.15, 0.075  # the paper's 0.3 m x 0.15 m
    assert size == pytest.approx(2.0 * math.sqrt(a * b), rel=1e-12)
    phi = math.atan2(n[1], n[0]) - th
    reach = math.sqrt((a * math.cos(phi)) ** 2 + (b * math.sin(phi)) ** 2)
    dy = (dist - reach) / n[1]
    t_hit = math.sqrt(2.0 * dy / 9.81)
    col = rockfall.collisions(quick_runs["case1"])
    assert col["wall"][0] == 0
    assert col["time"][0] == pytest.approx(t_hit, abs=deck.run.record_every + 1e-9)


def test_case1_conserves_energy(quick_runs):
    """No friction, no damping: kinetic + rotational + gravitational + strain within
    0.5 % of the initial energy over the quick run (measured 0.02 % over 2 s)."""
    rec = quick_runs["case1"]
    e = rec.total_energy()
    assert np.abs(e - e[0]).max() < 0.005 * e[0]
    assert len(rockfall.collisions(rec)["time"]) >= 2
    assert rec.energy["friction_dissipated"][-1] == 0.0
    assert rec.energy["damping_dissipated"][-1] == 0.0


def test_case2_dissipates(quick_runs):
    e1 = quick_runs["case1"].total_energy()
    rec = quick_runs["case2"]
    e2 = rec.total_energy()
    terms = rockfall.energy_terms(rec)
    assert terms["dissipated"][-1] > 0.05 * e2[0]
    assert e2[-1] < e1[-1] - 0.05 * e1[0]
    assert np.all(np.diff(terms["dissipated"]) >= -1e-9)


runner = CliRunner()


def test_cli_quick_writes_summary_and_figures(tmp_path):
    args = ["experiment", "rockfall", "--quick", "--resolver", "both", "--model", "no-such-model"]
    result = runner.invoke(cli.get_app(), [*args, "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert "NetDEM skipped" in result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["figures"] == [
        "rockfall_setup.png",
        "rockfall_case1.png",
        "rockfall_case2.png",
    ]
    for name in summary["figures"]:
        assert (tmp_path / name).stat().st_size > 10_000
    geo = summary["case1"]["runs"]["GeoDEM"]
    assert geo["mechanical_energy_drift_percent"] < 0.5
    assert geo["bounces"] == len(geo["collision_times_s"]) >= 2
    assert "NetDEM" not in summary["case1"]["runs"]


@pytest.mark.slow
def test_full_run_case1_energy_and_bounces(tmp_path):
    summary = rockfall.run("geo", tmp_path, quick=False)
    geo = summary["case1"]["runs"]["GeoDEM"]
    assert geo["mechanical_energy_drift_percent"] < 0.5
    assert geo["bounces"] >= 6
    assert geo["final_position_m"][0] < 8.5  # still on the slope at 2 s


def test_both_overlays_a_second_resolver(tmp_path, monkeypatch):
    """The NetDEM overlay path (figures, summary) with a stand-in resolver: an exact one,
    so the two runs must agree to the last bit."""
    from mldem import GeometricResolver

    monkeypatch.setattr(
        common, "load_network", lambda shape, model: (GeometricResolver(shape), None)
    )
    summary = rockfall.run("both", tmp_path, quick=True)
    runs = summary["case1"]["runs"]
    assert np.array_equal(runs["NetDEM"]["collision_times_s"], runs["GeoDEM"]["collision_times_s"])
    assert np.array_equal(runs["NetDEM"]["final_position_m"], runs["GeoDEM"]["final_position_m"])
    assert (tmp_path / "rockfall_case2.png").is_file()
