"""The DEM calculation cycle (paper Section 2): detection and resolution through a
resolver, contact law, Newton-Euler motion, position update.

One step is seven named phases, in this order (docs/engine.md, "The step"):

1. ``kick``: v(n) -> v(n+1/2) with F(n);
2. ``drift``: x(n) -> x(n+1) with v(n+1/2);
3. ``walls``: prescribed wall motion;
4. ``broad``: a new Verlet list if some particle moved more than skin / 2;
5. ``narrow``: gather the candidates whose bounding circles overlap and resolve
   them, one resolver call per (shape_i, shape_j) group and one per particle
   shape for walls;
6. ``forces``: contact law, tethers, gravity, local damping: F(n+1);
7. ``kick2``: v(n+1/2) -> v(n+1) with F(n+1), and the step's energy booking.

:meth:`Simulation.phases` lists them as callables and :meth:`Simulation.step`
runs them. When every particle is an ellipse and the resolver allows its
closed-form kernels (``Resolver.exact_ellipse_kernel``), the narrow phase runs
in one fused kernel, and a serial step runs narrow, forces and kick2 in one
kernel call: the same numbers bit for bit.

The resolver is used only through :class:`mldem.geometry.protocol.Resolver`.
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
from ..geometry.protocol import AreaPairResolver, CachedPairResolver, check_resolver
from ..shapes import Ellipse, Shape, shape_from_descriptor
from . import _kernels, checkpoint, guards
from .broadphase import candidate_pairs
from .buffers import (
    ACC_DAMPING,
    ACC_FRICTION,
    ACC_STRAIN,
    ACC_WALL_WORK,
    PRM_ALPHA,
    PRM_GX,
    PRM_GY,
    PRM_INC,
    PRM_WIDTH,
    PairBuffers,
    WallBuffers,
)
from .contact_law import (
    AreaSpring,
    ContactLaw,
    LinearSpring,
    LocalDamping,
    contact_law_from_config,
    critical_time_step,
)
from .inputs import per_particle, vec2
from .record import ContactSnapshot, Frame, Record
from .state import DynamicState, ParticleState
from .walls import (
    W_ACTIVE,
    W_CX,
    W_CY,
    W_OM,
    W_VX,
    W_VY,
    Wall,
    move_walls,
    wall_config,
    wall_endpoints,
    wall_row,
)

#: default fraction of the critical time step a dt may reach
DT_SAFETY = 0.5
#: default Verlet skin as a fraction of the mean bounding radius
SKIN_FRACTION = 0.3
#: active pairs from which the pair contact law runs on all threads (auto mode). On the
#: shared 2-core development machine (load ~5) the threaded loop was 4x slower than the
#: serial one at 37,000 pairs (2.2 ms vs 0.51 ms), so auto mode stays serial there;
#: parallel=True forces it. (The resolvers' kernels have their own threshold,
#: geometry.kernels.use_threads.)
PARALLEL_LAW_MIN_PAIRS = 1_000_000
DEFAULT_CHECKPOINT = "mldem-interrupted.ckpt.npz"
#: the phases of a step, in order (see the module docstring)
PHASES = ("kick", "drift", "walls", "broad", "narrow", "forces", "kick2")


class Simulation:
    """A 2D DEM simulation on a contact resolver (GeometricResolver or NetworkResolver).

    resolver: a :class:`mldem.geometry.protocol.Resolver`; dt (s); gravity (m/s^2);
    contact: LinearSpring; damping: LocalDamping or None; skin: Verlet skin (m),
    default 0.3 x mean bounding radius; parallel: True runs the pair contact law
    and (ellipses on exact geometry) the narrow phase on all threads at any size,
    None each when there are many pairs, False the law serially (the narrow phase
    keeps the resolver kernels' rule); see docs/engine.md, Speed; dt_safety: the
    largest allowed dt / critical time step.

    The dynamic state (particles, walls, tethers, Verlet list, contact history,
    energy accumulators, counters) is one :class:`DynamicState`, ``self.dynamic``;
    ``self.state`` is its ParticleState.
    """

    def __init__(
        self,
        resolver,
        dt: float,
        gravity=(0.0, -9.81),
        contact: ContactLaw | None = None,
        damping: LocalDamping | None = None,
        skin: float | None = None,
        parallel: bool | None = None,
        dt_safety: float = DT_SAFETY,
    ):
        resolver = check_resolver(resolver)
        contact = LinearSpring(kn=1e7, kt=1e7) if contact is None else contact
        if not isinstance(contact, (LinearSpring, AreaSpring)):
            raise InputError(f"contact must be a LinearSpring or an AreaSpring, got {contact!r}")
        if isinstance(contact, AreaSpring) and not isinstance(resolver, AreaPairResolver):
            raise InputError(
                f"contact: AreaSpring needs overlap areas, which {type(resolver).__name__} does "
                'not provide (exact geometry does: resolver type = "geo")'
            )
        if damping is not None and not isinstance(damping, LocalDamping):
            raise InputError(f"damping must be a LocalDamping or None, got {damping!r}")
        if skin is not None and not (math.isfinite(float(skin)) and float(skin) >= 0.0):
            raise InputError(f"skin must be a length >= 0 m, got {skin!r}")
        if not (0.0 < float(dt_safety) <= 2.0):
            raise InputError(f"dt_safety must be in (0, 2], got {dt_safety!r}")
        self.resolver = resolver
        self.gravity = vec2("gravity", gravity)
        self.contact = contact
        self.damping = damping
        self.skin = None if skin is None else float(skin)
        self.parallel = parallel
        self.dt_safety = float(dt_safety)
        self.shapes: list[Shape] = []
        self.walls: list[Wall] = []
        self.dynamic = DynamicState()
        self._callbacks: list[list] = []
        self._law = contact.as_array()
        self._prm = np.zeros(PRM_WIDTH)
        self.dt = dt  # the property: validated, and copied into self._prm[PRM_DT]
        self._prm[PRM_GX], self._prm[PRM_GY] = self.gravity
        self._prm[PRM_ALPHA] = 0.0 if damping is None else damping.alpha
        self._ready = False
        self._interrupted = False
        self._walls_move = False

    # ------------------------------------------------------------------ state
    @property
    def state(self) -> ParticleState:
        """The particles (struct of arrays; see ParticleState)."""
        return self.dynamic.particles

    @property
    def step_count(self) -> int:
        """Steps taken since t = 0."""
        return self.dynamic.step_count

    @property
    def rebuilds(self) -> int:
        """Verlet-list builds so far."""
        return self.dynamic.rebuilds

    dt = property(lambda self: self._dt, guards.set_dt, doc="Time step (s); guards.set_dt.")

    @property
    def time(self) -> float:
        """Simulated time (s) = step_count * dt."""
        return self.step_count * self.dt

    # ------------------------------------------------------------------ setup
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
        size = per_particle("sizes", sizes, n)
        rho = per_particle("density", density, n)
        if np.any(size <= 0.0):
            raise InputError(f"sizes must be > 0 m, got min {size.min()!r}")
        if np.any(rho <= 0.0):
            raise InputError(f"density must be > 0 kg/m^3, got min {rho.min()!r}")
        vel = (
            np.zeros((n, 2)) if velocities is None else per_particle("velocities", velocities, n, 2)
        )
        om = np.zeros(n) if omegas is None else per_particle("omegas", omegas, n)
        pos = per_particle("positions", pos, n, 2)
        angle = per_particle("angles", angles, n)
        new = ParticleState.of_shape(shape, sid, size, pos, angle, vel, om, rho)
        dyn = self.dynamic
        first = dyn.particles.n
        dyn.particles = dyn.particles.appended(new)
        hist = np.zeros((dyn.particles.n, len(self.walls)))
        hist[:first] = dyn.wall_hist
        dyn.wall_hist = hist
        self._ready = False
        return np.arange(first, first + n)

    def add_wall(self, wall: Wall) -> int:
        """Add a wall (static until set_wall_motion); returns its index."""
        if not isinstance(wall, Wall):
            raise InputError(f"add_wall needs a Wall (Wall.segment or Wall.line), got {wall!r}")
        dyn = self.dynamic
        self.walls.append(wall)
        dyn.walls = np.vstack([dyn.walls, wall_row(wall)[None, :]])
        dyn.wall_hist = np.hstack([dyn.wall_hist, np.zeros((dyn.particles.n, 1))])
        self._ready = False
        return len(self.walls) - 1

    def _wall_index(self, w: int) -> int:
        if not (isinstance(w, (int, np.integer)) and 0 <= w < len(self.walls)):
            raise InputError(f"wall index must be in [0, {len(self.walls) - 1}], got {w!r}")
        return int(w)

    def _update_walls_move(self) -> None:
        self._walls_move = bool(np.any(self.dynamic.walls[:, [W_VX, W_VY, W_OM]] != 0.0))

    def set_wall_motion(self, w: int, velocity=(0.0, 0.0), omega: float = 0.0, center=None) -> None:
        """Prescribe wall w's translation velocity (m/s) and angular velocity (rad/s,
        anticlockwise) about ``center`` (m; default: its current rotation centre, the
        segment midpoint or line foot point carried along). Zero velocity stops it."""
        w = self._wall_index(w)
        row = self.dynamic.walls[w]
        row[[W_VX, W_VY]] = vec2("wall velocity", velocity)
        om = float(omega)
        require_finite("wall omega", om)
        row[W_OM] = om
        if center is not None:
            row[[W_CX, W_CY]] = vec2("wall center", center)
        self._update_walls_move()

    def remove_wall(self, w: int) -> None:
        """Remove wall w: it keeps its index, stops acting, and records NaN end points."""
        w = self._wall_index(w)
        dyn = self.dynamic
        dyn.walls[w, W_ACTIVE] = 0.0
        dyn.walls[w, [W_VX, W_VY, W_OM]] = 0.0
        dyn.wall_hist[:, w] = 0.0
        self._update_walls_move()

    def add_tether(
        self, particle: int, anchor=(0.0, 0.0), length: float = 1.0, stiffness=1e8
    ) -> int:
        """Linear spring (N/m) from a fixed anchor (m) to the particle's centroid, acting
        only in tension beyond ``length`` (m): the pendulum rope. Returns its index."""
        if not (isinstance(particle, (int, np.integer)) and 0 <= particle < self.state.n):
            raise InputError(
                f"tether particle must be in [0, {self.state.n - 1}], got {particle!r}"
            )
        a = vec2("tether anchor", anchor)
        if not (math.isfinite(length) and length >= 0.0):
            raise InputError(f"tether length must be >= 0 m, got {length!r}")
        if not (math.isfinite(stiffness) and stiffness > 0.0):
            raise InputError(f"tether stiffness must be > 0 N/m, got {stiffness!r}")
        row = np.array([[float(particle), a[0], a[1], float(length), float(stiffness)]])
        self.dynamic.tethers = np.vstack([self.dynamic.tethers, row])
        self._ready = False
        return len(self.dynamic.tethers) - 1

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
        """(dt_crit s, why): see contact_law.critical_time_step."""
        st = self.state
        return critical_time_step(
            st.mass, st.inertia, st.radius, self.contact, self.dynamic.tethers
        )

    def check_time_step(self) -> None:
        """InputError unless dt <= dt_safety x the critical time step (run does this)."""
        dtc, why = self.critical_time_step()
        if self.dt > self.dt_safety * dtc:
            raise InputError(
                f"dt = {self.dt:.4g} s is above the safe limit {self.dt_safety:g} x critical "
                f"time step {dtc:.4g} s = {self.dt_safety * dtc:.4g} s ({why}); "
                f"use dt <= {self.dt_safety * dtc:.4g} s or softer springs"
            )

    # ------------------------------------------------ preparing the buffers
    def _rebuild(self) -> None:
        """New Verlet list; carries the tangential history of surviving pairs over."""
        dyn = self.dynamic
        st = dyn.particles
        n = st.n
        skin = self.skin if self.skin is not None else SKIN_FRACTION * float(np.mean(st.radius))
        pairs = candidate_pairs(st.pos, st.radius, skin)
        n_shapes = max(len(self.shapes), 1)
        group = st.shape_id[pairs[:, 0]] * n_shapes + st.shape_id[pairs[:, 1]]
        key = pairs[:, 0] * n + pairs[:, 1]
        order = np.lexsort((key, group))
        pairs, group, key = pairs[order], group[order], key[order]
        hist = np.zeros(len(pairs))
        old = dyn.pairs
        cache = np.zeros((len(pairs), 0 if old is None else old.cache.shape[1]))
        if old is not None and len(old.pairs):
            old_key = old.pairs[:, 0] * n + old.pairs[:, 1]
            o = np.argsort(old_key)
            old_sorted = old_key[o]
            at = np.minimum(np.searchsorted(old_sorted, key), len(old_sorted) - 1)
            found = old_sorted[at] == key
            hist[found] = old.hist[o[at[found]]]
            cache[found] = old.cache[o[at[found]]]
        group_off = np.searchsorted(group, np.arange(n_shapes * n_shapes + 1)).astype(np.int64)
        dyn.pairs = PairBuffers.allocate(pairs, hist, group_off, cache)
        st.ref_pos[:] = st.pos
        dyn.skin_used = skin
        dyn.rebuilds += 1

    def _configure(self) -> None:
        """Per-shape resolvers and the fused-ellipse choice (no dynamic state changes)."""
        n_shapes = max(len(self.shapes), 1)
        self._group_resolvers = [
            self.resolver.for_pair(self.shapes[g // n_shapes], self.shapes[g % n_shapes])
            for g in range(n_shapes * n_shapes)
        ]
        self._wall_resolvers = [self.resolver.for_pair(s, s) for s in self.shapes]
        self._update_walls_move()
        self._area_law = isinstance(self.contact, AreaSpring)
        # groups whose resolver keeps per-candidate state (depth features only)
        self._group_cached = [
            not self._area_law and isinstance(r, CachedPairResolver) and r.pair_cache_width > 0
            for r in self._group_resolvers
        ]
        width = max(
            (
                r.pair_cache_width
                for r, c in zip(self._group_resolvers, self._group_cached, strict=True)
                if c
            ),
            default=0,
        )
        pb = self.dynamic.pairs
        if pb is not None:  # empty rows: a new resolver may read its rows differently
            self.dynamic.pairs = pb._replace(cache=np.zeros((len(pb.pairs), width)))
        fused = (
            self.resolver.exact_ellipse_kernel
            and not self._area_law
            and all(isinstance(s, Ellipse) for s in self.shapes)
        )
        self._ellipse_semi = (
            np.array([[s.a, s.b] for s in self.shapes], dtype=float) if fused else None
        )
        self._trig = np.empty((self.state.n, 2))

    def _ensure_ready(self) -> None:
        """Lists, buffers and the forces at the current positions (no time advance)."""
        if self.state.n == 0:
            raise InputError("the simulation has no particles; call add_particles first")
        self.check_time_step()
        self._step_limit = guards.step_limit(self.state.radius)
        self._rebuild()
        dyn = self.dynamic
        dyn.walls_buf = WallBuffers.allocate(dyn.walls, dyn.wall_hist, len(self.shapes))
        self._configure()
        self._phase_narrow()
        self._forces(increment=False)
        _kernels.book_step_energies(dyn.acc, dyn.ledger, 0.0, 0.0)
        self._ready = True

    # ------------------------------------------------------------ the phases
    def _phase_kick(self) -> None:
        _kernels.first_half_kick(self.state, self.dt, self.dynamic.acc)

    def _phase_drift(self) -> None:
        self._max_displacement = guards.after_drift(self, *_kernels.drift(self.state, self.dt))

    def _phase_walls(self) -> None:
        if self._walls_move:
            guards.check_walls(self)
            move_walls(self.dynamic.walls, self.dt)

    def _phase_broad(self) -> None:
        if 2.0 * self._max_displacement > self.dynamic.skin_used:
            self._rebuild()

    def _phase_narrow(self) -> None:
        dyn = self.dynamic
        st, pb, wb = dyn.particles, dyn.pairs, dyn.walls_buf
        if self._ellipse_semi is not None:
            # threads on the same rule as the resolver's kernels, or always when parallel=True
            if (self.parallel and numba.get_num_threads() > 1) or use_threads(len(pb.pairs)):
                dyn.n_active, dyn.n_wall_rows = _kernels.narrow_ellipses_parallel(
                    st, pb, wb, self._ellipse_semi, self._trig, numba.get_num_threads()
                )
            else:
                dyn.n_active, dyn.n_wall_rows = _kernels.narrow_ellipses(
                    st, pb, wb, self._ellipse_semi, self._trig
                )
            return
        dyn.n_active = _kernels.gather_pairs(st, pb)
        if dyn.n_active:
            off = 0
            for g, cnt in enumerate(pb.group_cnt):
                if cnt:
                    s = slice(off, off + cnt)
                    res = self._group_resolvers[g]
                    args = (pb.size1[s], pb.pose1[s], pb.size2[s], pb.pose2[s], pb.geo[s])
                    if self._group_cached[g]:
                        res.particle_particle_cached_into(*args, pb.cache, pb.act[s])
                    elif self._area_law:
                        res.particle_particle_area_into(*args)
                    else:
                        res.particle_particle_into(*args)
                    off += cnt
            if self._area_law:
                _kernels.area_pair_rows(self._law, pb, dyn.n_active)
        dyn.n_wall_rows = (
            _kernels.gather_walls(st, st.shape_id, len(self.shapes), wb) if len(self.walls) else 0
        )
        if dyn.n_wall_rows:
            off = 0
            for sid, cnt in enumerate(wb.group_cnt):
                if cnt:
                    s = slice(off, off + cnt)
                    resolve = (
                        self._wall_resolvers[sid].particle_wall_area_into
                        if self._area_law
                        else self._wall_resolvers[sid].particle_wall_into
                    )
                    resolve(wb.size[s], wb.pose[s], wb.line[s], wb.geo[s])
                    off += cnt
            if self._area_law:
                _kernels.area_wall_rows(self._law, wb, dyn.n_wall_rows)

    def _phase_forces(self) -> None:
        self._forces(increment=True)

    def _phase_kick2(self) -> None:
        dyn = self.dynamic
        _kernels.second_half_kick(dyn.particles, self.dt, dyn.acc, dyn.ledger)

    def _parallel_law(self, n_act: int) -> bool:
        par = self.parallel
        if par is None:
            return n_act >= PARALLEL_LAW_MIN_PAIRS and numba.get_num_threads() > 1
        return bool(par)

    def _forces(self, increment: bool) -> None:
        """Contact law (with the tangential increment when ``increment``), tethers,
        gravity and local damping: F at the current positions, energy terms in the ledger."""
        prm = self._prm
        prm[PRM_INC] = 1.0 if increment else 0.0
        dyn = self.dynamic
        st, law, pb, wb = dyn.particles, self._law, dyn.pairs, dyn.walls_buf
        n_act, n_w, tethers, ledger = dyn.n_active, dyn.n_wall_rows, dyn.tethers, dyn.ledger
        if not self._parallel_law(n_act):
            _kernels.forces_serial(st, law, pb, n_act, wb, n_w, tethers, prm, ledger)
            return
        e_n, e_t = _kernels.pair_law_parallel(
            st, law, pb, n_act, self.dt, prm[PRM_INC], 8 * numba.get_num_threads()
        )
        _kernels.assemble(st, law, pb, n_act, wb, n_w, tethers, prm, ledger, e_n, e_t)

    def _fused_tail(self) -> bool:
        """Whether narrow, forces and kick2 run as one kernel call this step (serial
        all-ellipse runs on exact geometry; the same numbers as the three phases)."""
        n = len(self.dynamic.pairs.pairs)
        return self._ellipse_semi is not None and not use_threads(n) and not self._parallel_law(n)

    def phases(self) -> list[tuple[str, Callable[[], None]]]:
        """The phases of one step, (name, call) in order (PHASES); calling them in turn
        is one step, as :meth:`step` (without its fusion) and ``benchmarks/engine.py`` do;
        the caller then adds 1 to ``dynamic.step_count``."""
        if not self._ready:
            self._ensure_ready()
        return [
            ("kick", self._phase_kick),
            ("drift", self._phase_drift),
            ("walls", self._phase_walls),
            ("broad", self._phase_broad),
            ("narrow", self._phase_narrow),
            ("forces", self._phase_forces),
            ("kick2", self._phase_kick2),
        ]

    def step(self) -> None:
        """Advance one time step dt (the phases of PHASES, in order)."""
        if not self._ready:
            self._ensure_ready()
        self._phase_kick()
        self._phase_drift()
        self._phase_walls()
        self._phase_broad()
        if self._fused_tail():
            dyn = self.dynamic
            self._prm[PRM_INC] = 1.0
            dyn.n_active, dyn.n_wall_rows = _kernels.narrow_forces_kick_ellipses(
                dyn.particles, dyn.pairs, dyn.walls_buf, self._ellipse_semi, self._trig,
                self._law, dyn.tethers, self._prm, dyn.acc, dyn.ledger,
            )  # fmt: skip
        else:
            self._phase_narrow()
            self._phase_forces()
            self._phase_kick2()
        self.dynamic.step_count += 1

    # ---------------------------------------------------------------- run
    def run(
        self,
        duration: float,
        record_every: float | None = None,
        progress: bool = False,
        checkpoint_path: str | Path | None = None,
        on_frame: Callable[[Frame], None] | None = None,
        checkpoint_every: float | None = None,
        checkpoint_meta: dict | None = None,
        before_checkpoint: Callable[[], None] | None = None,
    ) -> Record:
        """Advance ``duration`` s (rounded to whole steps) and return the frames.

        Frames: the state at the start, then every ``record_every`` s of simulated
        time counted from t = 0 (rounded to whole steps; default: only the start and
        the end), and the end; ``on_frame(frame)`` is called with each as it is taken.
        ``checkpoint_every`` (s, counted from t = 0; None or 0: never) writes a
        checkpoint to ``checkpoint_path`` (default ./mldem-interrupted.ckpt.npz) after
        the frame of that step. SIGINT or SIGTERM finishes the current step, writes
        the checkpoint and raises ``run_loop.RunInterrupted`` (a KeyboardInterrupt).
        ``checkpoint_meta``: extra metadata of every checkpoint the run writes;
        ``before_checkpoint()`` is called before each (a buffered record flushes).
        """
        from . import run_loop

        return run_loop.run(
            self, duration, record_every, progress, checkpoint_path, on_frame,
            checkpoint_every, checkpoint_meta, before_checkpoint,
        )  # fmt: skip

    def _install_sigint(self) -> Callable[[], None]:
        """Make SIGINT and SIGTERM set ``_interrupted`` (the signal number) instead of
        stopping mid-step (main thread only); returns the call restoring the handlers."""
        if threading.current_thread() is not threading.main_thread():
            return lambda: None

        def handler(signum, frame):
            self._interrupted = signum

        sigs = (signal.SIGINT, signal.SIGTERM)
        previous = [signal.signal(s, handler) for s in sigs]
        return lambda: [signal.signal(s, p) for s, p in zip(sigs, previous, strict=True)]

    # ------------------------------------------------------------ records
    def energies(self) -> dict[str, float]:
        """Energies now (J per m of thickness); dissipation and wall work cumulative since t = 0."""
        st = self.state
        acc = self.dynamic.acc
        return {
            "kinetic": 0.5 * float(np.sum(st.mass * np.sum(st.vel**2, axis=1))),
            "rotational": 0.5 * float(np.sum(st.inertia * st.omega**2)),
            "gravitational": -float(np.sum(st.mass * (st.pos @ self.gravity))),
            "strain": float(acc[ACC_STRAIN]),
            "friction_dissipated": float(acc[ACC_FRICTION]),
            "damping_dissipated": float(acc[ACC_DAMPING]),
            "wall_work": float(acc[ACC_WALL_WORK]),
        }

    def contacts(self) -> ContactSnapshot:
        """Touching contacts now (see ContactSnapshot)."""
        dyn = self.dynamic
        return ContactSnapshot.from_buffers(dyn.pairs, dyn.walls_buf, dyn.n_active, dyn.n_wall_rows)

    def frame(self) -> Frame:
        """The state now as a record frame (copies)."""
        st = self.state
        return Frame(
            self.time,
            st.pos.copy(),
            st.angle.copy(),
            st.vel.copy(),
            st.omega.copy(),
            self.energies(),
            self.contacts(),
            wall_endpoints(self.dynamic.walls),
            self.dynamic.walls_buf.force.copy(),
        )

    def config(self) -> dict:
        """JSON-serializable description of the whole run configuration."""
        st = self.state
        walls = [wall_config(w, row) for w, row in zip(self.walls, self.dynamic.walls, strict=True)]
        from .._version import __version__

        return {
            "mldem_version": __version__,
            "resolver": repr(self.resolver),
            "resolver_spec": self.resolver.describe(),
            "resolver_counts": self.resolver.counts(),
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
                for t in self.dynamic.tethers
            ],
            "time": self.time,
            "step": int(self.step_count),
            "units": "SI; 2D, per metre of thickness",
            "time_integration": "velocity Verlet (central difference, half-step velocities)",
        }

    # -------------------------------------------------------- checkpoints
    def save_checkpoint(self, path: str | Path, meta_extra: dict | None = None) -> None:
        """Write the configuration and the complete dynamic state to ``path`` (.npz), so
        that :meth:`load_checkpoint` continues bit-for-bit; callbacks are not saved.
        ``meta_extra``: JSON-able entries added to the metadata (checkpoint.read_meta)."""
        dyn = self.dynamic
        meta = {
            "dt": self.dt,
            "gravity": [float(g) for g in self.gravity],
            "contact": self.contact.config(),
            "damping": None if self.damping is None else self.damping.alpha,
            "skin": self.skin,
            "parallel": self.parallel,
            "dt_safety": self.dt_safety,
            "shapes": [s.descriptor() for s in self.shapes],
            "walls": [[list(w.p0), list(w.p1), w.infinite] for w in self.walls],
            "ready": bool(self._ready),
            **{checkpoint.COUNTER_KEYS[k]: v for k, v in dyn.counters().items()},
        }
        clash = sorted(set(meta_extra or {}) & (set(meta) | {"format"}))
        if clash:
            raise InputError(f"save_checkpoint meta_extra: {clash} are reserved keys")
        meta.update(meta_extra or {})
        arrays = dyn.arrays()
        if not self._ready:  # buffers of a run that has not started are not state
            arrays = {k: v for k, v in arrays.items() if not k.startswith(("pb.", "wb."))}
        checkpoint.write(Path(path), meta, arrays)

    @classmethod
    def load_checkpoint(cls, path: str | Path, resolver) -> Simulation:
        """Rebuild a simulation from ``save_checkpoint`` output on ``resolver``; continues
        bit-for-bit. Callbacks must be added again."""
        meta, arrays = checkpoint.read(Path(path))
        sim = cls(
            resolver,
            meta["dt"],
            meta["gravity"],
            contact_law_from_config(meta["contact"]),
            None if meta["damping"] is None else LocalDamping(meta["damping"]),
            skin=meta["skin"],
            parallel=meta["parallel"],
            dt_safety=meta["dt_safety"],
        )
        sim.shapes = [shape_from_descriptor(d) for d in meta["shapes"]]
        sim.walls = [Wall(tuple(p0), tuple(p1), bool(inf)) for p0, p1, inf in meta["walls"]]
        counters = {k: meta[key] for k, key in checkpoint.COUNTER_KEYS.items()}
        if not meta["ready"]:
            arrays = {k: v for k, v in arrays.items() if not k.startswith(("pb.", "wb."))}
        sim.dynamic = DynamicState.from_arrays(arrays, counters)
        if meta["ready"]:
            sim._configure()
            sim._ready = True
        return sim
