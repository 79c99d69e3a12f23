"""Work cut into contiguous shares: the chunks of a pool's tasks (offboard.parallel,
offboard.tuning) and the threads of a loop that holds no GIL (in_threads: offboard.compiled's
flight, sitl_plant.environment's draws)."""
import os
from concurrent.futures import ThreadPoolExecutor


def split(n, parts):
    """(start, stop) of at most `parts` contiguous chunks of range(n), sizes within one of
    each other, the larger first (numpy.array_split's rule); none empty."""
    parts = max(1, min(int(parts), n))
    size, extra = divmod(n, parts)
    bounds, start = [], 0
    for k in range(parts):
        stop = start + size + (1 if k < extra else 0)
        bounds.append((start, stop))
        start = stop
    return bounds


_thread_limit = None  # in_threads' most threads in this process (None: one per core)


def limit_threads(count):
    """At most `count` threads for in_threads in this process from now on: a pool's worker
    process, which shares the machine's cores with the other workers (offboard.parallel)."""
    global _thread_limit
    _thread_limit = max(1, int(count))


def threads_available():
    """How many threads in_threads may use in this process."""
    return _thread_limit or os.cpu_count() or 1


def in_threads(fn, n, min_per_thread):
    """fn(first, stop) over contiguous shares of range(n) on one thread per core, each share
    at least min_per_thread long (else fn(0, n) here). For work that holds no GIL and whose
    shares are independent, so that the bits do not depend on the split: a numba kernel
    compiled nogil over independent vehicles, numpy's generators filling their own rows.
    Four shares a thread, taken as threads come free: a core that the machine slows does
    less of the work, instead of the others waiting for its half."""
    most = n // max(1, min_per_thread)
    threads = min(threads_available(), most)
    if threads <= 1:
        fn(0, n)
        return
    with ThreadPoolExecutor(threads) as pool:
        for share in [pool.submit(fn, first, stop) for first, stop in split(n, min(4 * threads, most))]:
            share.result()
