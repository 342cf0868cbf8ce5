"""The run loop behind :meth:`Simulation.run`: steps, callbacks, record frames (each also
handed to an ``on_frame`` callable, e.g. a streaming :class:`recorders.RecordWriter`),
periodic checkpoints, a clean stop on SIGINT / SIGTERM at a step boundary, and a
checkpoint of the failed state when a runtime guard stops the run (NumericalError)."""

from __future__ import annotations

import math
import signal
import sys
from collections.abc import Callable
from pathlib import Path

from ..errors import InputError, NumericalError
from .record import Frame, Record, record_from_frames
from .simulation import DEFAULT_CHECKPOINT


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by SIGINT or SIGTERM after finishing a step; ``signum`` says which."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


def _steps(dt: float, name: str, seconds: float | None, default: int) -> int:
    """Whole steps of dt (s) in ``seconds`` (s), >= 1; ``default`` when None."""
    if seconds is None:
        return default
    k = round(float(seconds) / dt)
    if k < 1:
        raise InputError(f"{name} must be >= dt = {dt:g} s, got {seconds!r}")
    return k


def run(
    sim,
    duration: float,
    record_every: float | None = None,
    progress: bool = False,
    checkpoint_path: str | Path | None = None,
    on_frame: Callable[[Frame], None] | None = None,
    checkpoint_every: float | None = None,
    checkpoint_meta: dict | None = None,
    before_checkpoint: Callable[[], None] | None = None,
) -> Record:
    """Advance ``sim`` by ``duration`` s and return the frames; see :meth:`Simulation.run`."""

    def save() -> None:
        if before_checkpoint is not None:
            before_checkpoint()  # e.g. a buffered record writes its frames first
        sim.save_checkpoint(path, meta_extra=checkpoint_meta)

    duration = float(duration)
    if not (math.isfinite(duration) and duration >= 0.0):
        raise InputError(f"duration must be >= 0 s, got {duration!r}")
    n_steps = round(duration / sim.dt)
    every = _steps(sim.dt, "record_every", record_every, max(n_steps, 1))
    ckpt_every = _steps(sim.dt, "checkpoint_every", checkpoint_every or None, 0)
    path = Path(checkpoint_path or DEFAULT_CHECKPOINT)
    from ..progress import RunProgress

    if not sim._ready:
        sim._ensure_ready()
    frames = [sim.frame()]
    if on_frame is not None:
        on_frame(frames[0])
    sim._interrupted = 0
    restore = sim._install_sigint()
    t0 = sim.time
    try:
        with RunProgress(t0, t0 + n_steps * sim.dt, enabled=progress) as bar:
            for s in range(n_steps):
                sim.step()
                k = sim.step_count
                for cb in sim._callbacks:
                    if k % cb[1] == 0:
                        cb[0](sim)
                if k % every == 0 or s == n_steps - 1:
                    frames.append(sim.frame())
                    if on_frame is not None:
                        on_frame(frames[-1])  # before the checkpoint: a resume finds it
                if ckpt_every and k % ckpt_every == 0:
                    save()
                if sim._interrupted:
                    raise RunInterrupted(sim._interrupted)
                if (s & 63) == 0:
                    bar.update(sim.time, s + 1)
            bar.update(sim.time, n_steps, force=True)
    except NumericalError as exc:
        # the state of the failed step (drifted, not counted), kept for inspection
        save()
        raise NumericalError(f"{exc}; the failed state is saved in {path}") from None
    except KeyboardInterrupt as exc:
        save()
        name = exc.args[0] if isinstance(exc, RunInterrupted) else "SIGINT"
        print(
            f"\ninterrupted ({name}) at t = {sim.time:.6g} s; checkpoint written to {path}",
            file=sys.stderr,
        )
        raise
    finally:
        restore()
    st = sim.state
    return record_from_frames(
        frames, st.size, st.shape_id, sim.shapes, st.density, len(sim.walls), sim.config()
    )
