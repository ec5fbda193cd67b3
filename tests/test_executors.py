"""Executors: identical records everywhere, faults become records, Ctrl-C resumes."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest

from pkmbench.executors import DaskExecutor, ProcessExecutor, SerialExecutor, make_executor
from pkmbench.runner import BenchmarkConfig, execute, plan

TIMING = {"wall_s", "cpu_s", "objective_s"}


def _strip(recs):
    return sorted(({k: v for k, v in r.items() if k not in TIMING} for r in recs), key=lambda r: r["run_id"])


def _specs():
    return (plan(BenchmarkConfig("toy-sphere", ["toy-random"], seeds=4, budget=60))
            + plan(BenchmarkConfig("crc-eai", ["paper-pso", "paper-ga"], seeds=2, budget=600)))


def _collect(executor, specs):
    return [rec for _, rec in executor.run(execute, specs)]


def test_serial_processes_and_dask_give_identical_records(toy):
    specs = _specs()
    serial = _collect(SerialExecutor(), specs)
    procs = _collect(ProcessExecutor(2), specs)
    dask = _collect(DaskExecutor(2), specs)
    assert len(serial) == len(procs) == len(dask) == len(specs)
    assert _strip(serial) == _strip(procs) == _strip(dask)
    assert all(r["status"] == "ok" for r in serial)


FAULTS = {
    "raise": ({"fail_on_seed": 2}, {"processes": "toy solver failure", "dask": "toy solver failure"}),
    "kill": ({"kill_on_seed": 2}, {"processes": "worker process died (exit code -9)", "dask": "KilledWorker"}),
}


@pytest.mark.parametrize("kind", ["processes", "dask"])
@pytest.mark.parametrize("fault", sorted(FAULTS))
def test_a_raising_task_or_killed_worker_fails_alone(toy, kind, fault):
    option, messages = FAULTS[fault]
    specs = plan(BenchmarkConfig("toy-sphere", ["toy-random"], seeds=4, budget=60,
                                 options={"toy-random": option}))
    ex = ProcessExecutor(2) if kind == "processes" else DaskExecutor(2)
    recs = {r["seed"]: r for r in _collect(ex, specs)}
    assert len(recs) == 4
    assert recs[2]["status"] == "failed" and messages[kind] in recs[2]["message"]
    assert all(recs[k]["status"] == "ok" and recs[k]["nfev"] == 60 for k in (0, 1, 3))


def test_make_executor_choices():
    assert isinstance(make_executor("local", "1"), SerialExecutor)
    assert isinstance(make_executor("local", "auto"), (SerialExecutor, ProcessExecutor))
    assert make_executor("local", "3").jobs == 3
    with pytest.raises(Exception, match="--scheduler is only used with --executor dask"):
        make_executor("local", "2", "tcp://x:1")


def test_ctrl_c_keeps_finished_runs_and_resumes_to_the_same_summary(toy, tmp_path):
    base = [sys.executable, "-m", "pkmbench", "run", "--problem", "toy-sphere", "--solvers", "toy-random",
            "--seeds", "10", "--budget", "60", "--option", "toy-random.sleep=0.1", "--no-plots", "--jobs", "2"]
    ref = subprocess.run(base + ["--out", str(tmp_path / "ref")], capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr
    out = tmp_path / "int"
    proc = subprocess.Popen(base + ["--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    runs = out / "runs.jsonl"
    deadline = time.time() + 60
    while time.time() < deadline and not (runs.exists() and len(runs.read_text().splitlines()) >= 2):
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    kept = len(runs.read_text().splitlines())
    assert 2 <= kept < 10
    assert f"interrupted: {kept} of 10 runs are stored" in err
    res = subprocess.run(base + ["--out", str(out)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and f"{kept} of 10 runs already stored are reused" in res.stdout
    a = json.loads((tmp_path / "ref" / "summary.json").read_text())["solvers"]["toy-random"]
    b = json.loads((out / "summary.json").read_text())["solvers"]["toy-random"]
    for key in ("best", "worst", "mean", "median", "std", "nfev", "feasible_runs", "runs", "best_x"):
        assert a[key] == b[key], key


def test_dask_on_an_existing_cluster_by_address(toy):
    import logging

    from distributed import LocalCluster

    specs = plan(BenchmarkConfig("toy-sphere", ["toy-random"], seeds=3, budget=60))
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        recs = _collect(DaskExecutor(1, scheduler=cluster.scheduler_address), specs)
        assert len(cluster.scheduler.workers) == 1  # pkmbench left the user's cluster running
    assert _strip(recs) == _strip(_collect(SerialExecutor(), specs))
