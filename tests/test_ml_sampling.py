"""Section 3.3 sampling: ranges, closed-form labels for circles, reproducibility, files."""

import numpy as np
import pytest

from mldem import Ellipse, FourierShape
from mldem.errors import InputError
from mldem.ml.sampling import (
    Dataset,
    SamplingConfig,
    make_dataset,
    pp_radius_bounds,
    pw_distance_bounds,
    sample_pp,
    sample_pw,
)


@pytest.mark.parametrize("shape", [Ellipse(0.5), FourierShape.template("grain-1")])
def test_samples_stay_in_the_paper_ranges(shape):
    rng = np.random.default_rng(0)
    raw = sample_pp(shape, shape, 5000, 2.0, rng)
    rel = raw[:, 0]
    assert rel.min() >= 1.0 and rel.max() <= 2.0
    r = np.hypot(raw[:, 1], raw[:, 2])
    lo, hi = pp_radius_bounds(shape, shape, rel)
    assert np.all(r >= lo - 1e-12) and np.all(r <= hi + 1e-12)
    np.testing.assert_allclose(hi, shape.bounding_radius * (1 + rel))
    np.testing.assert_allclose(lo, 0.9 * shape.inner_radius * (1 + rel))
    assert 0.0 <= raw[:, 3].min() and raw[:, 3].max() < 2 * np.pi
    wall = sample_pw(shape, 5000, rng)
    dlo, dhi = pw_distance_bounds(shape)
    assert np.all((0 <= wall[:, 0]) & (wall[:, 0] < np.pi))
    assert np.all((np.abs(wall[:, 1]) >= dlo) & (np.abs(wall[:, 1]) <= dhi))
    assert 0.45 < np.mean(wall[:, 1] > 0) < 0.55


def test_circle_labels_match_closed_form():
    """Circles (aspect 1): overlap = (1 + rel)/2 - r, point on the centre line, normal to O1."""
    ds = make_dataset(Ellipse(1.0), SamplingConfig(n_pp=2000, n_pw=1000, seed=3))
    rel, x, y = ds.pp_raw[:, 0], ds.pp_raw[:, 1], ds.pp_raw[:, 2]
    r = np.hypot(x, y)
    expected = 0.5 * (1 + rel) - r
    np.testing.assert_array_equal(ds.pp_status, expected > 0)
    t = ds.pp_status
    np.testing.assert_allclose(ds.pp_targets[t, 2], expected[t], atol=1e-7)
    u = np.column_stack([x, y])[t] / r[t, None]
    np.testing.assert_allclose(ds.pp_targets[t, 3:5], -u, atol=1e-6)
    # wall: overlap = 0.5 - |d|
    d = ds.pw_raw[:, 1]
    np.testing.assert_array_equal(ds.pw_status, np.abs(d) < 0.5)
    w = ds.pw_status
    np.testing.assert_allclose(ds.pw_targets[w, 2], 0.5 - np.abs(d[w]), atol=1e-7)
    assert np.all(np.isnan(ds.pp_targets[~t]))
    # at r_lower the scaled circles just touch: overlap = 10 % of (r1 + r2)
    np.testing.assert_allclose(pp_radius_bounds(Ellipse(1.0), Ellipse(1.0), 1.0)[0], 0.9)


def test_dataset_reproducible_and_round_trips(tmp_path):
    cfg = SamplingConfig(n_pp=600, n_pw=300, seed=11)
    a = make_dataset(Ellipse(0.5), cfg)
    b = make_dataset(Ellipse(0.5), cfg)
    np.testing.assert_array_equal(a.pp_raw, b.pp_raw)
    np.testing.assert_array_equal(a.pw_targets, b.pw_targets)
    a.save(tmp_path / "ds")
    c = Dataset.load(tmp_path / "ds")
    assert c.shape == a.shape and c.seed == 11
    np.testing.assert_array_equal(c.pp_targets, a.pp_targets)
    raw, status, _ = c.split("pp", "train")
    assert len(raw) == 300 and len(c.split("pp", "test")[0]) == 300
    meta = c.metadata()
    assert meta["n_pp"] == 600 and meta["shape_hash"] == Ellipse(0.5).shape_hash()


def test_bad_sampling_config_is_refused(tmp_path):
    with pytest.raises(InputError, match="r_max"):
        make_dataset(Ellipse(0.5), SamplingConfig(n_pp=10, n_pw=10, r_max=0.5))
    with pytest.raises(InputError, match="n_pp"):
        make_dataset(Ellipse(0.5), SamplingConfig(n_pp=-1))
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "dataset.json").write_text("{not json")
    with pytest.raises(InputError, match="corrupt"):
        Dataset.load(tmp_path / "bad")
