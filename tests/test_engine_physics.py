"""Engine physics against closed forms and conservation laws."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mldem import Ellipse, GeometricResolver, LinearSpring, LocalDamping, Simulation, Wall
from tests.reference.disk_resolver import DiskResolver

DISK = Ellipse(1.0)
RHO = 2700.0
G = 9.81


def disk_mass(d):
    return RHO * math.pi / 4 * d * d


def box_walls(sim, w, h):
    for a, b in [((0, 0), (w, 0)), ((w, 0), (w, h)), ((w, h), (0, h)), ((0, h), (0, 0))]:
        sim.add_wall(Wall.segment(a, b))


def test_frictionless_undamped_disks_in_box_conserve_energy():
    rng = np.random.default_rng(11)
    sim = Simulation(DiskResolver(), dt=1e-4, contact=LinearSpring(1e6, 1e6, friction=0.0))
    xy = np.array([[x, y] for y in (0.15, 0.35) for x in (0.12, 0.3, 0.48)])
    sim.add_particles(DISK, 0.1, xy, velocities=rng.normal(0, 1.0, (6, 2)))
    box_walls(sim, 0.6, 0.8)
    rec = sim.run(1.0, record_every=0.005)
    e = rec.total_energy()
    pp = sum(int(np.sum(c.pairs[:, 1] >= 0)) for c in rec.contacts)
    pw = sum(int(np.sum(c.pairs[:, 1] < 0)) for c in rec.contacts)
    assert pp > 3 and pw > 10  # collisions with each other and with the walls
    drift = np.max(np.abs(e - e[0])) / e[0]
    assert drift < 0.005, drift


def test_frictionless_undamped_spinning_ellipse_in_box_conserves_energy():
    """Ellipse-wall contacts through the closed-form reference (paper Appendix A point M).

    With M = (A + N) / 2 the lever arm of the normal force is short by a factor
    (1 - overlap / (2 h)), so the law is conservative only up to O(overlap / size):
    at kn = 1e7 (the paper's) we measure 0.24 % drift, at kn = 1e6 3.8 %.
    """
    shape = Ellipse(0.5)
    sim = Simulation(DiskResolver(shape), dt=5e-5, contact=LinearSpring(1e7, 1e7, friction=0.0))
    sim.add_particles(shape, 0.1, [[0.3, 0.3]], 0.4, velocities=[[1.3, -0.7]], omegas=[6.0])
    box_walls(sim, 0.6, 0.8)
    rec = sim.run(1.0, record_every=0.005)
    e = rec.total_energy()
    assert sum(len(c) for c in rec.contacts) >= 4
    assert np.ptp(rec.omega[:, 0]) > 1.0  # impacts change the spin: rotation is coupled
    drift = np.max(np.abs(e - e[0])) / e[0]
    assert drift < 0.005, drift


def ellipses_in_box(kn, dt, seed, aspect=0.5):
    """Six frictionless, undamped ellipses (aspect 0.5; 1.0: disks; D = 0.1 m, ~1 m/s) in a
    0.6 x 0.8 m box for 1 s, exact GeometricResolver. Returns (max |E - E0| / E0, peak
    overlap / D over every step and every contact, particle-particle contacts recorded)."""
    rng = np.random.default_rng(seed)
    shape = Ellipse(aspect)
    d = 0.1
    sim = Simulation(GeometricResolver(shape), dt=dt, contact=LinearSpring(kn, kn))
    xy = np.array([[x, y] for y in (0.15, 0.35) for x in (0.12, 0.3, 0.48)])
    sim.add_particles(shape, d, xy, rng.uniform(0, np.pi, 6), velocities=rng.normal(0, 1.0, (6, 2)))
    box_walls(sim, 0.6, 0.8)
    peak = [0.0]

    def track_overlap(s):  # frictionless, undamped, no tension: Fn = kn * overlap exactly
        c = s.contacts()
        if len(c):
            peak[0] = max(peak[0], float(c.normal_force.max()) / kn)

    sim.add_callback(track_overlap, every_steps=1)
    rec = sim.run(1.0, record_every=0.005)
    e = rec.total_energy()
    pp = sum(int(np.sum(c.pairs[:, 1] >= 0)) for c in rec.contacts)
    # the records see a subset of the steps: never more than the every-step peak
    recorded = max((float(c.normal_force.max()) for c in rec.contacts if len(c)), default=0.0)
    assert recorded / kn <= peak[0]
    return float(np.max(np.abs(e - e[0])) / e[0]), peak[0] / d, pp


@pytest.mark.slow
def test_frictionless_undamped_ellipses_in_box_conserve_energy_geometric():
    """In the regime docs/engine.md recommends (peak overlap <= 0.5 % of D), the drift of
    the paper's contact point M stays below the issue's 0.5 %. kn = 1e9 (critical dt
    8.1e-5 s; dt = 1e-5 s, about 30 steps per particle-particle contact); measured drift
    0.12 %, peak overlap 0.34 % of D. At kn = 1e8 this run peaks at 1.2 % of D."""
    drift, peak, pp = ellipses_in_box(kn=1e9, dt=1e-5, seed=11)
    assert pp > 0  # particle-particle contacts, not only walls
    assert 1e-3 < peak <= 5e-3, peak  # the test runs in the stated regime
    assert drift < 0.005, drift


@pytest.mark.slow
def test_ellipse_energy_drift_scales_with_peak_overlap():
    """The explanation of the drift (docs/engine.md): the paper's M gives a torque short of
    -dU/dtheta by a fraction proportional to overlap / D, so the drift per collision, and
    of the run, scales with the overlap (~ kn^-1/2): from kn = 1e7 to 1e8 both should fall
    by about the same factor (~3.2). Band: the drift ratio within a factor 2 of the peak
    overlap ratio (means over three seeds). dt keeps the integrator's own error small:
    the same runs with disks drift 0.015 % and 0.009 %. Measured: drifts 1.10 % and
    0.27 %, peak overlaps 4.1 % and 1.2 % of D (ratios 4.0 and 3.3)."""
    seeds = (11, 12, 13)
    soft = [ellipses_in_box(kn=1e7, dt=5e-5, seed=s) for s in seeds]
    stiff = [ellipses_in_box(kn=1e8, dt=1e-5, seed=s) for s in seeds]
    drift_ratio = np.mean([r[0] for r in soft]) / np.mean([r[0] for r in stiff])
    peak_ratio = np.mean([r[1] for r in soft]) / np.mean([r[1] for r in stiff])
    assert 2.5 < peak_ratio < 4.0, peak_ratio  # overlap ~ kn^-1/2 (sqrt(10) = 3.16)
    assert 0.5 < drift_ratio / peak_ratio < 2.0, (drift_ratio, peak_ratio)


def test_restitution_with_tensile_dashpot_matches_closed_form():
    z = 0.3
    d = 0.1
    sim = Simulation(
        DiskResolver(),
        dt=1e-5,
        gravity=(0, 0),
        contact=LinearSpring(1e6, 0.0, damping_ratio=z, allow_tension=True),
    )
    sim.add_particles(DISK, d, [[0.0, d / 2 + 1e-4]], velocities=[[0.0, -1.0]])
    sim.add_wall(Wall.line(0.0, 0.0))
    rec = sim.run(0.04, record_every=0.001)
    e = rec.velocity[-1, 0, 1] / 1.0
    assert len(rec.contacts[-1]) == 0  # separated
    expected = math.exp(-math.pi * z / math.sqrt(1 - z * z))
    assert e == pytest.approx(expected, rel=0.01)
    # the lost kinetic energy is booked as damping dissipation
    lost = rec.energy["kinetic"][0] - rec.energy["kinetic"][-1]
    assert rec.energy["damping_dissipated"][-1] == pytest.approx(lost, rel=0.01)


def test_restitution_with_clipped_dashpot_matches_ode_reference():
    """No-tension dashpot: compare with a tight ODE solve of m y'' = -max(0, k y + c y')."""
    z, d, k, v0 = 0.3, 0.1, 1e6, 1.0
    m = disk_mass(d)
    c = 2 * z * math.sqrt(k * m)

    def rhs(t, s):
        return [s[1], -max(0.0, k * s[0] + c * s[1]) / m]

    def leave(t, s):
        return s[0] if t > 1e-6 else 1.0

    leave.terminal, leave.direction = True, -1
    sol = solve_ivp(rhs, (0, 1), [0.0, v0], events=leave, rtol=1e-11, atol=1e-14, max_step=1e-5)
    e_ref = -sol.y_events[0][0][1] / v0
    sim = Simulation(
        DiskResolver(), dt=1e-5, gravity=(0, 0), contact=LinearSpring(k, 0.0, damping_ratio=z)
    )
    sim.add_particles(DISK, d, [[0.0, d / 2 + 1e-4]], velocities=[[0.0, -v0]])
    sim.add_wall(Wall.line(0.0, 0.0))
    rec = sim.run(0.04, record_every=0.001)
    e = rec.velocity[-1, 0, 1] / v0
    assert e == pytest.approx(e_ref, rel=0.01)
    assert e > math.exp(-math.pi * z / math.sqrt(1 - z * z)) * 1.02  # clipping raises e


@pytest.mark.parametrize(
    "resolver", ["reference", pytest.param("geometric", marks=pytest.mark.slow)]
)
def test_flat_ellipse_rests_at_mg_over_kn(resolver):
    shape = Ellipse(0.5)
    res = DiskResolver(shape) if resolver == "reference" else GeometricResolver(shape)
    d, kn = 0.1, 1e6
    sim = Simulation(res, dt=1e-4, contact=LinearSpring(kn, kn, 0.5, damping_ratio=0.5))
    half_minor = shape.b * d
    sim.add_particles(shape, d, [[0.3, half_minor]], 0.0)
    sim.add_wall(Wall.line(0.0, 0.0))
    rec = sim.run(0.3, record_every=0.01)
    overlap = half_minor - rec.position[-1, 0, 1]
    m = RHO * shape.area * d * d
    assert overlap == pytest.approx(m * G / kn, rel=0.005)
    assert abs(rec.velocity[-1, 0, 1]) < 1e-4
    c = rec.contacts[-1]
    assert len(c) == 1 and c.normal_force[0] == pytest.approx(m * G, rel=0.005)


def incline_run(theta_deg, mu, resolver):
    shape = Ellipse(0.5)
    res = DiskResolver(shape) if resolver == "reference" else GeometricResolver(shape)
    th = math.radians(theta_deg)
    d, kn = 0.1, 1e6
    m = RHO * shape.area * d * d
    sim = Simulation(res, dt=1e-4, contact=LinearSpring(kn, kn, mu, damping_ratio=0.5))
    normal = np.array([-math.sin(th), math.cos(th)])  # wall normal toward the particle
    start = (shape.b * d - m * G * math.cos(th) / kn) * normal  # near its equilibrium overlap
    sim.add_particles(shape, d, [start], th)
    sim.add_wall(Wall.line(th, 0.0))  # through the origin along (cos th, sin th)
    rec = sim.run(0.5, record_every=0.005)
    along = rec.position[:, 0] @ np.array([math.cos(th), math.sin(th)])
    return rec, along - along[0]


@pytest.mark.parametrize(
    "resolver", ["reference", pytest.param("geometric", marks=pytest.mark.slow)]
)
def test_flat_ellipse_slides_on_steep_incline(resolver):
    th, mu = 30.0, 0.3
    rec, s = incline_run(th, mu, resolver)
    t = rec.time
    keep = t > 0.05
    accel = 2.0 * np.polyfit(t[keep], s[keep], 2)[0]
    expected = -G * (math.sin(math.radians(th)) - mu * math.cos(math.radians(th)))
    assert accel == pytest.approx(expected, rel=0.01)
    assert rec.energy["friction_dissipated"][-1] > 0


GEO = pytest.param("geometric", marks=pytest.mark.slow)


@pytest.mark.parametrize("resolver", ["reference", GEO])
def test_flat_ellipse_sticks_and_rocks_on_gentle_incline(resolver):
    """tan(10 deg) = 0.18 < mu: no slip. Released flat, the ellipse rolls without slipping
    about its rocking equilibrium phi_eq = b^2 tan(theta) / (a^2 - b^2) (gravity line through
    the contact point; small angles) and back, undamped: angle in [0, 2 phi_eq]."""
    th, mu = 10.0, 0.3
    rec, s = incline_run(th, mu, resolver)
    shape = Ellipse(0.5)
    phi_eq = shape.b**2 * math.tan(math.radians(th)) / (shape.a**2 - shape.b**2)
    phi = rec.angle[:, 0] - rec.angle[0, 0]
    assert phi.max() == pytest.approx(2 * phi_eq, rel=0.05)
    free_slide = 0.5 * G * math.sin(math.radians(th)) * rec.time[-1] ** 2
    assert np.max(np.abs(s)) < 0.05 * free_slide
    back = np.argmin(phi[10:]) + 10  # the rock returns: no net slip, back where it started
    assert phi[back] < 0.02 * phi_eq and abs(s[back]) < 1e-4
    shear = np.array([abs(c.shear_force[0]) for c in rec.contacts[1:]])
    normal = np.array([c.normal_force[0] for c in rec.contacts[1:]])
    # at the extremes of the rock the dynamic shear demand touches the Coulomb limit in a
    # frame or two (measured: 1 of 100, 3e-4 J dissipated); a sliding block sits there always
    assert np.mean(shear >= 0.999 * mu * normal) < 0.05


@pytest.mark.parametrize("kind", ["disks", pytest.param("mixed-ellipses", marks=pytest.mark.slow)])
def test_collisions_conserve_linear_and_angular_momentum(kind):
    if kind == "disks":
        res = DiskResolver()
        shapes = [DISK, DISK]
    else:
        shapes = [Ellipse(0.5), Ellipse(0.8)]
        res = GeometricResolver(shapes[0])
    sim = Simulation(res, dt=1e-4, gravity=(0, 0), contact=LinearSpring(1e6, 1e6, friction=0.4))
    sim.add_particles(shapes[0], [0.1, 0.08], [[0, 0], [0.25, 0.03]], [0.3, 1.0],
                      velocities=[[1.5, 0.0], [-1.0, 0.2]], omegas=[5.0, -3.0])  # fmt: skip
    sim.add_particles(shapes[1], [0.09, 0.1], [[0.12, 0.2], [0.1, -0.16]], [2.0, 0.5],
                      velocities=[[0.0, -1.2], [0.2, 1.4]], omegas=[0.0, 8.0])  # fmt: skip
    rec = sim.run(0.2, record_every=0.002)
    st = sim.state
    p = np.einsum("i,tij->tj", st.mass, rec.velocity)
    x, v = rec.position, rec.velocity
    ang = (st.mass * (x[..., 0] * v[..., 1] - x[..., 1] * v[..., 0])).sum(1)
    ang += (st.inertia * rec.omega).sum(1)
    assert sum(len(c) for c in rec.contacts) > 10
    assert np.abs(rec.velocity[-1] - rec.velocity[0]).max() > 0.1  # collisions happened
    scale_p = np.abs(st.mass[:, None] * v[0]).sum()
    assert np.abs(p - p[0]).max() < 1e-12 * scale_p
    assert np.abs(ang - ang[0]).max() < 1e-11 * np.abs(ang[0]) + 1e-12


def test_small_amplitude_tether_pendulum_period():
    shape = Ellipse(0.5)
    d = math.sqrt(0.1 * 0.05)  # major 0.1 m, minor 0.05 m
    length, k, th0 = 1.0, 1e8, math.radians(2.0)
    sim = Simulation(DiskResolver(shape), dt=1e-4, contact=LinearSpring(1e7, 1e7))
    sim.add_particles(shape, d, [[length * math.sin(th0), -length * math.cos(th0)]])
    sim.add_tether(0, (0.0, 0.0), length, k)
    rec = sim.run(2.2, record_every=1e-3)
    x = rec.position[:, 0, 0]
    cross = np.nonzero((x[:-1] > 0) & (x[1:] <= 0) | (x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = rec.time[cross] - x[cross] * (rec.time[cross + 1] - rec.time[cross]) / (
        x[cross + 1] - x[cross]
    )
    assert len(tc) == 2
    period = 2.0 * (tc[1] - tc[0])
    m = RHO * shape.area * d * d
    l_eff = length + m * G / k
    expected = 2 * math.pi * math.sqrt(l_eff / G) * (1 + th0**2 / 16)
    assert period == pytest.approx(expected, rel=5e-4)
    e = rec.total_energy()
    assert np.max(np.abs(e - e[0])) < 1e-3 * m * G * length * (1 - math.cos(th0))


def test_moving_wall_work_and_local_damping_are_booked():
    """A piston pushing damped, frictional disks: energy + dissipation - wall work is constant."""
    sim = Simulation(
        DiskResolver(),
        dt=1e-4,
        contact=LinearSpring(1e6, 1e6, friction=0.3, damping_ratio=0.2),
        damping=LocalDamping(0.3),
    )
    xy = [[0.06, 0.06], [0.17, 0.07], [0.1, 0.17]]
    sim.add_particles(DISK, 0.1, xy)
    box_walls(sim, 0.24, 0.25)
    sim.set_wall_motion(2, velocity=(0.0, -0.1))  # lid moves down onto the pile
    rec = sim.run(1.0, record_every=0.01)
    assert rec.energy["wall_work"][-1] > 1.0
    assert rec.energy["damping_dissipated"][-1] > 0.5
    bal = rec.energy_balance()
    assert np.max(np.abs(bal - bal[0])) < 0.01 * rec.energy["wall_work"][-1]
    lid_force = rec.wall_force[-1, 2, 1]
    assert lid_force > 0  # the particles push the lid up
