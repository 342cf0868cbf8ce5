"""Mean velocity, energies and the Record frame adapter."""

import types

import numpy as np
import pytest

from mldem import Ellipse, FourierShape
from mldem.analysis import (
    contact_potential_energy,
    coordination_at,
    frame,
    kinetic_energy,
    mass_and_inertia,
    mean_speed,
    mean_velocity,
    motion_history,
    relative_kinetic_energy,
)
from mldem.errors import InputError


def test_mean_speed_and_velocity():
    v = np.array([[[3.0, 4.0], [0.0, 0.0]], [[1.0, 0.0], [-1.0, 0.0]]])  # (T=2, N=2, 2)
    assert np.allclose(mean_speed(v), [2.5, 1.0])
    assert np.allclose(mean_velocity(v), [[1.5, 2.0], [0.0, 0.0]])


def test_mass_inertia_and_kinetic_energy_of_an_ellipse():
    rho, d = 2700.0, 0.05
    shape = Ellipse(0.5)
    m, inertia = mass_and_inertia([shape], [0], [d], [rho])
    a, b = shape.a * d, shape.b * d  # semi-axes in metres
    assert m[0] == pytest.approx(rho * np.pi * a * b)
    assert inertia[0] == pytest.approx(m[0] * (a * a + b * b) / 4)
    e = kinetic_energy(m, np.array([[0.3, 0.4]]), inertia, np.array([2.0]))
    assert e == pytest.approx(0.5 * m[0] * 0.25 + 0.5 * inertia[0] * 4.0)
    grain = FourierShape.template("grain-1")
    m2, i2 = mass_and_inertia([shape, grain], [1, 0], [0.1, 0.1], [1000.0, 1000.0])
    assert m2[0] == pytest.approx(1000 * np.pi / 4 * 0.01)
    assert i2[0] == pytest.approx(1000 * grain.inertia * 1e-4)


def test_contact_potential_energy_of_linear_springs():
    kn, kt = 1e7, 5e6
    overlap, slip = np.array([1e-4, 2e-4]), np.array([1e-5, 0.0])
    e = contact_potential_energy(kn * overlap, kt * slip, kn, kt)
    assert e == pytest.approx(0.5 * kn * np.sum(overlap**2) + 0.5 * kt * np.sum(slip**2))
    with pytest.raises(InputError, match="kn"):
        contact_potential_energy([1.0], [0.0], 0.0, 1.0)


def test_relative_kinetic_energy_edge_cases():
    r = relative_kinetic_energy([1.0, 1.0, 0.0], [2.0, 0.0, 0.0])
    assert r[0] == 0.5 and np.isinf(r[1]) and np.isnan(r[2])


def _fake_record():
    """A two-frame record of three disks (duck-typed like engine.Record)."""
    t = np.array([0.0, 0.1])
    pos = np.array([[[0.0, 0.0], [0.05, 0.0], [1.0, 1.0]]] * 2)
    vel = np.zeros((2, 3, 2))
    vel[1] = [[0.0, 1.0], [0.0, 0.0], [0.0, 2.0]]
    snap = types.SimpleNamespace(
        pairs=np.array([[0, 1], [2, -1]]), point=np.zeros((2, 2)), normal=np.zeros((2, 2)),
        normal_force=np.array([1.0, 2.0]), shear_force=np.array([0.0, 0.5]),
    )  # fmt: skip
    energy = {k: np.zeros(2) for k in ("kinetic", "rotational", "strain")}
    energy["kinetic"][:] = [0.0, 4.0]
    energy["rotational"][:] = [0.0, 2.0]
    energy["strain"][:] = [1.0, 3.0]
    return types.SimpleNamespace(
        time=t, position=pos, angle=np.zeros((2, 3)), velocity=vel, omega=np.zeros((2, 3)),
        size=np.full(3, 0.05), shape_id=np.zeros(3, int), shapes=[Ellipse(1.0)],
        density=np.full(3, 2700.0), energy=energy, contacts=[snap, snap],
        walls=[np.zeros((1, 2, 2))] * 2, wall_force=np.zeros((2, 1, 2)), config={},
    )  # fmt: skip


def test_motion_history_and_frame_adapter():
    rec = _fake_record()
    hist = motion_history(rec)
    assert np.allclose(hist["mean_speed"], [0.0, 1.0])
    assert np.allclose(hist["relative_kinetic_energy"], [0.0, 2.0])
    assert np.allclose(motion_history(rec, include_rotational=False)["relative_kinetic_energy"],
                       [0.0, 4.0 / 3.0])  # fmt: skip
    f = frame(rec, -1)
    assert f.time == 0.1 and f.pairs.shape == (2, 2) and f.walls.shape == (1, 2, 2)
    assert coordination_at(rec, 1).tolist() == [1, 1, 1]
    assert coordination_at(rec, 1, include_walls=False).tolist() == [1, 1, 0]
    with pytest.raises(InputError, match="frame index"):
        frame(rec, 2)
    with pytest.raises(InputError, match="resolver"):
        coordination_at(rec, 1, expansion=0.01)


def test_frame_of_a_real_engine_record():
    engine = pytest.importorskip("mldem.engine.record")
    rec = _fake_record()
    snaps = [engine.ContactSnapshot(s.pairs, s.point, s.normal, s.normal_force, s.shear_force)
             for s in rec.contacts]  # fmt: skip
    real = engine.Record(rec.time, rec.position, rec.angle, rec.velocity, rec.omega, rec.size,
                         rec.shape_id, rec.shapes, rec.density, rec.energy, snaps, rec.walls,
                         rec.wall_force, {})  # fmt: skip
    assert coordination_at(real, 1).tolist() == [1, 1, 1]
