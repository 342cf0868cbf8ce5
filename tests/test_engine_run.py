"""Run control: checkpoints (bit-for-bit), Ctrl-C, dt refusal, callbacks, records, input errors."""

import json
import math
import os
import signal

import numpy as np
import pytest

from mldem import Ellipse, LinearSpring, LocalDamping, Simulation, Wall
from mldem.engine.record import ENERGY_KEYS
from mldem.errors import InputError
from tests.reference.disk_resolver import DiskResolver

DISK = Ellipse(1.0)


def lively_sim():
    rng = np.random.default_rng(2)
    sim = Simulation(
        DiskResolver(),
        dt=1e-4,
        contact=LinearSpring(1e6, 5e5, friction=0.3, damping_ratio=0.1),
        damping=LocalDamping(0.1),
    )
    xy = np.stack(np.meshgrid(np.arange(4), np.arange(4)), -1).reshape(-1, 2) * 0.055 + 0.04
    sim.add_particles(DISK, rng.uniform(0.045, 0.05, 16), xy, rng.uniform(0, 6, 16),
                      velocities=rng.normal(0, 0.5, (16, 2)))  # fmt: skip
    for a, b in [((0, 0), (0.3, 0)), ((0.3, 0), (0.3, 0.4)), ((0, 0.4), (0, 0))]:
        sim.add_wall(Wall.segment(a, b))
    sim.add_wall(Wall.line(0.0, -0.3))  # a lid above, moving down
    sim.set_wall_motion(3, velocity=(0.0, -0.5))
    sim.add_tether(0, (0.04, 0.3), 0.2, 1e6)
    return sim


def records_equal(a, b):
    for f in ("time", "position", "angle", "velocity", "omega", "wall_force"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
    for k in a.energy:
        assert np.array_equal(a.energy[k], b.energy[k]), k
    for ca, cb in zip(a.contacts, b.contacts, strict=True):
        assert np.array_equal(ca.pairs, cb.pairs)
        assert np.array_equal(ca.shear_force, cb.shear_force)


def test_checkpoint_restart_is_bit_for_bit(tmp_path):
    ref = lively_sim()
    ref.run(0.03, record_every=0.005)
    whole = ref.run(0.03, record_every=0.005)
    sim = lively_sim()
    sim.run(0.03, record_every=0.005)
    sim.save_checkpoint(tmp_path / "c.npz")
    again = Simulation.load_checkpoint(tmp_path / "c.npz", DiskResolver())
    cont = again.run(0.03, record_every=0.005)
    assert sum(len(c) for c in cont.contacts) > 10  # contacts with history carried over
    assert np.any([np.any(c.shear_force != 0) for c in cont.contacts])
    records_equal(whole, cont)


def test_ctrl_c_writes_checkpoint_then_reraises(tmp_path):
    sim = lively_sim()
    sim.add_callback(lambda s: os.kill(os.getpid(), signal.SIGINT), every_steps=37)
    path = tmp_path / "interrupt.npz"
    # the handler in place before the run: Python's default, or SIG_IGN when the test
    # process was started in the background by a non-interactive shell
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        sim.run(0.05, checkpoint_path=path)
    assert sim.step_count == 37  # the step finished, nothing after it ran
    back = Simulation.load_checkpoint(path, DiskResolver())
    assert back.step_count == 37
    for a, b in zip(sim.state, back.state, strict=True):
        assert np.array_equal(a, b)
    assert signal.getsignal(signal.SIGINT) is before  # the run put it back


def test_dt_above_safe_limit_is_refused_naming_both_numbers():
    sim = Simulation(DiskResolver(), dt=2e-3, contact=LinearSpring(1e7, 1e7))
    sim.add_particles(DISK, 0.05, [[0.0, 0.0]])
    m = 2700 * math.pi / 4 * 0.05**2
    crit = math.sqrt(m / 1e7)  # translation; rotation of a disk: sqrt(I/(k r^2)) = crit/sqrt(2)
    crit = min(crit, math.sqrt(2700 * DISK.inertia * 0.05**4 / (1e7 * 0.025**2)))
    with pytest.raises(InputError) as err:
        sim.run(0.01)
    msg = str(err.value)
    assert "dt = 0.002 s" in msg and f"{crit:.4g} s" in msg
    ok = Simulation(DiskResolver(), dt=0.4 * crit, contact=LinearSpring(1e7, 1e7))
    ok.add_particles(DISK, 0.05, [[0.0, 0.0]])
    ok.run(2 * 0.4 * crit)


def test_callbacks_fire_on_their_triggers_and_can_move_walls():
    sim = Simulation(DiskResolver(), dt=1e-3, gravity=(0, 0), contact=LinearSpring(1e3, 1e3))
    sim.add_particles(DISK, 0.1, [[0.0, 0.0]])
    w = sim.add_wall(Wall.segment((1.0, -1.0), (1.0, 1.0)))
    steps, times = [], []
    sim.add_callback(lambda s: steps.append(s.step_count), every_steps=3)
    sim.add_callback(lambda s: times.append(s.time), every_time=0.004)
    sim.add_callback(lambda s: s.set_wall_motion(w, velocity=(-1.0, 0.0)), every_steps=10)
    rec = sim.run(0.02, record_every=0.005)
    assert steps == [3, 6, 9, 12, 15, 18]
    assert np.allclose(times, [0.004, 0.008, 0.012, 0.016, 0.020])
    assert np.allclose(rec.time, [0, 0.005, 0.01, 0.015, 0.02])
    assert rec.walls[-1][w][0, 0] == pytest.approx(1.0 - 0.010)  # moved from step 10 on
    sim.remove_wall(w)
    rec2 = sim.run(0.002)
    assert np.all(np.isnan(rec2.walls[-1][w]))
    assert rec2.wall_force.shape == (2, 1, 2)
    json.dumps(rec2.config)


def test_record_fields_and_shapes():
    sim = lively_sim()
    rec = sim.run(0.01, record_every=0.002)
    t, n, w = 6, 16, 4
    assert rec.position.shape == (t, n, 2) and rec.velocity.shape == (t, n, 2)
    assert rec.angle.shape == (t, n) and rec.omega.shape == (t, n)
    assert rec.size.shape == (n,) and rec.density.shape == (n,) and len(rec.shapes) == 1
    assert set(rec.energy) == set(ENERGY_KEYS) and len(ENERGY_KEYS) == 7
    assert len(rec.contacts) == t and len(rec.walls) == t and rec.walls[0].shape == (w, 2, 2)
    assert rec.wall_force.shape == (t, w, 2)
    c = rec.contacts[-1]
    assert np.allclose(np.hypot(*c.normal.T), 1.0)
    assert np.all(c.normal_force >= 0)
    # forces on the walls are what the wall contacts push with: normal_force * (-normal) + ...
    wc = c.pairs[:, 1] < 0
    tang = np.column_stack([-c.normal[:, 1], c.normal[:, 0]])
    f_on_particle = c.normal_force[:, None] * c.normal + c.shear_force[:, None] * tang
    for k in range(w):
        sel = wc & (c.pairs[:, 1] == -1 - k)
        assert np.allclose(rec.wall_force[-1, k], -f_on_particle[sel].sum(0))
    cfg = json.loads(json.dumps(sim.config()))
    assert cfg["n_particles"] == n and len(cfg["walls"]) == w and cfg["contact"]["kn"] == 1e6


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: Simulation(DiskResolver(), dt=-1.0), "dt"),
        (lambda: LinearSpring(kn=0.0, kt=1.0), "kn"),
        (lambda: LinearSpring(kn=1.0, kt=1.0, friction=-0.1), "friction"),
        (lambda: LinearSpring(kn=1.0, kt=1.0, damping_ratio=1.5), "damping_ratio"),
        (lambda: LocalDamping(1.2), "alpha"),
        (lambda: Wall.segment((0, 0), (0, 0)), "end points"),
        (
            lambda: Simulation(DiskResolver(), 1e-4).add_particles(DISK, 0.1, [[0, 0, 0]]),
            "positions",
        ),
        (lambda: Simulation(DiskResolver(), 1e-4).add_particles(DISK, -0.1, [[0, 0]]), "sizes"),
        (lambda: Simulation(DiskResolver(), 1e-4).add_tether(0), "tether particle"),
        (lambda: Simulation(DiskResolver(), 1e-4).run(0.1), "no particles"),
    ],
)
def test_bad_input_names_the_field(call, field):
    with pytest.raises(InputError, match=field):
        call()
