"""Dask on a shared cluster: a run cannot poison it, an interrupted client leaves nothing running,
a cluster without workers is said in one line, bad scheduler addresses are refused before anything
is written, and shutdown is quiet (issue 20, points 7 and 10)."""

from __future__ import annotations

import functools
import logging
import os
import signal
import socket
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import invoke
from pkmbench import Solver
from pkmbench.run import execute
from pkmbench.run.executors import DaskExecutor, Terminated
from pkmbench.run.executors.dask import WorkersGone
from pkmbench.run.executors.hooks import clear_interrupt
from test_executors import _children_of, _dead, _specs, _wait_until

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc")


class WorkerKiller(Solver):
    """Kills the Dask worker its run is on (the run's launcher's parent), after noting its pid."""

    name = "worker-killer"
    description = "kills its Dask worker (tests of the lost-worker guard)"
    log = ""

    def _minimize(self, problem, budget, rng):
        launcher = os.getppid()
        with open(f"/proc/{launcher}/stat") as fh:
            worker = int(fh.read().rsplit(")", 1)[1].split()[1])
        with open(self.log, "a") as fh:
            fh.write(f"{worker}\n")
        os.kill(worker, signal.SIGKILL)
        time.sleep(60)  # killed with its worker's launcher
        return {"nit": 0, "message": "the worker survived"}


def _runs_on(worker_pid):
    """The isolated runs going on under a worker: the children of its run launchers."""
    return [run for launcher in _children_of(worker_pid) for run in _children_of(launcher)]


@pytest.fixture(scope="module")
def shared(toy_module):
    """A cluster as a user would start it (scheduler default ``allowed-failures`` = 3), with one
    nanny-restarted worker of two threads; its client, to look at it."""
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 3}):
        with LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=":0",
                          silence_logs=logging.CRITICAL) as cluster, Client(cluster) as client:
            yield cluster, client


@pytest.fixture(scope="module")
def toy_module():
    from conftest import PLUGINS, installed_plugins

    with installed_plugins(PLUGINS, ("toyplug", "broken_plugin")):
        yield


def _worker_pid(client):
    client.wait_for_workers(1, timeout=120)
    return next(iter(client.run(os.getpid).values()))


@pytest.mark.dask
def test_a_run_that_kills_its_worker_costs_one_worker_and_is_one_failed_record(shared, tmp_path):
    """On a scheduler that reschedules a lost worker's task (allowed-failures 3, as on a cluster
    pkmbench did not start), a run that kills its worker kills it once and is one failed record
    saying so.

    catches: the guard only in the client's config (0.2: the task rescheduled and the worker killed
    four times before KilledWorker), a silent retry of the lost run (a second pid in the log)."""
    cluster, client = shared
    first = _worker_pid(client)
    killer = WorkerKiller()
    killer.log = str(tmp_path / "killed.log")
    ex = DaskExecutor(1, scheduler=cluster.scheduler_address)
    recs = [rec for _, rec in ex.run(functools.partial(execute, solver=killer),
                                     _specs("toy-sphere", ["toy-random"], 1, 20))]
    assert Path(killer.log).read_text().split() == [str(first)]  # killed once, never run again
    assert [(r["status"], r["message"]) for r in recs] == [
        ("failed", "the Dask worker running this run was lost (RunLost); not retried")]
    assert _worker_pid(client) != first  # restarted by its nanny (the next test waits for it)


@pytest.mark.dask
def test_an_interrupted_client_leaves_no_run_occupying_a_worker(shared):
    """Ctrl-C or SIGTERM (`Terminated`) while a run hangs on an external cluster: the run's process is
    killed on the worker, which is free again at once, and the interruption propagates.

    catches: futures only cancelled (0.2: Dask does not stop a running task, so the hung run kept its
    worker thread for its whole sleep), the interruption swallowed."""
    cluster, client = shared
    worker = _worker_pid(client)
    hang = _specs("toy-sphere", ["toy-random"], 1, 1000, {"toy-random": {"sleep": 600.0}})
    quick = _specs("toy-sphere", ["toy-random"], 1, 20)
    hung: list[int] = []

    def specs():
        yield hang[0]
        yield quick[0]
        # asked for a third spec: the quick run has ended (and its process with it)
        _wait_until(lambda: len(_runs_on(worker)) == 1)
        hung.extend(_runs_on(worker))
        raise Terminated()

    got = []
    with pytest.raises(Terminated):
        for spec, rec in DaskExecutor(1, scheduler=cluster.scheduler_address).run(execute, specs()):
            got.append(rec["status"])
    assert got == ["ok"] and len(hung) == 1  # the finished run is yielded before the interruption
    _wait_until(lambda: _dead(hung[0]), 30)
    _wait_until(lambda: _runs_on(worker) == [], 30)
    assert _worker_pid(client) == worker  # the worker itself was not touched


@pytest.mark.dask
def test_a_sigterm_while_a_record_is_stored_waits_for_the_next_check(shared):
    """SIGTERM arriving while the consumer of the Dask executor handles a record (the CLI storing
    it) only sets the flag, as under the local executors: the handling completes, then the executor
    raises `Terminated` at its loop's next check, within a poll, and stores nothing more.

    catches (fails on the code before this fix): ``sigterm_raises``, whose handler raised
    `Terminated` at once, in the middle of the consumer's storing of the record."""
    cluster, client = shared
    _worker_pid(client)  # the worker (restarted by an earlier test) is back
    specs = _specs("toy-sphere", ["toy-random"], 3, 20)
    stored: list[str] = []
    t0 = None
    runs = DaskExecutor(1, scheduler=cluster.scheduler_address).run(execute, iter(specs))
    with pytest.raises(Terminated):
        for spec, rec in runs:
            if not stored:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.2)  # a store that takes a while: the signal arrives during it
                t0 = time.monotonic()
            stored.append(rec["status"])
    clear_interrupt()  # handled (as `execute_plan` does): nothing pending for the next test
    assert stored == ["ok"]  # the first record's handling completed; no later one was handled
    assert time.monotonic() - t0 < DaskExecutor.poll + 5.0


@pytest.fixture
def workerless():
    """A scheduler with no worker (all gone, or none ever came), started here."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, processes=True, dashboard_address=":0",
                      silence_logs=logging.CRITICAL) as cluster:
        yield cluster


@pytest.mark.dask
def test_with_every_worker_gone_the_client_stops_in_one_line(toy_module, workerless):
    """Runs pending on a scheduler that has no worker: after ``no_worker_wait`` the benchmark stops
    with `WorkersGone` (one line saying so, and that the stored runs are kept) instead of waiting.
    (No worker at all is the state "every worker gone" leads to; the scheduler holds the task for a
    worker that never comes either way.)

    catches: 0.2's endless wait (the thread still running after 60 s), a stop without the line,
    "1 runs in flight are" (the grammar before this fix)."""
    ex = DaskExecutor(1, scheduler=workerless.scheduler_address)
    ex.no_worker_wait, ex.poll = 0.3, 0.05
    outcome: dict[str, BaseException] = {}

    def drive():
        try:
            list(ex.run(execute, _specs("toy-sphere", ["toy-random"], 2, 20)))
        except BaseException as e:  # noqa: BLE001 - looked at below
            outcome["error"] = e

    th = threading.Thread(target=drive, daemon=True)
    th.start()
    th.join(60)
    assert not th.is_alive(), "the client still waits"
    err = outcome.get("error")
    assert isinstance(err, WorkersGone), err
    assert str(err) == (f"no Dask worker has been connected to {workerless.scheduler_address} for 0.3 s; "
                        "1 run in flight is not stored; the stored runs are kept: run the same command "
                        "again to resume once workers are back")


@pytest.fixture
def listener():
    """A TCP port where something listens (and never speaks)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


@pytest.mark.parametrize("scheme, words", [
    ("tls", "a tls:// scheduler needs the client's TLS certificates in Dask's configuration"),
    ("ws", "the ws:// scheme is not supported"),
])
def test_an_unusable_scheduler_address_is_one_line_and_exit_2_before_anything_is_written(
        toy_module, listener, tmp_path, capsys, scheme, words):
    """``--scheduler tls://...`` without TLS settings (or a scheme pkmbench does not support), with a
    port that is open: one line, exit status 2, no results directory. (No cluster: not `dask`.)

    catches: 0.2's port-only check for non-tcp schemes (the manifest written, then a 64-line
    traceback from the client)."""
    out = tmp_path / "res"
    address = f"{scheme}://127.0.0.1:{listener}"
    code, _, err = invoke(capsys, "run", "--problem", "toy-sphere", "--solvers", "toy-random", "--seeds", "1",
                          "--budget", "20", "--executor", "dask", "--scheduler", address, "--no-plots",
                          "--out", str(out))
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"pkmbench: error: --scheduler '{address}': {words}"), err
    assert not out.exists()


def test_a_run_that_kills_its_launcher_runs_once_and_is_one_failed_record(tmp_path, monkeypatch):
    """A run that kills the run launcher it was forked from (the Dask task's side, in this thread,
    no cluster needed) is one failed record saying so, and runs once: the launcher acknowledged the
    run ("started") before forking it, so its death is the run's end, not a lost launcher to retry.
    The next run gets a new launcher and succeeds.

    catches (fails on the code before the acknowledgement): a launcher death during a run retried
    as if the launcher had died between runs (the run ran twice, killing two launchers)."""
    from conftest import installed_plugins
    from pkmbench.run.executors import launcher
    from test_faults import FAULTPLUGINS, _specs as fault_specs

    mark = tmp_path / "starts"
    monkeypatch.setenv("FAULTPLUG_MARK", str(mark))
    with installed_plugins(FAULTPLUGINS, ("faultplug",)):
        launcher._discard()  # a launcher of this thread's own, started with the variable above
        try:
            (spec,) = fault_specs("fault-sphere", "fault-launcher-killer", seeds=1)
            rec = launcher.run_on_worker(execute, spec, 20.0, None)
            (ok,) = fault_specs("fault-sphere", "fault-solver", seeds=1)
            after = launcher.run_on_worker(execute, ok, 20.0, None)
        finally:
            launcher._discard()
    assert len(mark.read_text().split()) == 1  # the run started once
    assert rec["status"] == "failed" and rec["nfev"] == 0
    assert "the run launcher on the Dask worker died during the run" in rec["message"]
    assert "not retried" in rec["message"]
    assert after["status"] == "ok" and after["nfev"] == 20
