"""The resolver contract (mldem.geometry.protocol.Resolver): who satisfies it, and that the
engine needs nothing else (a double built only from the public batch methods gives the same
run as the GeometricResolver it wraps)."""

from __future__ import annotations

import numpy as np
import pytest
from reference.disk_resolver import DiskResolver

from mldem import FourierShape, GeometricResolver, LinearSpring, Polygon, Simulation, Wall
from mldem.errors import InputError
from mldem.geometry.protocol import BatchIntoMixin, PairResolver, Resolver
from mldem.ml.inference import NetworkResolver

GRAIN = FourierShape.template("grain-1")
PENTAGON = Polygon.regular(5)


class PublicOnly(BatchIntoMixin):
    """Exact geometry seen only through particle_particle / particle_wall (ContactBatch):
    the ``_into`` fast paths come from BatchIntoMixin, not from the kernels."""

    exact_ellipse_kernel = False

    def __init__(self, inner: GeometricResolver):
        self.inner = inner

    def for_pair(self, shape1, shape2) -> PublicOnly:
        return PublicOnly(self.inner.for_pair(shape1, shape2))

    def particle_particle(self, size1, pose1, size2, pose2):
        return self.inner.particle_particle(size1, pose1, size2, pose2)

    def particle_wall(self, size, pose, alpha, d_o):
        return self.inner.particle_wall(size, pose, alpha, d_o)

    def counts(self):
        return {}

    def reset_counts(self):
        pass

    def describe(self):
        return {"type": "public-only"}


@pytest.mark.parametrize(
    "resolver",
    [
        GeometricResolver(GRAIN),
        NetworkResolver.load("ellipse-0.5"),
        DiskResolver(),
        PublicOnly(GeometricResolver(GRAIN)),
    ],
    ids=["geo", "net", "disk-reference", "public-only"],
)
def test_resolvers_satisfy_the_protocol(resolver):
    assert isinstance(resolver, Resolver)
    assert isinstance(resolver, PairResolver)
    assert isinstance(resolver.describe()["type"], str)
    assert isinstance(resolver.counts(), dict)


def test_only_exact_geometry_allows_the_fused_ellipse_kernel():
    assert GeometricResolver(GRAIN).exact_ellipse_kernel
    assert not NetworkResolver.load("ellipse-0.5").exact_ellipse_kernel


def test_a_resolver_missing_the_contract_is_refused_by_name():
    class ForPairOnly:
        def for_pair(self, a, b):
            return self

    with pytest.raises(InputError, match="lacks exact_ellipse_kernel, counts, reset_counts"):
        Simulation(ForPairOnly(), dt=1e-5)


def scene(resolver):
    """Grains and pentagons (grain-grain, grain-pentagon, pentagon-pentagon groups and
    walls) packed close and thrown at each other and at a floor."""
    rng = np.random.default_rng(3)
    sim = Simulation(resolver, dt=2e-5, contact=LinearSpring(1e6, 1e6, friction=0.3))
    for row, shape in enumerate((GRAIN, PENTAGON)):
        xy = np.column_stack([0.05 + 0.052 * np.arange(6), np.full(6, 0.024 + 0.05 * row)])
        sim.add_particles(
            shape,
            0.05,
            xy,
            rng.uniform(0, 6, 6),
            velocities=rng.normal(0, 0.5, (6, 2)),
        )
    sim.add_wall(Wall.segment((0.0, 0.0), (0.4, 0.0)))
    return sim


def test_the_engine_needs_only_the_protocol():
    # near-node lists give the plain features bit for bit (tracks to round-off: not here)
    ra = scene(GeometricResolver(GRAIN, tracking=False)).run(0.01, record_every=0.002)
    rb = scene(PublicOnly(GeometricResolver(GRAIN))).run(0.01, record_every=0.002)
    pp = sum(int(np.sum(c.pairs[:, 1] >= 0)) for c in ra.contacts)
    pw = sum(int(np.sum(c.pairs[:, 1] < 0)) for c in ra.contacts)
    assert pp > 5 and pw > 0  # the scene exercises pair and wall contacts
    for f in ("position", "angle", "velocity", "omega", "wall_force"):
        assert np.array_equal(getattr(ra, f), getattr(rb, f)), f
    for k in ra.energy:
        assert np.array_equal(ra.energy[k], rb.energy[k]), k
