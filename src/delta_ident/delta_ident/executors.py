"""Where expensive evaluations run: a concurrent.futures-style executor.

``make_executor()`` gives local processes by default (one per core), a
thread or serial executor for debugging, or, with a scheduler address, a Dask
distributed cluster (``distributed.Client(address).get_executor()``), for
users whose sweeps outgrow one machine. All have ``submit``/``map`` and are
context managers.
"""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import os


class SerialExecutor(cf.Executor):
    """Runs each call at submit time, in this process (debugging, tests)."""

    def submit(self, fn, /, *args, **kwargs):
        """Call ``fn(*args, **kwargs)`` now; a done future with its result or its exception."""
        future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - delivered through the future
            future.set_exception(exc)
        return future


@contextlib.contextmanager
def make_executor(kind: str = 'process', workers: int | None = None, scheduler: str | None = None):
    """Yield ``(executor, workers)``. kind: process | thread | serial; scheduler: a Dask address."""
    if scheduler:
        from distributed import Client
        client = Client(scheduler)
        try:
            n = max(1, sum(client.nthreads().values()))
            yield client.get_executor(), n
        finally:
            client.close()
        return
    workers = workers or os.cpu_count() or 1
    if kind == 'process':
        import multiprocessing
        # spawn: workers start clean (no copied pybullet clients or ROS contexts)
        with cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('spawn')) as ex:
            yield ex, workers
    elif kind == 'thread':
        with cf.ThreadPoolExecutor(workers) as ex:
            yield ex, workers
    elif kind == 'serial':
        yield SerialExecutor(), 1
    else:
        raise ValueError(f'unknown executor {kind!r}; valid: process, thread, serial (or a Dask scheduler address)')
