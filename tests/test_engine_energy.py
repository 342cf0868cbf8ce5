"""Energy bookkeeping of dissipative runs: kinetic + rotational + gravitational + strain
+ friction and damping dissipation - wall work must stay constant.

The bookkeeping itself is exact (the work of each non-conservative force is booked
from the two velocity Verlet half kicks that apply it), so what remains is the
O(dt^2) error of the integrator on the contact springs. Disks are used so that the
paper's contact point (docs/engine.md) adds no error of its own.
"""

import numpy as np
import pytest

from mldem import Ellipse, GeometricResolver, LinearSpring, LocalDamping, Simulation, Wall

DISK = Ellipse(1.0)


def _disks_in_box(friction, damping_ratio, alpha, dt, duration=0.3, n=8, seed=3):
    rng = np.random.default_rng(seed)
    sim = Simulation(
        GeometricResolver(DISK),
        dt=dt,
        contact=LinearSpring(1e7, 1e7, friction=friction, damping_ratio=damping_ratio),
        damping=LocalDamping(alpha) if alpha else None,
    )
    k = np.arange(n)
    pos = np.column_stack([0.1 + 0.08 * (k % 4), 0.1 + 0.07 * (k // 4)])
    sim.add_particles(
        DISK,
        rng.uniform(0.04, 0.06, n),
        pos + rng.uniform(-0.01, 0.01, (n, 2)),
        velocities=rng.normal(0.0, 0.5, (n, 2)),
        omegas=rng.normal(0.0, 5.0, n),
    )
    for a, b in [((0, 0), (0.42, 0)), ((0.42, 0), (0.42, 1)), ((0, 1), (0, 0))]:
        sim.add_wall(Wall.segment(a, b))
    rec = sim.run(duration, record_every=0.005)
    bal = rec.energy_balance()
    return rec, float(np.max(np.abs(bal - bal[0])))


@pytest.mark.parametrize(
    "friction, damping_ratio, alpha",
    [(0.3, 0.0, 0.0), (0.0, 0.1, 0.0), (0.0, 0.0, 0.3), (0.3, 0.05, 0.1)],
    ids=["friction", "dashpot", "local-damping", "all"],
)
def test_dissipative_run_closes_its_energy_balance(friction, damping_ratio, alpha):
    """Tolerance 2e-4 of the initial energy E0 (62.6 J/m): the same disks with neither
    friction nor damping drift by 8e-5 E0 at this dt (the integrator's own error);
    measured here 3e-5 to 9e-5 E0. Booking the friction on the v(n+1/2) slip of each
    step (the first version) erred by 4e-3 of the friction work on a similar run."""
    rec, drift = _disks_in_box(friction, damping_ratio, alpha, dt=2e-5)
    e = rec.energy
    e0 = rec.total_energy()[0]
    dissipated = e["friction_dissipated"][-1] + e["damping_dissipated"][-1]
    assert dissipated > 0.2 * e0  # a run that dissipates a lot
    if friction:
        assert e["friction_dissipated"][-1] > 0.05 * dissipated
    if damping_ratio or alpha:
        assert e["damping_dissipated"][-1] > 0.05 * dissipated
    assert drift < 2e-4 * e0, drift / e0


def test_remaining_balance_error_is_second_order_in_dt():
    """Halving dt divides the balance error by about 4 (measured 3.8 and 4.7 at 4e-5 ->
    2e-5 -> 1e-5 s): no first-order bookkeeping error is left (it would halve)."""
    errs = [_disks_in_box(0.3, 0.1, 0.3, dt=dt, duration=0.2, n=4)[1] for dt in (4e-5, 2e-5)]
    assert errs[0] / errs[1] > 3.0, errs
