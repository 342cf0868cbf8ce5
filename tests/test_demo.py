"""`mldem demo` draws the contact figure; its cases are real contacts of the exact resolver."""

import numpy as np
from typer.testing import CliRunner

from mldem.cli import get_app
from mldem.demo import demo_cases, outline, overlap_segment
from mldem.geometry import GeometricResolver


def test_demo_command_writes_the_figure(tmp_path):
    result = CliRunner().invoke(get_app(), ["demo", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    png = tmp_path / "contact_geometry.png"
    assert png.stat().st_size > 10_000


def test_demo_pairs_touch_and_overlap_segment_matches_overlap():
    """The drawn segment N1 N2 (from dense outlines) has the resolver's overlap length."""
    for title, s1, d1, p1, s2, d2, p2 in demo_cases():
        if s2 is None or "crossings" in title:  # walls; the farthest-pair case has M outside
            continue
        c = GeometricResolver((s1, s2)).particle_particle(d1, p1, d2, p2)
        assert c is not None
        seg = overlap_segment(
            outline(s1, d1, p1, 4000), outline(s2, d2, p2, 4000), c.point, c.normal
        )
        assert seg is not None
        assert abs(np.hypot(*(seg[1] - seg[0])) - c.overlap) < 1e-3 * d1
