"""Where the bench's batches are flown: in this process, in local worker processes, or on a
Dask cluster (`offboard tune` and `offboard sweep`, `--workers N` and `--scheduler ADDRESS`).

A pool runs independent tasks, each a call fn(*args) of a module-level function of ours,
and hands their results back in the order of the tasks, whatever the order they finish in;
`done(i, result)` is called in this process as each one finishes (the progress bars). What
a task is stays with its caller: a sweep cell (offboard.sweep), a chunk of an iteration's
population or a (chunk, draw) pair (offboard.tuning). The optimiser and the tables stay in
this process. The scheduling is the executor's own: concurrent.futures' process pool on
this machine, distributed.Client on a cluster; nothing here queues tasks itself.

The results do not depend on the pool: a batch computes each vehicle exactly as a smaller
batch does (per-vehicle random streams, elementwise laws and physics, reductions over
samples in one order whatever the batch's width: tests/test_parallel.py), so any split of
the work gives the same numbers as one batch in this process. On a cluster that holds when
every worker runs the same code and packages as this process (numpy, numba) on a CPU of
the same kind: a different numba, or none, is a different physics step to the last bit.
"""
import math
import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

from offboard import shares

CONNECT_TIMEOUT_S = 10.0


class ClusterError(Exception):
    """The pool could not be had: no dask.distributed, no scheduler, no workers (one line)."""


def default_workers():
    """All cores of this machine."""
    return os.cpu_count() or 1


class InProcess:
    """The tasks one after another in this process (`--workers 1`; the library's default)."""

    slots = 1

    def describe(self):
        return "in this process"

    def map(self, fn, tasks, done=None):
        out = []
        for i, args in enumerate(tasks):
            out.append(fn(*args))
            if done:
                done(i, out[-1])
        return out

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class LocalProcesses(InProcess):
    """`workers` processes of this machine (concurrent.futures), started fresh ('spawn': no
    fork of a process that may hold threads), each kept for the life of the pool. The cores
    are shared out between them: a big batch flies on threads (offboard.shares.in_threads),
    and two workers each with a thread per core had run four threads on two cores."""

    def __init__(self, workers):
        self.slots = workers
        threads = max(1, default_workers() // workers)
        self._executor = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=shares.limit_threads, initargs=(threads,))

    def describe(self):
        return f"on {self.slots} local processes"

    def map(self, fn, tasks, done=None):
        futures = {self._executor.submit(fn, *args): i for i, args in enumerate(tasks)}
        out = [None] * len(futures)
        try:
            for future in as_completed(futures):
                i = futures[future]
                out[i] = future.result()
                if done:
                    done(i, out[i])
        except BaseException:
            for future in futures:
                future.cancel()
            raise
        return out

    def close(self):
        self._executor.shutdown(wait=True, cancel_futures=True)


class DaskCluster(InProcess):
    """The workers of a running Dask scheduler (`dask scheduler`, `dask worker ADDRESS`),
    through distributed.Client; its slots are the cluster's worker threads when asked."""

    def __init__(self, address, timeout_s=CONNECT_TIMEOUT_S):
        try:
            import distributed
        except ImportError:
            raise ClusterError("--scheduler needs dask's distributed package: pip install '.[cluster]'") from None
        self._distributed = distributed
        self.address = _checked_address(address)
        try:
            self.client = distributed.Client(address, timeout=timeout_s, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ClusterError(f"--scheduler {address}: no Dask scheduler answered within {timeout_s:g} s "
                               f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'no detail'})") from None
        try:
            self.client.wait_for_workers(1, timeout=timeout_s)
        except (OSError, TimeoutError):
            self.client.close()
            raise ClusterError(f"--scheduler {address}: the scheduler has no workers (start some: "
                               f"dask worker {address} --nthreads 1 --nworkers N)") from None

    @property
    def slots(self):
        return max(1, sum(self.client.nthreads().values()))

    def describe(self):
        workers = self.client.nthreads()
        return f"on the Dask cluster at {self.address} ({len(workers)} workers, {sum(workers.values())} threads)"

    def map(self, fn, tasks, done=None):
        futures = [self.client.submit(fn, *args, pure=False) for args in tasks]
        index = {f.key: i for i, f in enumerate(futures)}
        out = [None] * len(futures)
        try:
            for future, result in self._distributed.as_completed(futures, with_results=True, loop=self.client.loop):
                i = index[future.key]
                out[i] = result
                if done:
                    done(i, result)
        except BaseException:
            self.client.cancel(futures)
            raise
        return out

    def close(self):
        self.client.close()


def _checked_address(address):
    """The address if it is a scheduler's (scheme://host:port, the scheme tcp when left out);
    checked before connecting, since distributed.Client waits past its timeout on some bad
    ones (a port that is not a number)."""
    from distributed.comm import registry
    from distributed.comm.addressing import parse_address, parse_host_port
    try:
        scheme, location = parse_address(address)
        host, port = parse_host_port(location)
    except ValueError as exc:
        raise ClusterError(f"--scheduler {address}: not a scheduler address, tcp://host:port ({exc})") from None
    if scheme not in registry.backends:
        raise ClusterError(f"--scheduler {address}: unknown protocol {scheme}:// (Dask has "
                           f"{', '.join(sorted(registry.backends))})")
    if not host or not 0 < port < 65536:
        raise ClusterError(f"--scheduler {address}: not a scheduler address, tcp://host:port")
    return address


def open_pool(workers=None, scheduler=None, timeout_s=CONNECT_TIMEOUT_S):
    """The pool for `--workers N` (None: all cores; 1: this process) or `--scheduler ADDRESS`
    (a Dask scheduler, tcp://host:port); use it as a context manager, which closes it."""
    if scheduler:
        return DaskCluster(scheduler, timeout_s)
    workers = default_workers() if workers is None else workers
    if workers < 1 or workers != math.floor(workers):
        raise ClusterError(f"--workers {workers}: must be an integer >= 1")
    return InProcess() if workers == 1 else LocalProcesses(int(workers))
