"""Shape files (mldem.load_shape) and deck shapes from files and libraries."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

import mldem
from mldem.deck import build_simulation, load_deck, parse_deck
from mldem.errors import InputError
from mldem.shapes import FourierShape, Polygon, save_shape

#: an L-shaped outline (x, y), anticlockwise; area 3 by shoelace
ELL = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0], [1.0, 2.0], [0.0, 2.0]])


def _same_polygon(shape, outline):
    """The template is the outline rescaled to unit equivalent diameter about its
    centroid (shapely's area and centroid as the reference)."""
    ref = shapely.Polygon(outline)
    c = np.array(ref.centroid.coords[0])
    expect = (outline - c) * np.sqrt((np.pi / 4) / ref.area)
    assert isinstance(shape, Polygon)
    assert len(shape.vertices) == len(outline)
    got = shapely.Polygon(shape.vertices)
    assert got.symmetric_difference(shapely.Polygon(expect)).area < 1e-12


def test_csv_numpy_json_outlines(tmp_path):
    csv = tmp_path / "ell.csv"
    csv.write_text("x,y\n" + "\n".join(f"{x}, {y}" for x, y in ELL) + "\n0, 0\n")  # closed
    _same_polygon(mldem.load_shape(csv), ELL)
    np.save(tmp_path / "ell.npy", ELL)
    _same_polygon(mldem.load_shape(tmp_path / "ell.npy"), ELL)
    np.savez(tmp_path / "ell.npz", vertices=ELL)
    _same_polygon(mldem.load_shape(tmp_path / "ell.npz"), ELL)
    (tmp_path / "ell.json").write_text(json.dumps({"vertices": ELL.tolist()}))
    _same_polygon(mldem.load_shape(tmp_path / "ell.json"), ELL)


def test_json_descriptor_round_trip(tmp_path):
    grain = FourierShape.template("grain-1")
    path = save_shape(grain, tmp_path / "g.json", source="test")
    assert mldem.load_shape(path) == grain
    assert json.loads(path.read_text())["source"] == "test"


def test_svg_path_with_lines_and_curves(tmp_path):
    # a 2 x 1 rectangle drawn with relative lines (y down in SVG) under a translate
    svg = tmp_path / "r.svg"
    svg.write_text(
        '<svg xmlns="http://www.w3.org/2000/svg"><g transform="translate(10, 5)">'
        '<path d="M 0 0 h 2 v 1 H 0 z"/></g></svg>'
    )
    shape = mldem.load_shape(svg)
    _same_polygon(shape, np.array([[0.0, 0.0], [0.0, -1.0], [2.0, -1.0], [2.0, 0.0]]))
    # a circle from four cubic arcs (kappa 0.5523, radial error <= 2.7e-4 of r), each
    # flattened to 16 chords: an inscribed 64-gon has 1.6e-3 less area than its circle, so
    # rescaling to unit equivalent diameter puts its vertices at 0.5 (1 + 8e-4) (+ the
    # Bezier error): within (0.5, 0.5 (1 + 1.2e-3))
    k = 0.5523 * 10
    d = (
        f"M 10 0 C 10 {k} {k} 10 0 10 C {-k} 10 -10 {k} -10 0 "
        f"C -10 {-k} {-k} -10 0 -10 C {k} -10 10 {-k} 10 0 Z"
    )
    (tmp_path / "c.svg").write_text(
        f'<svg xmlns="http://www.w3.org/2000/svg"><path d="{d}"/></svg>'
    )
    c = mldem.load_shape(tmp_path / "c.svg")
    r = np.hypot(*c.vertices.T)
    assert len(r) == 64
    assert np.all((r > 0.5) & (r < 0.5 * (1 + 1.2e-3)))


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("x.json", "{", "not JSON"),
        ("x.csv", "0,0\n1,1\n", "at least 3"),
        ("x.csv", "0,0\n1,1\n1,0\n0,1\n", "self-intersecting"),  # a bow tie
        ("x.svg", "<svg><path d='M0 0 A 1 1 0 0 1 1 1 Z'/></svg>", "arcs"),
        ("x.svg", "<svg><path d='M0 0 L1 0 L1 1'/></svg>", "0 closed outlines"),
        ("x.xyz", "", "unknown suffix"),
    ],
)
def test_bad_shape_files(tmp_path, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        mldem.load_shape(path)
    assert str(path) in str(info.value)


def test_missing_file():
    with pytest.raises(InputError, match="does not exist"):
        mldem.load_shape("/nonexistent/grain.json")


DECK = """
[run]
dt = 1e-5
duration = 1e-4
record_every = 1e-4
seed = 2
[contact]
kn = 1e5
kt = 1e5
[shapes.one]
type = "file"
path = "shapes/0.csv"
[shapes.lib]
type = "library"
dir = "shapes"
glob = "*.csv"
pick = PICK
[[particles]]
shape = "lib"
generator = "random"
box = [0.0, 0.0, 1.0, 1.0]
count = 20
size = 0.05
[[particles]]
shape = "one"
positions = [[2.0, 2.0]]
sizes = 0.05
"""


def _library(tmp_path, n=4):
    folder = tmp_path / "shapes"
    folder.mkdir()
    for k in range(n):  # regular polygons of 3 + k sides: distinct shapes
        t = 2 * np.pi * np.arange(3 + k) / (3 + k)
        np.savetxt(folder / f"{k}.csv", np.column_stack([np.cos(t), np.sin(t)]), delimiter=",")
    return folder


def test_deck_file_and_library_shapes(tmp_path):
    _library(tmp_path)
    deck_file = tmp_path / "deck.toml"
    deck_file.write_text(DECK.replace("PICK", '"all"'))
    deck = load_deck(deck_file)  # paths relative to the deck file, not the working folder
    sim, _ = build_simulation(deck)
    assert len(sim.shapes) == 4  # the file shape is the library's 0.csv: one shape
    counts = np.bincount(sim.state.shape_id[:20], minlength=4)
    assert sorted(counts) == [5, 5, 5, 5]  # 20 particles over 4 shapes, balanced
    sides = sorted(len(s.vertices) for s in sim.shapes)
    assert sides == [3, 4, 5, 6]


def test_deck_library_pick_and_errors(tmp_path):
    _library(tmp_path)
    raw = DECK.replace("PICK", "2")
    import tomllib

    deck = parse_deck(tomllib.loads(raw), base=tmp_path)
    sim, _ = build_simulation(deck)
    assert len({s.shape_hash() for s in sim.shapes}) in (2, 3)  # 2 drawn + the file one
    bad = tomllib.loads(DECK.replace("PICK", "9"))
    with pytest.raises(InputError, match=r"shapes.lib: pick = 9: the library .* holds 4"):
        parse_deck(bad, base=tmp_path)
    bad = tomllib.loads(DECK.replace("PICK", '"all"').replace('dir = "shapes"', 'dir = "no"'))
    with pytest.raises(InputError, match="shapes.lib: shape library .* is not a folder"):
        parse_deck(bad, base=tmp_path)
    bad = tomllib.loads(DECK.replace("PICK", '"all"').replace("shapes/0.csv", "shapes/9.csv"))
    with pytest.raises(InputError, match="shapes.one: shape file .* does not exist"):
        parse_deck(bad, base=tmp_path)
