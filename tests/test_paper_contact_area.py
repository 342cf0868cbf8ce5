"""``mldem paper --contact area`` and ``mldem experiment X --contact area`` (issue 19): the
experiments on AreaSpring (GeoDEM only) in their own folder, and the report's "Appendix A
law vs area law" table against a depth-law run.

The runs are the quick rockfall (the cheapest experiment: one ellipse and three walls),
shortened further so that the suite stays fast; a stand-in NetDEM (an exact resolver)
makes NetDEM available, so that skipping it under --contact area is the law's doing."""

from __future__ import annotations

import json
import re
import shutil

import pytest
from typer.testing import CliRunner

from mldem import AreaSpring, GeometricResolver, LinearSpring, cli
from mldem.experiments import common, realizations, report, rockfall

runner = CliRunner()

#: simulated time of the shortened quick rockfall (s): past the first bounces
DURATION = 0.35


@pytest.fixture
def built(monkeypatch, tmp_path):
    """Run in ``tmp_path`` with the shortened rockfall and a stand-in NetDEM; the list of
    (law class, resolver class, resolver type) of every simulation the experiments build."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(rockfall, "QUICK_DURATION", DURATION)
    monkeypatch.setattr(
        common, "load_network", lambda shape, model: (GeometricResolver(shape), None)
    )
    seen = []
    original = common.build

    def spy(deck, resolver=None):
        sim, kw = original(deck, resolver)
        seen.append((type(sim.contact), sim.resolver))
        return sim, kw

    monkeypatch.setattr(common, "build", spy)
    return seen


def invoke(*args: str):
    return runner.invoke(cli.get_app(), list(args))


def table_row(md: str, quantity: str) -> list[str]:
    """The cells of the report's table row that starts with ``quantity``."""
    for line in md.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] == quantity:
            return cells
    raise AssertionError(f"no row {quantity!r} in the report")


def section(md: str, title: str) -> str:
    """The text of the report's ``## title`` section."""
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", md, re.S | re.M)
    assert match, f"no section {title!r}"
    return match.group(1)


def test_paper_area_runs_geodem_on_areaspring_in_its_folder_and_compares(built, tmp_path):
    depth_dir = tmp_path / "results/paper/quick"
    area_dir = tmp_path / "results/paper-area/quick"

    result = invoke("paper", "--quick", "--only", "rockfall")
    assert result.exit_code == 0, result.output
    depth_built = list(built)
    assert {law for law, _ in depth_built} == {LinearSpring}
    assert {r.describe()["type"] for _, r in depth_built} == {"geo"}  # stand-in NetDEM: exact
    # per case GeoDEM, the stand-in NetDEM, and the stand-in again as the paper's nets
    assert len(depth_built) == 3 * len(rockfall.CASES)
    depth_summary = (depth_dir / "rockfall/summary.json").read_bytes()
    depth = json.loads(depth_summary)
    assert set(depth["case1"]["runs"]) == {"GeoDEM", "NetDEM"}
    paper_nets = json.loads((depth_dir / "rockfall_paper-nets/summary.json").read_text())
    assert set(paper_nets["case1"]["runs"]) == {"NetDEM, paper's nets"}
    assert depth["contact_law"] == "depth"

    built.clear()
    result = invoke("paper", "--quick", "--contact", "area", "--only", "rockfall")
    assert result.exit_code == 0, result.output
    assert (depth_dir / "rockfall/summary.json").read_bytes() == depth_summary  # untouched
    assert {law for law, _ in built} == {AreaSpring}
    assert all(isinstance(r, GeometricResolver) for _, r in built)
    assert len(built) == len(rockfall.CASES)  # NetDEM available, but not run
    area = json.loads((area_dir / "rockfall/summary.json").read_text())
    assert area["contact_law"] == "area"
    assert set(area["case1"]["runs"]) == {"GeoDEM"}
    assert common.AREA_NETDEM_NOTE in area["notes"]
    for case in rockfall.CASES:  # the quick runs reach the walls: the laws act
        assert area[case]["runs"]["GeoDEM"]["bounces"] >= 1

    md = (area_dir / "report.md").read_text()
    assert md.count("NetDEM is not run") == 1 and common.AREA_NETDEM_NOTE not in md
    assert "FAILED" not in md
    law = section(md, "Appendix A law vs area law")
    assert str(depth_dir.relative_to(tmp_path)) in law  # the default comparison folder
    for quantity, case, key in [
        (
            "rockfall case 1: mechanical energy drift (%)",
            "case1",
            "mechanical_energy_drift_percent",
        ),
        ("rockfall case 2: dissipated energy (J/m)", "case2", "dissipated_J_per_m"),
        ("wall time (s): rockfall", "case1", "wall_s"),
    ]:
        d = depth[case]["runs"]["GeoDEM"][key]
        a = area[case]["runs"]["GeoDEM"][key]
        assert table_row(law, quantity)[1:] == [report.fmt(d, 4), report.fmt(a, 4),
                                                 report.fmt(a / d, 3)]  # fmt: skip
    # the two laws give different numbers: the area run is not the depth run again
    d2, a2 = (s["case2"]["runs"]["GeoDEM"]["dissipated_J_per_m"] for s in (depth, area))
    assert d2 != a2
    # experiments that neither run has are left out of the table
    assert "packing" not in law and "pendulum" not in law

    # --report-only with --compare: another folder, or one without depth-law summaries
    shutil.copytree(depth_dir, tmp_path / "elsewhere")
    shutil.rmtree(depth_dir)
    args = ("paper", "--quick", "--contact", "area", "--report-only")
    result = invoke(*args, "--compare", str(area_dir))  # area summaries only: nothing to compare
    assert result.exit_code == 0, result.output
    law = section((area_dir / "report.md").read_text(), "Appendix A law vs area law")
    assert "No depth-law summaries" in law and "|" not in law
    result = invoke(*args, "--compare", str(tmp_path / "elsewhere"))
    assert result.exit_code == 0, result.output
    law = section((area_dir / "report.md").read_text(), "Appendix A law vs area law")
    d = depth["case2"]["runs"]["GeoDEM"]["dissipated_J_per_m"]
    assert table_row(law, "rockfall case 2: dissipated energy (J/m)")[1] == report.fmt(d, 4)

    # each law's report reads only its own summaries
    assert report.collect(area_dir, quick=True, contact="depth") == {}
    assert set(report.collect(area_dir, quick=True, contact="area")) == {"rockfall"}
    assert report.collect(tmp_path / "elsewhere", quick=True, contact="area") == {}


def test_experiment_contact_area_writes_under_results_area(built, tmp_path):
    result = invoke("experiment", "rockfall", "--quick", "--contact", "area")
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "results/area/rockfall/summary.json").read_text())
    assert summary["contact_law"] == "area" and set(summary["case2"]["runs"]) == {"GeoDEM"}
    assert {law for law, _ in built} == {AreaSpring}
    assert not (tmp_path / "results/rockfall").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("paper", "--contact", "area", "--resolver", "net"), "error: --contact area: the area"),
        (("experiment", "rockfall", "--contact", "area", "--resolver", "net"),
         "error: --contact area: the area"),
        (("paper", "--compare", "results/paper"), "error: --compare: only with --contact area"),
        (("paper", "--contact", "hertz"), None),
    ],
)  # fmt: skip
def test_bad_contact_options_are_refused_before_any_run(built, tmp_path, args, message):
    result = invoke(*args)
    assert result.exit_code == 2, result.output
    if message is not None:
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(message), result.output
    assert built == []
    assert not (tmp_path / "results").exists()


def test_realizations_carry_the_contact_law_to_their_workers(tmp_path):
    """Realization tasks may run in other processes: the law travels in their payload
    (depth tasks keep the payload, and so the run ids, they had before --contact)."""
    stages = realizations.STAGES["packing"]
    depth, _ = realizations.tasks(stages, "geo", 2, True, common.DEFAULT_MODEL, tmp_path)
    with common.contact_law("area"):
        area, notes = realizations.tasks(stages, "both", 2, True, common.DEFAULT_MODEL, tmp_path)
    assert all("contact" not in t.payload for t in depth)
    assert [t.payload["contact"] for t in area] == ["area", "area"]
    assert {t.payload["resolver"] for t in area} == {"geo"} and notes == [common.AREA_NETDEM_NOTE]
    assert {t.run_id for t in area}.isdisjoint(t.run_id for t in depth)
