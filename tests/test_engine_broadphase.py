"""Broad phase: the cell list finds exactly the pairs a brute-force O(N^2) search finds."""

import numpy as np
import pytest

from mldem import Ellipse, LinearSpring, Simulation, Wall
from mldem.engine.broadphase import candidate_pairs
from mldem.errors import InputError
from tests.reference.disk_resolver import DiskResolver


def brute_force(pos, radius, skin):
    out = set()
    n = len(pos)
    for i in range(n):
        for j in range(i + 1, n):
            if np.hypot(*(pos[i] - pos[j])) < radius[i] + radius[j] + skin:
                out.add((i, j))
    return out


@pytest.mark.parametrize("layout", ["uniform", "clustered", "line"])
def test_cell_list_matches_brute_force(layout):
    rng = np.random.default_rng(7)
    n = 400
    radius = rng.uniform(0.01, 0.05, n)
    if layout == "uniform":
        pos = rng.uniform(0.0, 1.0, (n, 2))
    elif layout == "clustered":  # dense cluster plus far outliers: exercises the grid cap
        pos = rng.normal(0.0, 0.05, (n, 2))
        pos[:5] = rng.uniform(-50.0, 50.0, (5, 2))
    else:
        pos = np.column_stack([np.linspace(0, 10, n), rng.normal(0, 0.01, n)])
    skin = 0.01
    pairs = candidate_pairs(pos, radius, skin)
    got = {(int(i), int(j)) for i, j in pairs}
    assert len(got) == len(pairs)  # no duplicates
    assert np.all(pairs[:, 0] < pairs[:, 1])
    assert got == brute_force(pos, radius, skin)
    assert len(got) > 50


def test_candidate_pairs_edge_cases():
    assert candidate_pairs(np.zeros((1, 2)), np.ones(1), 0.1).shape == (0, 2)
    same = candidate_pairs(np.zeros((3, 2)), np.full(3, 0.1), 0.0)  # coincident centres
    assert {tuple(p) for p in same} == {(0, 1), (0, 2), (1, 2)}
    with pytest.raises(InputError, match="skin"):
        candidate_pairs(np.zeros((2, 2)), np.ones(2), -1.0)


def test_verlet_list_always_holds_every_overlapping_pair():
    """During a lively run, every pair whose bounding circles overlap is a candidate."""
    rng = np.random.default_rng(3)
    sim = Simulation(DiskResolver(), dt=1e-4, contact=LinearSpring(1e5, 1e5, friction=0.3))
    n = 60
    xy = np.stack(np.meshgrid(np.arange(6), np.arange(10)), -1).reshape(-1, 2) * 0.055 + 0.03
    sim.add_particles(
        Ellipse(1.0), rng.uniform(0.04, 0.05, n), xy, velocities=rng.normal(0, 1.0, (n, 2))
    )
    for a, b in [((0, 0), (0.36, 0)), ((0.36, 0), (0.36, 2)), ((0, 2), (0, 0))]:
        sim.add_wall(Wall.segment(a, b))
    checked = []

    def check(s):
        st = s.state
        want = brute_force(st.pos, st.radius, 0.0)
        have = {(int(i), int(j)) for i, j in s.dynamic.pairs.pairs}
        assert want <= have
        checked.append(len(want))

    sim.add_callback(check, every_steps=5)
    sim.run(0.1)
    assert sim.rebuilds > 2  # the list was rebuilt during the run
    assert sum(checked) > 0
