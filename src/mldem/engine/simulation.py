"""The DEM calculation cycle (paper Section 2): detection and resolution through a
resolver, contact law, Newton-Euler motion, position update.

One step (see ``_kernels`` for the time scheme): half kick + drift, move the
walls, rebuild the Verlet list if some particle moved more than skin / 2,
gather the candidates whose bounding circles overlap, resolve them with one
resolver call per (shape_i, shape_j) group and one per particle shape for
walls, then the contact law, tethers, gravity, local damping and the second
half kick. When every particle is an ellipse and the resolver is the
GeometricResolver, gathering and the exact ellipse kernels run in one fused
kernel (the same results bit for bit), and a serial step does narrow phase and
forces in one kernel call.
"""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np

from ..errors import InputError, require_finite
from ..geometry.kernels import use_threads
from ..geometry.resolver import GeometricResolver
from ..shapes import Ellipse, Shape
from . import _kernels
from .broadphase import candidate_pairs
from .buffers import (
    ACC_DAMPING,
    ACC_FRICTION,
    ACC_STRAIN,
    ACC_WALL_WORK,
    ACC_WIDTH,
    LAW_OUT_FN,
    LAW_OUT_FS,
    LAW_OUT_TOUCH,
    PRM_ALPHA,
    PRM_CORRECT,
    PRM_DT,
    PRM_GX,
    PRM_GY,
    PRM_INC,
    PRM_WIDTH,
    TETHER_WIDTH,
    PairBuffers,
    WallBuffers,
)
from .contact_law import LinearSpring, LocalDamping
from .record import ContactSnapshot, Record
from .resolve import resolve_pairs_into, resolve_walls_into
from .state import ParticleState
from .walls import (
    W_ACTIVE,
    W_CX,
    W_CY,
    W_OM,
    W_VX,
    W_VY,
    WALL_WIDTH,
    Wall,
    move_walls,
    wall_endpoints,
    wall_row,
)

#: default fraction of the critical time step a dt may reach
DT_SAFETY = 0.5
#: default Verlet skin as a fraction of the mean bounding radius
SKIN_FRACTION = 0.3
#: active pairs from which the pair loop runs on all threads (auto mode). On the shared
#: 2-core development machine (load ~5) the threaded loop was 4x slower than the serial one
#: at 37,000 pairs (2.2 ms vs 0.51 ms), so auto mode stays serial there; parallel=True forces it.
PARALLEL_MIN_PAIRS = 1_000_000
DEFAULT_CHECKPOINT = "mldem-interrupted.ckpt.npz"


def _vec2(name: str, value) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (2,):
        raise InputError(f"{name} must be a pair (x, y), got {value!r}")
    require_finite(name, v)
    return v


def _per_particle(name: str, value, n: int, width: int | None = None) -> np.ndarray:
    """Broadcast a scalar / (n,) / (n, width) input to n rows, as a contiguous float array."""
    shape = (n,) if width is None else (n, width)
    a = np.asarray(value, dtype=float)
    try:
        a = np.broadcast_to(a, shape)
    except ValueError:
        raise InputError(f"{name} must broadcast to shape {shape}, got shape {a.shape}") from None
    require_finite(name, a)
    return np.ascontiguousarray(a, dtype=float)


class Simulation:
    """A 2D DEM simulation on a contact resolver (GeometricResolver or NetworkResolver).

    resolver: object with ``for_pair(shape1, shape2)`` returning something with
    ``particle_particle`` and ``particle_wall`` (ContactBatch outputs); dt (s);
    gravity (m/s^2); contact: LinearSpring; damping: LocalDamping or None;
    skin: Verlet skin (m), default 0.3 x mean bounding radius; parallel: True
    runs the pair contact law and (ellipses on the GeometricResolver) the narrow
    phase on all threads at any size, None each when there are many pairs, False
    the law serially (the narrow phase keeps the resolver kernels' rule); see
    docs/engine.md, Speed;
    dt_safety: the largest allowed dt / critical time step.
    """

    def __init__(
        self,
        resolver,
        dt: float,
        gravity=(0.0, -9.81),
        contact: LinearSpring | None = None,
        damping: LocalDamping | None = None,
        skin: float | None = None,
        parallel: bool | None = None,
        dt_safety: float = DT_SAFETY,
    ):
        if not hasattr(resolver, "for_pair"):
            raise InputError(f"resolver must provide for_pair(shape1, shape2), got {resolver!r}")
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise InputError(f"dt must be a positive number of seconds, got {dt!r}")
        contact = LinearSpring(kn=1e7, kt=1e7) if contact is None else contact
        if not isinstance(contact, LinearSpring):
            raise InputError(f"contact must be a LinearSpring, got {contact!r}")
        if damping is not None and not isinstance(damping, LocalDamping):
            raise InputError(f"damping must be a LocalDamping or None, got {damping!r}")
        if skin is not None and not (math.isfinite(float(skin)) and float(skin) >= 0.0):
            raise InputError(f"skin must be a length >= 0 m, got {skin!r}")
        if not (0.0 < float(dt_safety) <= 2.0):
            raise InputError(f"dt_safety must be in (0, 2], got {dt_safety!r}")
        self.resolver = resolver
        self.dt = dt
        self.gravity = _vec2("gravity", gravity)
        self.contact = contact
        self.damping = damping
        self.skin = None if skin is None else float(skin)
        self.parallel = parallel
        self.dt_safety = float(dt_safety)
        self.shapes: list[Shape] = []
        self.state = ParticleState.empty()
        self.walls: list[Wall] = []
        self._walls = np.zeros((0, WALL_WIDTH))
        self._wall_hist = np.zeros((0, 0))
        self._tethers = np.zeros((0, TETHER_WIDTH))
        self._callbacks: list[list] = []
        self.step_count = 0
        self._acc = np.zeros(ACC_WIDTH)
        self._law = contact.as_array()
        self._prm = np.zeros(PRM_WIDTH)
        self._prm[PRM_DT] = dt
        self._prm[PRM_GX], self._prm[PRM_GY] = self.gravity
        self._prm[PRM_ALPHA] = 0.0 if damping is None else damping.alpha
        self._pairs = np.zeros((0, 2), dtype=np.int64)
        self._pair_hist = np.zeros(0)
        self._group_off = np.zeros(1, dtype=np.int64)
        self._skin_used = 0.0
        self._ready = False
        self._interrupted = False
        self._walls_move = False
        self._n_act = 0
        self._n_w = 0
        self.rebuilds = 0

    # ------------------------------------------------------------------ setup
    @property
    def time(self) -> float:
        """Simulated time (s) = step_count * dt."""
        return self.step_count * self.dt

    def _shape_id(self, shape: Shape) -> int:
        if not isinstance(shape, Shape):
            raise InputError(f"shape must be an mldem Shape, got {shape!r}")
        for k, s in enumerate(self.shapes):
            if s == shape:
                return k
        self.shapes.append(shape)
        return len(self.shapes) - 1

    def add_particles(
        self,
        shape: Shape,
        sizes,
        positions,
        angles=0.0,
        density=2700.0,
        velocities=None,
        omegas=None,
    ) -> np.ndarray:
        """Add n particles of one shape; returns their indices (n,).

        sizes: equivalent diameters (m), scalar or (n,); positions (n, 2) m;
        angles (rad), density (kg/m^3), scalar or (n,); velocities (n, 2) m/s
        and omegas (n,) rad/s default to rest.
        """
        pos = np.asarray(positions, dtype=float)
        if pos.ndim == 1 and pos.shape == (2,):
            pos = pos[None, :]
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise InputError(f"positions must have shape (n, 2), got {pos.shape}")
        n = len(pos)
        sid = self._shape_id(shape)
        size = _per_particle("sizes", sizes, n)
        rho = _per_particle("density", density, n)
        if np.any(size <= 0.0):
            raise InputError(f"sizes must be > 0 m, got min {size.min()!r}")
        if np.any(rho <= 0.0):
            raise InputError(f"density must be > 0 kg/m^3, got min {rho.min()!r}")
        vel = (
            np.zeros((n, 2))
            if velocities is None
            else _per_particle("velocities", velocities, n, 2)
        )
        om = np.zeros(n) if omegas is None else _per_particle("omegas", omegas, n)
        pos = _per_particle("positions", pos, n, 2)
        mass = rho * shape.area * size**2
        new = ParticleState(
            pos,
            _per_particle("angles", angles, n),
            vel,
            om,
            size,
            np.full(n, sid, dtype=np.int64),
            rho,
            mass,
            rho * shape.inertia * size**4,
            shape.bounding_radius * size,
            np.zeros((n, 2)),
            np.zeros(n),
            pos.copy(),
            np.zeros((n, 6)),
        )
        first = self.state.n
        self.state = self.state.appended(new)
        hist = np.zeros((self.state.n, len(self.walls)))
        hist[:first] = self._wall_hist
        self._wall_hist = hist
        self._ready = False
        return np.arange(first, first + n)

    def add_wall(self, wall: Wall) -> int:
        """Add a wall (static until set_wall_motion); returns its index."""
        if not isinstance(wall, Wall):
            raise InputError(f"add_wall needs a Wall (Wall.segment or Wall.line), got {wall!r}")
        self.walls.append(wall)
        self._walls = np.vstack([self._walls, wall_row(wall)[None, :]])
        self._wall_hist = np.hstack([self._wall_hist, np.zeros((self.state.n, 1))])
        self._ready = False
        return len(self.walls) - 1

    def _wall_index(self, w: int) -> int:
        if not (isinstance(w, (int, np.integer)) and 0 <= w < len(self.walls)):
            raise InputError(f"wall index must be in [0, {len(self.walls) - 1}], got {w!r}")
        return int(w)

    def set_wall_motion(self, w: int, velocity=(0.0, 0.0), omega: float = 0.0, center=None) -> None:
        """Prescribe wall w's translation velocity (m/s) and angular velocity (rad/s,
        anticlockwise) about ``center`` (m; default: its current rotation centre, the
        segment midpoint or line foot point carried along). Zero velocity stops it."""
        w = self._wall_index(w)
        row = self._walls[w]
        row[[W_VX, W_VY]] = _vec2("wall velocity", velocity)
        om = float(omega)
        require_finite("wall omega", om)
        row[W_OM] = om
        if center is not None:
            row[[W_CX, W_CY]] = _vec2("wall center", center)
        self._walls_move = bool(np.any(self._walls[:, [W_VX, W_VY, W_OM]] != 0.0))

    def remove_wall(self, w: int) -> None:
        """Remove wall w: it keeps its index, stops acting, and records NaN end points."""
        w = self._wall_index(w)
        self._walls[w, W_ACTIVE] = 0.0
        self._walls[w, [W_VX, W_VY, W_OM]] = 0.0
        self._wall_hist[:, w] = 0.0
        self._walls_move = bool(np.any(self._walls[:, [W_VX, W_VY, W_OM]] != 0.0))

    def add_tether(
        self, particle: int, anchor=(0.0, 0.0), length: float = 1.0, stiffness=1e8
    ) -> int:
        """Linear spring (N/m) from a fixed anchor (m) to the particle's centroid, acting
        only in tension beyond ``length`` (m): the pendulum rope. Returns its index."""
        if not (isinstance(particle, (int, np.integer)) and 0 <= particle < self.state.n):
            raise InputError(
                f"tether particle must be in [0, {self.state.n - 1}], got {particle!r}"
            )
        a = _vec2("tether anchor", anchor)
        if not (math.isfinite(length) and length >= 0.0):
            raise InputError(f"tether length must be >= 0 m, got {length!r}")
        if not (math.isfinite(stiffness) and stiffness > 0.0):
            raise InputError(f"tether stiffness must be > 0 N/m, got {stiffness!r}")
        row = np.array([[float(particle), a[0], a[1], float(length), float(stiffness)]])
        self._tethers = np.vstack([self._tethers, row])
        self._ready = False
        return len(self._tethers) - 1

    def add_callback(
        self, fn: Callable[[Simulation], None], every_steps: int | None = None, every_time=None
    ) -> None:
        """Call ``fn(sim)`` after every ``every_steps`` steps or every ``every_time`` s
        (rounded to whole steps, counted from t = 0)."""
        if not callable(fn):
            raise InputError(f"callback must be callable, got {fn!r}")
        if (every_steps is None) == (every_time is None):
            raise InputError("add_callback needs exactly one of every_steps or every_time")
        k = int(every_steps) if every_steps is not None else round(float(every_time) / self.dt)
        if k < 1:
            raise InputError(f"callback period must be >= 1 step (dt = {self.dt:g} s), got {k}")
        self._callbacks.append([fn, k])

    # ----------------------------------------------------------- time step
    def critical_time_step(self) -> tuple[float, str]:
        """Smallest of sqrt(m / k) and sqrt(I / (k r^2)) over the particles, with k the
        largest contact stiffness plus the particle's tether stiffnesses; (dt_crit s, why)."""
        st = self.state
        if st.n == 0:
            return math.inf, "no particles"
        k = np.full(st.n, max(self.contact.kn, self.contact.kt))
        np.add.at(k, self._tethers[:, 0].astype(np.int64), self._tethers[:, 4])
        trans = np.sqrt(st.mass / k)
        kr = max(self.contact.kn, self.contact.kt) * st.radius**2
        rot = np.sqrt(st.inertia / kr)
        it, ir = int(np.argmin(trans)), int(np.argmin(rot))
        if trans[it] <= rot[ir]:
            return float(trans[it]), f"sqrt(m/k) of particle {it}"
        return float(rot[ir]), f"sqrt(I/(k r^2)) of particle {ir}"

    def _check_dt(self) -> None:
        dtc, why = self.critical_time_step()
        if self.dt > self.dt_safety * dtc:
            raise InputError(
                f"dt = {self.dt:.4g} s is above the safe limit {self.dt_safety:g} x critical "
                f"time step {dtc:.4g} s = {self.dt_safety * dtc:.4g} s ({why}); "
                f"use dt <= {self.dt_safety * dtc:.4g} s or softer springs"
            )

    # --------------------------------------------------------- broad phase
    def _rebuild(self) -> None:
        """New Verlet list; carries the tangential history of surviving pairs over."""
        st = self.state
        n = st.n
        skin = self.skin if self.skin is not None else SKIN_FRACTION * float(np.mean(st.radius))
        pairs = candidate_pairs(st.pos, st.radius, skin)
        n_shapes = max(len(self.shapes), 1)
        group = st.shape_id[pairs[:, 0]] * n_shapes + st.shape_id[pairs[:, 1]]
        key = pairs[:, 0] * n + pairs[:, 1]
        order = np.lexsort((key, group))
        pairs, group, key = pairs[order], group[order], key[order]
        hist = np.zeros(len(pairs))
        if len(self._pairs):
            old_key = self._pairs[:, 0] * n + self._pairs[:, 1]
            o = np.argsort(old_key)
            old_sorted = old_key[o]
            at = np.minimum(np.searchsorted(old_sorted, key), len(old_sorted) - 1)
            found = old_sorted[at] == key
            hist[found] = self._pair_hist[o[at[found]]]
        self._group_off = np.searchsorted(group, np.arange(n_shapes * n_shapes + 1)).astype(
            np.int64
        )
        self._pairs = pairs
        self._pair_hist = hist
        self._pb = PairBuffers.allocate(pairs, hist, self._group_off)
        self._pair_hist = self._pb.hist
        self._pairs = self._pb.pairs
        self._group_resolvers = [
            self.resolver.for_pair(self.shapes[g // n_shapes], self.shapes[g % n_shapes])
            for g in range(n_shapes * n_shapes)
        ]
        st.ref_pos[:] = st.pos
        self._skin_used = skin
        self.rebuilds += 1

    def _prepare_walls(self) -> None:
        self._wb = WallBuffers.allocate(self._walls, self._wall_hist, len(self.shapes))
        self._wall_resolvers = [self.resolver.for_pair(s, s) for s in self.shapes]
        self._walls_move = bool(np.any(self._walls[:, [W_VX, W_VY, W_OM]] != 0.0))
        # ellipses on the exact resolver: one fused narrow-phase kernel (same results)
        fused = type(self.resolver) is GeometricResolver and all(
            isinstance(s, Ellipse) for s in self.shapes
        )
        self._ellipse_semi = (
            np.array([[s.a, s.b] for s in self.shapes], dtype=float) if fused else None
        )
        self._trig = np.empty((self.state.n, 2))

    # -------------------------------------------------------- narrow phase
    def _narrow_phase(self) -> None:
        st, pb, wb = self.state, self._pb, self._wb
        if self._ellipse_semi is not None:
            # threads on the same rule as the resolver's kernels (geometry/_threads.py), or
            # always when parallel=True
            if (self.parallel and numba.get_num_threads() > 1) or use_threads(len(pb.pairs)):
                self._n_act, self._n_w = _kernels.narrow_ellipses_parallel(
                    st, pb, wb, self._ellipse_semi, self._trig, numba.get_num_threads()
                )
            else:
                self._n_act, self._n_w = _kernels.narrow_ellipses(
                    st, pb, wb, self._ellipse_semi, self._trig
                )
            return
        self._n_act = n_act = _kernels.gather_pairs(st, pb)
        if n_act:
            off = 0
            for g, cnt in enumerate(pb.group_cnt):
                if cnt:
                    s = slice(off, off + cnt)
                    res = self._group_resolvers[g]
                    resolve_pairs_into(
                        res, pb.size1[s], pb.pose1[s], pb.size2[s], pb.pose2[s], pb.geo[s]
                    )
                    off += cnt
        self._n_w = n_w = (
            _kernels.gather_walls(st, st.shape_id, len(self.shapes), wb) if len(self.walls) else 0
        )
        if n_w:
            off = 0
            for sid, cnt in enumerate(wb.group_cnt):
                if cnt:
                    s = slice(off, off + cnt)
                    resolve_walls_into(
                        self._wall_resolvers[sid], wb.size[s], wb.pose[s], wb.line[s], wb.geo[s]
                    )
                    off += cnt

    def _parallel_law(self, n_act: int) -> bool:
        par = self.parallel
        if par is None:
            return n_act >= PARALLEL_MIN_PAIRS and numba.get_num_threads() > 1
        return bool(par)

    def _narrow_and_forces(self) -> None:
        """Narrow phase and forces of a step; one kernel call for serial ellipse runs."""
        pb = self._pb
        if (
            self._ellipse_semi is not None
            and not use_threads(len(pb.pairs))
            and not self._parallel_law(len(pb.pairs))
        ):
            prm = self._prm
            prm[PRM_INC] = 1.0
            prm[PRM_CORRECT] = 1.0
            self._n_act, self._n_w = _kernels.narrow_forces_ellipses(
                self.state, pb, self._wb, self._ellipse_semi, self._trig, self._law,
                self._tethers, prm, self._acc,
            )  # fmt: skip
            return
        self._narrow_phase()
        self._forces(increment=True, correct=True)

    def _forces(self, increment: bool, correct: bool) -> None:
        prm = self._prm
        prm[PRM_INC] = 1.0 if increment else 0.0
        prm[PRM_CORRECT] = 1.0 if correct else 0.0
        par = self._parallel_law(self._n_act)
        st, law, pb, wb = self.state, self._law, self._pb, self._wb
        if not par:
            _kernels.forces_serial(
                st, law, pb, self._n_act, wb, self._n_w, self._tethers, prm, self._acc
            )
            return
        e_n, e_t = _kernels.pair_law_parallel(
            st, law, pb, self._n_act, self.dt, prm[PRM_INC], 8 * numba.get_num_threads()
        )
        _kernels.assemble(
            st, law, pb, self._n_act, wb, self._n_w, self._tethers, prm, self._acc, e_n, e_t
        )

    def _ensure_ready(self) -> None:
        """Lists, buffers and the forces at the current positions (no time advance)."""
        if self.state.n == 0:
            raise InputError("the simulation has no particles; call add_particles first")
        self._check_dt()
        self._rebuild()
        self._prepare_walls()
        self._narrow_phase()
        self._forces(increment=False, correct=False)
        self._ready = True

    def step(self) -> None:
        """Advance one time step dt."""
        if not self._ready:
            self._ensure_ready()
        disp = _kernels.predict(self.state, self.dt, self._acc)
        if self._walls_move:
            move_walls(self._walls, self.dt)
        if 2.0 * disp > self._skin_used:
            self._rebuild()
        self._narrow_and_forces()
        self.step_count += 1

    # ---------------------------------------------------------------- run
    def run(
        self,
        duration: float,
        record_every: float | None = None,
        progress: bool = False,
        checkpoint_path: str | Path | None = None,
    ) -> Record:
        """Advance ``duration`` s (rounded to whole steps) and return the frames.

        Frames: the state at the start, then every ``record_every`` s of simulated
        time counted from t = 0 (rounded to whole steps; default: only the start and
        the end), and the end. Ctrl-C finishes the current step, writes a checkpoint
        to ``checkpoint_path`` (default ./mldem-interrupted.ckpt.npz) and re-raises
        KeyboardInterrupt.
        """
        duration = float(duration)
        if not (math.isfinite(duration) and duration >= 0.0):
            raise InputError(f"duration must be >= 0 s, got {duration!r}")
        n_steps = round(duration / self.dt)
        if record_every is None:
            every = max(n_steps, 1)
        else:
            every = round(float(record_every) / self.dt)
            if every < 1:
                raise InputError(
                    f"record_every must be >= dt = {self.dt:g} s, got {record_every!r}"
                )
        from ..progress import RunProgress

        if not self._ready:
            self._ensure_ready()
        frames = [self._frame()]
        self._interrupted = False
        restore = self._install_sigint()
        t0 = self.time
        try:
            with RunProgress(t0, t0 + n_steps * self.dt, enabled=progress) as bar:
                for s in range(n_steps):
                    self.step()
                    k = self.step_count
                    for cb in self._callbacks:
                        if k % cb[1] == 0:
                            cb[0](self)
                    if k % every == 0 or s == n_steps - 1:
                        frames.append(self._frame())
                    if self._interrupted:
                        raise KeyboardInterrupt
                    if (s & 63) == 0:
                        bar.update(self.time, s + 1)
                bar.update(self.time, n_steps, force=True)
        except KeyboardInterrupt:
            path = Path(checkpoint_path or DEFAULT_CHECKPOINT)
            self.save_checkpoint(path)
            import sys

            print(
                f"\ninterrupted at t = {self.time:.6g} s; checkpoint written to {path}",
                file=sys.stderr,
            )
            raise
        finally:
            restore()
        return self._assemble_record(frames)

    def _install_sigint(self) -> Callable[[], None]:
        if threading.current_thread() is not threading.main_thread():
            return lambda: None

        def handler(signum, frame):
            self._interrupted = True

        previous = signal.signal(signal.SIGINT, handler)
        return lambda: signal.signal(signal.SIGINT, previous)

    # ------------------------------------------------------------ records
    def energies(self) -> dict[str, float]:
        """Energies now (J per m of thickness); dissipation and wall work cumulative since t = 0."""
        st = self.state
        return {
            "kinetic": 0.5 * float(np.sum(st.mass * np.sum(st.vel**2, axis=1))),
            "rotational": 0.5 * float(np.sum(st.inertia * st.omega**2)),
            "gravitational": -float(np.sum(st.mass * (st.pos @ self.gravity))),
            "strain": float(self._acc[ACC_STRAIN]),
            "friction_dissipated": float(self._acc[ACC_FRICTION]),
            "damping_dissipated": float(self._acc[ACC_DAMPING]),
            "wall_work": float(self._acc[ACC_WALL_WORK]),
        }

    def contacts(self) -> ContactSnapshot:
        """Touching contacts now (see ContactSnapshot)."""
        pb, wb = self._pb, self._wb
        na, nw = self._n_act, self._n_w
        tp = pb.out[:na, LAW_OUT_TOUCH] > 0.5
        tw = wb.out[:nw, LAW_OUT_TOUCH] > 0.5
        pp = pb.pairs[pb.act[:na][tp]]
        pw = wb.idx[:nw][tw].copy()
        pw[:, 1] = -1 - pw[:, 1]
        return ContactSnapshot(
            np.concatenate([pp, pw]),
            np.concatenate([pb.geo[:na][tp, 2:4], wb.geo[:nw][tw, 2:4]]),
            np.concatenate([pb.geo[:na][tp, 4:6], wb.geo[:nw][tw, 4:6]]),
            np.concatenate([pb.out[:na][tp, LAW_OUT_FN], wb.out[:nw][tw, LAW_OUT_FN]]),
            np.concatenate([pb.out[:na][tp, LAW_OUT_FS], wb.out[:nw][tw, LAW_OUT_FS]]),
        )

    def _frame(self) -> tuple:
        st = self.state
        return (
            self.time,
            st.pos.copy(),
            st.angle.copy(),
            st.vel.copy(),
            st.omega.copy(),
            self.energies(),
            self.contacts(),
            wall_endpoints(self._walls),
            self._wb.force.copy(),
        )

    def _assemble_record(self, frames: list[tuple]) -> Record:
        st = self.state
        n = st.n
        keys = frames[0][5].keys()

        # particles added by a callback during the run: earlier frames padded with NaN
        def pad(a, shape):
            if a.shape[0] == shape[0]:
                return a
            out = np.full(shape, np.nan)
            out[: a.shape[0]] = a
            return out

        return Record(
            time=np.array([f[0] for f in frames]),
            position=np.stack([pad(f[1], (n, 2)) for f in frames]),
            angle=np.stack([pad(f[2], (n,)) for f in frames]),
            velocity=np.stack([pad(f[3], (n, 2)) for f in frames]),
            omega=np.stack([pad(f[4], (n,)) for f in frames]),
            size=st.size.copy(),
            shape_id=st.shape_id.copy(),
            shapes=list(self.shapes),
            density=st.density.copy(),
            energy={k: np.array([f[5][k] for f in frames]) for k in keys},
            contacts=[f[6] for f in frames],
            walls=[f[7] for f in frames],
            wall_force=np.stack([pad(f[8], (len(self.walls), 2)) for f in frames]),
            config=self.config(),
        )

    def config(self) -> dict:
        """JSON-serializable description of the whole run configuration."""
        st = self.state
        walls = []
        for w, wall in enumerate(self.walls):
            row = self._walls[w]
            walls.append(
                {
                    **wall.config(),
                    "velocity": [float(row[W_VX]), float(row[W_VY])],
                    "omega": float(row[W_OM]),
                    "center": [float(row[W_CX]), float(row[W_CY])],
                    "active": bool(row[W_ACTIVE] > 0.5),
                }
            )
        from .._version import __version__

        return {
            "mldem_version": __version__,
            "resolver": repr(self.resolver),
            "dt": self.dt,
            "dt_safety": self.dt_safety,
            "gravity": [float(g) for g in self.gravity],
            "contact": self.contact.config(),
            "damping": None if self.damping is None else self.damping.config(),
            "skin": self.skin,
            "parallel": self.parallel,
            "shapes": [s.descriptor() for s in self.shapes],
            "n_particles": int(st.n),
            "particles_per_shape": [int(np.sum(st.shape_id == k)) for k in range(len(self.shapes))],
            "walls": walls,
            "tethers": [
                {
                    "particle": int(t[0]),
                    "anchor": [float(t[1]), float(t[2])],
                    "length": float(t[3]),
                    "stiffness": float(t[4]),
                }
                for t in self._tethers
            ],
            "time": self.time,
            "step": int(self.step_count),
            "units": "SI; 2D, per metre of thickness",
            "time_integration": "velocity Verlet (central difference, half-step velocities)",
        }

    # -------------------------------------------------------- checkpoints
    def save_checkpoint(self, path: str | Path) -> None:
        """Write the complete dynamic state to ``path`` (.npz); callbacks are not saved."""
        from .checkpoint import save

        save(self, Path(path))

    @classmethod
    def load_checkpoint(cls, path: str | Path, resolver) -> Simulation:
        """Rebuild a simulation from ``save_checkpoint`` output; continues bit-for-bit.
        Callbacks must be added again."""
        from .checkpoint import load

        return load(cls, Path(path), resolver)
