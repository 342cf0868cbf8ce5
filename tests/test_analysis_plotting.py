"""Plotting helpers write files and encode values as promised (widths ~ force)."""

import matplotlib
import numpy as np

from mldem import Ellipse, FourierShape
from mldem.analysis import rose_histogram
from mldem.analysis.plotting import (
    draw_force_chains,
    draw_particles,
    draw_walls,
    histogram_plot,
    new_figure,
    rose_plot,
    save,
)


def test_backend_is_agg():
    assert matplotlib.get_backend().lower() == "agg"


def test_particles_walls_and_chains_figure(tmp_path):
    shapes = [Ellipse(0.5), FourierShape.template("grain-1")]
    pos = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.05]])
    fig, ax = new_figure()
    coll = draw_particles(ax, shapes, [0, 1, 0], [0.05, 0.05, 0.04], pos, [0, 1, 2],
                          values=[1.0, 2.0, 3.0], n_boundary=50)  # fmt: skip
    assert len(coll.get_paths()) == 3 and np.allclose(coll.get_array(), [1, 2, 3])
    # the first outline is the rotated, scaled template around its centroid
    verts = coll.get_paths()[0].vertices[:50]
    assert np.allclose(np.hypot(*verts.T).max(), Ellipse(0.5).a * 0.05, rtol=1e-3)
    walls = draw_walls(ax, np.array([[[-1, -0.1], [1, -0.1]], [[np.nan, 0], [0, 0]]]))
    assert len(walls.get_segments()) == 1  # the removed (NaN) wall is skipped
    segs = np.array([[[0, 0], [0.1, 0]], [[0.1, 0], [0.2, 0.05]]])
    chains = draw_force_chains(ax, segs, [2.0, 4.0], max_width=6.0)
    assert np.allclose(chains.get_linewidths(), [3.0, 6.0])
    out = save(fig, tmp_path / "sub" / "snap.png")
    assert out.exists() and out.read_bytes()[:4] == b"\x89PNG"


def test_rose_and_histogram(tmp_path):
    rose = rose_histogram(np.random.default_rng(0).uniform(0, np.pi, 500), bins=12)
    fig, ax = new_figure(polar=True)
    bars = rose_plot(ax, rose)
    assert len(bars) == 24
    assert np.allclose([b.get_height() for b in bars], rose.fraction)
    save(fig, tmp_path / "rose.png")
    fig, ax = new_figure()
    bars = histogram_plot(ax, [0.0, 1.0, 3.0], [5, 2], xlabel="force (N/m)")
    assert [b.get_width() for b in bars] == [1.0, 2.0]
    assert save(fig, tmp_path / "hist.pdf").stat().st_size > 0
