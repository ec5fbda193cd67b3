"""SIGTERM and SIGINT are honoured in every phase, never lost during a fork (issue 20, point 2).

Each signal is sent at a moment chosen by an event (a record stored, a plugin's mark file
written), never after a fixed sleep. The full acceptance (50 SIGTERMs and 20 SIGINTs at random
moments of a 400-run benchmark) is benchmarks/signals.py.
"""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from pkmbench.run.executors import ProcessExecutor, Terminated
from pkmbench.run.executors.isolation import (check_interrupt, children_of, clear_interrupt, deferred_signals,
                                              honour_signals, pending_interrupt)
from pkmbench.run import execute

from conftest import installed_plugins, invoke

FAULTPLUGINS = Path(__file__).parent / "faultplugins"


@pytest.fixture(scope="module")
def faulty():
    with installed_plugins(FAULTPLUGINS, ("faultplug",)):
        yield


@pytest.fixture(autouse=True)
def python_signal_defaults():
    """Python's own SIGINT / SIGTERM handling for each test, as a command line starts with.

    A pytest-xdist worker may run with SIGINT ignored; `honour_signals` keeps a signal the process
    was started ignoring ignored (right for a shell's background jobs), so without this the SIGINT
    tests below waited forever under ``-n 2`` (the hook child asleep, the signal dropped)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler), signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old[0])
        signal.signal(signal.SIGTERM, old[1])


def _children():
    """This process's children (what earlier tests left, a Dask cluster closing, is compared)."""
    return children_of(os.getpid())


def test_a_signal_inside_a_deferred_section_waits_for_the_check():
    """catches: a handler that raises wherever the signal lands (0.2: inside fork's internals,
    where the exception was printed as 'Exception ignored' and the signal lost)."""
    with honour_signals():
        with deferred_signals():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0)  # the handler runs here: it must not raise
            assert pending_interrupt() == signal.SIGTERM
            with pytest.raises(Terminated):
                check_interrupt()
        clear_interrupt()
        with pytest.raises(KeyboardInterrupt):  # outside a deferred section: at once
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):
                time.sleep(0.001)
        clear_interrupt()


def _sigterm_parent_task(spec):
    if spec.run_index == 0:
        os.kill(os.getppid(), signal.SIGTERM)  # while the parent forks the next run
    return execute(spec)


def test_a_sigterm_while_the_next_run_is_forked_is_honoured(faulty):
    """The first run's child signals the parent at once, so the signal lands while the parent forks the
    second run (jobs 2), three times over. catches: a SIGTERM swallowed in a fork (the executor
    goes on to its end), or children left running after the interruption."""
    from test_faults import _specs

    before = _children()
    for _ in range(3):
        specs = _specs("fault-sphere", "fault-sleepy", {"delay": 30.0}, seeds=4)
        got = []
        with pytest.raises(Terminated):
            for spec, rec in ProcessExecutor(2).run(_sigterm_parent_task, iter(specs)):
                got.append(rec)
        assert got == []  # the runs sleep 30 s: none ended, and none is left
        clear_interrupt()
        assert _children() <= before


def test_sigterm_during_the_runs_is_honoured_and_leaves_nothing_running(faulty, tmp_path):
    """`execute_plan` as the command line runs it; SIGTERM to this process once the second record
    is stored (the progress callback: an event): the benchmark ends interrupted with the stored
    runs kept, each once, the line says how many, and no run's process is left.
    catches: a lost signal (the benchmark runs on to its end), orphaned runs, a wrong count."""
    from pkmbench import Instance
    from pkmbench.run import BenchmarkConfig, plan
    from pkmbench.run.benchmark import execute_plan, interrupted_line

    before = _children()
    p = plan(BenchmarkConfig([Instance("s", "fault-sphere")], ["fault-sleepy"],
                             options={"fault-sleepy": {"delay": 0.3}}, seeds=8, budget=10))

    class Progress:
        n = 0

        def start(self, total, reused):
            pass

        def __call__(self, spec, rec):
            self.n += 1
            if self.n == 2:
                os.kill(os.getpid(), signal.SIGTERM)

        def close(self):
            pass

    res = execute_plan(p, tmp_path, ProcessExecutor(2), command="t", echo=lambda s: None, progress=Progress())
    assert res["interrupted"] and pending_interrupt() is None
    ids = [json.loads(line)["run_id"] for line in (tmp_path / "runs.jsonl").read_text().splitlines()]
    assert 2 <= len(ids) < 8 and len(set(ids)) == len(ids) == res["stored"]
    assert interrupted_line() == (f"interrupted: {len(ids)} of 8 runs are stored in {tmp_path}; "
                                  "run the same command again to resume")
    assert _children() <= before


def test_sigint_during_start_up_ends_the_hook_and_says_nothing_ran(faulty, tmp_path, capsys, monkeypatch):
    """The command line (in-process); SIGINT once a plugin's hanging construction has written its
    mark file (a thread waits for it): exit 130 with one line, the construction's child gone.
    catches: 0.2's hang in this process (construction ran here, uninterruptible by --timeout),
    a traceback, a child left behind, a count of another benchmark's runs."""
    mark = tmp_path / "mark"
    monkeypatch.setenv("FAULTPLUG_MARK", str(mark))

    def interrupt():
        while not mark.exists():
            time.sleep(0.01)
        os.kill(os.getpid(), signal.SIGINT)

    before = _children()
    th = threading.Thread(target=interrupt, daemon=True)
    th.start()
    code, _, err = invoke(capsys, "run", "--problem", "fault-hook", "--param", "hook=__init__",
                          "--param", "how=hang", "--solvers", "fault-solver", "--seeds", "1",
                          "--timeout", "60",  # a lost signal fails the test in a minute, never hangs it
                          "--out", str(tmp_path / "o"))
    th.join()
    assert code == 130, err
    assert err.strip().splitlines()[-1] == "interrupted before any run started; nothing was stored"
    assert "Traceback" not in err and pending_interrupt() is None
    assert _children() <= before
