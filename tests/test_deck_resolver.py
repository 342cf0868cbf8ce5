"""Decks choose their resolver: ``[resolver]`` and ``mldem run --model``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from mldem import cli
from mldem.deck import build_simulation, parse_deck
from mldem.errors import InputError
from mldem.geometry import GeometricResolver
from mldem.ml.inference import NetworkResolver

runner = CliRunner()

# twelve ellipses dropped on a floor, close enough to collide within the run
DECK = """
[run]
dt = 1e-4
duration = 0.1
record_every = 0.02

[contact]
kn = 1e6
kt = 1e6
friction = 0.2
{resolver}
[shapes.ell]
type = "ellipse"
aspect = 0.5

[[particles]]
shape = "ell"
generator = "grid"
box = [0.0, 0.0, 0.5, 0.3]
count = 12
size = [0.04, 0.06]
gap = 0.0

[[walls]]
type = "segment"
p0 = [0.0, 0.0]
p1 = [0.5, 0.0]
"""
NET = '\n[resolver]\ntype = "net"\nmodel = "ellipse-0.5"\n'


def raw(resolver: str = "") -> dict:
    import tomllib

    return tomllib.loads(DECK.format(resolver=resolver))


def run_cli(tmp_path, text: str, *extra: str):
    deck = tmp_path / "deck.toml"
    deck.write_text(text)
    out = tmp_path / "out"
    result = runner.invoke(
        cli.get_app(), ["run", str(deck), "-o", str(out), "--no-progress", *extra]
    )
    return result, out


def test_a_net_deck_runs_on_the_named_model_and_its_summary_names_it(tmp_path):
    result, out = run_cli(tmp_path, DECK.format(resolver=NET))
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resolver"]["type"] == "net"
    assert summary["resolver"]["model"] == "ellipse-0.5"
    assert summary["resolver_counts"]["evaluated"] > 0  # the nets were called
    config = json.loads((out / "config.json").read_text())
    assert config["resolver_spec"]["model"] == "ellipse-0.5"


def test_the_deck_resolver_is_the_one_the_api_gives_when_passed_by_hand():
    """The deck path builds the same NetDEM as NetworkResolver.load, bit for bit."""
    by_deck, kw = build_simulation(parse_deck(raw(NET)))
    assert isinstance(by_deck.resolver, NetworkResolver)
    spec = parse_deck(raw())
    by_hand, _ = build_simulation(spec, resolver=NetworkResolver.load("ellipse-0.5"))
    a = by_deck.run(kw["duration"], kw["record_every"])
    b = by_hand.run(kw["duration"], kw["record_every"])
    assert sum(len(c) for c in a.contacts) > 0
    assert np.array_equal(a.position, b.position) and np.array_equal(a.velocity, b.velocity)


def test_model_option_overrides_a_geo_deck(tmp_path):
    result, out = run_cli(tmp_path, DECK.format(resolver=""), "--model", "ellipse-0.5-paper+refine")
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resolver"]["model"] == "ellipse-0.5-paper" and summary["resolver"]["refine"]


def test_geo_is_the_default():
    sim, _ = build_simulation(parse_deck(raw()))
    assert isinstance(sim.resolver, GeometricResolver)
    assert sim.resolver.describe()["type"] == "geo"


@pytest.mark.parametrize(
    ("text", "extra", "message"),
    [
        (NET.replace("ellipse-0.5", "no-such-model"), (), "error: resolver.model: model "),
        ("", ("--model", "no-such-model"), "error: --model: model "),
        ("", ("--model", "grain-1"), "error: --model: model 'grain-1' was trained for"),
    ],
)
def test_a_bad_model_is_one_error_line_and_no_output(tmp_path, text, extra, message):
    result, out = run_cli(tmp_path, DECK.format(resolver=text), *extra)
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), result.output
    assert not out.exists()  # nothing written before the resolver was built


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ('type = "net"', "resolver: type = 'net' needs model"),
        ('type = "geo"\nmodel = "ellipse-0.5"', "resolver: model and strict are options"),
        ('type = "exact"', "resolver.type: "),
        ('type = "net"\nmodel = "ellipse-0.5"\nstrikt = true', "resolver.strikt: unknown field"),
    ],
)
def test_resolver_table_validation_names_the_field(table, message):
    with pytest.raises(InputError, match="^" + message.replace("(", r"\(")):
        parse_deck(raw("\n[resolver]\n" + table + "\n"))
