"""Progress reporting for long runs: a rich progress bar with simulated time, steps/s and ETA."""

from __future__ import annotations

import time

from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn


class RunProgress:
    """Context manager showing simulated time t / t_end, steps per second and ETA.

    ``update(sim_time, steps)`` is cheap to call often: the display refreshes at
    most every ``min_interval`` seconds of wall time. Disabled, it does nothing.
    """

    def __init__(self, t_start: float, t_end: float, enabled: bool = True, min_interval=0.2):
        self.enabled = bool(enabled)
        self.t_start = float(t_start)
        self.t_end = float(t_end)
        self.min_interval = float(min_interval)
        self._progress = None
        self._task = None
        self._wall0 = 0.0
        self._last = 0.0

    def __enter__(self) -> RunProgress:
        if self.enabled:
            self._progress = Progress(
                TextColumn("[bold]simulating"),
                BarColumn(),
                TextColumn("t = {task.fields[t]:.4g} / {task.fields[t_end]:.4g} s"),
                TextColumn("{task.fields[rate]:,.0f} steps/s"),
                TimeRemainingColumn(),
                transient=False,
            )
            self._progress.__enter__()
            span = max(self.t_end - self.t_start, 1e-300)
            self._task = self._progress.add_task(
                "run", total=span, t=self.t_start, t_end=self.t_end, rate=0.0
            )
        self._wall0 = self._last = time.perf_counter()
        return self

    def update(self, sim_time: float, steps: int, force: bool = False) -> None:
        """Report that ``steps`` steps of this run are done and the clock reads ``sim_time`` s."""
        if self._progress is None:
            return
        now = time.perf_counter()
        if not force and now - self._last < self.min_interval:
            return
        self._last = now
        rate = steps / max(now - self._wall0, 1e-9)
        self._progress.update(
            self._task, completed=sim_time - self.t_start, t=sim_time, rate=rate, refresh=force
        )

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)
            self._progress = None


class TaskProgress:
    """Context manager showing a bar over runs: done / total, running, failed and ETA.

    ``update(done, running, failed)`` redraws; disabled, it does nothing.
    """

    def __init__(self, total: int, label: str = "runs", enabled: bool = True):
        self.total = int(total)
        self.label = label
        self.enabled = bool(enabled)
        self._progress = None
        self._task = None

    def __enter__(self) -> TaskProgress:
        if self.enabled:
            self._progress = Progress(
                TextColumn(f"[bold]{self.label}"),
                BarColumn(),
                TextColumn("{task.completed:.0f}/{task.total:.0f} done"),
                TextColumn("{task.fields[running]} running"),
                TextColumn("{task.fields[failed]} failed"),
                TimeRemainingColumn(),
                transient=False,
            )
            self._progress.__enter__()
            self._task = self._progress.add_task(
                self.label, total=max(self.total, 1), running=0, failed=0
            )
        return self

    def update(self, done: int, running: int, failed: int) -> None:
        """``done`` runs finished (``failed`` of them failed), ``running`` in progress."""
        if self._progress is not None:
            self._progress.update(self._task, completed=done, running=running, failed=failed)

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.__exit__(*exc)
            self._progress = None
