"""Plugin code outside runs (construction, ``_variables``, ``best_known``, ``warm``) runs isolated.

Issue 20, point 1: on 0.2 these hooks ran in the benchmark's own process, so a plugin that
crashed there took the benchmark (here: the test process) with it, one that hung ignored
``--timeout``, and one that raised printed a traceback. Each failure must now be one
`ContractError` line naming the plugin and the hook, and nothing stored may be lost.
The plugins live in tests/faultplugins (``fault-hook``).
"""

from __future__ import annotations

import fnmatch
import os
from pathlib import Path

import pytest

from pkmbench import Instance
from pkmbench.data.store import ResultsStore
from pkmbench.errors import ConfigError, ContractError
from pkmbench.run import BenchmarkConfig, plan
from pkmbench.run.benchmark import execute_plan
from pkmbench.run.executors import ProcessExecutor, SerialExecutor

from conftest import installed_plugins, invoke

FAULTPLUGINS = Path(__file__).parent / "faultplugins"


@pytest.fixture(scope="module")
def faulty():
    with installed_plugins(FAULTPLUGINS, ("faultplug",)):
        yield


def _config(hook="none", how="raise", solver="fault-solver", seeds=1):
    inst = Instance("h", "fault-hook", {"hook": hook, "how": how})
    return BenchmarkConfig([inst], [solver], seeds=seeds, budget=10)


@pytest.mark.parametrize("hook, how, timeout, memory, words", [
    ("_variables", "raise", None, None,
     "problem 'fault-hook': _variables() raised ValueError: injected hook failure"),
    ("__init__", "segfault", None, None, "problem 'fault-hook': construction crashed (SIGSEGV)"),
    ("best_known", "exit0", None, None, "problem 'fault-hook': best_known() exited with code 0"),
    ("best_known", "hang", 0.5, None,
     "problem 'fault-hook': best_known() did not return within the timeout of 0.5 s"),
    ("_variables", "memory", None, 300,
     "problem 'fault-hook': _variables() raised MemoryError: * (memory limit 300 MB)"),
])
def test_a_failing_hook_while_planning_is_one_line_naming_plugin_and_hook(faulty, hook, how, timeout,
                                                                           memory, words):
    """catches: construction / best_known run in this process (a segfault or os._exit would end
    pytest itself, a hang would ignore the timeout, a 2 GiB allocation would succeed), a hook
    named wrongly, or a raw exception with its traceback instead of one ContractError line."""
    with pytest.raises(ContractError) as e:
        plan(_config(hook, how), timeout=timeout, memory_mb=memory)
    assert fnmatch.fnmatchcase(str(e.value), words) and "\n" not in str(e.value), str(e.value)


def test_a_bad_parameter_is_still_the_plugins_config_error(faulty):
    """catches: an isolated construction that turns the user's bad --param (a ConfigError) into a
    ContractError or loses its text."""
    inst = Instance("h", "fault-hook", {"how": "nonsense"})
    with pytest.raises(ConfigError, match="how"):
        plan(BenchmarkConfig([inst], ["fault-solver"], seeds=1, budget=10))


def test_a_healthy_plugin_plans_as_before(faulty):
    """catches: the isolated plan losing facts (parameters, budget, n_obj) on the way back."""
    p = plan(_config())
    (inst,) = p.instances
    assert (inst.problem_name, inst.params, inst.problem.n_obj, p.count) == \
        ("fault-hook", {"hook": "none", "how": "raise"}, 1, 1)
    assert [s.budget for s in p.specs()] == [10]


@pytest.mark.parametrize("executor, how, words", [
    ("jobs1", "segfault", "problem 'fault-hook': warm() crashed (SIGSEGV)"),
    ("jobs0", "exit0", "problem 'fault-hook': warm() exited with code 0"),
    ("jobs2", "hang", "problem 'fault-hook': warm() did not return within the timeout of 0.5 s"),
])
def test_a_failing_warm_is_one_line_and_keeps_what_is_stored(faulty, tmp_path, executor, how, words):
    """catches: warm() run in this process before forking (0.2: exit 0 with nothing stored, a
    segfault, a hang past --timeout), or stored records lost when it fails."""
    healthy = plan(_config())  # fault-hook with no fault: stored first
    ex0 = SerialExecutor()
    res = execute_plan(healthy, tmp_path, ex0, command="t", echo=lambda s: None)
    assert res["stored"] == 1
    before = (tmp_path / "runs.jsonl").read_bytes()
    ex = {"jobs0": SerialExecutor(), "jobs1": ProcessExecutor(1),
          "jobs2": ProcessExecutor(2, timeout=0.5)}[executor]
    with pytest.raises(ContractError) as e:
        execute_plan(plan(_config("warm", how)), tmp_path, ex, command="t", echo=lambda s: None)
    assert str(e.value) == words
    assert (tmp_path / "runs.jsonl").read_bytes() == before
    assert len(ResultsStore(tmp_path).records()) == 1


def test_the_cli_prints_one_line_without_a_traceback_for_a_failing_variables(faulty, tmp_path, capsys):
    """The command line (in-process): an exception in ``_variables`` is one line and exit status 2.
    catches: the 37-line traceback of 0.2 (the exception escaped from the parent's plan)."""
    code, _, err = invoke(capsys, "run", "--problem", "fault-hook", "--param", "hook=_variables",
                          "--solvers", "fault-solver", "--seeds", "1", "--out", str(tmp_path / "o"),
                          "--no-plots")
    assert code == 2, err
    assert err.splitlines() == [
        "pkmbench: error: problem 'fault-hook': _variables() raised ValueError: injected hook failure"]
    assert not (tmp_path / "o").exists()
