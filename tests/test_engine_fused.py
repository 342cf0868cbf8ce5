"""The fused ellipse narrow phase (Simulation on GeometricResolver with ellipses only) gives,
bit for bit, what the generic path through the resolver's public kernels gives."""

import numba
import numpy as np
import pytest

from mldem import Ellipse, GeometricResolver, LinearSpring, LocalDamping, Simulation, Wall
from mldem.geometry import _threads

SHAPES = (Ellipse(0.5), Ellipse(0.8), Ellipse(1.0))


class GenericPath:
    """Delegates to a GeometricResolver but does not allow the engine's closed-form ellipse
    kernels (exact_ellipse_kernel = False): the engine takes its generic path."""

    exact_ellipse_kernel = False

    def __init__(self, shape):
        self.inner = GeometricResolver(shape)

    def for_pair(self, shape1, shape2):
        return self.inner.for_pair(shape1, shape2)

    def particle_particle(self, size1, pose1, size2, pose2):
        return self.inner.particle_particle(size1, pose1, size2, pose2)

    def particle_wall(self, size, pose, alpha, d_o):
        return self.inner.particle_wall(size, pose, alpha, d_o)

    def particle_particle_into(self, size1, pose1, size2, pose2, out):
        self.inner.particle_particle_into(size1, pose1, size2, pose2, out)

    def particle_wall_into(self, size, pose, wall, out):
        self.inner.particle_wall_into(size, pose, wall, out)

    def counts(self):
        return {}

    def reset_counts(self):
        pass

    def describe(self):
        return {"type": "test-double"}


def mixed_scene(resolver, parallel=None):
    """Three ellipse shapes (9 shape groups), friction, dashpot, local damping, segment walls
    (one moving and turning), a line wall and a tether; particles start close and fast."""
    rng = np.random.default_rng(5)
    sim = Simulation(
        resolver,
        dt=2e-5,
        contact=LinearSpring(1e7, 5e6, friction=0.3, damping_ratio=0.1),
        damping=LocalDamping(0.1),
        parallel=parallel,
    )
    for row, shape in enumerate(SHAPES):
        xy = np.column_stack([0.05 + 0.055 * np.arange(8), np.full(8, 0.05 + 0.055 * row)])
        sim.add_particles(
            shape,
            rng.uniform(0.045, 0.06, 8),
            xy + rng.uniform(-0.005, 0.005, (8, 2)),
            rng.uniform(0, 3, 8),
            velocities=rng.normal(0, 1, (8, 2)),
            omegas=rng.normal(0, 5, 8),
        )
    for a, b in [((0, 0), (0.5, 0)), ((0.5, 0), (0.5, 0.4)), ((0, 0.4), (0, 0))]:
        sim.add_wall(Wall.segment(a, b))
    sim.add_wall(Wall.line(0.05, -0.25))  # a slightly tilted lid
    sim.set_wall_motion(0, velocity=(0.0, 0.1), omega=0.2)
    sim.add_tether(3, (0.2, 0.35), 0.2, 1e6)
    return sim


def test_fused_ellipse_path_is_bit_identical_to_the_generic_path():
    fused = mixed_scene(GeometricResolver(SHAPES[0]))
    generic = mixed_scene(GenericPath(SHAPES[0]))
    ra = fused.run(0.015, record_every=0.0005)
    rb = generic.run(0.015, record_every=0.0005)
    assert fused._ellipse_semi is not None and generic._ellipse_semi is None
    pp = sum(int(np.sum(c.pairs[:, 1] >= 0)) for c in ra.contacts)
    pw = sum(int(np.sum(c.pairs[:, 1] < 0)) for c in ra.contacts)
    assert pp > 50 and pw > 10 and fused.rebuilds > 3  # a scene that exercises the paths
    for f in ("position", "angle", "velocity", "omega", "wall_force"):
        assert np.array_equal(getattr(ra, f), getattr(rb, f)), f
    for k in ra.energy:
        assert np.array_equal(ra.energy[k], rb.energy[k]), k
    for ca, cb in zip(ra.contacts, rb.contacts, strict=True):
        for f in ("pairs", "point", "normal", "normal_force", "shear_force"):
            assert np.array_equal(getattr(ca, f), getattr(cb, f)), f
    assert np.array_equal(fused.dynamic.pairs.hist, generic.dynamic.pairs.hist)
    assert np.array_equal(fused.dynamic.walls_buf.hist, generic.dynamic.walls_buf.hist)


def test_threaded_fused_path_is_bit_identical_to_the_serial_one(monkeypatch):
    """Pair rows resolved on all threads (thread threshold lowered to zero pairs)."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    serial = mixed_scene(GeometricResolver(SHAPES[0]))
    monkeypatch.setattr(_threads, "THREADED_KERNEL_MIN_ROWS", 10**12)
    ra = serial.run(0.005, record_every=0.0005)
    threaded = mixed_scene(GeometricResolver(SHAPES[0]))
    monkeypatch.setattr(_threads, "THREADED_KERNEL_MIN_ROWS", 0)
    before = numba.get_num_threads()
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    try:
        rb = threaded.run(0.005, record_every=0.0005)
    finally:
        numba.set_num_threads(before)
    assert sum(int(np.sum(c.pairs[:, 1] >= 0)) for c in ra.contacts) > 10
    for f in ("position", "angle", "velocity", "omega", "wall_force"):
        assert np.array_equal(getattr(ra, f), getattr(rb, f)), f
    for k in ra.energy:
        assert np.array_equal(ra.energy[k], rb.energy[k]), k


def test_parallel_true_threads_everything_with_the_same_motion(monkeypatch):
    """parallel=True: narrow phase and pair law on all threads at any size. The motion is
    bit for bit the serial one (each row is computed alone); the strain energy is summed
    per chunk, so energies agree to rounding only."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    monkeypatch.setattr(_threads, "THREADED_KERNEL_MIN_ROWS", 10**12)
    ra = mixed_scene(GeometricResolver(SHAPES[0])).run(0.005, record_every=0.0005)
    before = numba.get_num_threads()
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    try:
        rb = mixed_scene(GeometricResolver(SHAPES[0]), parallel=True).run(
            0.005, record_every=0.0005
        )
    finally:
        numba.set_num_threads(before)
    for f in ("position", "angle", "velocity", "omega", "wall_force"):
        assert np.array_equal(getattr(ra, f), getattr(rb, f)), f
    e0 = ra.total_energy()[0]
    for k in ra.energy:
        assert np.allclose(ra.energy[k], rb.energy[k], rtol=0, atol=1e-12 * e0), k


def test_fused_path_checkpoint_restart_is_bit_for_bit(tmp_path):
    whole = mixed_scene(GeometricResolver(SHAPES[0]))
    whole.run(0.01)
    ref = whole.run(0.01, record_every=0.002)
    sim = mixed_scene(GeometricResolver(SHAPES[0]))
    sim.run(0.01)
    sim.save_checkpoint(tmp_path / "c.npz")
    again = Simulation.load_checkpoint(tmp_path / "c.npz", GeometricResolver(SHAPES[0]))
    cont = again.run(0.01, record_every=0.002)
    assert again._ellipse_semi is not None
    for f in ("position", "angle", "velocity", "omega"):
        assert np.array_equal(getattr(ref, f), getattr(cont, f)), f
    for k in ref.energy:
        assert np.array_equal(ref.energy[k], cont.energy[k]), k
