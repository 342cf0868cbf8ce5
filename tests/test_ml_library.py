"""Library models (ml/library.py, `mldem train --shapes DIR`): every pair of a shape folder's
templates against GeoDEM (status exact for all pair types, polygon pairs and walls exact
geometry), a deck of many shapes run with the library, and the refusals."""

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from mldem import Ellipse, FourierShape, GeometricResolver
from mldem.errors import InputError
from mldem.geometry.sampling_region import sample_pair_cases, sample_wall_cases
from mldem.ml.library import LibraryResolver, build_library, folder_shapes
from mldem.shapes import save_shape

GRAVEL = Path(__file__).resolve().parents[1] / "examples" / "gravel_shapes"
# two gravel Fourier grains (non-convex), two gravel polygons, and an ellipse
PICKS = ("0076", "0423", "0051", "0354")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("shapes")
    for name in PICKS:
        shutil.copy(GRAVEL / f"{name}.json", d)
    save_shape(Ellipse(0.6), d / "ellipse.json")
    (d / "summary.json").write_text(json.dumps({"source": "skimage:gravel", "grains": 4}))
    return d


@pytest.fixture(scope="module")
def library(folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("lib") / "lib"
    build_library(folder_shapes(folder), out, "lib", "test")
    return LibraryResolver.load(out)


def test_folder_shapes_skips_the_from_image_record(folder):
    found = folder_shapes(folder)
    assert [name for name, _ in found] == sorted([*PICKS, "ellipse"])


def test_every_pair_type_has_geodem_s_status(folder, library):
    """1500 pairs of the sampling region (deep to apart) for each of the 25 ordered
    template pairs: the status is GeoDEM's on every pair; polygon pairs are GeoDEM's rows
    exactly; smooth pairs' overlaps within 1e-3 of a size (leading-order features in the
    band, exact rows beyond)."""
    shapes = [s for _, s in folder_shapes(folder)]
    library.reset_counts()
    total = 0
    for k, a in enumerate(shapes):
        for m, b in enumerate(shapes):
            cases = sample_pair_cases(a, b, 1500, np.random.default_rng(10 * k + m))
            got = np.empty((1500, 6))
            want = np.empty((1500, 6))
            library.for_pair(a, b).particle_particle_into(*cases, got)
            GeometricResolver((a, b)).particle_particle_into(*cases, want)
            assert np.array_equal(got[:, 0], want[:, 0]), (k, m)
            if not (
                isinstance(a, FourierShape | Ellipse) and isinstance(b, FourierShape | Ellipse)
            ):
                assert np.array_equal(got, want)
            size = np.minimum(cases[0], cases[2])
            assert np.all(np.abs(got[:, 1] - want[:, 1]) <= 1e-3 * size)
            total += 1500
    counts = library.counts()
    assert counts["evaluated"] + counts["fallbacks"] == total
    assert counts["evaluated"] > 0 and counts["fallbacks"] > 0


def test_walls_from_tables_for_convex_smooth_templates_else_exact(folder, library):
    for k, shape in enumerate(s for _, s in folder_shapes(folder)):
        size, pose, alpha, d_o = sample_wall_cases(shape, 2000, np.random.default_rng(k))
        wall = np.ascontiguousarray(np.column_stack([alpha, d_o]))
        got, want = np.empty((2000, 6)), np.empty((2000, 6))
        library.for_pair(shape, shape).particle_wall_into(size, pose, wall, got)
        GeometricResolver(shape).particle_wall_into(size, pose, wall, want)
        if isinstance(shape, Ellipse):  # linear table: h to ~1e-8 of a size
            assert np.all(np.abs(got[:, 1] - want[:, 1]) <= 1e-7 * size)
            ok = np.abs(want[:, 1]) > 1e-7 * size
            assert np.array_equal(got[ok, 0], want[ok, 0])
        else:
            assert np.array_equal(got, want)


def test_a_deck_of_many_shapes_runs_with_the_library(folder, library, tmp_path):
    """A small bed of the five templates settles with the library and with GeoDEM; the
    library answered from its tables and sent the polygon pairs to exact geometry."""
    from mldem.deck import build_simulation, parse_deck

    raw = {
        "run": {
            "dt": 1e-4,
            "duration": 0.2,
            "record_every": 0.05,
            "seed": 3,
            "gravity": [0.0, -9.81],
        },
        "contact": {"kn": 2.5e5, "kt": 2.5e5, "friction": 0.3, "damping_ratio": 0.1},
        "shapes": {"mix": {"type": "library", "dir": str(folder), "glob": "[0-9e]*.json"}},
        "particles": [
            {
                "shape": "mix",
                "generator": "random",
                "box": [0.0, 0.0, 0.2, 0.12],
                "count": 25,
                "size": [0.012, 0.016],
                "density": 2650.0,
            }
        ],  # fmt: skip
        "walls": [{"type": "segment", "p0": [0.0, 0.0], "p1": [0.2, 0.0]}],
        "resolver": {"type": "net", "model": str(library.model.path)},
    }
    sim, kw = build_simulation(parse_deck(raw))
    assert isinstance(sim.resolver, LibraryResolver) and len(sim.shapes) == 5
    sim.run(**kw)
    counts = sim.resolver.counts()
    assert counts["evaluated"] > 0 and counts["fallbacks"] > 0
    assert sim.dynamic.pairs.cache.shape[1] > 0  # exact rows keep near-node lists
    strict = {**raw, "resolver": {**raw["resolver"], "strict": True}}
    with pytest.raises(InputError, match="no trained ranges"):
        build_simulation(parse_deck(strict))


def test_a_template_outside_the_library_is_refused(library):
    with pytest.raises(InputError, match="no template"):
        library.for_pair(Ellipse(0.3), Ellipse(0.3))


def test_train_shapes_writes_a_library_in_one_command(folder, tmp_path):
    import typer

    from mldem.ml.cli import register

    app = typer.Typer()
    register(app)
    out = tmp_path / "lib"
    res = CliRunner().invoke(app, ["train", "--shapes", str(folder), "--out", str(out)])
    assert res.exit_code == 0, res.output
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["shapes"]) == 5 and "--shapes" in manifest["training"]["command"]
    kinds = {e["id"]: e["pp"] for e in manifest["shapes"]}
    assert kinds["0051"] == "exact" and kinds["0076"] == "support_table"
    both = CliRunner().invoke(
        app, ["train", "--shapes", str(folder), "--shape", "grain-1", "--out", str(out)]
    )
    assert both.exit_code != 0 and "one of --shape or --shapes" in str(both.exception)
    empty = tmp_path / "empty"
    empty.mkdir()
    none = CliRunner().invoke(app, ["train", "--shapes", str(empty), "--out", str(out)])
    assert "no shape files" in str(none.exception)
    (out / "tables.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="unreadable") as exc:
        LibraryResolver.load(out)
    assert "\n" not in str(exc.value)


def test_a_deck_library_of_all_a_from_image_folder_skips_its_record(folder):
    """pick = "all" over a from-image folder: its summary.json is not a shape (before this,
    the deck failed on it)."""
    from mldem.deck.schema import LibraryShapeSpec

    spec = LibraryShapeSpec.model_validate({"type": "library", "dir": str(folder)})
    assert len(spec.shapes()) == 5


def test_damaged_libraries_are_refused_in_one_line(folder, tmp_path):
    """A truncated tables.npz, tables of another band, a missing template's tables."""
    out = tmp_path / "lib"
    build_library(folder_shapes(folder)[:2], out, "lib", "test")
    good = (out / "tables.npz").read_bytes()
    (out / "tables.npz").write_bytes(good[: len(good) // 2])
    cases = [("unreadable", None)]
    arrays = dict(np.load(io.BytesIO(good)))
    cases.append(("cap levels", {**arrays, "levels": arrays["levels"] * 2.0}))
    first = next(k for k in arrays if k.endswith("/table"))
    cases.append(("lacks", {k: v for k, v in arrays.items() if k != first}))
    for match, content in cases:
        if content is not None:
            np.savez(out / "tables.npz", **content)
        with pytest.raises(InputError, match=match) as exc:
            LibraryResolver.load(out)
        assert "\n" not in str(exc.value)
