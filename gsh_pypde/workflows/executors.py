"""Run independent tasks in parallel, locally or on a Dask cluster, with one interface.

Every executor offers :meth:`Executor.map_unordered`, which calls ``func(item)`` for each
item and yields ``(item, result)`` pairs as they finish. While tasks run it polls
``should_stop()`` every :data:`POLL_S` seconds (a signal, a wall-time limit): when it
returns true the tasks still queued or running are cancelled and the iteration ends.
An exception raised by a task is *yielded* in place of its result (never raised), so
that the caller can record a failed task and carry on with the others. Which executor
ran a task does not change its result: the tasks run in single-threaded worker
processes (no shared state, no thread-count dependent reductions), so the arithmetic is
the same up to last-bit differences of numpy's alignment-dependent SIMD reductions
(measured: equal or 1 ulp apart).

:class:`LocalExecutor`
    ``workers`` processes of a :class:`concurrent.futures.ProcessPoolExecutor` started
    with the ``'spawn'`` method (identical behaviour on Linux, macOS and Windows; no
    forked copies of the parent's threads or locks). ``workers`` 0 or 1 runs the tasks
    serially in the calling process, which is what tests and debuggers want.
:class:`DaskExecutor`
    tasks on a ``dask.distributed`` cluster, given a ``Client`` or a scheduler address.
    The tasks of a worker that dies run again on the others (a bounded number of
    times, then ``KilledWorker`` is yielded). Needs the optional extra:
    ``pip install "gsh-pypde[dask]"``.

Threads: the spectral solver is fastest on one thread per process (measured, see
``DESIGN.md``), and several threaded BLAS/FFT pools per core only oversubscribe it.
Workers therefore get ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS``
and ``NUMBA_NUM_THREADS`` set to 1 (:data:`SINGLE_THREAD_ENV`): local worker processes
inherit them at start-up, before numpy is imported; on Dask they are set on every worker
(``Client.run``) and again before each task, and distributed's nanny already starts
workers with the first three set to 1 by default.

.. autosummary::
   :nosignatures:

   Executor
   LocalExecutor
   DaskExecutor
   make_executor
"""

from __future__ import annotations

import collections
import contextlib
import logging
import math
import multiprocessing
import os
import queue
import signal
import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from typing import Any

__all__ = [
    "NO_WORKERS_S",
    "POLL_S",
    "SINGLE_THREAD_ENV",
    "DaskExecutor",
    "Executor",
    "LocalExecutor",
    "NoWorkersError",
    "make_executor",
    "set_single_thread_env",
]

#: How often a running map polls its ``should_stop`` (seconds): stops within this.
POLL_S = 0.2
#: A Dask cluster without workers for this long (seconds) ends the map with
#: :class:`NoWorkersError` (a nanny restarts a killed worker within about a second).
NO_WORKERS_S = 5.0


class NoWorkersError(RuntimeError):
    """The Dask cluster has no workers left: the tasks cannot run."""


#: Environment of a worker process: one thread for every numerical library.
SINGLE_THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}

_logger = logging.getLogger(__name__)

_DASK_MISSING = (
    "the Dask executor needs dask.distributed: install gsh-pypde[dask] "
    '(pip install "gsh-pypde[dask]", or pip install "dask[distributed]")'
)


def set_single_thread_env() -> None:
    """Set :data:`SINGLE_THREAD_ENV` in this process (libraries loaded later obey it)."""
    os.environ.update(SINGLE_THREAD_ENV)


def _init_local_worker() -> None:
    """Start of a local worker process: one thread per library, and Ctrl-C ignored (it
    reaches the whole process group; the parent decides what an interrupt stops)."""
    set_single_thread_env()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _environment(env: dict[str, str]):
    """Temporarily set environment variables (inherited by processes started inside)."""
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _single_threaded_call(func: Callable[[Any], Any], item: Any) -> Any:
    """Run one task with the single-thread environment (a no-op when already set)."""
    set_single_thread_env()
    return func(item)


def _abandon(pool: Any) -> None:
    """Shut a pool down without waiting: drop its queued tasks, terminate its workers
    (their running tasks are lost)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.terminate()


class Executor:
    """Interface: ``map_unordered(func, items)`` yields ``(item, result_or_exception)``.

    ``func`` and the items must be picklable for the parallel executors (a function
    defined at module level, plain data). Executors are context managers; leaving the
    ``with`` block releases what they own.
    """

    #: Short description for logs, e.g. ``"2 local processes"``.
    description: str = "executor"
    #: Tasks of the running map on a worker now (at most one per worker thread).
    running: int = 0

    def map_unordered(
        self,
        func: Callable[[Any], Any],
        items: Iterable[Any],
        should_stop: Callable[[], bool] | None = None,
    ) -> Iterator[tuple[Any, Any]]:
        raise NotImplementedError

    def close(self) -> None:
        """Release resources owned by the executor (nothing by default)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class LocalExecutor(Executor):
    """Tasks in local worker processes (``'spawn'`` start method).

    Args:
        workers: number of processes; None: ``os.cpu_count()``. 0 or 1 runs the tasks
            serially in the calling process (exceptions are still yielded, not raised;
            KeyboardInterrupt and SystemExit propagate).

    As with every non-fork start method, a script that uses more than one worker must
    start the work under ``if __name__ == "__main__":`` (the workers import the main
    module); otherwise the workers die and every task comes back as
    ``BrokenProcessPool``. A worker that dies (a crash, out of memory) fails the tasks
    it and the pool still held, each yielded as ``BrokenProcessPool``.
    """

    def __init__(self, workers: int | None = None) -> None:
        if workers is None:
            workers = os.cpu_count() or 1
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
            raise ValueError(f"workers = {workers!r} is out of range (allowed: integer >= 0)")
        self.workers = workers
        self.description = (
            "serial, in-process" if workers <= 1 else f"{workers} local processes (spawn)"
        )

    def map_unordered(self, func, items, should_stop=None):
        items = list(items)
        stop = should_stop or (lambda: False)
        if self.workers <= 1:
            yield from self._serial(func, items, stop)
        else:
            yield from self._parallel(func, items, stop)

    def _serial(self, func, items, stop):
        # a task running here polls the process's RunMonitor itself
        for i, item in enumerate(items):
            if stop():
                return
            self.running = 1
            try:
                result = func(item)
            except Exception as err:  # noqa: BLE001 - reported to the caller per task
                result = err
            finally:
                self.running = int(i + 1 < len(items))  # the next starts after the yield
            yield item, result

    def _parallel(self, func, items, stop):
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        if not items:
            return
        ctx = multiprocessing.get_context("spawn")
        n = min(self.workers, len(items))
        pool = ProcessPoolExecutor(
            max_workers=n,
            mp_context=ctx,
            initializer=_init_local_worker,
        )
        try:
            # worker processes are started by submit() and inherit this environment
            with _environment(SINGLE_THREAD_ENV):
                pending = {pool.submit(_single_threaded_call, func, it): it for it in items}
            while pending:
                self.running = min(len(pending), n)
                done, _ = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for fut in done:
                    item = pending.pop(fut)
                    err = fut.exception()
                    self.running = min(len(pending), n)
                    yield item, (err if err is not None else fut.result())
                if pending and stop():
                    break
        except BaseException:
            self.running = 0
            # the consumer stopped early (GeneratorExit) or was interrupted: drop the
            # queued tasks and do not wait for the running ones
            _abandon(pool)
            raise
        self.running = 0
        if pending:  # stopped: the running tasks are abandoned
            _abandon(pool)
            return
        pool.shutdown(wait=True)


class DaskExecutor(Executor):
    """Tasks on a ``dask.distributed`` cluster.

    Args:
        client_or_address: a ``distributed.Client`` (used, not closed) or a scheduler
            address such as ``"tcp://10.0.0.5:8786"`` (a client is opened and closed
            by :meth:`close`).

    Raises:
        ImportError: dask.distributed is not installed (install ``gsh-pypde[dask]``).
        ValueError: no scheduler answers at the address (within distributed's connect
            timeout, ``distributed.comm.timeouts.connect``, 30 s by default).

    A lost worker: distributed reschedules the tasks a worker was running when it died
    on the other workers, and a task that was running on more than
    ``distributed.scheduler.allowed-failures`` workers that died (a setting of the
    scheduler, 3 by default; :attr:`allowed_failures`) ends with ``KilledWorker``, which
    is yielded like any other exception. The scheduler charges such a death to every
    task *assigned* to the worker, also to those only queued there (dask/distributed
    issue 5234), so the executor keeps no more tasks on the cluster than it has worker
    threads (asked at most once a second): a worker that dies is charged with the task
    it was running only, and a task that keeps killing its workers cannot take its
    neighbours down with it. A result is released on the cluster as soon as it has
    been yielded, so a worker that dies later costs no recomputation.

    ``Client.submit(..., retries=N)`` is not used: it reruns a task that *raised*, and
    the tasks here are deterministic, so a rerun raises the same error.

    A stop (``should_stop``, or the consumer closing the iteration) cancels the tasks on
    the cluster; a task that a worker is already running runs to its end in the
    background (distributed cannot interrupt a running task) and its result is dropped.
    """

    def __init__(self, client_or_address) -> None:
        try:
            import distributed
        except ImportError as err:
            raise ImportError(_DASK_MISSING) from err
        if isinstance(client_or_address, str):
            try:
                self.client = distributed.Client(client_or_address)
            except OSError as err:  # includes TimeoutError
                raise ValueError(
                    f"dask = {client_or_address!r}: cannot connect to a Dask scheduler there "
                    f"({type(err).__name__}: {err})"
                ) from None
            self._owns_client = True
        elif isinstance(client_or_address, distributed.Client):
            self.client = client_or_address
            self._owns_client = False
        else:
            raise ValueError(
                "dask must be a distributed.Client or a scheduler address string, got "
                f"{type(client_or_address).__name__}"
            )
        self.client.run(set_single_thread_env)
        nthreads = self.client.nthreads()
        self.workers = sum(nthreads.values())
        #: the scheduler's dashboard (``http://host:port/status``; its plots need bokeh
        #: on the scheduler), None when it serves none (``dask scheduler --no-dashboard``)
        self.dashboard = _dashboard_link(self.client)
        #: ``distributed.scheduler.allowed-failures`` of the scheduler (None: unknown)
        self.allowed_failures = _allowed_failures(self.client)
        self.description = (
            f"Dask cluster at {self.client.scheduler.address} "
            f"({len(nthreads)} workers, {self.workers} threads, dashboard "
            f"{self.dashboard or 'none'})"
        )
        self._seen = (len(nthreads), self.workers)  # workers and threads last logged
        self._asked, self._threads, self._empty_since = -math.inf, self.workers, None

    def map_unordered(self, func, items, should_stop=None):
        items = list(items)
        stop = should_stop or (lambda: False)
        waiting = collections.deque(range(len(items)))
        pending: dict[Any, int] = {}  # future -> index: on the cluster, not yet yielded
        finished: queue.SimpleQueue = queue.SimpleQueue()  # futures whose task ended
        self._asked, self._empty_since = -math.inf, None  # each map waits anew

        def submit(threads: int) -> None:
            while waiting and len(pending) < threads:
                i = waiting.popleft()
                # the key names the function on the dashboard; unique: never cached
                key = f"{getattr(func, '__name__', 'task')}-{uuid.uuid4().hex}"
                fut = self.client.submit(_single_threaded_call, func, items[i], key=key)
                fut.add_done_callback(finished.put)
                pending[fut] = i
            self.running = min(len(pending), threads)

        try:
            while waiting or pending:
                threads = self._capacity(len(waiting) + len(pending))
                submit(threads)
                try:
                    fut = finished.get(timeout=POLL_S)
                except queue.Empty:
                    fut = None
                if fut is not None and fut in pending:
                    i = pending.pop(fut)
                    outcome = self._outcome(fut)
                    fut.release()  # the workers drop the result now
                    submit(threads)  # the next point runs while this one is recorded
                    yield items[i], outcome
                if stop():
                    return
        finally:
            self.running = 0
            if pending:
                self.client.cancel(list(pending))

    def _capacity(self, waiting: int) -> int:
        """Worker threads of the cluster, asked at most once a second; changes are
        logged. Raises :class:`NoWorkersError` after :data:`NO_WORKERS_S` without any
        while ``waiting`` tasks wait."""
        now = time.monotonic()
        if now - self._asked < 1.0:
            return self._threads
        self._asked = now
        nthreads = self.client.nthreads()
        self._threads = sum(nthreads.values())
        seen = (len(nthreads), self._threads)
        if seen != self._seen:
            lost = seen[0] < self._seen[0]
            _logger.log(
                logging.WARNING if lost else logging.INFO,
                "the Dask cluster has %d worker(s) with %d thread(s) now (had %d with %d)%s",
                *seen,
                *self._seen,
                f": the points of a worker that left run again on the others (at most "
                f"{self.allowed_failures} times each)"
                if lost and self.allowed_failures is not None
                else "",
            )
            self._seen = seen
        if self._threads or not waiting:
            self._empty_since = None
        elif self._empty_since is None:
            self._empty_since = now
        elif now - self._empty_since >= NO_WORKERS_S:
            raise NoWorkersError(
                f"the Dask cluster at {self.client.scheduler.address} has had no workers for "
                f"{NO_WORKERS_S:g} s: {waiting} task(s) cannot run (start workers and run "
                "the same command again)"
            )
        return self._threads

    @staticmethod
    def _outcome(fut: Any) -> Any:
        if fut.status == "error":
            return fut.exception()
        if fut.status == "cancelled":
            return RuntimeError("the Dask task was cancelled")
        try:
            return fut.result()
        except Exception as err:  # noqa: BLE001 - e.g. a lost worker
            return err

    def close(self) -> None:
        if self._owns_client:
            self.client.close()


def _dashboard_link(client: Any) -> str | None:
    """The scheduler's dashboard address, None when it serves none."""
    try:
        return client.dashboard_link or None
    except Exception:  # noqa: BLE001 - KeyError: no dashboard service
        return None


def _allowed_failures(client: Any) -> int | None:
    """``distributed.scheduler.allowed-failures`` as the scheduler sees it."""
    import dask.config

    try:
        return int(
            client.run_on_scheduler(dask.config.get, "distributed.scheduler.allowed-failures")
        )
    except Exception:  # noqa: BLE001 - a scheduler that refuses to run functions
        return None


def make_executor(dask=None, workers: int | None = None) -> Executor:
    """A :class:`DaskExecutor` if ``dask`` (a Client or an address) is given, else a
    :class:`LocalExecutor` with ``workers`` processes (None: one per CPU)."""
    if dask is not None and dask != "":
        if workers is not None:
            raise ValueError(
                "workers and dask exclude each other: the Dask cluster decides how many "
                "workers run (give one of --workers and --dask)"
            )
        return DaskExecutor(dask)
    return LocalExecutor(workers)
