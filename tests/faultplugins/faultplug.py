"""Misbehaving toy plugins for pkmbench's fault-injection tests (registered through entry points).

``fault-solver`` is a random search that commits one fault (option ``fault``) on the run
index ``on_run``, after its first batch, and behaves on every other run.
"""

from __future__ import annotations

import ctypes
import faulthandler
import os
import signal
import sys
import time
from typing import ClassVar

import numpy as np

from pkmbench import Param, Problem, Solver, Variable

FAULTS = ("none", "raise", "segfault", "sigkill", "exit0", "sysexit3", "keyboard", "baseexc", "hang",
          "memory", "nit-str", "nit-inf")


class Sphere(Problem):
    name: ClassVar[str] = "fault-sphere"
    description: ClassVar[str] = "2-D sphere, minimum 0 at the origin; infeasible: never"
    parameters: ClassVar[dict[str, Param]] = {}

    def _variables(self):
        return [Variable("x0", -1.0, 1.0), Variable("x1", -1.0, 1.0)]

    def _evaluate(self, X):
        return (X ** 2).sum(axis=1), np.zeros(len(X))


class NonFinite(Problem):
    """Returns NaN or inf in f or the violation for designs with x0 > 0."""

    name: ClassVar[str] = "fault-nonfinite"
    description: ClassVar[str] = "2-D sphere that returns non-finite f or violation where x0 > 0"
    parameters: ClassVar[dict[str, Param]] = {
        "mode": Param("nan-f", str, choices=("nan-f", "inf-f", "nan-v", "inf-v"))}

    def _variables(self):
        return [Variable("x0", -1.0, 1.0), Variable("x1", -1.0, 1.0)]

    def _evaluate(self, X):
        f = (X ** 2).sum(axis=1)
        v = np.zeros(len(X))
        bad = X[:, 0] > 0
        value, which = self.params["mode"].split("-")
        target = f if which == "f" else v
        target[bad] = np.nan if value == "nan" else np.inf
        return f, v


class Boom(BaseException):
    """Not an Exception: escapes ``except Exception``."""


class FaultySolver(Solver):
    name: ClassVar[str] = "fault-solver"
    description: ClassVar[str] = "random search that misbehaves on one run; infeasible: ignored"
    options: ClassVar[dict[str, Param]] = {
        "fault": Param("none", str, choices=FAULTS),
        "on_run": Param(0, int, 0, doc="the run index that misbehaves"),
    }
    default_budget: ClassVar[int | None] = 20

    def _minimize(self, problem, budget, rng):
        run_index = rng.bit_generator.seed_seq.spawn_key[-1]  # the runner's k (tests only)
        nit = 0
        while problem.remaining > 0:
            problem.evaluate(rng.uniform(problem.lower, problem.upper, (5, problem.dim)))
            nit += 1
            if nit == 1 and run_index == self.options["on_run"]:
                bad_nit = self._fault(self.options["fault"])
                if bad_nit is not None:
                    return {"nit": bad_nit, "message": "done"}
        return {"nit": nit, "message": "done"}

    @staticmethod
    def _fault(fault):
        if fault == "raise":
            raise RuntimeError("injected solver failure")
        if fault == "segfault":
            faulthandler.disable()  # no dump of every thread's stack on the test's stderr
            ctypes.string_at(0)
        if fault == "sigkill":
            os.kill(os.getpid(), signal.SIGKILL)
        if fault == "exit0":
            os._exit(0)
        if fault == "sysexit3":
            sys.exit(3)
        if fault == "keyboard":
            raise KeyboardInterrupt
        if fault == "baseexc":
            raise Boom("injected BaseException")
        if fault == "hang":
            while True:
                time.sleep(3600)
        if fault == "memory":
            np.ones(2**37, dtype=np.uint8)  # 128 GiB, far above any limit the tests set
        if fault == "nit-str":
            return "x"
        if fault == "nit-inf":
            return float("inf")
        return None


_SHARED = {"owner": None}


class UnsafeSolver(Solver):
    """Keeps its state in a module global, as a backend using process-global state does."""

    name: ClassVar[str] = "fault-unsafe"
    description: ClassVar[str] = "random search whose state is process-global; infeasible: ignored"
    options: ClassVar[dict[str, Param]] = {}
    default_budget: ClassVar[int | None] = 20

    def _minimize(self, problem, budget, rng):
        me = int(rng.integers(2**62))
        _SHARED["owner"] = me
        time.sleep(0.2)  # another run in this process at once would overwrite the global
        clash = _SHARED["owner"] != me
        while problem.remaining > 0:
            problem.evaluate(rng.uniform(problem.lower, problem.upper, (5, problem.dim)))
        return {"nit": 4, "message": "shared state overwritten" if clash else "done"}


# -- plugins for tests/test_isolation_hooks.py, test_signals.py and the run-tree tests ----------

HOOK_FAULTS = ("raise", "segfault", "exit0", "sysexit", "hang", "memory")


def _mark() -> None:
    """Create the file named by FAULTPLUG_MARK (an event a test waits for), if set."""
    path = os.environ.get("FAULTPLUG_MARK")
    if path:
        with open(path, "a") as f:
            f.write(f"{os.getpid()}\n")


def _commit(how):
    _mark()
    if how == "raise":
        raise ValueError("injected hook failure")
    if how == "segfault":
        faulthandler.disable()
        ctypes.string_at(0)
    if how == "exit0":
        os._exit(0)
    if how == "sysexit":
        sys.exit(3)
    if how == "hang":
        while True:
            time.sleep(3600)
    if how == "memory":
        np.ones(2**31, dtype=np.uint8)  # 2 GiB, far above the tests' limit


class HookFault(Problem):
    """The sphere, with one hook (parameter ``hook``) committing the fault ``how``."""

    name: ClassVar[str] = "fault-hook"
    description: ClassVar[str] = "2-D sphere whose hook `hook` commits the fault `how`"
    parameters: ClassVar[dict[str, Param]] = {
        "hook": Param("none", str, choices=("none", "_variables", "__init__", "best_known", "warm")),
        "how": Param("raise", str, choices=HOOK_FAULTS),
    }

    def __init__(self, **params):
        super().__init__(**params)
        if self.params["hook"] == "__init__":
            _commit(self.params["how"])

    def _variables(self):
        if self.params["hook"] == "_variables":
            _commit(self.params["how"])
        return [Variable("x0", -1.0, 1.0), Variable("x1", -1.0, 1.0)]

    def best_known(self):
        if self.params["hook"] == "best_known":
            _commit(self.params["how"])
        return None

    def warm(self):
        if self.params["hook"] == "warm":
            _commit(self.params["how"])

    def _evaluate(self, X):
        return (X ** 2).sum(axis=1), np.zeros(len(X))


class GlobalRngSolver(Solver):
    """Random search that draws from the global states (np.random and random) besides its Generator."""

    name: ClassVar[str] = "fault-globalrng"
    description: ClassVar[str] = "random search drawing from np.random and random; infeasible: ignored"
    options: ClassVar[dict[str, Param]] = {}
    default_budget: ClassVar[int | None] = 10

    def _minimize(self, problem, budget, rng):
        import random

        a, b = np.random.random(), random.random()
        while problem.remaining > 0:
            problem.evaluate(rng.uniform(problem.lower, problem.upper, (5, problem.dim)))
        return {"nit": 2, "message": f"{a!r} {b!r}"}


class ForkingSolver(Solver):
    """Random search whose run starts a child sleeping 30 s and one in a session of its own (setsid)
    that does the same; its message is the two pids."""

    name: ClassVar[str] = "fault-forker"
    description: ClassVar[str] = "random search leaving two sleeping processes behind; infeasible: ignored"
    options: ClassVar[dict[str, Param]] = {}
    default_budget: ClassVar[int | None] = 10

    def _minimize(self, problem, budget, rng):
        r, w = os.pipe()
        plain = os.fork()
        if plain == 0:
            os.close(r)
            time.sleep(30)
            os._exit(0)
        middle = os.fork()
        if middle == 0:  # the session leader's parent exits at once: it is an orphan
            os.close(r)
            leader = os.fork()
            if leader == 0:
                os.setsid()
                os.write(w, f"{os.getpid()}\n".encode())
                time.sleep(30)
                os._exit(0)
            os._exit(0)
        os.close(w)
        os.waitpid(middle, 0)
        with os.fdopen(r) as f:
            leader = int(f.readline())
        while problem.remaining > 0:
            problem.evaluate(rng.uniform(problem.lower, problem.upper, (5, problem.dim)))
        return {"nit": 2, "message": f"{plain} {leader}"}


class SleepySolver(Solver):
    """Random search that sleeps ``delay`` seconds per run (a benchmark that takes a while)."""

    name: ClassVar[str] = "fault-sleepy"
    description: ClassVar[str] = "random search sleeping `delay` s per run; infeasible: ignored"
    options: ClassVar[dict[str, Param]] = {"delay": Param(0.05, float, 0.0)}
    default_budget: ClassVar[int | None] = 10

    def _minimize(self, problem, budget, rng):
        time.sleep(self.options["delay"])
        while problem.remaining > 0:
            problem.evaluate(rng.uniform(problem.lower, problem.upper, (5, problem.dim)))
        return {"nit": 2, "message": "done"}


class LauncherKiller(Solver):
    """Evaluates one batch, notes its start (FAULTPLUG_MARK), then kills its parent: a Dask worker's
    run launcher when the run is forked from one (tests of the launcher's "started" reply)."""

    name: ClassVar[str] = "fault-launcher-killer"
    description: ClassVar[str] = "kills the process its run was forked from; infeasible: ignored"
    options: ClassVar[dict[str, Param]] = {}
    default_budget: ClassVar[int | None] = 20

    def _minimize(self, problem, budget, rng):
        problem.evaluate(rng.uniform(problem.lower, problem.upper, (5, problem.dim)))
        _mark()
        os.kill(os.getppid(), signal.SIGKILL)
        time.sleep(60)  # killed with its parent (the parent-death signal)
        return {"nit": 1, "message": "the launcher survived"}
