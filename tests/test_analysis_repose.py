"""Angle of repose recovered from hand-built heaps of disks at known angles."""

import numpy as np
import pytest

from mldem import Ellipse
from mldem.analysis import angle_of_repose, fit_angle_of_repose, surface_profile
from mldem.errors import InputError

DISK = [Ellipse(1.0)]


def heap(angle_deg, rng, crest=0.2, foot=1.2, toe=0.4):
    """Disks filling a wall-side crest, a slope at ``angle_deg`` and a one-layer toe.

    Surface disks sit with their centres on the slope line (jittered along its
    normal by +-10 % of a radius); the body below is a loose grid.
    """
    slope = np.tan(np.radians(angle_deg))
    top = (foot - crest) * slope

    def surface(x):
        return np.where(x < crest, top, np.clip(top - slope * (x - crest), 0.0, None))

    centres, sizes = [], []
    s = 0.0  # surface layer, disks touching along the line
    while s < foot + toe:
        d = rng.uniform(0.04, 0.06)
        x = s + d / 2
        normal_jitter = rng.uniform(-0.1, 0.1) * d / 2
        centres.append([x, max(surface(x) - d / 2, 0.0) + d / 2 + normal_jitter])
        sizes.append(d)
        s += d
    for x in np.arange(0.03, foot, 0.06):  # body: grid below the surface layer
        for y in np.arange(0.03, surface(x) - 0.06, 0.06):
            centres.append([x, y])
            sizes.append(0.05)
    return np.array(centres), np.array(sizes)


@pytest.mark.parametrize("angle", [20.5, 30.0, 37.5])
def test_recovers_the_angle_of_a_hand_built_heap(angle):
    pos, sizes = heap(angle, np.random.default_rng(int(angle * 10)))
    n = len(pos)
    fit, profile = angle_of_repose(DISK, np.zeros(n, int), sizes, pos, np.zeros(n),
                                   rng=np.random.default_rng(1))  # fmt: skip
    sigma = max(fit.stderr_deg, fit.bootstrap_stderr_deg)
    assert abs(fit.angle_deg - angle) < 3 * sigma
    assert sigma < 1.5  # the uncertainty is informative, not huge
    assert fit.ci95_deg[0] < fit.angle_deg < fit.ci95_deg[1]
    # crest (at max height) and toe (single layer on the floor) are left out of the fit
    assert not np.any(fit.used & (profile.x < 0.2 - profile.bin_width))
    assert not np.any(fit.used & (profile.x > 1.2 + profile.bin_width))


def test_profile_is_the_highest_boundary_point_per_bin():
    pos = np.array([[0.05, 0.1], [0.05, 0.3], [0.25, 0.2]])
    sizes = np.array([0.08, 0.08, 0.08])
    prof = surface_profile(DISK, [0, 0, 0], sizes, pos, [0, 0, 0], bin_width=0.1,
                           x_range=(0.0, 0.3), n_boundary=400)  # fmt: skip
    assert np.allclose(prof.x, [0.05, 0.15, 0.25])
    assert prof.height[0] == pytest.approx(0.34, abs=1e-6)  # top of the upper disk
    assert prof.particle[0] == 1 and prof.particle[2] == 2
    assert np.isnan(prof.height[1]) and prof.particle[1] == -1


def test_fit_needs_enough_bins():
    pos = np.array([[0.0, 0.0], [0.1, 0.0]])
    prof = surface_profile(DISK, [0, 0], [0.05, 0.05], pos, [0, 0], bin_width=0.05)
    with pytest.raises(InputError, match="needs >= 4"):
        fit_angle_of_repose(prof)
    with pytest.raises(InputError, match="height_band"):
        fit_angle_of_repose(prof, height_band=(0.9, 0.1))
