"""mldem experiment gravel (slow: about two minutes on 2 cores): a bed of >= 20 distinct
gravel shapes runs on exact geometry with every pair type in contact, and on NetDEM's
library model of its shapes (ml/library.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytestmark = pytest.mark.slow


def test_gravel_quick(tmp_path):
    from mldem.engine.recorders import read_hdf5
    from mldem.experiments import gravel

    s = gravel.run("both", tmp_path, quick=True)
    assert s["distinct_shapes"] >= 20
    assert set(s["shapes_by_kind"]) == {"fourier", "polygon"}
    geo = s["runs"]["GeoDEM"]
    # every pair type met at least once (exact geometry for all of them)
    for kind in ("fourier-fourier", "fourier-polygon", "polygon-polygon", "fourier-wall",
                 "polygon-wall"):  # fmt: skip
        assert geo["contacts_by_pair_type"].get(kind, 0) > 0, kind
    assert geo["particles_below_floor"] == 0
    assert geo["final_mean_speed_m_per_s"] < 0.05  # settled heap
    assert geo["runout_m"] > gravel.QUICK["width"]  # the bed slumped past the removed wall
    assert 0.5 < geo["packing"]["packing_fraction"] < 0.9
    rec = read_hdf5(tmp_path / "record_geo.h5")
    for v in rec.energy.values():
        assert np.all(np.isfinite(v))
    # the from-image library was written (made here, not reused)
    assert (tmp_path / "shapes" / "grains.csv").is_file()
    assert json.loads((tmp_path / "summary.json").read_text())["shapes_reused"] is False
    for fig in s["figures"]:
        assert (tmp_path / fig).is_file()
    # NetDEM: the library built from the deck's shapes, a settled heap too
    net = s["runs"]["NetDEM"]
    assert "LibraryResolver" in s["netdem_model"] and net["netdem_fallbacks"] > 0
    assert net["particles_below_floor"] == 0 and net["final_mean_speed_m_per_s"] < 0.05
    assert (tmp_path / "library" / "manifest.json").is_file()
    assert (tmp_path / "record_net.h5").is_file()
