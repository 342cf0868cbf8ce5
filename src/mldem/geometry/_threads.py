"""When a contact kernel should run on all threads.

Starting numba's thread pool costs tens of microseconds (far more on a loaded
machine), so batches below ``PARALLEL_MIN_PAIRS`` run on the calling thread.
"""

import numba

#: batches at least this large use the parallel kernel variant
PARALLEL_MIN_PAIRS = 4096


def use_threads(n_pairs: int) -> bool:
    """True when a batch of ``n_pairs`` should use the threaded kernel."""
    return n_pairs >= PARALLEL_MIN_PAIRS and numba.get_num_threads() > 1
