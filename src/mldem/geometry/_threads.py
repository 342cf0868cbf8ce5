"""Where a contact kernel should run on all threads, and how its rows are chunked.

Starting numba's thread pool costs tens of microseconds (far more on a loaded
machine), so batches below ``THREADED_KERNEL_MIN_ROWS`` run on the calling
thread.
"""

import numba
import numpy as np

#: batches at least this large use the parallel kernel variant
THREADED_KERNEL_MIN_ROWS = 4096


def use_threads(n_rows: int) -> bool:
    """True when a batch of ``n_rows`` should use the threaded kernel."""
    return n_rows >= THREADED_KERNEL_MIN_ROWS and numba.get_num_threads() > 1


def chunk_bounds(n: int) -> np.ndarray:
    """(k + 1,) int64 row bounds of k chunks of n rows for a prange loop, k = 8 per thread
    (at most n, at least 1)."""
    k = max(1, min(n, 8 * numba.get_num_threads()))
    return np.linspace(0, n, k + 1).astype(np.int64)
