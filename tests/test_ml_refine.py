"""Refined NetDEM (``NetworkResolver(refine=True)``): nets for the status and a seed
point, exact geometry for the features, checked against the GeometricResolver on the
shipped grain model's world pairs."""

from __future__ import annotations

import numpy as np
import pytest

from mldem import GeometricResolver, NetworkResolver
from mldem.engine import LinearSpring, Simulation
from mldem.errors import InputError
from mldem.experiments import common
from mldem.geometry.sampling_region import sample_pair_cases
from mldem.ml.evaluate import feature_errors

MODEL = "grain-1-gap"


@pytest.fixture(scope="module")
def pairs_and_results():
    plain = NetworkResolver.load(MODEL)
    refined = NetworkResolver.load(MODEL + "+refine")
    shape = plain.model.shape
    cases = sample_pair_cases(shape, shape, 5000, np.random.default_rng(11))
    geo = GeometricResolver(shape).particle_particle(*cases)
    return (
        cases,
        plain,
        refined,
        plain.particle_particle(*cases),
        refined.particle_particle(*cases),
        geo,
    )


def test_suffix_loads_a_refined_resolver(pairs_and_results):
    _, plain, refined, *_ = pairs_and_results
    assert refined.refine and not plain.refine
    assert "refine=True" in repr(refined) and "refine" not in repr(plain)


def test_refined_features_are_the_exact_ones(pairs_and_results):
    """Pairs touching in both: features within 1e-9 of exact geometry on >= 99.5 % of them
    (100000 pairs: 99.99 %; this sample holds 3 of the rare pairs whose reported region
    lies beyond the local search), overlap and normal MAEs below the issue's targets (1e-4,
    1e-3) and the point MAE below 1e-3, where the nets alone are far above them."""
    cases, _, _, net, ref, geo = pairs_and_results
    size = np.minimum(cases[0], cases[2])
    refined, plain = feature_errors(ref, geo, size), feature_errors(net, geo, size)
    assert refined["features_within_1e-9"] >= 0.995
    assert refined["overlap_mae"] <= 1e-4 and plain["overlap_mae"] > 1e-3
    assert refined["normal_mae"] <= 1e-3 and plain["normal_mae"] > 1e-2
    assert refined["point_mae"] <= 1e-3 and plain["point_mae"] > 1e-2


def test_refined_status_has_no_false_positives(pairs_and_results):
    """A pair refined as touching has crossing boundaries; wrongly touching seeds go to the
    exact kernel and come out apart. Missed contacts stay missed."""
    _, plain, refined, net, ref, geo = pairs_and_results
    assert not np.any(ref.touching & ~geo.touching)
    assert np.array_equal(ref.touching & geo.touching, net.touching & geo.touching)
    false_positives = int(np.sum(net.touching & ~geo.touching))
    assert refined.refined_count == int(net.touching.sum())
    assert refined.refine_exact_count >= false_positives > 0
    assert refined.refine_exact_count < 0.15 * int(net.touching.sum())
    assert plain.refine_exact_count == 0
    refined.reset_counts()
    assert refined.refine_exact_count == 0 and refined.refined_count == 0


def test_a_simulation_reports_its_refined_pairs():
    """Two grains pressed together through the engine: the run's info counts the pairs
    that went to the exact kernel, and the contact force follows the exact overlap."""
    net = NetworkResolver.load(MODEL, refine=True)
    shape = net.model.shape
    sim = Simulation(
        resolver=net, dt=1e-5, gravity=(0.0, 0.0), contact=LinearSpring(kn=1e5, kt=1e5)
    )
    sim.add_particles(shape, [1.0, 1.0], [(0.0, 0.0), (0.93, 0.05)], [0.3, 1.1], density=1.0)
    result = common.timed_run(sim, duration=1e-4, record_every=1e-4)
    info = common.run_info(result)
    assert info["netdem_refine_exact"] == net.refine_exact_count
    assert info["netdem_refined"] == net.refined_count > 0
    assert "'grain-1-gap'" in info["netdem"] and "refine=True" in info["netdem"]
    pose = np.column_stack([sim.state.pos, sim.state.angle])
    got = net.particle_particle(1.0, pose[0], 1.0, pose[1])
    want = GeometricResolver(shape).particle_particle(1.0, pose[0], 1.0, pose[1])
    assert got is not None and want is not None
    assert abs(got.overlap - want.overlap) < 1e-9


def test_exact_band_makes_the_status_exact(pairs_and_results):
    """With exact_band the pairs no rule decides and the classifier calls apart get the
    exact kernel: no contact is missed, and those pairs are counted."""
    cases, *_, geo = pairs_and_results
    refined = NetworkResolver.load(MODEL + "+refine")
    both = NetworkResolver.load(MODEL + "+refine+exact-band")
    assert both.refine and both.exact_band
    refined.particle_particle(*cases)
    got = both.particle_particle(*cases)
    assert np.array_equal(got.touching, geo.touching)
    assert both.refined_count > refined.refined_count
    assert both.refine_exact_count > refined.refine_exact_count
    size = np.minimum(cases[0], cases[2])
    assert feature_errors(got, geo, size)["features_within_1e-9"] >= 0.995


def test_exact_band_needs_a_model_with_rules():
    with pytest.raises(InputError, match="centre-line rules"):
        NetworkResolver.load("grain-1-paper+exact-band")


@pytest.mark.parametrize("name", ["grain-1-gap+refine+exact-band", "grain-1-paper", "grain-1"])
def test_threads_and_blocks_do_not_change_the_records(name):
    """A call gives the same records and counts on 1 and 2 numba threads (2 and 4 blocks)."""
    import numba

    from mldem.geometry.records import FEATURE_WIDTH
    from mldem.geometry.sampling_region import sample_wall_cases
    from mldem.ml.inference import block_rows

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    resolver = NetworkResolver.load(name)
    shape = resolver.model.shape
    rng = np.random.default_rng(3)
    pairs = sample_pair_cases(shape, shape, 20000, rng)
    size, pose, alpha, d_o = sample_wall_cases(shape, 20000, rng)
    wall = np.ascontiguousarray(np.column_stack([alpha, d_o]))
    runs = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        resolver.reset_counts()
        pp, pw = np.empty((20000, FEATURE_WIDTH)), np.empty((20000, FEATURE_WIDTH))
        resolver.particle_particle_into(*pairs, pp)
        resolver.particle_wall_into(size, pose, wall, pw)
        counts = (resolver.evaluated_count, resolver.refined_count, resolver.refine_exact_count)
        runs.append((pp, pw, counts))
        if threads == 2:  # 4 blocks of 5000 cases (2 of 10000 on one thread)
            assert block_rows(20000) == 5000
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2] and runs[0][2][0] > 0
    assert runs[0][0][:, 0].sum() > 1000
