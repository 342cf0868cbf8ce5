"""Matplotlib helpers for the experiments' figures (Agg backend, files only, no screen)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402

from .frame import world_outlines  # noqa: E402


def new_figure(width: float = 6.0, height: float = 4.0, polar: bool = False):
    """A (figure, axes) pair of ``width`` x ``height`` inches; polar axes when asked."""
    fig = plt.figure(figsize=(width, height))
    ax = fig.add_subplot(projection="polar" if polar else None)
    return fig, ax


def save(fig, path, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path`` (parents created), close it, return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def draw_particles(
    ax,
    shapes,
    shape_id,
    sizes,
    positions,
    angles,
    values=None,
    cmap: str = "viridis",
    facecolor="0.8",
    edgecolor="k",
    linewidth: float = 0.3,
    n_boundary: int = 64,
    clim=None,
) -> PolyCollection:
    """Filled particle outlines; coloured by ``values`` (N,) through ``cmap`` when given."""
    outlines = world_outlines(shapes, shape_id, sizes, positions, angles, n_boundary)
    coll = PolyCollection(
        outlines, facecolors=facecolor, edgecolors=edgecolor, linewidths=linewidth
    )
    if values is not None:
        coll.set_array(np.asarray(values, dtype=float))
        coll.set_cmap(cmap)
        if clim is not None:
            coll.set_clim(*clim)
    ax.add_collection(coll)
    ax.set_aspect("equal")
    ax.autoscale_view()
    return coll


def draw_walls(ax, segments, color="k", linewidth: float = 1.5) -> LineCollection:
    """Wall segments (W, 2, 2) m; removed (NaN) walls are skipped."""
    s = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
    s = s[np.isfinite(s).all(axis=(1, 2))]
    coll = LineCollection(s, colors=color, linewidths=linewidth)
    ax.add_collection(coll)
    return coll


def draw_force_chains(
    ax, segments, force, max_width: float = 4.0, color="tab:red", max_force=None
) -> LineCollection:
    """Force-chain segments (k, 2, 2) with line width proportional to ``force`` (k,).

    The largest force (or ``max_force``) gets ``max_width`` points.
    """
    f = np.abs(np.asarray(force, dtype=float))
    top = float(f.max(initial=0.0)) if max_force is None else float(max_force)
    widths = max_width * f / top if top > 0 else np.zeros_like(f)
    coll = LineCollection(np.asarray(segments, dtype=float), linewidths=widths, colors=color)
    ax.add_collection(coll)
    ax.set_aspect("equal")
    ax.autoscale_view()
    return coll


def rose_plot(ax, rose, color="tab:blue", edgecolor="k"):
    """Bars of a fabric.RoseHistogram on polar axes (fraction per sector)."""
    return ax.bar(
        rose.centres, rose.fraction, width=rose.width, color=color, edgecolor=edgecolor,
        align="center",
    )  # fmt: skip


def histogram_plot(ax, edges, counts, xlabel: str = "", ylabel: str = "count", **kwargs):
    """Step-free bar histogram from (edges (b+1,), counts (b,))."""
    edges = np.asarray(edges, dtype=float)
    bars = ax.bar(edges[:-1], counts, width=np.diff(edges), align="edge", **kwargs)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    return bars
