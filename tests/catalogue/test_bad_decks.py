"""Issue 14 catalogue: bad decks are one `error:` line naming the field, exit 2, no output.

Strict types (strings and booleans are not numbers, floats are not integers), sizes
bounded before anything is allocated, non-UTF-8 files, negative seeds, path-like
template names."""

from __future__ import annotations

import time
import tracemalloc

import pytest
from typer.testing import CliRunner

from mldem import cli
from mldem.deck import parse_deck
from mldem.errors import InputError

runner = CliRunner()

DECK = """
[run]
dt = 1e-4
duration = 0.002
record_every = 0.001
seed = 1

[contact]
kn = 1e6
kt = 1e6
friction = 0.2

[shapes.ell]
type = "ellipse"
aspect = 0.5

[[particles]]
shape = "ell"
generator = "grid"
box = [0.0, 0.0, 0.3, 0.2]
count = 6
size = 0.04

[output]
hdf5 = false
checkpoint = false
"""

FOURIER = (
    '[shapes.ell]\ntype = "fourier"\nelongation = 0.1\nirregularity = 0.05\nroughness = 0.01\n'
)


def _replace(line: str, new: str) -> str:
    assert line in DECK
    return DECK.replace(line, new)


def run_cli(tmp_path, text: str | bytes):
    deck = tmp_path / "deck.toml"
    deck.write_bytes(text if isinstance(text, bytes) else text.encode())
    out = tmp_path / "out"
    result = runner.invoke(cli.get_app(), ["run", str(deck), "--out", str(out), "--no-progress"])
    return result, out


def assert_one_error(result, out, start: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: " + start), result.output
    assert not out.exists()


CASES = [
    # strings, booleans and fractional floats are not numbers / integers
    ("dt = 1e-4", 'dt = "1e-4"', "run.dt: input should be a valid number, got '1e-4'"),
    ("count = 6", 'count = "10"', "particles[0].count: input should be a valid integer, got '10'"),
    (
        "friction = 0.2",
        "friction = true",
        "contact.friction: input should be a valid number, got True",
    ),
    ("count = 6", "count = 10.5", "particles[0].count: input should be a valid integer, got 10.5"),
    ("count = 6", "count = 10.0", "particles[0].count: input should be a valid integer, got 10.0"),
    ("seed = 1", "seed = true", "run.seed: input should be a valid integer, got True"),
    ("hdf5 = false", "hdf5 = 0", "output.hdf5: input should be a valid boolean, got 0"),
    (
        "aspect = 0.5",
        'aspect = "0.5"',
        "shapes.ell.aspect: input should be a valid number, got '0.5'",
    ),
    ("size = 0.04", "size = [true, 0.05]", "particles[0].size: expected a number or [min, max]"),
    # sizes bounded in validation
    (
        "count = 6",
        "count = 99999999999999999999",
        "particles[0].count: input should be less than or equal to 10000000, "
        "got 99999999999999999999",
    ),
    ("count = 6", "count = 1000000000", "particles[0].count: input should be less than or equal"),
    ("size = 0.04", "size = 5e-324", "particles[0]: size must be in [1e-09, 1e+09] m"),
    ("dt = 1e-4", "dt = 1e-300", "run: duration / dt = 2e+297 steps; at most 1e+12"),
    ("size = 0.04", "size = 0.04\nattempts = 10", "particles[0].attempts: unknown field"),
    ("box = [0.0, 0.0, 0.3, 0.2]", "box = [-1e308, 0.0, 1e308, 0.2]", "particles[0].box: expected"),
    # seeds, templates, harmonics
    ("seed = 1", "seed = -1", "run.seed: input should be greater than or equal to 0, got -1"),
    (
        '[shapes.ell]\ntype = "ellipse"\naspect = 0.5\n',
        FOURIER + "seed = -1\n",
        "shapes.ell.seed: input should be greater than or equal to 0, got -1",
    ),
    (
        '[shapes.ell]\ntype = "ellipse"\naspect = 0.5\n',
        FOURIER + "seed = 3\nn_harmonics = 1000000000\n",
        "shapes.ell.n_harmonics: input should be less than or equal to 2047, got 1000000000",
    ),
    (
        '[shapes.ell]\ntype = "ellipse"\naspect = 0.5\n',
        '[shapes.ell]\ntype = "fourier"\ntemplate = "../x"\n',
        "shapes.ell.template: expected a shipped template name, one of ['grain-1'], got '../x'",
    ),
    (
        '[shapes.ell]\ntype = "ellipse"\naspect = 0.5\n',
        '[shapes.ell]\ntype = "fourier"\ntemplate = "../data/grain-1"\n',
        "shapes.ell.template: expected a shipped template name",
    ),
    (
        '[shapes.ell]\ntype = "ellipse"\naspect = 0.5\n',
        '[shapes.ell]\ntype = "polygon"\nvertices = [[0, 0], [1, 1], [1, 0], [0, 1]]\n',
        "shapes.ell: Polygon is self-intersecting: edges 0, 2 cross or touch at (0.5, 0.5)",
    ),
    ('generator = "grid"', "generator = [1]", "particles[0].generator: expected one of"),
]


@pytest.mark.parametrize(("line", "new", "message"), CASES, ids=[c[1][:40] for c in CASES])
def test_bad_deck_is_one_error_line_and_no_output(tmp_path, line, new, message):
    result, out = run_cli(tmp_path, _replace(line, new))
    assert_one_error(result, out, message)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (b"[run]\ndt = 1e-4 # \xff\xfe\n", "deck "),
        ("# caf\xe9\n".encode("latin-1") + DECK.encode(), "deck "),
        (("x = " + "[" * 3000 + "]" * 3000).encode(), "deck "),
        (DECK.replace("count = 6", "count = " + "9" * 5000).encode(), "deck "),
    ],
    ids=["non-utf8", "latin-1", "deeply-nested", "5000-digit-int"],
)
def test_unreadable_decks_are_one_error_line(tmp_path, text, message):
    result, out = run_cli(tmp_path, text)
    assert_one_error(result, out, message)
    assert ("not UTF-8 text" in result.output) == (b"\xff" in text or b"\xe9" in text)


def test_integers_still_count_as_floats():
    raw = {
        "run": {"dt": 1e-4, "duration": 1, "record_every": 1},
        "contact": {"kn": 10000000, "kt": 0},
        "shapes": {"s": {"type": "ellipse", "aspect": 1}},
        "particles": [{"shape": "s", "positions": [[0, 0]], "sizes": 1}],
    }
    deck = parse_deck(raw)
    assert deck.contact.kn == 1e7 and isinstance(deck.contact.kn, float)
    assert deck.run.duration == 1.0 and deck.blocks[0].sizes == 1.0


def test_huge_count_is_refused_fast_without_allocating():
    raw = {
        "run": {"dt": 1e-4, "duration": 0.01, "record_every": 0.01},
        "contact": {"kn": 1e6, "kt": 1e6},
        "shapes": {"s": {"type": "ellipse", "aspect": 0.5}},
        "particles": [
            {"shape": "s", "generator": g, "box": [0, 0, 1, 1], "count": n, "size": 1e-5}
            for g, n in (("grid", 6_000_000), ("random", 6_000_000))
        ],
    }
    tracemalloc.start()
    start = time.perf_counter()
    with pytest.raises(InputError, match=r"^particles: the deck defines 12000000 particles"):
        parse_deck(raw)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert time.perf_counter() - start < 5.0 and peak < 50e6


def test_a_fine_deck_still_runs(tmp_path):
    result, out = run_cli(tmp_path, DECK)
    assert result.exit_code == 0, result.output
    assert (out / "summary.json").exists()
