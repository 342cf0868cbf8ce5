"""Experiments 3-6 (quick variants) and the report: physics-level sanity against
independent expectations (areas, closed-form contact distances, Coulomb's law,
kinematics of the lid), outputs on disk, and the cvt deck generator."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from shapely.geometry import Polygon as ShapelyPolygon

from mldem import Ellipse
from mldem.deck import cvt as cvt_module
from mldem.deck import parse_deck, place_particles
from mldem.deck.state_file import load_state
from mldem.engine.recorders import read_hdf5
from mldem.errors import InputError
from mldem.experiments import compression, packing, repose
from mldem.experiments.dense import VTK_INSTANTS, load_raw, packing_raw, signature


def _cvt_raw(count=40, box=(0.0, 0.0, 0.5, 0.5)):
    return {
        "run": {"dt": 1e-4, "duration": 0.01, "record_every": 0.01, "seed": 4},
        "contact": {"kn": 1e7, "kt": 1e7},
        "shapes": {"e": {"type": "ellipse", "aspect": 0.5}},
        "particles": [
            {"shape": "e", "generator": "cvt", "box": list(box), "count": count,
             "size": [0.04, 0.06], "angle": [0.0, math.pi], "iterations": 30}
        ],
    }  # fmt: skip


def _outline(shape, size, pos, angle, n=256):
    c, s = math.cos(angle), math.sin(angle)
    pts = shape.boundary(n) * size
    return ShapelyPolygon(pts @ np.array([[c, s], [-s, c]]) + pos)


def test_cvt_generator_removes_all_overlaps_checked_by_polygon_clipping():
    # a little denser than the paper (42 per 0.25 m^2) so that overlaps occur at the start
    deck = parse_deck(_cvt_raw(count=45, box=(0.0, 0.0, 0.5, 0.5)))
    ((_, p),) = place_particles(deck)
    report = cvt_module.last_report()
    assert report.found > 0 and report.removed == report.found and report.remaining == 0
    shape = Ellipse(0.5)
    polys = [
        _outline(shape, s, x, a) for s, x, a in zip(p.sizes, p.positions, p.angles, strict=True)
    ]
    box = ShapelyPolygon([(0, 0), (0.5, 0), (0.5, 0.5), (0, 0.5)])
    for i, pi in enumerate(polys):
        assert box.contains(pi), f"particle {i} crosses the box"
        for pj in polys[i + 1 :]:
            # 256-gon outlines lie inside the ellipses: a true overlap would show here
            assert pi.intersection(pj).area < 1e-9
    assert np.all((p.sizes >= 0.04) & (p.sizes <= 0.06))


def test_cvt_generator_rejects_bad_angle_range_naming_the_field():
    raw = _cvt_raw()
    raw["particles"][0]["angle"] = [1.0, 0.5]
    with pytest.raises(InputError, match=r"particles\[0\]"):
        parse_deck(raw)


@pytest.fixture(scope="module")
def dense(tmp_path_factory):
    """Quick packing, compression and repose with GeoDEM, in one temporary results tree."""
    root = tmp_path_factory.mktemp("results")
    out = {"root": root}
    out["packing"] = packing.run("geo", root / "packing", quick=True)
    out["compression"] = compression.run(
        "geo", root / "compression", quick=True, packing_out=root / "packing"
    )
    out["repose"] = repose.run("geo", root / "repose", quick=True, packing_out=root / "packing")
    return out


def test_packing_settles_inside_the_box_at_a_plausible_density(dense):
    root = dense["root"] / "packing"
    rec = read_hdf5(root / "record_geo.h5")
    deck = parse_deck(packing_raw(True))
    x0, y0, x1, y1 = deck.blocks[0].box
    pos, size = rec.position[-1], rec.size
    shape = rec.shapes[0]
    assert np.all((pos[:, 0] > x0) & (pos[:, 0] < x1) & (pos[:, 1] > y0))
    # every particle's outline (inner 256-gon) inside the box: walls held them
    for s, x, a in zip(size, pos, rec.angle[-1], strict=True):
        b = _outline(shape, s, x, a).bounds
        assert b[0] > x0 - 0.01 * s and b[2] < x1 + 0.01 * s and b[1] > y0 - 0.01 * s
    run = dense["packing"]["runs"]["GeoDEM"]
    phi = run["packing_fraction"]
    # independent lower bound: all solid area spread over the box width up to the highest point
    solid = float(np.sum(shape.area * size**2))
    highest = max(
        _outline(shape, s, x, a).bounds[3] for s, x, a in zip(size, pos, rec.angle[-1], strict=True)
    )
    assert solid / ((x1 - x0) * highest) < phi < 0.9069  # densest ellipse packing (affine hex)
    assert phi > 0.7


def test_packing_kinetic_energy_decays_and_expansion_adds_contacts(dense):
    run = dense["packing"]["runs"]["GeoDEM"]
    assert run["final_kinetic_energy_J_per_m"] < 1e-3 * run["max_kinetic_energy_J_per_m"]
    # enlarging every particle by 1 % can only create contacts
    assert run["mean_coordination_expanded_1pct"] >= run["mean_coordination"] > 1.0
    assert run["initial_overlaps_removed"] == run["initial_overlaps_found"]
    hist = run["coordination_histogram"]
    assert sum(hist) == run["particles"] == packing.QUICK["count"]


def test_packing_writes_its_outputs(dense):
    root = dense["root"] / "packing"
    summary = json.loads((root / "summary.json").read_text())
    for name in summary["figures"]:
        assert (root / name).stat().st_size > 1000
    assert (root / "packing_geo.gif").read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert len(list((root / "vtk_geo").glob("*.vtu"))) >= VTK_INSTANTS
    arrays, meta = load_state(root / "state_geo.npz")
    assert meta["signature"] == signature(packing_raw(True))
    assert len(arrays["sizes"]) == packing.QUICK["count"]


def test_compression_stress_rises_with_lid_kinematics_and_coulomb_bound(dense):
    run = dense["compression"]["runs"]["GeoDEM"]
    assert run["packing_state_reused"] is True
    # the lid moves at 0.1 m/s for the quick duration: strain from kinematics alone
    expected = 0.1 * compression.QUICK_DURATION / run["initial_height_m"]
    assert run["strain"] == pytest.approx(expected, rel=1e-6)
    assert run["peak_axial_stress_Pa"] > 1e3
    assert 0.0 < run["lateral_over_axial_last_quarter"] < 1.0
    assert run["max_shear_over_friction_normal"] <= 1.0 + 1e-9


def test_compression_stress_history_rises(dense):
    rec = read_hdf5(dense["root"] / "compression" / "record_geo.h5")
    raw = load_raw(compression.DECK)
    s = compression.stresses(rec, compression.lid_index(raw))
    n = len(s["axial"])
    assert np.mean(s["axial"][-n // 5 :]) > 5 * np.mean(s["axial"][: n // 5] + 1.0)
    # lid height falls linearly at 0.1 m/s
    np.testing.assert_allclose(s["height"][0] - s["height"], 0.1 * (s["time"] - s["time"][0]),
                               atol=1e-9)  # fmt: skip


def test_repose_heap_angle_is_positive_and_below_45_degrees(dense):
    run = dense["repose"]["runs"]["GeoDEM"]
    assert 0.0 < run["angle_of_repose_deg"] < 45.0
    assert run["angle_uncertainty_deg"] > 0.0
    assert run["particles_below_floor"] == 0
    width = packing.QUICK["width"]
    assert run["runout_m"] > width  # the bed spread past the removed right wall


def test_tangent_distances_match_ellipse_axes():
    shape = Ellipse(0.5)
    size = 0.05
    d = repose.tangent_distances(shape, size, size, 0.0, np.array([0.0, math.pi / 2]))
    a = shape.a * size  # semi-major axis (m) of an ellipse of this size
    b = shape.b * size
    np.testing.assert_allclose(d, [2 * a, 2 * b], rtol=1e-7)


def test_tangent_scan_geodem_reports_no_overlap_at_tangency():
    from mldem import GeometricResolver

    shape = Ellipse(0.5)
    scan = repose.tangent_scan({"geo": GeometricResolver(shape)}, shape, n=90)
    assert np.max(scan["geo"]) < 1e-6 * repose.SCAN_SIZES[0]
    # the cue sits between the inscribed and the bounding circles of the pair
    r_in, r_out = shape.inner_radius * 0.05, shape.bounding_radius * 0.05
    assert np.all((scan["distance"] > 2 * r_in) & (scan["distance"] < 2 * r_out))


def test_tangent_scan_shows_the_paper_nets_beside_the_default_model():
    """Fig. 27 with the default ellipse-0.5 (support function) also scans the paper's nets:
    at exact tangency ours report no overlap (below 1e-9 of a size), the paper's do."""
    from mldem import NetworkResolver

    shape = Ellipse(0.5)
    ours = {"net": NetworkResolver.load("ellipse-0.5")}
    scanned = {**ours, **repose.paper_nets(ours, shape, "ellipse-0.5")}
    assert list(scanned) == ["net", "net-paper"]
    assert repose.paper_nets(ours, shape, "ellipse-0.5-paper") == {}
    scan = repose.tangent_scan(scanned, shape, n=360)
    size = repose.SCAN_SIZES[0]
    assert np.max(scan["net"]) < 1e-9 * size
    assert np.max(scan["net-paper"]) > 1e-4 * size


def test_report_tables_and_inline_figures(dense, tmp_path):
    from mldem.experiments import report_render

    results = {k: dense[k] for k in ("packing", "compression", "repose")}
    for k in results:  # the report reads figures relative to its folder
        (tmp_path / k).symlink_to(dense["root"] / k)
    md, page = report_render.write_report(results, tmp_path, quick=True, total_s=1.0)
    text = md.read_text()
    assert "Table 2" in text and "angle of repose" in text and "41,760" in text
    assert "fig17_snapshots.png" in text and "fig27_tangent_scan.png" in text
    geo_time = dense["packing"]["runs"]["GeoDEM"]["wall_s"]
    assert f"{geo_time:.4g}" in text
    assert page.read_text().count("data:image/png;base64,") >= 10


@pytest.mark.slow
def test_irregular_quick_packing_and_compression(tmp_path):
    from mldem.experiments import irregular

    s = irregular.run("geo", tmp_path / "irregular", quick=True)
    pack = s["packing"]["runs"]["GeoDEM"]
    comp = s["compression"]["runs"]["GeoDEM"]
    assert pack["particles_outside_box"] == 0
    assert 0.0 < comp["lateral_over_axial_last_quarter"] < 1.0
    assert comp["max_shear_over_friction_normal"] <= 1.0 + 1e-9


def test_collect_merges_a_separate_netdem_run_and_skips_the_other_mode(tmp_path):
    from mldem.experiments import report, report_render

    def write(folder, runs, quick, figures=()):
        (tmp_path / folder).mkdir()
        for f in figures:
            (tmp_path / folder / f).write_bytes(b"\x89PNG fake")
        summary = {"quick": quick, "runs": runs, "figures": list(figures), "notes": []}
        (tmp_path / folder / "summary.json").write_text(json.dumps(summary))

    write("repose", {"GeoDEM": {"wall_s": 2.0, "steps": 10}}, False, ["a.png"])
    write("repose_net", {"NetDEM": {"wall_s": 5.0, "steps": 10}}, False, ["b.png"])
    write("repose_quick", {"NetDEM": {"wall_s": 9.0, "steps": 1}}, True)
    write("packing", {"GeoDEM": {"wall_s": 1.0, "steps": 10}}, True)
    got = report.collect(tmp_path, quick=False)
    assert set(got) == {"repose"}  # the quick packing is not mixed into a full report
    assert got["repose"]["runs"]["NetDEM"]["wall_s"] == 5.0
    assert got["repose"]["_folders"] == ["repose", "repose_net"]
    md, _ = report_render.write_report(got, tmp_path, quick=False, total_s=0.0)
    text = md.read_text()
    assert "repose/a.png" in text and "repose_net/b.png" in text


def test_irregular_rows_and_explanation_use_both_stages():
    """The irregular experiment's numbers reach the comparison table and the explanations,
    with the stresses in kPa and the expanded coordination in brackets."""
    from mldem.experiments import report, report_render

    pack = {
        label: {"mean_coordination": c, "mean_coordination_expanded_1pct": e,
                "final_relative_kinetic_energy": k, "packing_fraction": f,
                "bed_surface_m": [1.0, top]}
        for label, c, e, k, f, top in (("GeoDEM", 3.6, 3.8, 0.004, 0.81, 1.345),
                                       ("NetDEM", 1.8, 4.2, 0.41, 0.86, 1.252))
    }  # fmt: skip
    comp = {"GeoDEM": {"peak_axial_stress_Pa": 312e3}, "NetDEM": {"peak_axial_stress_Pa": 83e3}}
    results = {"irregular": {"packing": {"runs": pack}, "compression": {"runs": comp}}}
    rows = {r[0]: r for r in report.comparison_rows(results)}
    assert rows["irregular packing: mean coordination (1 % expanded)"][2:4] == [
        "3.6 (3.8)",
        "1.8 (4.2)",
    ]
    assert rows["irregular compression: peak axial stress (kPa)"][2:4] == ["312", "83"]
    text = " ".join(report_render.explanations(results))
    assert "83 kPa against GeoDEM's 312 kPa" in text and "1.252 m vs 1.345 m" in text


def test_explanations_attribute_the_flaws_to_the_paper_nets_and_describe_ours():
    """With our support-function NetDEM and the paper's nets side by side (mldem paper),
    the prose on missed contacts quotes the paper's nets; ours gets its own paragraph."""
    from mldem.experiments import report, report_render

    def run(c, e, k, f, **extra):
        return {"mean_coordination": c, "mean_coordination_expanded_1pct": e,
                "final_relative_kinetic_energy": k, "packing_fraction": f, **extra}  # fmt: skip

    pack = {
        "GeoDEM": run(4.20, 4.33, 1e-4, 0.826),
        "NetDEM": run(4.18, 4.30, 2e-4, 0.824, netdem_pp_method="support_table"),
        report.PAPER_NETS: run(1.36, 3.68, 0.35, 0.802, netdem_pp_method="nets"),
    }
    text = " ".join(report_render.explanations({"packing": {"runs": pack}}))
    assert "mean coordination is 1.36 against GeoDEM's 4.20" in text
    assert "coordination 4.18 (GeoDEM 4.20)" in text
    # a NetDEM run of our model alone is not blamed for the nets' flaws
    alone = {k: pack[k] for k in ("GeoDEM", "NetDEM")}
    text = " ".join(report_render.explanations({"packing": {"runs": alone}}))
    assert "missing contacts" not in text and "coordination 4.18 (GeoDEM 4.20)" in text
