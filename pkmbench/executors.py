"""Where runs execute: in this process, in local worker processes, or on a Dask cluster.

Every executor takes the same task function and specs and yields ``(spec, record)``
pairs as runs finish, in completion order. A run's record depends only on its spec,
so the executor never changes a number (only the timing fields).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import signal
import sys
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import wait
from typing import Any

from .errors import ConfigError
from .runner import RunSpec, failed_record

__all__ = ["SerialExecutor", "ProcessExecutor", "DaskExecutor", "make_executor", "usable_cores"]

Task = Callable[[RunSpec], dict[str, Any]]


def usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def limited_task(task: Task, spec: RunSpec) -> dict[str, Any]:
    """Run ``task`` with BLAS/OpenMP pools limited to one thread (one per worker)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return task(spec)


class SerialExecutor:
    """Runs the specs one after the other in this process."""

    name = "serial"

    def run(self, task: Task, specs: Sequence[RunSpec]) -> Iterator[tuple[RunSpec, dict[str, Any]]]:
        for spec in specs:
            yield spec, task(spec)


def _child(conn: Any, task: Task, spec: RunSpec) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C
    try:
        rec = limited_task(task, spec)
    except BaseException as e:  # noqa: BLE001 - anything becomes a record
        rec = failed_record(spec, f"{type(e).__name__}: {e}")
    conn.send(rec)
    conn.close()


class ProcessExecutor:
    """Runs each spec in its own worker process, at most ``jobs`` at a time.

    One process per run (forked, so start-up is cheap) means a worker that dies
    takes only its own run with it: that run gets a failed record naming the exit
    code and the others go on.
    """

    name = "processes"

    def __init__(self, jobs: int) -> None:
        self.jobs = max(1, int(jobs))
        method = "fork" if sys.platform.startswith("linux") else "spawn"
        self.ctx = mp.get_context(method)

    def run(self, task: Task, specs: Sequence[RunSpec]) -> Iterator[tuple[RunSpec, dict[str, Any]]]:
        pending = list(reversed(specs))
        running: dict[Any, tuple[Any, Any, RunSpec]] = {}  # conn -> (process, conn, spec)
        try:
            while pending or running:
                while pending and len(running) < self.jobs:
                    spec = pending.pop()
                    recv, send = self.ctx.Pipe(duplex=False)
                    proc = self.ctx.Process(target=_child, args=(send, task, spec), daemon=True)
                    proc.start()
                    send.close()
                    running[recv] = (proc, recv, spec)
                ready = wait(list(running))
                for conn in ready:
                    proc, _, spec = running.pop(conn)
                    try:
                        rec = conn.recv()
                    except (EOFError, OSError):  # died before sending: join first for its exit code
                        proc.join()
                        rec = failed_record(
                            spec, f"worker process died (exit code {proc.exitcode}) before reporting"
                        )
                    conn.close()
                    proc.join()
                    yield spec, rec
        finally:
            for proc, conn, _ in running.values():
                proc.terminate()
                proc.join()
                conn.close()


class DaskExecutor:
    """Submits each spec as an independent task to a Dask cluster.

    With ``scheduler=None`` a `LocalCluster` of ``jobs`` single-threaded worker
    processes is started and closed by pkmbench; each worker runs one task at a
    time, and a task whose worker dies is not retried (``allowed-failures = 0``):
    it gets a failed record, the rest go on. On an existing cluster
    (``scheduler=ADDRESS``) the cluster's own retry policy applies; a task it gives
    up on gets a failed record the same way.
    """

    name = "dask"

    def __init__(self, jobs: int, scheduler: str | None = None) -> None:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise ConfigError(
                "--executor dask needs the dask extra: pip install 'pkmbench[dask]'"
            ) from None
        self.jobs = max(1, int(jobs))
        self.scheduler = scheduler

    def run(self, task: Task, specs: Sequence[RunSpec]) -> Iterator[tuple[RunSpec, dict[str, Any]]]:
        import dask
        from distributed import Client, LocalCluster, as_completed

        # a run whose worker dies is not retried (allowed-failures 0)
        quiet = logging.getLogger("distributed")
        old_level = quiet.level
        quiet.setLevel(logging.CRITICAL)  # the failed record carries the reason
        with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                              "distributed.worker.daemon": False}):
            cluster = None
            if self.scheduler:
                client = Client(self.scheduler)
            else:
                cluster = LocalCluster(n_workers=self.jobs, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.ERROR)
                client = Client(cluster)
            try:
                # back-pressure: at most one run in flight per worker thread, the next
                # submitted as one finishes, so a dying worker holds no queued runs
                slots = self.jobs if cluster is not None else max(1, sum(client.nthreads().values()))
                pending = list(reversed(specs))
                futures: dict[Any, RunSpec] = {}
                queue = as_completed()

                def submit() -> None:
                    spec = pending.pop()
                    fut = client.submit(limited_task, task, spec, pure=False,
                                        key=f"pkmbench-{spec.run_id}")
                    futures[fut] = spec
                    queue.add(fut)

                for _ in range(min(slots, len(pending))):
                    submit()
                try:
                    for fut in queue:
                        spec = futures.pop(fut)
                        try:
                            rec = fut.result()
                        except Exception as e:  # KilledWorker, lost task, ...
                            rec = failed_record(spec, f"dask task failed: {type(e).__name__}: {e}")
                        if pending:
                            submit()
                        yield spec, rec
                finally:
                    client.cancel(list(futures))
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
                quiet.setLevel(old_level)


def make_executor(kind: str, jobs: int | str, scheduler: str | None = None) -> Any:
    """Build an executor from CLI choices (``jobs`` may be ``"auto"``)."""
    if jobs == "auto":
        n = usable_cores()
    else:
        try:
            n = int(jobs)
        except (TypeError, ValueError):
            raise ConfigError(f"--jobs {jobs!r} is not accepted; expected a positive integer or auto") from None
        if n < 1:
            raise ConfigError(f"--jobs {jobs!r} is not accepted; expected a positive integer or auto")
    if kind == "dask":
        return DaskExecutor(n, scheduler)
    if scheduler:
        raise ConfigError("--scheduler is only used with --executor dask")
    if kind == "local":
        return SerialExecutor() if n == 1 else ProcessExecutor(n)
    raise ConfigError(f"--executor {kind!r} is not accepted; expected local or dask")
