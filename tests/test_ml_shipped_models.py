"""The shipped models still score what their manifests claim, on fresh pairs labelled by
the GeometricResolver (same sampling as their training data, another seed)."""

import math

import numpy as np
import pytest

from mldem.ml import NetworkModel
from mldem.ml.evaluate import compute_metrics, refined_metrics
from mldem.ml.inference import resolve_model_path
from mldem.ml.sampling import SamplingConfig, make_dataset

SHIPPED = [
    "ellipse-0.5-paper",
    "ellipse-0.5-gap",
    "grain-1-paper",
    "grain-1-gap",
]  # the nets models
SCORED = ["ellipse-0.5", *SHIPPED]  # and the support-function model: no nets to refine


@pytest.mark.parametrize("name", SCORED)
def test_shipped_model_scores_its_manifest_on_fresh_pairs(name):
    """Status accuracy within 5 binomial standard errors (plus 0.02 %) of the manifest's
    test figure, overlap and point MAEs within 15 % of it (fixed seed: deterministic)."""
    model = NetworkModel.load(resolve_model_path(name), dtype=np.float32)
    fresh = make_dataset(model.shape, SamplingConfig(n_pp=40000, n_pw=20000, seed=20261214))
    got = compute_metrics(model, fresh)
    claimed = model.manifest["metrics"]
    for kind in ("pp", "pw"):
        new, old = got[kind]["test"], claimed[kind]["test"]
        p = old["status_accuracy_percent"] / 100.0
        sigma = 100.0 * math.sqrt(max(p * (1.0 - p), 1e-6) / new["n"])
        assert new["status_accuracy_percent"] >= old["status_accuracy_percent"] - 5 * sigma - 0.02
        for feature in ("overlap", "point"):
            assert new["mae"][feature] <= 1.15 * old["mae"][feature] + 1e-9, (kind, feature)


@pytest.mark.parametrize("name", SHIPPED)
def test_refined_model_scores_its_manifest_on_fresh_pairs(name):
    """The refined resolver (exact features from the nets' contact point): status as
    above, no false contacts, overlap MAE within the issue's 1e-4 and normal MAE within
    1e-3. The point MAE is not compared: it comes mostly from the rare pairs whose
    reported overlap region lies beyond the local search (about 1 in 3000-7000 touching grain
    pairs), of which a sample this size holds only a few, so the manifest's figure (on
    the whole test half) is the measurement."""
    model = NetworkModel.load(resolve_model_path(name), dtype=np.float32)
    fresh = make_dataset(model.shape, SamplingConfig(n_pp=40000, n_pw=10, seed=20261216))
    new = refined_metrics(model, fresh)["test"]
    old = model.manifest["metrics"]["pp_refined"]["test"]
    p = old["status_accuracy_percent"] / 100.0
    sigma = 100.0 * math.sqrt(max(p * (1.0 - p), 1e-6) / new["n"])
    assert new["status_accuracy_percent"] >= old["status_accuracy_percent"] - 5 * sigma - 0.02
    assert new["false_contacts"] == 0
    assert new["mae"]["overlap"] <= 1e-4 and new["mae"]["normal"] <= 1e-3
