"""Experiment 1 (paper Section 5.1, Figs. 13-14): a simple pendulum hitting a wall (a)
or a second identical pendulum (b), against the large-amplitude analytical solution.

Runs are built from ``examples/pendulum_a.toml`` and ``examples/pendulum_b.toml``.
The rope is tied to the centroid, so no force has a moment about it and the bob
swings as a point mass (its rotation stays zero; checked in the summary). The
analytical solution, for release from rest at theta0::

    theta(t) = 2 arcsin(k sn(K - omega0 t, k)),  k = sin(theta0 / 2),
    omega0 = sqrt(g / L),  K = K(k),  period T = 4 K / omega0

(``scipy.special.ellipj`` / ``ellipk`` take the parameter m = k^2). Two readings
of ours, both documented in docs/experiments.md:

* the rope is a spring, so L is the stretched length L + m g / k_rope (the
  stretch at the bottom at rest, about 1e-6 m here; the deck starts each bob at
  its radial equilibrium stretch so the rope does not ring);
* contacts are linear springs, not instantaneous: a wall impact lasts
  tau = pi sqrt(m / kn) (a half oscillation of the bob on the contact spring),
  during which the bob penetrates by v sqrt(m / kn); two equal bobs stay in
  contact tau = pi sqrt(m / (2 kn)) and the struck one leaves tau / 2 later than
  an instantaneous exchange would make it. The analytical curves carry these
  lags; ``ideal`` curves (instantaneous collisions) are reported too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import ellipj, ellipk

from ..errors import InputError
from . import common

DECKS = {"a": "pendulum_a", "b": "pendulum_b"}
#: simulated time of --quick runs (s): release, first impact at T/4 ~ 0.505 s, and after
QUICK_DURATION = 0.6


# -- analytical solution ----------------------------------------------------------------------


def period(theta0: float, length: float, g: float = 9.81) -> float:
    """Exact period (s) of a pendulum of ``length`` (m) released from rest at theta0 (rad)."""
    k = math.sin(abs(theta0) / 2.0)
    return 4.0 * float(ellipk(k * k)) / math.sqrt(g / length)


def free_angle(t, theta0: float, length: float, g: float = 9.81) -> np.ndarray:
    """theta(t) (rad) of a free pendulum released from rest at theta0 at t = 0; t (s) array."""
    k = math.sin(abs(theta0) / 2.0)
    K = float(ellipk(k * k))
    sn, _, _, _ = ellipj(K - math.sqrt(g / length) * np.asarray(t, dtype=float), k * k)
    return math.copysign(1.0, theta0) * 2.0 * np.arcsin(np.clip(k * sn, -1.0, 1.0))


def bottom_speed(theta0: float, length: float, g: float = 9.81) -> float:
    """Speed (m/s) at theta = 0 after release from rest at theta0: 2 sqrt(g L) sin(theta0 / 2)."""
    return 2.0 * math.sqrt(g * length) * math.sin(abs(theta0) / 2.0)


def _half_swing(t, start: float, sign: float, theta0: float, length: float, g: float):
    """A swing out from theta = 0 at ``start`` and back, in direction ``sign``."""
    return sign * free_angle(t - start - period(theta0, length, g) / 4.0, theta0, length, g)


def wall_angle(
    t, theta0: float, length: float, g: float = 9.81, tau: float = 0.0, mass_over_kn: float = 0.0
) -> np.ndarray:
    """Pendulum released at theta0 > 0 bouncing elastically off a wall at theta = 0.

    Each impact lasts ``tau`` s (0: instantaneous), with the half-sine penetration
    of a bob on a linear contact spring (``mass_over_kn`` = m / kn, s^2).
    """
    t = np.asarray(t, dtype=float)
    T = period(theta0, length, g)
    out = free_angle(t, theta0, length, g)
    cycle = T / 2.0 + tau
    u = t - T / 4.0
    after = u >= 0.0
    r = np.mod(u, cycle)
    depth = bottom_speed(theta0, length, g) * math.sqrt(mass_over_kn) / length
    in_contact = after & (r < tau)
    out[in_contact] = -depth * np.sin(np.pi * r[in_contact] / tau)
    swing = after & (r >= tau)
    out[swing] = _half_swing(r[swing], tau, 1.0, theta0, length, g)
    return out


def pair_angles(
    t, theta0: float, length: float, g: float = 9.81, lag: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """(theta_l, theta_r) of two identical pendulums, the left one released at -|theta0|,
    the right one at rest at theta = 0 touching it; collisions exchange the momenta.

    The struck bob starts its swing ``lag`` s after the striking one reaches
    theta = 0 (tau / 2 for linear springs, 0 for instantaneous collisions).
    """
    t = np.asarray(t, dtype=float)
    th0 = abs(theta0)
    T = period(th0, length, g)
    left = -free_angle(t, th0, length, g)
    right = np.zeros_like(t)
    left[t >= T / 4.0] = 0.0
    start, mover = T / 4.0 + lag, "r"
    while start < (t.max() if t.size else 0.0):
        seg = (t >= start) & (t < start + T / 2.0)
        if mover == "r":
            right[seg] = _half_swing(t[seg], start, 1.0, th0, length, g)
        else:
            left[seg] = _half_swing(t[seg], start, -1.0, th0, length, g)
        start += T / 2.0 + lag
        mover = "l" if mover == "r" else "r"
    return left, right


# -- setup from the deck ----------------------------------------------------------------------


@dataclass(frozen=True)
class PendulumSetup:
    """What the analytical solution needs, read from a pendulum deck.

    anchors (n, 2) m; rope_length, rope_stiffness (n,) m, N/m; mass (n,) kg/m;
    theta0 (n,) rad from the downward vertical (anticlockwise positive);
    kn N/m; g m/s^2 (magnitude).
    """

    anchors: np.ndarray
    rope_length: np.ndarray
    rope_stiffness: np.ndarray
    mass: np.ndarray
    theta0: np.ndarray
    kn: float
    g: float

    @property
    def effective_length(self) -> np.ndarray:
        """Rope length plus its stretch at rest at the bottom, L + m g / k (m), (n,)."""
        return self.rope_length + self.mass * self.g / self.rope_stiffness


def setup_from_deck(deck) -> PendulumSetup:
    """Read anchors, ropes, masses and release angles of a pendulum deck."""
    from ..deck import place_particles

    placements = place_particles(deck)
    pos = np.concatenate([p.positions for _, p in placements])
    size = np.concatenate([p.sizes for _, p in placements])
    area = np.concatenate(
        [np.full(len(p.sizes), deck.shapes[name].build().area) for name, p in placements]
    )
    density = np.concatenate(
        [
            np.full(len(p.sizes), b.density)
            for b, (_, p) in zip(deck.blocks, placements, strict=True)
        ]
    )
    n = len(pos)
    if len(deck.tethers) != n or sorted(t.particle for t in deck.tethers) != list(range(n)):
        raise InputError(
            f"tethers: a pendulum deck needs one tether per particle (0..{n - 1}), got "
            f"{[t.particle for t in deck.tethers]}"
        )
    tethers = sorted(deck.tethers, key=lambda t: t.particle)
    anchors = np.array([t.anchor for t in tethers], dtype=float)
    d = pos - anchors
    return PendulumSetup(
        anchors=anchors,
        rope_length=np.array([t.length for t in tethers]),
        rope_stiffness=np.array([t.stiffness for t in tethers]),
        mass=density * area * size**2,
        theta0=np.arctan2(d[:, 0], -d[:, 1]),
        kn=deck.contact.kn,
        g=float(np.hypot(*deck.run.gravity)),
    )


def rope_angles(record, anchors: np.ndarray) -> np.ndarray:
    """Angles (T, n) rad of the ropes from the downward vertical, anticlockwise positive."""
    d = record.position - anchors[None, :, :]
    return np.arctan2(d[..., 0], -d[..., 1])


def first_zero_crossing(t: np.ndarray, theta: np.ndarray) -> float:
    """First time (s) theta changes sign, linearly interpolated between records; NaN if never."""
    s = np.sign(theta)
    k = np.flatnonzero(s[1:] * s[:-1] <= 0)
    k = k[s[k] != 0] if len(k) else k
    if not len(k):
        return float("nan")
    i = int(k[0])
    return float(t[i] - theta[i] * (t[i + 1] - t[i]) / (theta[i + 1] - theta[i]))


def analytical(case: str, setup: PendulumSetup, t: np.ndarray, ideal: bool = False) -> np.ndarray:
    """Analytical angles (T, n) rad for case "a" (wall) or "b" (pair) at times t (s)."""
    L, m = float(setup.effective_length[0]), float(setup.mass[0])
    th0 = float(setup.theta0[0])
    if case == "a":
        tau = 0.0 if ideal else math.pi * math.sqrt(m / setup.kn)
        return wall_angle(t, th0, L, setup.g, tau, 0.0 if ideal else m / setup.kn)[:, None]
    lag = 0.0 if ideal else 0.5 * math.pi * math.sqrt(m / (2.0 * setup.kn))
    left, right = pair_angles(t, th0, L, setup.g, lag)
    return np.column_stack([left, right])


# -- runs, figures, summary -------------------------------------------------------------------


def _measure(case: str, setup: PendulumSetup, res: common.RunResult) -> dict[str, Any]:
    rec = res.record
    t = rec.time
    theta = rope_angles(rec, setup.anchors)
    exact = analytical(case, setup, t)
    ideal = analytical(case, setup, t, ideal=True)
    T = period(float(setup.theta0[0]), float(setup.effective_length[0]), setup.g)
    before = t < T / 4.0 - 0.01  # the swing before the first contact
    r = np.hypot(*(rec.position - setup.anchors[None]).transpose(2, 0, 1))
    t_cross = first_zero_crossing(t, theta[:, 0])
    e = rec.total_energy()
    return {
        "first_zero_crossing_s": t_cross,
        "period_from_first_quarter_s": 4.0 * t_cross,
        "max_angle_error_before_impact_deg": float(np.degrees(np.abs(theta - exact)[before].max())),
        "max_angle_error_deg": float(np.degrees(np.abs(theta - exact).max())),
        "max_angle_error_vs_instantaneous_collisions_deg": float(
            np.degrees(np.abs(theta - ideal).max())
        ),
        "max_rope_stretch_m": float((r - setup.rope_length[None]).max()),
        "max_abs_rotation_rad": float(np.abs(rec.angle).max()),
        "energy_drift_percent_of_swing_energy": float(
            100.0 * np.abs(e - e[0]).max() / rec.energy["kinetic"].max()
        ),
        **common.run_info(res),
    }


def _free_period(deck, resolver, setup: PendulumSetup) -> float:
    """Period (s) of the deck's pendulum with its walls removed: twice the time between
    its first two zero crossings (needs duration > 3T/4)."""
    sim, kw = common.build(deck.model_copy(update={"walls": []}), resolver)
    rec = common.timed_run(sim, deck.run.duration, kw["record_every"]).record
    theta = rope_angles(rec, setup.anchors)[:, 0]
    t1 = first_zero_crossing(rec.time, theta)
    later = rec.time > t1 + 0.05
    t2 = first_zero_crossing(rec.time[later], theta[later])
    return 2.0 * (t2 - t1)


def _setup_axes(ax, case: str, deck, setup: PendulumSetup) -> None:
    """Fig. 13A / 14A: supports, ropes, bobs at release (grey) and at rest (outline)."""
    from ..analysis.plotting import draw_particles, draw_walls

    shape = deck.shapes[deck.blocks[0].shape].build()
    size = math.sqrt(setup.mass[0] / (deck.blocks[0].density * shape.area))
    L = setup.rope_length
    bob = setup.anchors + L[:, None] * np.column_stack(
        [np.sin(setup.theta0), -np.cos(setup.theta0)]
    )
    rest = setup.anchors + L[:, None] * np.array([0.0, -1.0])
    n = len(bob)
    for pos, face in ((rest, "none"), (bob, "0.75")):
        draw_particles(
            ax, [shape], np.zeros(n, int), np.full(n, size), pos, np.zeros(n), facecolor=face
        )
    for a, p in zip(setup.anchors, bob, strict=True):
        ax.plot([a[0], p[0]], [a[1], p[1]], "k-", lw=0.8)
        ax.plot(*a, "k^", ms=6)
    for a in setup.anchors:
        ax.plot([a[0], a[0]], [a[1], a[1] - L[0]], color="0.6", lw=0.6, ls=":")
    segs = [np.array([w.p0, w.p1]) for w in deck.walls]
    if segs:
        draw_walls(ax, np.array(segs))
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("(A) setup" + (": wall" if case == "a" else ": two pendulums"))


def _figure(case, deck, setup, runs, folder: Path, t_full: np.ndarray) -> Path:
    from ..analysis.plotting import new_figure, save

    fig, ax0 = new_figure(12.0, 4.0)
    ax0.remove()
    axs = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.0, 1.6, 1.2]})
    _setup_axes(axs[0], case, deck, setup)
    exact = analytical(case, setup, t_full)
    names = ["bob"] if case == "a" else ["$p_l$", "$p_r$"]
    ax, axe = axs[1], axs[2]
    for j, nm in enumerate(names):
        st = common.style("analytical")
        if j:
            st["color"] = "0.45"
        ax.plot(t_full, np.degrees(exact[:, j]), label=f"analytical {nm}", zorder=3, **st)
    for key, res in runs.items():
        theta = rope_angles(res.record, setup.anchors)
        err = theta - analytical(case, setup, res.record.time)
        for j, nm in enumerate(names):
            st = common.style(key)
            if j:
                st["alpha"] = 0.6
                st["linestyle"] = "-." if key == "geo" else ":"
            ax.plot(
                res.record.time, np.degrees(theta[:, j]), label=f"{common.label(key)} {nm}", **st
            )
            axe.plot(
                res.record.time, np.degrees(err[:, j]), label=f"{common.label(key)} {nm}", **st
            )
    ax.set_xlabel("time (s)")
    ax.set_ylabel(r"$\theta$ (deg)")
    ax.set_title(r"(B) inclination angle $\theta$")
    ax.legend(fontsize=7)
    axe.set_xlabel("time (s)")
    axe.set_ylabel(r"$\theta - \theta_{analytical}$ (deg)")
    axe.set_title("(C) difference from the analytical solution")
    axe.legend(fontsize=7)
    fig.tight_layout()
    return save(fig, folder / f"pendulum_{case}.png")


def run_case(
    case: str, resolvers: dict[str, Any], folder: Path, quick: bool = False, progress: bool = False
) -> dict[str, Any]:
    """Run pendulum case "a" or "b" on each resolver; figure ``pendulum_<case>.png``; summary."""
    deck = common.load_experiment_deck(DECKS[case])
    setup = setup_from_deck(deck)
    duration = QUICK_DURATION if quick else deck.run.duration
    runs = {}
    for key, resolver in resolvers.items():
        sim, kw = common.build(deck, resolver)
        runs[key] = common.timed_run(sim, duration, kw["record_every"], progress)
    t_full = np.linspace(0.0, duration, 2001)
    fig = _figure(case, deck, setup, runs, folder, t_full)
    L = float(setup.effective_length[0])
    th0 = float(setup.theta0[0])
    m = float(setup.mass[0])
    out: dict[str, Any] = {
        "deck": str(common.deck_path(DECKS[case])),
        "duration_s": duration,
        "theta0_deg": math.degrees(abs(th0)),
        "effective_length_m": L,
        "period_analytical_s": period(th0, L, setup.g),
        "period_small_angle_s": 2.0 * math.pi * math.sqrt(L / setup.g),
        "contact_duration_s": math.pi * math.sqrt(m / (setup.kn * (1.0 if case == "a" else 2.0))),
        "figure": fig.name,
        "runs": {common.label(k): _measure(case, setup, r) for k, r in runs.items()},
    }
    if case == "a" and not quick and "geo" in resolvers:
        out["period_measured_free_swing_s"] = _free_period(deck, resolvers["geo"], setup)
    return out


def run(
    resolver: str = "geo",
    out: str | Path | None = None,
    quick: bool = False,
    progress: bool = False,
    model: str = common.DEFAULT_MODEL,
) -> dict[str, Any]:
    """Experiment 1, cases (a) and (b): figures and summary.json under ``out``
    (default results/pendulum); returns the summary."""
    from ..shapes import Ellipse

    folder = common.output_dir("pendulum", out)
    deck = common.load_experiment_deck(DECKS["a"])
    shape = deck.shapes[deck.blocks[0].shape].build()
    if not isinstance(shape, Ellipse):
        raise InputError(f"shapes: the pendulum decks use an ellipse bob, got {shape!r}")
    resolvers, notes = common.select_resolvers(resolver, shape, model)
    summary: dict[str, Any] = {
        "experiment": "pendulum (paper Section 5.1, Figs. 13-14)",
        "resolver": resolver,
        "quick": quick,
        "notes": notes,
    }
    for case in DECKS:
        summary[f"case_{case}"] = run_case(case, resolvers, folder, quick, progress)
    common.write_summary(folder, summary)
    return summary
