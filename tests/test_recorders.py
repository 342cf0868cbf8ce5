"""HDF5 round trip and VTK output of engine Records (synthetic records, no engine run)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import h5py
import meshio
import numpy as np
import pytest
import shapely

from mldem.engine.record import ENERGY_KEYS, ContactSnapshot, Record
from mldem.engine.recorders import OUTLINE_POINTS, read_hdf5, write_hdf5, write_vtk
from mldem.errors import InputError
from mldem.shapes import Ellipse, Polygon

N_FRAMES, N_PARTICLES, N_WALLS = 4, 5, 3


def _snapshot(rng, pairs) -> ContactSnapshot:
    k = len(pairs)
    theta = rng.uniform(0, 2 * np.pi, k)
    return ContactSnapshot(
        pairs=np.asarray(pairs, dtype=np.int64).reshape(k, 2),
        point=rng.uniform(0, 1, (k, 2)),
        normal=np.column_stack([np.cos(theta), np.sin(theta)]),
        normal_force=rng.uniform(0, 100, k),
        shear_force=rng.uniform(-10, 10, k),
    )


@pytest.fixture
def record() -> Record:
    rng = np.random.default_rng(7)
    t, n, w = N_FRAMES, N_PARTICLES, N_WALLS
    contact_pairs = [[], [[0, 1], [2, -1]], [[0, 1], [1, 3], [4, -3]], [[3, 4]]]
    walls = [rng.uniform(-1, 2, (w, 2, 2)) for _ in range(t)]
    walls[-1][2] = np.nan  # wall 2 removed in the last frame
    return Record(
        time=np.arange(t) * 0.01,
        position=rng.uniform(0, 1, (t, n, 2)),
        angle=rng.uniform(0, np.pi, (t, n)),
        velocity=rng.normal(size=(t, n, 2)),
        omega=rng.normal(size=(t, n)),
        size=rng.uniform(0.04, 0.06, n),
        shape_id=np.array([0, 1, 0, 1, 0]),
        shapes=[Ellipse(0.5), Polygon.regular(5)],
        density=np.full(n, 2700.0),
        energy={k: rng.uniform(0, 1, t) for k in ENERGY_KEYS},
        contacts=[_snapshot(rng, p) for p in contact_pairs],
        walls=walls,
        wall_force=rng.normal(size=(t, w, 2)),
        config={"dt": 1e-4, "gravity": [0.0, -9.81], "law": {"kn": np.float64(1e7)}},
    )


def test_hdf5_round_trip_preserves_every_field(record, tmp_path):
    path = write_hdf5(record, tmp_path / "r.h5")
    back = read_hdf5(path)
    assert isinstance(back, Record)
    for name in ("time", "position", "angle", "velocity", "omega", "size", "shape_id", "density"):
        np.testing.assert_array_equal(getattr(back, name), getattr(record, name), err_msg=name)
    assert [s.shape_hash() for s in back.shapes] == [s.shape_hash() for s in record.shapes]
    assert set(back.energy) == set(record.energy)
    for k in ENERGY_KEYS:
        np.testing.assert_array_equal(back.energy[k], record.energy[k])
    assert len(back.contacts) == N_FRAMES
    for got, want in zip(back.contacts, record.contacts, strict=True):
        for name in ("pairs", "point", "normal", "normal_force", "shear_force"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
    for got, want in zip(back.walls, record.walls, strict=True):
        np.testing.assert_array_equal(got, want)  # NaN of the removed wall included
    np.testing.assert_array_equal(back.wall_force, record.wall_force)
    assert back.config == {"dt": 1e-4, "gravity": [0.0, -9.81], "law": {"kn": 1e7}}


def test_hdf5_datasets_carry_units_and_are_compressed(record, tmp_path):
    path = write_hdf5(record, tmp_path / "r.h5")
    with h5py.File(path) as f:
        assert f["time"].attrs["units"] == "s"
        assert f["particles/position"].attrs["units"] == "m"
        assert f["particles/velocity"].attrs["units"] == "m/s"
        assert f["particles/omega"].attrs["units"] == "rad/s"
        assert f["energy/kinetic"].attrs["units"] == "J/m"
        assert f["contacts/normal_force"].attrs["units"] == "N/m"
        assert f["particles/position"].compression == "gzip"
        assert json.loads(f.attrs["config"])["dt"] == 1e-4
        off = f["contacts/offsets"][()]
        np.testing.assert_array_equal(np.diff(off), [len(c) for c in record.contacts])


def test_read_hdf5_rejects_other_files(tmp_path):
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = np.zeros(3)
    with pytest.raises(InputError, match="not an mldem record"):
        read_hdf5(tmp_path / "other.h5")
    with pytest.raises(InputError, match="does not exist"):
        read_hdf5(tmp_path / "missing.h5")


def test_hdf5_without_wall_force(record, tmp_path):
    record.wall_force = None
    assert read_hdf5(write_hdf5(record, tmp_path / "r.h5")).wall_force is None


def _frame_mesh(out, kind, frame):
    return meshio.read(out / f"{kind}_{frame:05d}.vtu")


def test_vtk_particle_outlines_match_the_particles(record, tmp_path):
    write_vtk(record, tmp_path)
    frame = 2
    mesh = _frame_mesh(tmp_path, "particles", frame)
    (block,) = mesh.cells
    assert block.type == "polygon"
    assert block.data.shape == (N_PARTICLES, OUTLINE_POINTS)
    cd = {k: v[0] for k, v in mesh.cell_data.items()}
    np.testing.assert_allclose(cd["velocity"][:, :2], record.velocity[frame])
    np.testing.assert_allclose(cd["velocity"][:, 2], 0.0)
    np.testing.assert_allclose(cd["omega"], record.omega[frame])
    np.testing.assert_allclose(cd["angle"], record.angle[frame])
    np.testing.assert_allclose(cd["size"], record.size)
    np.testing.assert_array_equal(cd["shape_id"], record.shape_id)
    for i, cell in enumerate(block.data):
        poly = shapely.Polygon(mesh.points[cell, :2])
        assert poly.is_valid
        size = record.size[i]
        # 64-point outline of a unit-equivalent-diameter template: area pi/4 D^2 within 0.5 %
        assert poly.area == pytest.approx(np.pi / 4 * size**2, rel=5e-3)
        centroid = np.array(poly.centroid.coords[0])
        np.testing.assert_allclose(centroid, record.position[frame, i], atol=1e-3 * size)
        if record.shape_id[i] == 0:  # ellipse: farthest outline point lies along the major axis
            rel = mesh.points[cell, :2] - record.position[frame, i]
            far = rel[np.argmax(np.hypot(*rel.T))]
            major = np.array([np.cos(record.angle[frame, i]), np.sin(record.angle[frame, i])])
            assert abs(far @ major) / np.hypot(*far) > np.cos(2 * np.pi / OUTLINE_POINTS)


def test_vtk_contacts_are_lines_carrying_forces(record, tmp_path):
    write_vtk(record, tmp_path)
    frame = 2
    snap = record.contacts[frame]
    mesh = _frame_mesh(tmp_path, "contacts", frame)
    (block,) = mesh.cells
    assert block.type == "line" and len(block.data) == len(snap)
    cd = {k: v[0] for k, v in mesh.cell_data.items()}
    np.testing.assert_allclose(cd["normal_force"], snap.normal_force)
    np.testing.assert_allclose(cd["shear_force"], snap.shear_force)
    tangent = np.column_stack([-snap.normal[:, 1], snap.normal[:, 0]])
    force = snap.normal_force[:, None] * snap.normal + snap.shear_force[:, None] * tangent
    np.testing.assert_allclose(cd["force"][:, :2], force)
    pos = record.position[frame]
    for (i, j), line, point in zip(snap.pairs, block.data, snap.point, strict=True):
        start, end = mesh.points[line, :2]
        np.testing.assert_allclose(start, pos[i])
        np.testing.assert_allclose(end, point if j < 0 else pos[j])


def test_vtk_empty_contact_frame_is_written(record, tmp_path):
    write_vtk(record, tmp_path, frames=[0])
    piece = ET.parse(tmp_path / "contacts_00000.vtu").getroot().find(".//Piece")
    assert piece.get("NumberOfCells") == "0"


def test_vtk_walls_and_pvd_collection(record, tmp_path):
    frames = [1, 3]
    paths = write_vtk(record, tmp_path, frames=frames)
    assert sorted(paths) == ["contacts", "particles", "walls"]
    for kind, pvd in paths.items():
        datasets = ET.parse(pvd).getroot().findall("./Collection/DataSet")
        times = [float(d.get("timestep")) for d in datasets]
        np.testing.assert_allclose(times, record.time[frames])
        assert all((tmp_path / d.get("file")).is_file() for d in datasets), kind
    assert not (tmp_path / "particles_00000.vtu").exists()
    mesh = _frame_mesh(tmp_path, "walls", 1)
    assert len(mesh.cells[0].data) == N_WALLS
    np.testing.assert_allclose(mesh.points[:, :2].reshape(-1, 2, 2), record.walls[1])
    last = _frame_mesh(tmp_path, "walls", 3)  # wall 2 removed: left out
    np.testing.assert_array_equal(last.cell_data["wall_id"][0], [0, 1])
    np.testing.assert_allclose(last.cell_data["force"][0][:, :2], record.wall_force[3, :2])


def test_vtk_rejects_frames_out_of_range(record, tmp_path):
    with pytest.raises(InputError, match="frames"):
        write_vtk(record, tmp_path, frames=[0, N_FRAMES])


def test_vtk_line_walls_are_shortened_to_the_particles(record, tmp_path):
    foot, direction = np.array([0.3, -0.2]), np.array([np.cos(0.4), np.sin(0.4)])
    for w in record.walls:  # wall 1 is an infinite line, recorded as +-1000 m about its foot
        w[1] = [foot - 1000 * direction, foot + 1000 * direction]
    record.config["walls"] = [{"type": "segment"}, {"type": "line"}, {"type": "segment"}]
    write_vtk(record, tmp_path, frames=[0])
    mesh = _frame_mesh(tmp_path, "walls", 0)
    seg = mesh.points[mesh.cells[0].data[1], :2]
    rel = seg - foot
    np.testing.assert_allclose(rel[:, 0] * direction[1] - rel[:, 1] * direction[0], 0, atol=1e-12)
    length = np.hypot(*(seg[1] - seg[0]))
    assert 1.0 < length < 10.0  # positions span [0, 1]^2: a few metres, not 2 km
    np.testing.assert_allclose(mesh.points[mesh.cells[0].data[0], :2], record.walls[0][0])


def test_round_trip_of_a_real_run(tmp_path):
    import mldem

    sim = mldem.Simulation(
        resolver=mldem.GeometricResolver(mldem.Ellipse(0.5)),
        dt=1e-4,
        contact=mldem.LinearSpring(kn=1e6, kt=1e6, friction=0.2),
    )
    # two ellipses pressed onto a floor: contacts with the wall and with each other
    sim.add_particles(mldem.Ellipse(0.5), [0.05, 0.05], [[0.0, 0.0172], [0.05, 0.0172]], [0, 0])
    sim.add_wall(mldem.Wall.segment((-1.0, 0.0), (1.0, 0.0)))
    record = sim.run(duration=0.003, record_every=0.001)
    assert sum(len(c) for c in record.contacts) > 0
    back = read_hdf5(write_hdf5(record, tmp_path / "run.h5"))
    for name in ("time", "position", "angle", "velocity", "omega", "size", "wall_force"):
        np.testing.assert_array_equal(getattr(back, name), getattr(record, name), err_msg=name)
    for got, want in zip(back.contacts, record.contacts, strict=True):
        np.testing.assert_array_equal(got.pairs, want.pairs)
        np.testing.assert_array_equal(got.normal_force, want.normal_force)
    np.testing.assert_array_equal(back.energy_balance(), record.energy_balance())
    assert back.config == json.loads(json.dumps(record.config, default=str))
    write_vtk(back, tmp_path / "vtk")
    mesh = _frame_mesh(tmp_path / "vtk", "contacts", len(back.time) - 1)
    assert len(mesh.cells[0].data) == len(back.contacts[-1])
