"""Where the runs of a study execute: a local process pool, or a Dask cluster.

Both expose the same three calls, so sweeps and optimisations do not care:

* ``submit(fn, *args) -> handle``
* ``as_completed(handles)``: iterate over handles as they finish
* ``result(handle)``: the return value (or the exception it raised)

``make_executor(workers=None, scheduler=None)``: with ``scheduler`` (an address such as
``tcp://10.0.0.5:8786``) a :class:`distributed.Client` to that scheduler; otherwise a
``ProcessPoolExecutor`` with ``workers`` processes (default: all cores). Worker
processes start with the ``spawn`` method, so each imports legsim and MuJoCo afresh.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent import futures

from legsim.processes import in_spawned_process

__all__ = ["make_executor", "LocalExecutor", "DaskExecutor", "exit_with_parent"]


def exit_with_parent(parent: int, every: float = 1.0) -> None:
    """In a worker process: exit when the process that started it is gone (no orphans after a kill -9)."""
    import threading
    import time

    def watch() -> None:
        while True:
            time.sleep(every)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="legsim-parent-watch").start()


class _Executor:
    """Context-manager plumbing shared by the executors (``close`` on exit)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class LocalExecutor(_Executor):
    """A pool of local worker processes."""

    kind = "local"

    def __init__(self, workers: int | None = None):
        if in_spawned_process():
            from legsim.errors import LegsimError

            raise LegsimError(
                "a study was started inside one of its own worker processes: worker processes are spawned and "
                "re-import the script that started them, so put the code that runs the study under "
                '`if __name__ == "__main__":`'
            )
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        #: the pool's size: what was asked, at most one process per core (a simulation is CPU-bound, so
        #: more only contend); the pool starts them as points arrive, so a short study starts fewer
        self.workers = min(workers or cores, cores)
        self.requested = workers
        self._pool = self._new_pool()

    def _new_pool(self) -> futures.ProcessPoolExecutor:
        return futures.ProcessPoolExecutor(
            self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=exit_with_parent,
            initargs=(os.getpid(),),
        )

    def restart(self) -> bool:
        """A fresh pool after a worker died (the broken pool fails every task it still held);
        True: the lost points can be tried again."""
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()
        return True

    def submit(self, fn, *args):
        return self._pool.submit(fn, *args)

    def as_completed(self, handles):
        return futures.as_completed(handles)

    def result(self, handle):
        return handle.result()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)

    def describe(self) -> str:
        capped = (
            f" ({self.requested} asked for: one per core)" if self.requested and self.requested > self.workers else ""
        )
        return f"{self.workers} local worker process{'es' if self.workers != 1 else ''}{capped}"


#: how long a study waits for a Dask worker after losing one, s
DASK_WORKER_WAIT = 60.0


class DaskExecutor(_Executor):
    """Runs on an existing Dask distributed cluster."""

    kind = "dask"

    def __init__(self, address: str):
        from legsim.errors import LegsimError
        from legsim.extras import require

        Client = require("distributed", "cluster", "a Dask scheduler (--scheduler)").Client

        try:
            self._client = Client(address, timeout=5)
        except ValueError as e:  # (not an address at all)
            raise LegsimError(
                f"--scheduler {address!r}: not a Dask scheduler address ({e}); give one such as tcp://10.0.0.5:8786"
            ) from None
        except OSError as e:
            raise LegsimError(
                f"cannot reach the Dask scheduler at {address}: {e}; start one with `dask scheduler` and "
                "workers with `dask worker ADDRESS` (see the README)"
            ) from None
        self.address = address

    @property
    def workers(self) -> int:
        info = self._client.scheduler_info()
        return sum(w.get("nthreads", 1) for w in info.get("workers", {}).values())

    def restart(self) -> bool:
        """After Dask gave up on a task (``KilledWorker``: its workers died ``allowed-failures``
        times): wait up to ``DASK_WORKER_WAIT`` s for a live worker (a nanny restarts dead ones);
        True if there is one to try the lost points again on."""
        try:
            self._client.wait_for_workers(1, timeout=DASK_WORKER_WAIT)
        except Exception:  # (distributed raises TimeoutError, or OSError when the scheduler is gone)
            return False
        return True

    def submit(self, fn, *args):
        return self._client.submit(fn, *args, pure=False)

    def as_completed(self, handles):
        from distributed import as_completed

        return as_completed(handles)

    def result(self, handle):
        return handle.result()

    def close(self) -> None:
        self._client.close()

    def describe(self) -> str:
        return f"Dask scheduler {self.address} ({self.workers} worker threads)"


def make_executor(workers: int | None = None, scheduler: str | None = None):
    """A :class:`DaskExecutor` if ``scheduler`` is given, else a :class:`LocalExecutor`."""
    if scheduler:
        return DaskExecutor(scheduler)
    return LocalExecutor(workers)
