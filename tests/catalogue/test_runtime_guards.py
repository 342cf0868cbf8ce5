"""Runtime guards (issue 14): a non-finite state, a tunnelling step, a wall moving too far
per step and an unchecked dt stop the run with a named error (engine/guards.py).

Expected numbers come from the physics of the set-up (v dt, omega dt x extent,
0.25 x the bounding radius, sqrt(m / k)), never from the code under test.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the reference helpers
from reference.disk_resolver import DiskResolver  # noqa: E402

from mldem import Ellipse, LinearSpring, LocalDamping, Simulation, Wall  # noqa: E402
from mldem.engine.guards import STEP_FRACTION  # noqa: E402
from mldem.errors import InputError, MldemError, NumericalError  # noqa: E402

DISK = Ellipse(1.0)
DT = 1e-4
SIZE = 0.05  # disk diameter (m)


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    """A run stopped by a guard saves the failed state (default: the working folder)."""
    monkeypatch.chdir(tmp_path)


def settled_bed() -> Simulation:
    """16 disks settled under gravity in a box (damped, 0.15 s)."""
    sim = Simulation(
        DiskResolver(),
        dt=DT,
        contact=LinearSpring(1e6, 5e5, friction=0.3, damping_ratio=0.2),
        damping=LocalDamping(0.7),
    )
    xy = np.stack(np.meshgrid(np.arange(4), np.arange(4)), -1).reshape(-1, 2) * 0.052 + 0.03
    sim.add_particles(DISK, SIZE, xy)
    for a, b in [((0, 0), (0.22, 0)), ((0.22, 0), (0.22, 0.4)), ((0, 0.4), (0, 0))]:
        sim.add_wall(Wall.segment(a, b))
    sim.run(0.15)
    assert np.max(np.abs(sim.state.vel)) < 0.05  # settled
    return sim


def _message_parts(err: Exception) -> dict:
    msg = str(err)
    m = re.search(r"particle (\d+): (.+?) at t = ([0-9.e+-]+) s \(step (\d+)\)", msg)
    assert m, msg
    return {"particle": int(m[1]), "what": m[2], "t": float(m[3]), "step": int(m[4])}


def test_numerical_error_is_an_mldem_error():
    assert issubclass(NumericalError, MldemError)  # the CLI prints it and exits 2


def test_nan_velocity_in_settled_bed_stops_naming_particle_time_step(tmp_path):
    sim = settled_bed()
    done = sim.step_count
    sim.state.vel[7, 1] = np.nan
    with pytest.raises(NumericalError) as e:
        sim.run(0.01, checkpoint_path=tmp_path / "nan.npz")
    p = _message_parts(e.value)
    assert p["particle"] == 7 and p["what"] == "velocity is NaN"
    assert p["step"] == done + 1  # the very next step
    assert p["t"] == pytest.approx((done + 1) * DT, rel=1e-5)


def test_nan_velocity_writes_checkpoint_where_interrupt_does(tmp_path):
    sim = settled_bed()
    sim.state.vel[3, 0] = np.nan
    path = tmp_path / "nan.npz"
    with pytest.raises(NumericalError):
        sim.run(0.01, checkpoint_path=path)
    assert path.exists(), "the run loop writes a checkpoint before re-raising"
    back = Simulation.load_checkpoint(path, DiskResolver())
    assert np.isnan(back.state.vel[3, 0])  # the state that failed, for inspection
    assert np.all(np.isfinite(np.delete(back.state.vel, 3, axis=0)))


def test_nan_position_is_named():
    sim = settled_bed()
    sim.state.pos[11, 0] = np.nan
    with pytest.raises(NumericalError) as e:
        sim.step()
    p = _message_parts(e.value)
    assert p["particle"] == 11 and p["what"] == "position is NaN"


def test_infinite_force_is_named_as_force():
    sim = settled_bed()
    sim.state.force[5, 0] = np.inf  # F(n) before the kick that uses it
    with pytest.raises(NumericalError) as e:
        sim.step()
    p = _message_parts(e.value)
    assert p["particle"] == 5 and p["what"] == "force is infinite"


def test_nan_omega_is_named_as_angular_velocity():
    sim = settled_bed()
    sim.state.omega[2] = np.nan
    with pytest.raises(NumericalError) as e:
        sim.step()
    assert _message_parts(e.value)["what"] == "angular velocity is NaN"


def test_lowest_bad_particle_is_named():
    sim = settled_bed()
    sim.state.vel[12, 0] = np.inf
    sim.state.angle[4] = np.nan
    with pytest.raises(NumericalError) as e:
        sim.step()
    p = _message_parts(e.value)
    assert p["particle"] == 4 and p["what"] == "angle is NaN"


def test_finite_run_is_not_stopped():
    sim = settled_bed()
    sim.run(0.02)  # nothing raised
    assert np.all(np.isfinite(sim.state.pos))


def _fast_disks(dt: float) -> Simulation:
    """Two disks (d = 0.05 m) 0.1 m apart closing at 2 x 100 m/s, kn = 1e3 N/m."""
    sim = Simulation(DiskResolver(), dt=dt, gravity=(0.0, 0.0), contact=LinearSpring(1e3, 1e3))
    sim.add_particles(DISK, SIZE, [(0.0, 0.0), (0.1, 0.0)], velocities=[(100, 0), (-100, 0)])
    return sim


def test_fast_soft_disks_raise_tunnelling_error():
    m = 2700.0 * math.pi * SIZE**2 / 4
    dt = 0.3 * math.sqrt(m / 1e3)  # below 0.5 x sqrt(I / (k r^2)) = 0.5 x sqrt(m / 2k)
    sim = _fast_disks(dt)
    with pytest.raises(NumericalError) as e:
        sim.run(10 * dt)
    msg = str(e.value)
    step = 100.0 * dt  # v dt, m
    limit = STEP_FRACTION * SIZE / 2
    assert msg.startswith("particle 0 moved")
    got = float(re.search(r"moved ([0-9.e+-]+) m in one step", msg)[1])
    assert got == pytest.approx(step, rel=1e-3)
    assert float(re.search(r"the limit ([0-9.e+-]+) m", msg)[1]) == pytest.approx(limit, rel=1e-3)
    assert "step 1)" in msg and "smaller dt" in msg
    assert sim.step_count == 0  # stopped in the first step


def test_slow_enough_step_is_accepted():
    limit = STEP_FRACTION * SIZE / 2
    sim = _fast_disks(0.9 * limit / 100.0)  # 0.9 of the limit per step
    sim.step()
    assert sim.step_count == 1


def _bed_with_lid(velocity=(0.0, 0.0), omega=0.0):
    sim = settled_bed()
    w = sim.add_wall(Wall.segment((0.0, 0.3), (0.2, 0.3)))
    sim.set_wall_motion(w, velocity=velocity, omega=omega)
    return sim, w


def test_wall_moving_a_tenth_metre_per_step_raises():
    sim, w = _bed_with_lid(velocity=(0.0, -0.1 / DT))
    with pytest.raises(NumericalError) as e:
        sim.run(0.01)
    msg = str(e.value)
    assert msg.startswith(f"wall {w} moves")
    assert float(re.search(r"moves ([0-9.e+-]+) m per step", msg)[1]) == pytest.approx(0.1)
    assert "slower wall" in msg


def test_rotating_wall_raises_with_extent_from_centre():
    limit = STEP_FRACTION * SIZE / 2
    omega = 2.0 * limit / (0.1 * DT)  # ends 0.1 m from the midpoint move 2 x the limit
    sim, w = _bed_with_lid(omega=omega)
    with pytest.raises(NumericalError) as e:
        sim.step()
    got = float(re.search(r"moves ([0-9.e+-]+) m per step", str(e.value))[1])
    assert got == pytest.approx(2.0 * limit, rel=1e-3)


def test_wall_speed_set_by_callback_mid_run_raises():
    sim, w = _bed_with_lid(velocity=(0.0, -0.1))  # 1e-5 m per step: fine
    sim.add_callback(lambda s: s.set_wall_motion(w, velocity=(0.0, -100.0)), every_steps=20)
    start = sim.step_count  # 1500, a multiple of 20
    with pytest.raises(NumericalError, match=f"wall {w} moves"):
        sim.run(0.01)
    assert sim.step_count == start + 20  # stopped in the step after the change


def test_dt_too_big_after_run_is_refused_and_kept():
    sim = settled_bed()
    m = 2700.0 * math.pi * SIZE**2 / 4
    dtc = math.sqrt(m / 2e6)  # disk: sqrt(I / (k r^2)) = sqrt(m / 2k) < sqrt(m / k)
    with pytest.raises(InputError, match="above the safe limit") as e:
        sim.dt = 0.6 * dtc
    assert f"{0.5 * dtc:.4g} s" in str(e.value)
    assert sim.dt == DT
    for bad in (0.0, -1e-4, math.nan, math.inf):
        with pytest.raises(InputError, match="positive number of seconds"):
            sim.dt = bad


def test_dt_set_after_run_is_the_kernels_dt():
    """A simulation built with dt1 and set to dt2 before stepping runs exactly like one
    built with dt2 (contact law, dashpot and tangential increment use the new dt)."""

    def build(dt):
        sim = Simulation(
            DiskResolver(),
            dt=dt,
            contact=LinearSpring(1e6, 5e5, friction=0.3, damping_ratio=0.3),
            damping=LocalDamping(0.2),
        )
        xy = np.stack(np.meshgrid(np.arange(3), np.arange(3)), -1).reshape(-1, 2) * 0.049
        rng = np.random.default_rng(4)
        sim.add_particles(DISK, SIZE, xy + 0.03, velocities=rng.normal(0, 0.3, (9, 2)))
        sim.add_wall(Wall.line(0.0, 0.0))
        return sim

    changed = build(1e-4)
    changed.run(0.0)  # a run: lists, buffers and forces are ready
    changed.dt = 5e-5
    changed.run(0.01)
    fresh = build(5e-5)
    fresh.run(0.01)
    assert changed.step_count == fresh.step_count == 200
    assert np.array_equal(changed.state.pos, fresh.state.pos)
    assert np.array_equal(changed.state.vel, fresh.state.vel)
