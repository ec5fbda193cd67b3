"""Executors: identical records everywhere, isolation by default, clean ends, checked schedulers."""

from __future__ import annotations

import functools
import http.server
import json
import logging
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import pytest

from conftest import invoke
from pkmbench.errors import ConfigError
from pkmbench.run.executors import (DaskExecutor, ProcessExecutor, SerialExecutor, check_scheduler,
                                make_executor, spec_plugins)
from pkmbench.run import BenchmarkConfig, execute, plan
from pkmbench.data.store import ResultsStore
from pkmbench import Instance, Solver

TIMING = {"wall_s", "cpu_s", "objective_s"}
PLUGINS = Path(__file__).parent / "plugins"


def _strip(recs):
    return sorted(({k: v for k, v in r.items() if k not in TIMING} for r in recs), key=lambda r: r["run_id"])


def _specs(problem, solvers, seeds, budget, options=None):
    """The runs of ``solvers`` on one instance (the only place that builds specs)."""
    cfg = BenchmarkConfig([Instance(problem, problem)], solvers, options=options or {}, seeds=seeds,
                          budget=budget)
    return list(plan(cfg).specs())


def _collect(executor, specs):
    """The records of ``specs``, the executor warmed first with their plugins (as `pkmbench run` does)."""
    plugins = {json.dumps(p, sort_keys=True): p for spec in specs for p in spec_plugins(spec)}
    executor.warm(list(plugins.values()))
    return [rec for _, rec in executor.run(execute, specs)]


def _failures(recs):
    return [(r["solver"], r["run_index"], r["message"]) for r in recs if r["status"] != "ok"]


def _builtin_solvers():
    """Every single-objective solver pkmbench itself registers (new built-ins are covered without
    editing this); the multi-objective ones have their own determinism tests (test_mo_solvers.py)."""
    import pkmbench

    classes = pkmbench.solvers.load_all()
    return sorted(n for n, d in pkmbench.solvers.dists.items()
                  if d.startswith("pkmbench==") and not classes[n].multiobjective
                  and n not in CONSTRAINED)


#: solvers left out of the identity test: none. The multistart constrained ones (scipy-slsqp, ...) were
#: left out while their records differed between executors (scipy-slsqp on crc-eai: fun 1.0324 against
#: 1.0100): scipy's own OpenBLAS, loaded by numba's compiler after the runner's threadpool_limits(1),
#: ran two threads when a kernel was compiled during the run (`pkmbench.run.runner.one_thread` now
#: starts every library loaded later with one thread; test_a_blas_library_loaded_during_a_run_has_one_thread)
CONSTRAINED: set[str] = set()
#: the constrained solvers that are slow per run (their local solves; up to 2 s at 240 evaluations
#: under load): one start each (a local solve from its first evaluations on, the part whose BLAS
#: sums differed), fewer evaluations still for the three slowest (nlopt-ccsaq: about 1.6 s per run
#: under load whatever its budget, from 20 evaluations on)
LOCAL_SOLVERS = ("scipy-slsqp", "scipy-trust-constr", "scipy-cobyqa", "scipy-cobyla", "nlopt-slsqp",
                 "nlopt-ccsaq", "nlopt-cobyla", "nlopt-auglag")
SLOWEST = {"scipy-cobyqa": 20, "nlopt-ccsaq": 20, "scipy-cobyla": 40}
#: nlopt-ccsaq on hexapod (34 constraints): on crc-eai its first CCSA step alone (the dual of 171
#: constraints and the per-point values, inside nlopt's C code) is 1.6 CPU s per run whatever the
#: budget, 5 ms on hexapod, where its 20 evaluations reach a feasible design (f 6.95); the adapter,
#: multistart and nlopt paths a record could pick process state up on are the same on both
ON_HEXAPOD = {"nlopt-ccsaq"}


@contextmanager
def _port_taken(port):
    """Hold ``port`` on every interface (if someone else holds it already, it is taken anyway)."""
    s = socket.socket()
    try:
        s.bind(("", port))
        s.listen()
    except OSError:
        pass
    try:
        yield
    finally:
        s.close()


@pytest.mark.dask
def test_in_process_isolated_dask_and_threaded_dask_give_identical_records(toy, capfd):
    """Every built-in solver's record is the same in-process, isolated (one and two jobs) and on the
    cluster pkmbench starts (each run forked from a freshly started launcher on a worker process).
    A user's cluster with one two-thread worker (two launchers in one worker, two runs at once, the
    cluster left running) is tests/test_faults.py's module cluster, where runs of a solver that keeps
    its state in a module global match the serial ones (what a threaded worker adds is the same code
    whatever the solver).

    Each solver's own Dask path (warmed in a fresh launcher, forked, its record shipped back) is
    the same on every cluster and is covered in full on pkmbench's cluster (one worker: a second
    worker process adds two more start-ups and full warm-ups of every solver backend, and nothing a
    solver could depend on: its run is a forked child either way).

    The cluster pkmbench starts prints nothing, from start to shutdown, even while port 8787 (Dask's
    default dashboard port) is taken: no "Port 8787 is already in use" warning, no worker logs or
    heartbeat tracebacks on stderr.

    catches: a record that depends on the executor (a solver drawing on state of the process it is
    forked from, a record altered in transit), 0.2's port warning (its scheduler's HTTP server on 8787)."""
    builtins = _builtin_solvers()
    assert len(builtins) >= 21
    # NGOpt at half the budget (its metamodel makes it 2 s at 240 evaluations, the others 0.02 to 0.3 s)
    slow = "nevergrad-ngopt"
    local = [s for s in builtins if s in LOCAL_SOLVERS]
    assert len(local) == len(LOCAL_SOLVERS)  # the constrained multistart solvers are covered
    one_start = {s: {"starts": 1} for s in local}
    specs = (_specs("crc-eai", [s for s in builtins if s != slow and s not in local], 1, 240)
             + _specs("crc-eai", [slow], 1, 120)
             + [sp for s in local for sp in _specs("hexapod" if s in ON_HEXAPOD else "crc-eai", [s], 1,
                                                   SLOWEST.get(s, 120), {s: one_start[s]})]
             + _specs("toy-sphere", ["toy-random"], 3, 60))
    sample = [s for s in specs if s.solver in ("toy-random", "paper-nms", "scipy-de")]
    assert len(sample) == 5
    serial = _collect(SerialExecutor(), specs)
    # one job on the sample (the same executor class as two jobs: what one job adds is the order)
    results = {"isolated, 1 job": _collect(ProcessExecutor(1), sample),
               "isolated, 2 jobs": _collect(ProcessExecutor(2), specs)}
    capfd.readouterr()
    with _port_taken(8787), warnings.catch_warnings(record=True) as warned:
        warnings.simplefilter("always")
        results["dask, pkmbench's cluster"] = _collect(DaskExecutor(1), specs)
    # quiet from start to shutdown, also with Dask's default dashboard port taken (issue 20)
    assert [str(w.message) for w in warned if issubclass(w.category, UserWarning)] == []
    assert capfd.readouterr().err == ""
    assert _failures(serial) == [] and len(serial) == len(specs)
    by_id = {r["run_id"]: r for r in serial}
    for name, recs in results.items():
        assert _failures(recs) == [], name
        assert _strip(recs) == _strip([by_id[r["run_id"]] for r in recs]), name
        assert len(recs) == (len(sample) if name == "isolated, 1 job" else len(specs)), name


@pytest.mark.slow
def test_specs_are_consumed_lazily(toy):
    pulled = []

    def specs():
        for spec in _specs("toy-sphere", ["toy-random"], 6, 20):
            pulled.append(spec)
            yield spec

    runs = ProcessExecutor(2).run(execute, specs())
    next(runs)
    assert len(pulled) <= 3  # two in flight and the one started when the first finished
    assert len(list(runs)) == 5 and len(pulled) == 6


def test_make_executor_choices():
    assert isinstance(make_executor("local", "1"), ProcessExecutor)  # isolated by default
    assert isinstance(make_executor("local", "0"), SerialExecutor)
    assert isinstance(make_executor("local", "auto"), ProcessExecutor)
    ex = make_executor("local", "3", timeout="2.5", memory_mb="512")
    assert (ex.jobs, ex.timeout, ex.memory_mb) == (3, 2.5, 512)
    with pytest.raises(ConfigError, match="--scheduler is only used with --executor dask"):
        make_executor("local", "2", "tcp://x:1")
    for jobs in ("-1", "two", "1.5"):
        with pytest.raises(ConfigError, match=rf"--jobs '{jobs}' is not accepted; expected an integer >= 0"):
            make_executor("local", jobs)
    for bad in ("0", "-3", "nan", "inf", "soon"):
        with pytest.raises(ConfigError, match=rf"--timeout '{bad}' is not accepted"):
            make_executor("local", "1", timeout=bad)
    with pytest.raises(ConfigError, match="not available with --jobs 0"):
        make_executor("local", "0", timeout=5)
    with pytest.raises(ConfigError, match="--jobs 0 .* only accepted with --executor local"):
        make_executor("dask", "0")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("address, words", [
    ("tcp://127.0.0.1:notaport", "is not a valid address"),
    ("nonsense://x:1", "is not a valid address (unknown address scheme"),
    ("127.0.0.1", "is not a valid address (missing port number"),
])
@pytest.mark.slow
def test_a_malformed_scheduler_address_is_one_clear_line(address, words):
    with pytest.raises(ConfigError) as info:
        check_scheduler(address)
    assert str(info.value).startswith(f"--scheduler {address!r} {words}")


def test_a_scheduler_address_where_nothing_listens_is_refused():
    addr = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(ConfigError, match="nothing is listening there"):
        make_executor("dask", "1", scheduler=addr)


@pytest.mark.slow
def test_an_http_server_is_not_taken_for_a_scheduler():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    th = threading.Thread(target=server.serve_forever, daemon=True)
    th.start()
    try:
        addr = f"tcp://127.0.0.1:{server.server_address[1]}"
        with pytest.raises(ConfigError, match=r"does not answer as a Dask scheduler within 2 s"):
            check_scheduler(addr, timeout=2.0)
    finally:
        server.shutdown()
        server.server_close()


_PARENT = textwrap.dedent("""
    import multiprocessing as mp, sys
    from pkmbench.run.executors import ProcessExecutor, Terminated
    from pkmbench.run import BenchmarkConfig, execute, plan
    from pkmbench import Instance

    cfg = BenchmarkConfig([Instance("toy-sphere", "toy-sphere")], ["toy-random"], seeds=6, budget=100000,
                          options={"toy-random": {"sleep": 0.5}})
    try:
        for _ in ProcessExecutor(2).run(execute, plan(cfg).specs()):
            pass
    except Terminated:
        sys.exit(143)
""")


def _dead(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")  # a zombie is dead
    except FileNotFoundError:
        return True


def _wait_until(condition, seconds=60.0):
    """Poll ``condition`` until it holds (an event, not a fixed sleep); fail after ``seconds``."""
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "the condition did not come true"
        time.sleep(0.02)


def _children_of(pid):
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc and PR_SET_PDEATHSIG")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
@pytest.mark.slow
def test_the_runs_die_with_their_parent(toy, tmp_path, sig):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(PLUGINS), os.environ.get("PYTHONPATH", "")])}
    parent = subprocess.Popen([sys.executable, "-c", _PARENT], env=env, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        kids = []
        while len(kids) < 2 and time.monotonic() < deadline and parent.poll() is None:
            time.sleep(0.05)
            kids = _children_of(parent.pid)
        assert len(kids) == 2, parent.stderr.read() if parent.poll() is not None else kids
        parent.send_signal(sig)
        parent.wait(30)
        deadline = time.monotonic() + 30
        while not all(_dead(k) for k in kids) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert all(_dead(k) for k in kids)
        assert parent.returncode == (143 if sig == signal.SIGTERM else -signal.SIGKILL)
    finally:
        if parent.poll() is None:
            parent.kill()


@pytest.mark.slow
def test_ctrl_c_keeps_finished_runs_and_resumes_to_the_same_summary(toy, tmp_path):
    base = [sys.executable, "-m", "pkmbench", "run", "--problem", "toy-sphere", "--solvers", "toy-random",
            "--seeds", "10", "--budget", "60", "--option", "toy-random.sleep=0.1", "--no-plots",
            "--jobs", "2"]
    ref = subprocess.run(base + ["--out", str(tmp_path / "ref")], capture_output=True, text=True, timeout=300)
    assert ref.returncode == 0, ref.stderr
    out = tmp_path / "int"
    proc = subprocess.Popen(base + ["--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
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
    def summary(d):
        inst = json.loads((d / "summary.json").read_text())["instances"]["toy-sphere"]
        return inst["solvers"]["toy-random"]

    a, b = summary(tmp_path / "ref"), summary(out)
    for key in ("best", "worst", "mean", "median", "std", "nfev", "feasible_runs", "runs", "best_x"):
        assert a[key] == b[key], key


class _Spec:
    solver = "paper-pso"


def test_progress_in_a_log_is_a_line_per_run_at_most_every_interval_with_an_eta():
    from io import StringIO

    from pkmbench.cli.progress import Progress

    now = [0.0]
    out = StringIO()
    p = Progress(6, reused=2, stream=out, live=False, interval=10, clock=lambda: now[0])
    for t, status in ((4, "ok"), (8, "ok"), (16, "failed"), (30, "ok")):
        now[0] = t
        p(_Spec, {"status": status, "message": "boom"})
    p.close()
    # ETA = elapsed / runs done here x runs left: 4/1 x 3 = 12 s; 16/3 x 1 = 5.3 s; 0 at the end
    assert out.getvalue().splitlines() == [
        "  3/6 runs  paper-pso  4 s elapsed, ETA 12 s",  # t = 8 is within 10 s of it: no line
        "  5/6 runs (1 failed)  paper-pso  16 s elapsed, ETA 5 s  [failed: boom]",
        "  6/6 runs (1 failed)  paper-pso  30 s elapsed, ETA 0 s",
    ]


def test_progress_on_a_terminal_rewrites_one_line():
    from io import StringIO

    from pkmbench.cli.progress import Progress, format_duration

    now = [0.0]
    out = StringIO()
    p = Progress(130, stream=out, live=True, clock=lambda: now[0])
    now[0] = 65.0
    p(_Spec, {"status": "ok"})
    now[0] = 7300.0
    p(_Spec, {"status": "ok"})
    p.close()
    first = "1/130 runs  paper-pso  1 min 05 s elapsed, ETA 2 h 20 min"  # 65 x 129 = 8385 s = 139.75 min
    second = "2/130 runs  paper-pso  2 h 02 min elapsed, ETA 129 h 47 min"  # 3650 x 128 s = 7786.7 min
    assert out.getvalue() == f"\r  {first}\r  {second}\n"
    assert [format_duration(s) for s in (0.4, 59, 61, 3600)] == ["0 s", "59 s", "1 min 01 s", "1 h 00 min"]


@pytest.mark.slow
def test_a_third_party_solver_warm_hook_runs_isolated_never_in_the_parent(toy, tmp_path, capsys,
                                                                          monkeypatch):
    """A plugin's ``warm()`` is plugin code: it runs once per plugin name in an isolated child
    (with a run's limits), never in the benchmark's own process; the runs are forked from the
    parent, so they start cold.

    catches: warming a third-party plugin in the parent (the 0.2 behaviour, outside isolation),
    warming it once per variant or per run, or skipping the isolated check altogether."""
    log = tmp_path / "warm.log"
    monkeypatch.setenv("TOY_WARM_LOG", str(log))
    code, _, err = invoke(capsys, "run", "--problem", "toy-sphere", "--solvers", "toy-random", "--seeds", "4",
                          "--option", "toy-random.batch=5,10", "--budget", "40", "--jobs", "2", "--no-plots",
                          "--out", str(tmp_path / "res"))
    assert code == 0, err
    pids = log.read_text().split()
    assert len(pids) == 1 and pids[0] != str(os.getpid())  # once, in a child
    msgs = [r["message"] for r in ResultsStore(tmp_path / "res").records()]
    assert msgs == ["done; warmed in None"] * 8  # no run inherited a warm-up


@pytest.mark.dask
def test_dask_workers_warm_every_plugin_of_the_benchmark_before_its_runs(toy, tmp_path, capsys,
                                                                         monkeypatch):
    """Each worker's run launcher warms the benchmark's plugins (not only its first run's), once per
    plugin name, and nothing is warmed here; a long-lived cluster given a benchmark with a plugin
    its launcher has not warmed warms it in that same launcher before the plugin's first run; a
    killed launcher is noticed, and the next one warms everything before its first run.

    catches: warming in the client or in each run (another pid), warming only the first run's
    plugins, warming a variant per parameter set (two lines), a new plugin run cold or warmed by
    a restarted launcher (a pid that is not the first launcher's), a dead launcher kept or
    replaced by one that runs cold ("warmed in None")."""
    from distributed import Client, LocalCluster

    log = tmp_path / "warm.log"
    monkeypatch.setenv("TOY_WARM_LOG", str(log))  # before the worker starts: it inherits it
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.CRITICAL) as cluster:
        def run(solvers, batches, out):
            option = ["--option", f"toy-random.batch={batches}"] if batches else []
            code, _, err = invoke(capsys, "run", "--problem", "toy-sphere", "--solvers", solvers,
                                  "--seeds", "2", *option, "--budget", "40", "--executor", "dask",
                                  "--scheduler", cluster.scheduler_address, "--no-plots",
                                  "--out", str(tmp_path / out))
            assert code == 0, err
            return [r["message"] for r in ResultsStore(tmp_path / out).records() if r["solver"] == "toy-random"]

        with Client(cluster) as client:
            worker = next(iter(client.run(os.getpid).values()))
        assert run("paper-nms", "", "a") == []  # a benchmark without toy-random starts the launcher
        assert not log.exists()
        launchers = _children_of(worker)
        assert len(launchers) == 1
        second = run("toy-random", "5,10", "b")  # a solver that launcher has not warmed
        assert log.read_text().split() == [str(launchers[0])]  # warmed there, once for both variants
        assert second == [f"done; warmed in {launchers[0]}"] * 4
        assert run("toy-random", "20", "c") == [f"done; warmed in {launchers[0]}"] * 2  # still warm
        assert log.read_text().split() == [str(launchers[0])]
        os.kill(launchers[0], signal.SIGKILL)
        _wait_until(lambda: _dead(launchers[0]))
        fourth = run("toy-random", "5", "d")
        pids = log.read_text().split()
        assert len(pids) == 2 and pids[1] not in (str(launchers[0]), str(os.getpid()))
        assert _children_of(worker) == [int(pids[1])]  # the dead launcher reaped, one new one
        assert fourth == [f"done; warmed in {pids[1]}"] * 2


def test_finished_runs_are_yielded_before_a_failure_to_start_the_next(toy):
    """A failure while starting runs (no fork left, Ctrl-C) never loses a finished run's record."""
    specs = _specs("toy-sphere", ["toy-random"], 3, 20)

    def flaky():
        yield from specs[:2]
        raise OSError("Resource temporarily unavailable (fork)")

    got = []
    with pytest.raises(OSError, match="fork"):
        for spec, rec in ProcessExecutor(1).run(execute, flaky()):
            got.append((spec.run_id, rec["status"]))
    assert got == [(specs[0].run_id, "ok"), (specs[1].run_id, "ok")]


class ForkingSolver(Solver):
    """Evaluates one batch, forks a child that sleeps 30 s, and returns the child's pid as its message."""

    name = "forking"
    description = "leaves a sleeping child behind (tests of the process-group kill)"

    def _minimize(self, problem, budget, rng):
        problem.evaluate(rng.uniform(problem.lower, problem.upper, (4, problem.dim)))
        pid = os.fork()
        if pid == 0:  # the grandchild: in the run's process group, outliving the run unless killed
            try:
                time.sleep(30)
            finally:
                os._exit(0)
        return {"nit": 1, "message": str(pid)}


forking_task = functools.partial(execute, solver=ForkingSolver())


def leftovers_die(records, seconds=15.0):
    """Every run's forked child (its pid in the message) has died within ``seconds`` of the run's
    end (polled: a child not killed sleeps 30 s); the records are ok."""
    pids = [int(r["message"]) for r in records]
    assert [r["status"] for r in records] == ["ok"] * len(records) and len(set(pids)) == len(pids)
    _wait_until(lambda: all(_dead(p) for p in pids), seconds)


@pytest.mark.parametrize("jobs", [1, 2])
@pytest.mark.slow
def test_a_run_leaves_no_process_behind_when_it_ends_normally(toy, jobs):
    """A run that ends with a record (not by a timeout or death) has its whole process group
    killed: the sleeping child its solver forked dies at once. catches: a group killed only on
    timeout or crash, a group kill skipped for runs that sent their record."""
    specs = _specs("toy-sphere", ["toy-random"], 3, 20)
    leftovers_die([rec for _, rec in ProcessExecutor(jobs).run(forking_task, specs)])


_BLAS_LOADED_IN_A_RUN = textwrap.dedent('''
    import json, os, sys
    import numpy as np
    from threadpoolctl import threadpool_info
    from pkmbench import Problem, Solver, Variable
    from pkmbench.run import execute
    from pkmbench.run.plan import RunSpec

    class Sphere(Problem):
        name = "blas-sphere"
        description = "sphere"
        parameters = {}
        def _variables(self):
            return [Variable("x0", -1.0, 1.0), Variable("x1", -1.0, 1.0)]
        def _evaluate(self, X):
            return (X ** 2).sum(axis=1), np.zeros(len(X))

    class LoadsBlas(Solver):
        """Loads a BLAS library during its run (as numba's compiler loads scipy's), says its threads."""
        name = "blas-loader"
        description = "loads scipy.linalg in its run"
        options = {}
        def _minimize(self, problem, budget, rng):
            problem.evaluate(np.zeros((1, 2)))
            before = {i["filepath"] for i in threadpool_info()}
            import scipy.linalg  # noqa: F401
            new = [i for i in threadpool_info() if i["filepath"] not in before]
            return {"nit": 1, "message": json.dumps([[i["filepath"], i["num_threads"]] for i in new])}

    spec = RunSpec("blas-sphere", "blas-sphere", {}, "blas-loader", {}, 0, 1, 1)
    rec = execute(spec, Sphere(), LoadsBlas())
    print(json.dumps({"loaded": json.loads(rec["message"]) if rec["status"] == "ok" else rec["message"],
                      "env": os.environ.get("OPENBLAS_NUM_THREADS")}))
''')


def test_a_blas_library_loaded_during_a_run_has_one_thread():
    """A BLAS library that a run loads after the runner's threadpool_limits(1) (numba's compiler
    loads scipy's own OpenBLAS when it compiles a kernel, in a warm() or a run's first call) starts
    with one thread, even with OPENBLAS_NUM_THREADS=2 in the user's environment, and that
    environment is the user's again after the run. In a fresh interpreter: the test's own process
    has scipy's BLAS loaded already.

    catches (fails on the code before this fix): threadpoolctl's limit alone, which misses a
    library loaded later (it ran 2 threads: scipy-slsqp's record on crc-eai then depended on
    whether a kernel was compiled during the run); an environment left at 1 after the run."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2"}
    out = subprocess.run([sys.executable, "-c", _BLAS_LOADED_IN_A_RUN], capture_output=True, text=True,
                         env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert isinstance(got["loaded"], list) and got["loaded"], got  # the run did load a BLAS library
    assert [n for _, n in got["loaded"]] == [1] * len(got["loaded"]), got
    assert got["env"] == "2"
