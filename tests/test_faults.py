"""Fault injection: misbehaving plugins become failed records, alike under every executor.

The plugins live in tests/faultplugins and are installed through their dist-info's
entry points. Every executor runs the same specs; each faulty run must be one failed
record with a clear message, every other run must complete, and the same fault must
give the same status, stop reason and message everywhere.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import pytest

from pkmbench.run.executors import DaskExecutor, ProcessExecutor, SerialExecutor, run_isolated, spec_plugins
from pkmbench.run import BenchmarkConfig, execute, plan
from pkmbench.data.store import ResultsStore
from pkmbench import Instance

from conftest import installed_plugins

FAULTPLUGINS = Path(__file__).parent / "faultplugins"
TIMEOUT = 2.0
MEMORY_MB = 1024

# fault -> (stop reason, words the message must contain)
EXPECTED = {
    "raise": ("failed", "RuntimeError: injected solver failure"),
    "segfault": ("failed", "killed by SIGSEGV (segmentation fault)"),
    "sigkill": ("failed", "killed by SIGKILL"),
    "exit0": ("failed", "exited with code 0 before reporting a result"),
    "sysexit3": ("failed", "the run called sys.exit(3)"),
    "keyboard": ("failed", "the run raised KeyboardInterrupt"),
    "baseexc": ("failed", "Boom: injected BaseException"),
    "hang": ("timeout", "run exceeded the timeout of 2 s"),
    "memory": ("failed", "MemoryError"),
    "nit-str": ("failed", "returned nit='x'"),
    "nit-inf": ("failed", "returned nit=inf"),
}
NONFINITE = {"nan-f": None, "nan-v": None, "inf-f": "f is +inf at a design with violation 0",
             "inf-v": "violation is infinite"}


def _index(rec):
    return rec.get("run_index", rec.get("seed"))


def _specs(problem, solver, options=None, params=None, seeds=2, budget=20):
    """The runs of one solver variant on one instance (the only place that builds specs)."""
    inst = Instance(problem, problem, params or {})
    return list(plan(BenchmarkConfig([inst], [solver], options={solver: options or {}},
                                     seeds=seeds, budget=budget)).specs())


def _all_specs():
    """Two healthy runs, one run per fault, one per kind of non-finite output."""
    specs = _specs("fault-sphere", "fault-solver", seeds=2)
    for fault in EXPECTED:
        specs += _specs("fault-sphere", "fault-solver", {"fault": fault, "on_run": 0}, seeds=1)
    for mode in NONFINITE:
        specs += _specs("fault-nonfinite", "fault-solver", params={"mode": mode}, seeds=1)
    return specs


@pytest.fixture(scope="module")
def faulty():
    """Install the fault plugins for this module (also for Dask workers started in it)."""
    with installed_plugins(FAULTPLUGINS, ("faultplug",)):
        yield


@pytest.fixture(scope="module")
def cluster(faulty):
    """One external cluster for the module: one worker process with two threads."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as c:
        # start the worker's fork server now, so that no timed run pays for it
        warm = _specs("fault-sphere", "fault-solver", seeds=1, budget=5)
        list(DaskExecutor(1, scheduler=c.scheduler_address).run(execute, warm))
        yield c


@pytest.fixture(scope="module")
def outcomes(faulty, cluster):
    """The records of every spec under one isolated job, two jobs and Dask."""
    specs = _all_specs()
    executors = {
        "jobs1": ProcessExecutor(1, timeout=TIMEOUT, memory_mb=MEMORY_MB),
        "jobs2": ProcessExecutor(2, timeout=TIMEOUT, memory_mb=MEMORY_MB),
        "dask": DaskExecutor(1, scheduler=cluster.scheduler_address, timeout=TIMEOUT, memory_mb=MEMORY_MB),
    }
    out = {}
    for name, ex in executors.items():
        got = [(spec, rec) for spec, rec in ex.run(execute, iter(specs))]
        assert len(got) == len(specs), name
        out[name] = {spec.run_id: rec for spec, rec in got}
    return specs, out


@pytest.mark.parametrize("kind", ["jobs1", "jobs2", "dask"])
def test_each_fault_fails_alone_with_a_clear_message(outcomes, kind):
    specs, out = outcomes
    recs = out[kind]
    assert set(recs) == {s.run_id for s in specs}
    for spec in specs:
        rec = recs[spec.run_id]
        fault = spec.options.get("fault", "none")
        if spec.problem == "fault-nonfinite":
            breach = NONFINITE[spec.params["mode"]]
            if breach is None:  # NaN counts as infeasible: the run goes on
                assert rec["status"] == "ok" and rec["nfev"] == 20
                assert rec["x"] is None or rec["x"][0] <= 0.0  # never credited with a NaN design
            else:
                assert rec["status"] == "failed" and breach in rec["message"], rec["message"]
            continue
        if fault == "none":
            assert rec["status"] == "ok", (fault, rec["message"])
            assert rec["nfev"] == 20 and rec["stop_reason"] != "failed"
            continue
        stop, words = EXPECTED[fault]
        assert rec["status"] == "failed", (fault, rec)
        assert rec["stop_reason"] == stop, (fault, rec["stop_reason"])
        if fault == "memory":
            assert "MemoryError" in rec["message"] and f"(memory limit {MEMORY_MB} MB)" in rec["message"]
        else:
            assert words in rec["message"], (fault, rec["message"])


@pytest.mark.parametrize("kind", ["jobs1", "jobs2", "dask"])
def test_a_failed_run_keeps_the_evaluations_it_used(outcomes, kind):
    """Every faulty run committed its fault after its first batch of 5 designs (nit-*: returned then):
    its record says so, however the run ended, under every executor, Dask's launcher's forked runs
    included.

    catches (fails on the code before the shared counter): a run killed by a signal (segfault,
    sigkill), one that exits (exit0) or hangs past the timeout, and one whose BaseException escapes
    the runner (keyboard, baseexc, sysexit3), all recorded with nfev 0; a count published before the
    batch is counted (4 or 0) or not at all."""
    specs, out = outcomes
    for spec in specs:
        fault = spec.options.get("fault", "none")
        if spec.problem != "fault-sphere" or fault == "none":
            continue
        rec = out[kind][spec.run_id]
        assert rec["status"] == "failed"
        assert rec["nfev"] == 5, (fault, rec["nfev"], rec["message"])


def test_the_same_fault_gives_the_same_record_under_every_executor(outcomes):
    specs, out = outcomes
    keys = ("status", "stop_reason", "message", "nfev", "fun", "x", "trace")
    for spec in specs:
        seen = {kind: tuple(json.dumps(recs[spec.run_id][k]) for k in keys) for kind, recs in out.items()}
        assert len(set(seen.values())) == 1, (spec.options, spec.params, seen)


def test_every_record_of_a_faulty_benchmark_is_stored_and_read_back(outcomes, tmp_path):
    specs, out = outcomes
    store = ResultsStore(tmp_path)
    for rec in out["jobs2"].values():
        store.append(rec)
    back = {r["run_id"]: r for r in store.records()}
    assert set(back) == {s.run_id for s in specs} and store.skipped == {"undecodable": 0, "ill-typed": 0}
    assert sum(r["status"] == "failed" for r in back.values()) == len(EXPECTED) + 2  # + the inf modes


def test_run_isolated_returns_the_runs_record_like_in_process(faulty):
    spec = _specs("fault-sphere", "fault-solver", seeds=1)[0]
    direct = execute(spec)
    isolated = run_isolated(execute, spec, timeout=30)
    timing = {"wall_s", "cpu_s", "objective_s"}
    assert {k: v for k, v in isolated.items() if k not in timing} == \
        {k: v for k, v in direct.items() if k not in timing}


def test_a_thread_unsafe_solver_on_a_two_thread_worker_matches_serial(faulty, cluster):
    # fault-unsafe keeps its state in a module global for 0.3 s: two runs sharing a
    # process at once would overwrite each other's (and say so in their message)
    specs = _specs("fault-sphere", "fault-unsafe", seeds=4)
    serial = {s.run_id: r for s, r in SerialExecutor().run(execute, specs)}
    dask = {s.run_id: r for s, r in DaskExecutor(1, scheduler=cluster.scheduler_address).run(execute, specs)}
    assert all(r["message"] == "done" for r in serial.values())
    for rid, rec in dask.items():
        assert rec["message"] == "done" and rec["x"] == serial[rid]["x"] and rec["fun"] == serial[rid]["fun"]
    assert len(dask) == 4 and len(cluster.scheduler.workers) == 1  # pkmbench left the user's cluster running


def test_a_run_on_a_dask_worker_leaves_no_process_behind(faulty, cluster):
    """Under Dask too, a run's process group is killed when it ends normally: the sleeping child
    its solver forked dies (polled). catches: the launcher's runs not in their own group, or their
    group killed only on timeout or crash."""
    from test_executors import _specs as toy_specs, forking_task, leftovers_die

    specs = toy_specs("fault-sphere", ["fault-solver"], 2, 20)
    leftovers_die([rec for _, rec in DaskExecutor(1, scheduler=cluster.scheduler_address).run(forking_task,
                                                                                                specs)])


def _stuck_on_run_0(task, spec, timeout, memory_mb, plugins=()):
    """A worker-side task that blocks its worker thread itself (not its isolated run)."""
    from pkmbench.run.executors.launcher import run_on_worker

    if spec.options["on_run"] == 0:
        time.sleep(3600)
    return run_on_worker(task, spec, timeout, memory_mb, plugins)


#: the runs' timeout in the stuck-worker test: generous, so that the healthy runs finish in it on a
#: busy machine (issue 20, point 11: with 1 s they did not); the watchdog is set apart from it
STUCK_TIMEOUT = 60.0
#: seconds after its submission that a task not returned is given up (1.5 timeout + grace)
STUCK_WATCHDOG = 4.0


class _StuckDask(DaskExecutor):
    remote = staticmethod(_stuck_on_run_0)
    watchdog_grace = STUCK_WATCHDOG - 1.5 * STUCK_TIMEOUT


@pytest.mark.dask
def test_a_stuck_worker_is_restarted_and_the_cluster_goes_on(faulty, cluster):
    """catches: a stuck worker thread waited for forever, or a cluster that takes no work after
    its worker is restarted. (The healthy runs 5 and 6 get 60 s: no bet on a busy machine's speed;
    they must end within the 4 s watchdog of their submission.)"""
    # runs last in this module: it restarts the module's worker
    specs = [_specs("fault-sphere", "fault-solver", {"on_run": k}, seeds=1)[0] for k in (0, 5, 6)]
    stuck = _StuckDask(1, scheduler=cluster.scheduler_address, timeout=STUCK_TIMEOUT)
    stuck.warm([p for spec in specs for p in spec_plugins(spec)])  # as pkmbench run does
    recs = {s.options["on_run"]: r for s, r in stuck.run(execute, specs)}
    assert recs[0]["status"] == "failed" and recs[0]["stop_reason"] == "timeout"
    assert recs[0]["message"] == "run exceeded the timeout of 60 s"
    assert recs[5]["status"] == recs[6]["status"] == "ok", (recs[5]["message"], recs[6]["message"])
    # the restarted worker takes unrelated work again, with both threads
    more = _specs("fault-sphere", "fault-solver", seeds=2)
    assert [r["status"] for _, r in DaskExecutor(1, scheduler=cluster.scheduler_address).run(execute, more)] \
        == ["ok", "ok"]



def _executor(kind, cluster):
    return {"jobs0": lambda: SerialExecutor(), "jobs2": lambda: ProcessExecutor(2),
            "dask": lambda: DaskExecutor(1, scheduler=cluster.scheduler_address)}[kind]()


def test_a_plugin_drawing_from_the_global_rngs_gets_independent_runs_alike_everywhere(faulty, cluster):
    """fault-globalrng reports one draw of np.random and one of random per run (its message).
    catches: runs forked from one parent state (0.2: every run under --jobs 2 drew the same
    values), an executor that seeds otherwise (other values under --jobs 0 or Dask), seeding
    that is not reproducible, or seeding that disturbs the run's own Generator (x and fun
    differ from the solver's seeded stream: compared with a run of fault-solver's sibling)."""
    specs = _specs("fault-sphere", "fault-globalrng", seeds=3, budget=10)
    got = {kind: {s.run_id: r for s, r in _executor(kind, cluster).run(execute, iter(specs))}
           for kind in ("jobs0", "jobs2", "dask")}
    again = {s.run_id: r for s, r in SerialExecutor().run(execute, iter(specs))}
    msgs = [got["jobs0"][s.run_id]["message"] for s in specs]
    assert len(set(msgs)) == 3 and all(len(m.split()) == 2 for m in msgs)
    for kind, recs in got.items():
        assert [recs[s.run_id]["message"] for s in specs] == msgs, kind
        assert [recs[s.run_id]["x"] for s in specs] == [again[s.run_id]["x"] for s in specs], kind
    assert [again[s.run_id]["message"] for s in specs] == msgs
    # the global draws are not the run Generator's first draws (an independent sequence)
    first = [float(s.rng().random()) for s in specs]
    assert not set(first) & {float(m.split()[0]) for m in msgs}


@pytest.mark.parametrize("kind", ["jobs0", "jobs2", pytest.param("dask", marks=pytest.mark.dask)])
def test_nothing_a_run_starts_outlives_it(faulty, cluster, kind):
    """fault-forker's runs leave a child sleeping 30 s and an orphan in a session of its own
    (setsid) that sleeps too; both must be gone once the run has ended (polled, up to 15 s: an
    event; alive, they would sleep 30 s).
    catches: only the process group killed (0.2: the setsid orphan survived every executor),
    nothing killed at all after an in-process run (--jobs 0), or no subreaper in the run's child."""
    from test_executors import _dead, _wait_until

    specs = _specs("fault-sphere", "fault-forker", seeds=2, budget=10)
    recs = [rec for _, rec in _executor(kind, cluster).run(execute, iter(specs))]
    assert [r["status"] for r in recs] == ["ok", "ok"], [r["message"] for r in recs]
    pids = [int(p) for r in recs for p in r["message"].split()]
    assert len(set(pids)) == 4
    _wait_until(lambda: all(_dead(p) for p in pids), 15.0)  # they would sleep 30 s
