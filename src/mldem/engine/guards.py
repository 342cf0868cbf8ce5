"""Runtime guards of a run: a non-finite state, a step long enough to tunnel, a dt above
the critical-step limit (docs/contact-geometry.md, "Runtime guards"). Failures raise NumericalError
(mldem.errors) naming the particle or wall, the time (s) and the step.

- Finiteness, every step at no extra pass: the drift kernel sums the new positions and
  angles of all particles; a NaN or infinite force, torque, velocity, omega, position or
  angle makes that sum non-finite in the step it appears (the kick carries forces into
  velocities, the drift velocities into positions). Only then is the state scanned to
  name the particle and the quantity.
- Tunnelling: the drift kernel also returns the largest displacement of the step; a
  particle may move at most STEP_FRACTION x the smallest bounding radius per step. A
  moving wall likewise (|v| dt + |omega| dt x its extent from the rotation centre),
  checked when its motion, dt or the particles change.
- ``Simulation.dt`` is a property whose setter is :func:`set_dt`.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError, NumericalError
from .buffers import PRM_DT
from .walls import W_ACTIVE, W_CX, W_CY, W_INF, W_OM, W_VX, W_VY, W_X0, W_X1, W_Y0, W_Y1

#: largest displacement per step of a particle or wall point, as a fraction of the
#: smallest particle's bounding radius (a contact overlap builds over >= 4 steps)
STEP_FRACTION = 0.25
#: the quantities scanned to name a non-finite state, in the order they are reported
#: (a bad force makes the velocity bad in the kick, a bad velocity the position)
_QUANTITIES = (
    ("force", "force"),
    ("torque", "torque"),
    ("velocity", "vel"),
    ("angular velocity", "omega"),
    ("position", "pos"),
    ("angle", "angle"),
)


def step_limit(radius: np.ndarray) -> float:
    """Largest allowed displacement per step (m): STEP_FRACTION x min bounding radius (m)."""
    return STEP_FRACTION * float(np.min(radius))


def _when(sim) -> str:
    """'t = ... s (step k)' of the step being taken (k = steps done + 1, t = k dt)."""
    k = sim.step_count + 1
    return f"t = {k * sim.dt:.6g} s (step {k})"


def nonfinite(sim) -> NumericalError | None:
    """The error naming the lowest-index particle with a NaN or infinite quantity, or None."""
    st = sim.state
    first, what = st.n, ""
    for name, attr in _QUANTITIES:
        a = getattr(st, attr).reshape(st.n, -1)
        bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
        if len(bad) and bad[0] < first:
            first = int(bad[0])
            kind = "NaN" if np.any(np.isnan(a[first])) else "infinite"
            what = f"{name} is {kind}"
    if not what:
        return None
    return NumericalError(
        f"particle {first}: {what} at {_when(sim)}; the run stopped; check dt = "
        f"{sim.dt:.4g} s, the contact stiffness and the loading"
    )


def after_drift(sim, since_ref: float, step: float, i: int, probe: float) -> float:
    """Check the drift kernel's result (``_kernels.drift``): raise NumericalError for a
    non-finite state or a particle that moved more than the step limit (m) in this step;
    return the largest displacement since the last Verlet list (m)."""
    lim = getattr(sim, "_step_limit", None)
    if lim is None:  # a simulation continued from a checkpoint
        lim = sim._step_limit = step_limit(sim.state.radius)
    if step <= lim and math.isfinite(probe):
        return since_ref
    if not math.isfinite(probe):
        err = nonfinite(sim)
        if err is not None:
            raise err
        if step <= lim:  # the sum overflowed, every value is finite
            return since_ref
    rmin = lim / STEP_FRACTION
    speed = step / sim.dt
    raise NumericalError(
        f"particle {i} moved {step:.4g} m in one step at {_when(sim)} (speed {speed:.4g} m/s), "
        f"more than the limit {lim:.4g} m = {STEP_FRACTION:g} x the smallest bounding radius "
        f"{rmin:.4g} m: it could pass through a particle or a wall; use a smaller dt (now "
        f"{sim.dt:.4g} s; <= {sim.dt * lim / step:.3g} s at this speed) or gentler loading"
    )


def _wall_extent(sim, row: np.ndarray) -> float:
    """Distance (m) from a wall's rotation centre to the farthest point of it that can
    touch a particle: a segment's farther end; an infinite line's farthest particle."""
    c = row[[W_CX, W_CY]]
    if row[W_INF] > 0.5:
        st = sim.state
        return float(np.max(np.hypot(*(st.pos - c).T) + st.radius)) if st.n else 0.0
    return float(max(np.hypot(*(row[[W_X0, W_Y0]] - c)), np.hypot(*(row[[W_X1, W_Y1]] - c))))


def check_walls(sim) -> None:
    """Raise NumericalError if a moving wall moves more than the step limit per step.

    Runs its check only when the walls' motion, dt or the particles changed since the
    last one (cached key), so a step with moving walls costs one comparison."""
    walls = sim.dynamic.walls
    lim = getattr(sim, "_step_limit", None)
    if lim is None:
        lim = sim._step_limit = step_limit(sim.state.radius)
    key = (walls[:, [W_VX, W_VY, W_OM, W_ACTIVE]].tobytes(), sim.dt, lim)
    if getattr(sim, "_wall_key", None) == key:
        return
    dt = sim.dt
    for w, row in enumerate(walls):
        if row[W_ACTIVE] < 0.5:
            continue
        speed, om = float(np.hypot(row[W_VX], row[W_VY])), float(row[W_OM])
        ext = _wall_extent(sim, row) if om != 0.0 else 0.0
        d = (speed + abs(om) * ext) * dt
        if d > lim:
            raise NumericalError(
                f"wall {w} moves {d:.4g} m per step (velocity {speed:.4g} m/s, omega "
                f"{om:.4g} rad/s over {ext:.4g} m from its centre, dt = {dt:.4g} s) at "
                f"{_when(sim)}, more than the limit {lim:.4g} m = {STEP_FRACTION:g} x the "
                f"smallest bounding radius {lim / STEP_FRACTION:.4g} m: particles could pass "
                f"through it; use a slower wall or a smaller dt (<= {dt * lim / d:.3g} s)"
            )
    sim._wall_key = key


def set_dt(sim, value) -> None:
    """Setter of ``Simulation.dt`` (s): positive and finite, and once there are particles at
    most dt_safety x the critical time step; updates the kernels' parameter row."""
    try:
        dt = float(value)
    except (TypeError, ValueError):
        raise InputError(f"dt must be a positive number of seconds, got {value!r}") from None
    if not (math.isfinite(dt) and dt > 0.0):
        raise InputError(f"dt must be a positive number of seconds, got {value!r}")
    if sim.dynamic.particles.n:
        dtc, why = sim.critical_time_step()
        safe = sim.dt_safety * dtc
        if dt > safe:
            raise InputError(
                f"dt = {dt:.4g} s is above the safe limit {sim.dt_safety:g} x critical time "
                f"step {dtc:.4g} s = {safe:.4g} s ({why}); use dt <= {safe:.4g} s or softer "
                "springs"
            )
    sim._dt = dt
    sim._prm[PRM_DT] = dt
