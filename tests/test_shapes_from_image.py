"""Grain shapes from images (mldem.shapes.from_image): a made image whose grains are
known exactly (outlines within one pixel), bad input, and the gravel photograph
(grain count and size distribution recorded in tests/data/gravel_grains.json)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely
from skimage import draw

from mldem.errors import InputError
from mldem.shapes.from_image import ImageOptions, grains_from_image

H, W = 170, 260


def _regular(n, centre, radius, angle=0.0, ry=None):
    t = angle + 2 * np.pi * np.arange(n) / n
    ry = radius if ry is None else ry
    return np.column_stack([centre[0] + radius * np.cos(t), centre[1] + ry * np.sin(t)])


def _rotated_ellipse(centre, a, b, angle, n=720):
    t = 2 * np.pi * np.arange(n) / n
    x, y = a * np.cos(t), b * np.sin(t)
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([centre[0] + c * x - s * y, centre[1] + s * x + c * y])


#: the made image's grains, vertices in (column, row) px; expected kind (None: either)
TRUTH = {
    "disk": (_regular(720, (40.3, 40.6), 18.0), "fourier"),
    "ellipse": (_rotated_ellipse((110.2, 42.7), 24.0, 12.5, 0.5), "fourier"),
    # corners: Fourier if 64 harmonics fit within fourier_tol, else a polygon
    "square": (_regular(4, (185.6, 44.1), 22.0, 0.3), None),
    "triangle": (_regular(3, (45.2, 118.4), 24.0, 0.2), None),
    # an L whose centroid lies outside it: not star-shaped about its centroid
    "ell": (np.array([[95, 95], [140, 95], [140, 108], [108, 108], [108, 140], [95, 140]]) + 0.4,
            "polygon"),
}  # fmt: skip
#: grains the segmentation must drop: a speck (area < min_area) and one cut by the border
SPECK = _regular(90, (190.0, 120.0), 2.2)
CUT = _regular(180, (250.0, 130.0), 20.0)


def _paint(img, verts, value):
    rr, cc = draw.polygon(verts[:, 1], verts[:, 0], img.shape)
    img[rr, cc] = value


def made_image(colour: bool = False) -> np.ndarray:
    img = np.full((H, W), 0.15)
    for verts, _ in TRUTH.values():
        _paint(img, verts, 0.85)
    _paint(img, SPECK, 0.85)
    _paint(img, CUT, 0.85)
    img = (img * 255).astype(np.uint8)
    return np.stack([img, img // 2, img], axis=-1) if colour else img


def _truth_geometry(verts) -> shapely.Polygon:
    return shapely.Polygon(np.column_stack([verts[:, 0], -verts[:, 1]]))  # x = col, y = -row


@pytest.fixture(scope="module")
def made():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing may be skipped
        return grains_from_image(made_image(), ImageOptions(sigma=0.0, opening=0))


def _match(gs, verts):
    truth = _truth_geometry(verts)
    c = np.array(truth.centroid.coords[0])
    return min(gs.grains, key=lambda g: np.hypot(*(g.centre - c))), truth


def test_made_image_finds_each_grain_and_drops_speck_and_border(made):
    assert len(made.grains) == len(TRUTH)
    assert made.dropped_border == 1
    assert made.dropped_small == 1
    assert made.skipped == []


@pytest.mark.parametrize("name", sorted(TRUTH))
def test_made_image_outlines_within_one_pixel(made, name):
    verts, kind = TRUTH[name]
    g, truth = _match(made, verts)
    assert kind is None or g.kind == kind
    placed = shapely.Polygon(g.placed_outline(2048))
    # the template as placed: within one pixel of the exact outline (both directions)
    dist = shapely.hausdorff_distance(placed.exterior, truth.exterior, densify=0.01)
    assert dist <= 1.0, (name, dist)
    assert abs(placed.area - truth.area) / truth.area < 0.04
    # the built template has the equivalent diameter the file records
    assert g.size == pytest.approx(np.sqrt(placed.area / (np.pi / 4)), rel=1e-3)


def test_made_image_morphology_against_exact_shapes(made):
    g, truth = _match(made, TRUTH["ellipse"][0])
    assert g.morphology["aspect"] == pytest.approx(12.5 / 24.0, abs=0.03)
    # D_2 of an exact ellipse's radius about its centre, from a fine FFT
    t = 2 * np.pi * np.arange(4096) / 4096
    r = 1.0 / np.sqrt((np.cos(t) / 24.0) ** 2 + (np.sin(t) / 12.5) ** 2)
    f = np.abs(np.fft.rfft(r))
    assert g.morphology["elongation"] == pytest.approx(2 * f[2] / f[0], abs=0.02)
    d, _ = _match(made, TRUTH["disk"][0])
    assert d.morphology["convexity"] == pytest.approx(1.0, abs=0.02)
    assert d.morphology["elongation"] < 0.02
    ell, truth = _match(made, TRUTH["ell"][0])
    assert ell.morphology["convexity"] == pytest.approx(
        truth.area / truth.convex_hull.area, abs=0.03
    )
    assert np.isnan(ell.morphology["elongation"])  # not star-shaped: no radial spectrum
    assert d.morphology["equivalent_diameter_px"] == pytest.approx(36.0, abs=0.5)


def test_colour_image_gives_the_same_grains(made):
    gs = grains_from_image(made_image(colour=True), ImageOptions(sigma=0.0, opening=0))
    a = sorted(g.morphology["area_px"] for g in gs.grains)
    b = sorted(g.morphology["area_px"] for g in made.grains)
    assert a == b


def test_touching_disks_are_split():
    img = np.zeros((80, 120))
    _paint(img, _regular(360, (40.0, 40.0), 16.0), 1.0)
    _paint(img, _regular(360, (70.0, 40.0), 16.0), 1.0)  # overlapping by 2 px
    gs = grains_from_image(img, ImageOptions(sigma=0.0, opening=0))
    assert len(gs.grains) == 2
    for g in gs.grains:
        assert g.morphology["area_px"] == pytest.approx(np.pi * 16**2, rel=0.08)


def test_pixel_size_and_files(made, tmp_path):
    from mldem.shapes import load_shape
    from mldem.shapes.from_image import write_grains

    gs = grains_from_image(made_image(), ImageOptions(sigma=0.0, opening=0, pixel_size=1e-3))
    write_grains(gs, tmp_path)
    rows = (tmp_path / "grains.csv").read_text().splitlines()
    assert len(rows) == 1 + len(TRUTH)
    head = rows[0].split(",")
    for col in ("id", "area_px", "equivalent_diameter_px", "aspect", "convexity", "roundness",
                "elongation", "irregularity", "roughness"):  # fmt: skip
        assert col in head
    first = dict(zip(head, rows[1].split(","), strict=True))
    assert float(first["equivalent_diameter_m"]) == pytest.approx(
        1e-3 * float(first["equivalent_diameter_px"]), rel=1e-5
    )
    rec = json.loads((tmp_path / first["file"]).read_text())
    assert rec["size_m"] == pytest.approx(1e-3 * rec["size_px"])
    shape = load_shape(tmp_path / first["file"])
    assert shape.family == rec["family"]
    assert (tmp_path / "outlines.png").stat().st_size > 10_000


# -- bad input ----------------------------------------------------------------------------


def test_empty_segmentation_is_an_input_error():
    with pytest.raises(InputError, match="segmentation is empty"):
        grains_from_image(np.full((50, 50), 0.3))
    img = np.zeros((60, 60))
    _paint(img, _regular(90, (30.0, 30.0), 2.0), 1.0)  # a speck only
    with pytest.raises(InputError, match="specks below --min-area"):
        grains_from_image(img, ImageOptions(sigma=0.0, opening=0))


def test_too_small_to_resolve_and_bad_options():
    with pytest.raises(InputError, match="cannot be resolved"):
        ImageOptions(min_area=4).check()
    with pytest.raises(InputError, match="--threshold"):
        ImageOptions(threshold="best").check()
    with pytest.raises(InputError, match="--pixel-size"):
        ImageOptions(pixel_size=-1.0).check()
    with pytest.raises(InputError, match="too small"):
        grains_from_image(np.zeros((4, 4)))


def test_unrepresentable_grain_is_skipped_with_a_warning():
    # a ring has a hole: filled first, so a grain; a grain that only a polygon can be
    # (the L) is skipped with --shape-kind fourier, saying which and why
    img = np.full((H, W), 0.15)
    _paint(img, TRUTH["ell"][0], 0.85)
    _paint(img, TRUTH["disk"][0], 0.85)
    with pytest.warns(UserWarning, match=r"grain at label \d+ skipped: no Fourier shape: not star"):
        gs = grains_from_image(img, ImageOptions(sigma=0.0, opening=0, shape_kind="fourier"))
    assert len(gs.grains) == 1 and len(gs.skipped) == 1


def test_cli_errors_are_one_line_exit_2(tmp_path):
    from typer.testing import CliRunner

    from mldem.cli import get_app

    runner = CliRunner()
    bad = tmp_path / "bad.png"
    bad.write_text("not an image")
    flat = tmp_path / "flat.png"
    from skimage import io

    io.imsave(flat, np.full((40, 40), 90, dtype=np.uint8), check_contrast=False)
    for args, message in (
        ([str(tmp_path / "missing.png")], "does not exist"),
        ([str(bad)], "cannot be read as an image"),
        ([str(flat)], "segmentation is empty"),
        ([str(flat), "--min-area", "3"], "cannot be resolved"),
    ):
        res = runner.invoke(
            get_app(), ["shapes", "from-image", *args, "--out", str(tmp_path / "o")]
        )
        assert res.exit_code == 2, res.output
        lines = [ln for ln in res.output.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]


def test_cli_writes_and_refuses_to_mix_runs(tmp_path):
    from skimage import io
    from typer.testing import CliRunner

    from mldem.cli import get_app

    path = tmp_path / "made.png"
    io.imsave(path, made_image(colour=True), check_contrast=False)
    out = tmp_path / "grains"
    args = ["shapes", "from-image", str(path), "--out", str(out), "--sigma", "0", "--opening", "0"]
    res = CliRunner().invoke(get_app(), args)
    assert res.exit_code == 0, res.output
    assert len(list(out.glob("[0-9]*.json"))) == len(TRUTH)
    res = CliRunner().invoke(get_app(), args)
    assert res.exit_code == 2 and "--overwrite" in res.output
    res = CliRunner().invoke(get_app(), [*args, "--overwrite"])
    assert res.exit_code == 0, res.output


# -- the gravel photograph ------------------------------------------------------------------

GRAVEL_RECORD = Path(__file__).parent / "data" / "gravel_grains.json"
#: the options the record was made with (also the README's and the experiment's)
GRAVEL_OPTIONS = {"threshold": "local"}


def gravel_statistics(gs) -> dict:
    d = np.array([g.morphology["equivalent_diameter_px"] for g in gs.grains])
    return {
        "grains": len(gs.grains),
        "diameter_px_percentiles": {
            str(q): float(np.percentile(d, q)) for q in (10, 25, 50, 75, 90)
        },
        "fourier_fraction": float(np.mean([g.kind == "fourier" for g in gs.grains])),
    }


def test_gravel_count_and_size_distribution_are_stable():
    """Stability, not truth: the numbers of tests/data/gravel_grains.json were recorded
    from this code (scikit-image 0.26) on skimage.data.gravel() with GRAVEL_OPTIONS, after
    checking the outline figure by eye. A change of the pipeline or of scikit-image that
    moves the grain count by more than 3 % or a diameter percentile by more than 3 %
    fails here and must be looked at (and the record remade on purpose)."""
    from skimage import data

    gs = grains_from_image(data.gravel(), ImageOptions(**GRAVEL_OPTIONS))
    now = gravel_statistics(gs)
    rec = json.loads(GRAVEL_RECORD.read_text())
    assert now["grains"] == pytest.approx(rec["grains"], rel=0.03)
    for q, v in rec["diameter_px_percentiles"].items():
        assert now["diameter_px_percentiles"][q] == pytest.approx(v, rel=0.03), q
    assert now["fourier_fraction"] == pytest.approx(rec["fourier_fraction"], abs=0.05)
    # independent bounds: the grains cover less than the foreground, the image's 512 px
    # hold grains of 10-30 px (by eye on the photograph)
    assert 8 < now["diameter_px_percentiles"]["50"] < 30
    assert sum(g.morphology["area_px"] for g in gs.grains) < 512 * 512
    # the library shipped beside examples/gravel.toml is 30 of these grains (same ids)
    from mldem.experiments.common import EXAMPLES_DIR

    shipped = sorted((EXAMPLES_DIR / "gravel_shapes").glob("*.json"))
    assert len(shipped) == 30
    by_id = {g.id: g for g in gs.grains}
    for path in shipped:
        rec = json.loads(path.read_text())
        g = by_id[rec["id"]]
        assert g.kind == rec["family"], path.name
        assert g.size == pytest.approx(rec["size_px"], rel=0.03), path.name


def test_polygons_capped_at_max_vertices():
    img = np.zeros((80, 80))
    verts = _regular(720, (40.0, 40.0), 25.0)
    _paint(img, verts, 1.0)
    opts = ImageOptions(sigma=0.0, opening=0, shape_kind="polygon", max_vertices=12)
    (g,) = grains_from_image(img, opts).grains
    assert 3 <= len(g.descriptor["vertices"]) <= 12
    assert "at most 12 vertices" in g.note
    # still the disk: a 12-gon inscribed in r = 25 is within r (1 - cos(pi / 12)) = 0.85 px
    placed = shapely.Polygon(g.placed_outline(2048))
    truth = _truth_geometry(verts)
    assert shapely.hausdorff_distance(placed.exterior, truth.exterior, densify=0.01) < 2.0
