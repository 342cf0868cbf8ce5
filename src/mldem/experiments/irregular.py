"""Experiment 6 (paper Section 5.6, Figs. 28-30): packing then oedometric compression of
500 irregular grains of one template, all of size 0.05 m.

The paper's CT-scanned template is not given; ours is the shipped Fourier
grain ``grain-1`` (PAPER_NOTES.md). Runs are built from
``examples/irregular_packing.toml`` and ``examples/irregular_compression.toml``
with the packing and compression code of experiments 3-4; outputs go to
``results/irregular/packing/`` and ``results/irregular/compression/``, the
summary to ``results/irregular/summary.json``. NetDEM needs a shipped
``grain-1`` model. ``--quick``: :data:`QUICK` (20 grains, 0.8 s of settling),
then a 0.6 s compression.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..deck import parse_deck
from . import common, compression, dense, packing

PACKING_DECK = "irregular_packing"
COMPRESSION_DECK = "irregular_compression"
DEFAULT_MODEL = "grain-1"  # the tangency table (models/README.md)
PAPER_MODEL = "grain-1-paper"  # the paper's nets, for `mldem paper`'s third column
#: --quick: 20 grains in a 0.3 m x 0.45 m box (about the paper's number density), 0.8 s
QUICK: dict[str, float] = {"count": 20, "width": 0.3, "height": 0.45, "duration": 0.8}


def run(
    resolver: str = "both",
    out: str | Path | None = None,
    quick: bool = False,
    progress: bool = False,
    model: str = DEFAULT_MODEL,
) -> dict[str, Any]:
    """Experiment 6 under ``out`` (default results/irregular); returns the summary."""
    folder = common.output_dir("irregular", out)
    pfolder = common.output_dir("irregular/packing", folder / "packing")
    cfolder = common.output_dir("irregular/compression", folder / "compression")
    deck = parse_deck(dense.packing_raw(quick, PACKING_DECK, QUICK))
    shape = deck.shapes[deck.blocks[0].shape].build()
    resolvers, notes = common.select_resolvers(resolver, shape, model)
    pack, _ = packing.run_packing(
        resolvers, pfolder, quick, progress, model, PACKING_DECK, QUICK,
        stem="irregular_packing",
        fig_prefix={
            "snap": "fig28_snapshots", "orient": "fig28b_orientation",
            "coord": "fig28c_coordination", "motion": "fig28d_motion",
            "status": "fig28e_contact_status",
        },
    )  # fmt: skip
    comp, _ = compression.run_compression(
        resolvers, cfolder, pfolder, quick, progress, model, COMPRESSION_DECK, PACKING_DECK,
        QUICK, stem="irregular_compression",
        fig_names={
            "chains": "fig29_force_chains", "hist": "fig29b_force_histograms",
            "stress": "fig30_wall_stresses",
        },
    )  # fmt: skip
    summary = {
        "experiment": "irregular grains: packing and compression (paper Section 5.6, Figs. 28-30)",
        "resolver": resolver,
        "quick": quick,
        "template": "grain-1 (Fourier series, shipped; ours)",
        "notes": notes + comp["notes"],
        "packing": {**pack, "folder": "packing"},
        "compression": {**comp, "folder": "compression"},
    }
    common.write_summary(folder, summary)
    return summary
