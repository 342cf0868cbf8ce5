"""Dask for sweeps, realizations and dataset chunks: a client from ``--workers N`` /
``--scheduler ADDRESS`` and an ordered map over it (a leaf module: sweeps in
``experiments`` and dataset chunks in ``ml`` both use it).

``--workers N`` starts a ``LocalCluster`` of N worker processes, one thread each,
with ``NUMBA_NUM_THREADS=1`` in their environment (N runs side by side, not N runs
fighting over every core); ``--scheduler tcp://host:port`` connects to a cluster
that runs already (``dask scheduler`` / ``dask worker``, dask-jobqueue, Kubernetes).
Neither: tasks run one after another in this process.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .errors import InputError

#: environment of LocalCluster workers (and of the runs they start)
WORKER_ENV = {"NUMBA_NUM_THREADS": "1"}
#: seconds to wait for a scheduler given by address
CONNECT_TIMEOUT_S = 10


def check_options(workers: int | None, scheduler: str | None) -> None:
    """InputError for ``--workers`` below 1 or both options at once."""
    if workers is not None and scheduler is not None:
        raise InputError("--workers and --scheduler exclude each other: give one")
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise InputError(f"--workers must be >= 1, got {workers!r}")
    if scheduler is not None and not scheduler.strip():
        raise InputError("--scheduler: expected an address such as tcp://127.0.0.1:8786")


@contextlib.contextmanager
def open_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: a LocalCluster of ``workers`` processes (one thread and
    one numba thread each) or the cluster at ``scheduler``; None (serial) without either.
    Closed (and the LocalCluster stopped) on exit."""
    check_options(workers, scheduler)
    if workers is None and scheduler is None:
        yield None
        return
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            why = " ".join(str(exc).split()) or type(exc).__name__
            raise InputError(f"--scheduler {scheduler!r}: cannot connect: {why}") from None
        with client:
            yield client
        return
    # before the worker process starts: a Nanny's env= is set only once the worker runs,
    # after numba has read its config (2 threads on this machine); the first kernel
    # compiled in the worker then reloads it as 1 and fails ("Cannot set
    # NUMBA_NUM_THREADS ... once the threads have been launched") where the threads
    # started already, and the worker runs 2 numba threads where none compiles
    spawn = {**dask.config.get("distributed.nanny.pre-spawn-environ", {}), **WORKER_ENV}
    with dask.config.set({"distributed.nanny.pre-spawn-environ": spawn}):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            env=dict(WORKER_ENV),
            dashboard_address=None,
        )
    with cluster, Client(cluster) as client:
        yield client


def _running(client, keys: set) -> int:
    """How many of ``keys`` a worker is processing now (0 if the scheduler cannot say)."""
    try:
        return sum(1 for ks in client.processing().values() for k in ks if k in keys)
    except Exception:  # a scheduler that went away: the wait below raises properly
        return 0


def map_tasks(
    fn: Callable,
    items: Sequence,
    client=None,
    keys: Sequence[str] | None = None,
    on_done: Callable[[int, Any], None] | None = None,
    on_tick: Callable[[int, int, int], None] | None = None,
    poll_s: float = 1.0,
) -> list:
    """``[fn(item) for item in items]``, on the cluster of ``client`` (else here, in order).

    ``on_done(i, result)`` is called as each item finishes (in completion order);
    ``on_tick(done, running, failed)`` at least every ``poll_s`` s on a cluster. An
    item whose task raises (a killed worker past Dask's retries included) gets the
    exception as its result; ``fn`` itself should record its own failures. ``keys``:
    the Dask key of each item (unique), so that a task killed with its worker is
    resubmitted under the same name by the scheduler.
    """
    results: list = [None] * len(items)
    failed = 0
    if client is None:
        for i, item in enumerate(items):
            if on_tick:
                on_tick(i, 1, failed)
            try:
                results[i] = fn(item)
            except Exception as exc:  # recorded like a task error on a cluster
                results[i] = exc
                failed += 1
            if on_done:
                on_done(i, results[i])
        if on_tick:
            on_tick(len(items), 0, failed)
        return results
    from distributed import wait

    names = list(keys) if keys is not None else [None] * len(items)
    futures = {}
    for i, (item, key) in enumerate(zip(items, names, strict=True)):
        kw = {"key": key} if key is not None else {}
        futures[client.submit(fn, item, pure=False, **kw)] = i
    pending = set(futures)
    done_count = 0
    last_tick = 0.0
    while pending:
        try:
            finished, pending = wait(pending, timeout=poll_s, return_when="FIRST_COMPLETED")
        except TimeoutError:  # distributed.wait raises when nothing finished in time
            finished = set()
        for fut in finished:
            i = futures[fut]
            try:
                results[i] = fut.result()
            except Exception as exc:  # KilledWorker after allowed-failures, a lost scheduler
                results[i] = exc
                failed += 1
            done_count += 1
            if on_done:
                on_done(i, results[i])
        now = time.monotonic()
        if on_tick and (finished or now - last_tick >= poll_s):
            last_tick = now
            on_tick(done_count, _running(client, {f.key for f in pending}), failed)
    if on_tick:
        on_tick(done_count, 0, failed)
    return results
