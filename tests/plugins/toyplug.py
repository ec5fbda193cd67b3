"""Toy plugins for pkmbench's tests, registered through a dist-info's entry points."""

from __future__ import annotations

import os
import signal
import time
from typing import ClassVar

import numpy as np

from pkmbench import BestKnown, Instance, Param, Problem, Solver, Suite, Variable
from pkmbench.plugin import uniform

CENTER = np.array([1.0, -2.0, 0.5, 3.0])

if os.environ.get("TOY_ATEXIT_LOG"):  # tests of the console script's fast exit: atexit handlers run
    import atexit

    def _exited(path: str, pid: int) -> None:
        if os.getpid() == pid:  # the importing process only, never a forked copy
            with open(path, "a") as fh:
                fh.write(f"{pid}\n")

    atexit.register(_exited, os.environ["TOY_ATEXIT_LOG"], os.getpid())


class Sphere(Problem):
    name: ClassVar[str] = "toy-sphere"
    description: ClassVar[str] = "shifted sphere in 4-D, minimum 0 at (1, -2, 0.5, 3)"
    parameters: ClassVar[dict[str, Param]] = {
        "scale": Param(1.0, float, 0.0, open_low=True, doc="multiplies f"),
        "fail_above": Param(None, float, nullable=True, doc="raise when some x0 exceeds this"),
    }
    def _variables(self):
        return [Variable(f"x{i}", -5.0, 5.0) for i in range(4)]

    def best_known(self):
        return BestKnown(0.0, tuple(CENTER), "the shifted centre", exact=True)

    def _evaluate(self, X):
        if self.params["fail_above"] is not None and np.any(X[:, 0] > self.params["fail_above"]):
            raise RuntimeError("objective exploded")
        return self.params["scale"] * ((X - CENTER) ** 2).sum(axis=1), np.zeros(len(X))

    def _diagnostics(self, X):
        return {"norm": np.linalg.norm(X, axis=1)}


class Constrained(Problem):
    """min x0^2 + x1^2 subject to x0 + x1 >= rhs, in [-2, 2]^2; optimum rhs^2/2."""

    name: ClassVar[str] = "toy-constrained"
    description: ClassVar[str] = "disc objective with a linear constraint; infeasible: f=inf"
    parameters: ClassVar[dict[str, Param]] = {"rhs": Param(1.0, float, -5.0, 5.0)}

    def _variables(self):
        return [Variable("x0", -2.0, 2.0), Variable("x1", -2.0, 2.0)]

    def _evaluate(self, X):
        v = np.maximum(self.params["rhs"] - X[:, 0] - X[:, 1], 0.0)
        return np.where(v > 0.0, np.inf, (X ** 2).sum(axis=1)), v  # f = inf exactly where infeasible


_WARMED_IN: list[int] = []  # the pid of the process whose warm() ran, if one did


class RandomSearch(Solver):
    name: ClassVar[str] = "toy-random"
    description: ClassVar[str] = "uniform random search in batches; infeasible: ignored"
    options: ClassVar[dict[str, Param]] = {
        "batch": Param(10, int, 1),
        "sleep": Param(0.0, float, 0.0, doc="seconds to sleep per batch"),
        "fail_on_seed": Param(-1, int, doc="raise on this run index"),
        "kill_on_seed": Param(-1, int, doc="SIGKILL own process on this run index"),
        "overshoot": Param(False, bool, doc="ignore the budget and keep asking"),
        "spread": Param(1.0, float, 1.0, doc="sample from the box scaled by this about its centre"),
        "nit": Param("", str, doc="return this text as nit (tests of the solver contract)"),
    }
    default_budget: ClassVar[int | None] = 200

    def warm(self):
        log = os.environ.get("TOY_WARM_LOG")  # tests of the solver warm hook: who called it
        if log:
            _WARMED_IN[:] = [os.getpid()]
            with open(log, "a") as fh:
                fh.write(f"{os.getpid()}\n")

    def _minimize(self, problem, budget, rng):
        run_index = rng.bit_generator.seed_seq.spawn_key[-1]  # the runner's k (tests only)
        nit = 0
        while self.options["overshoot"] or problem.remaining > 0:
            X = uniform(problem, rng, self.options["batch"])
            if self.options["spread"] != 1.0:  # a solver that does not keep to the box
                mid = 0.5 * (problem.lower + problem.upper)
                X = mid + self.options["spread"] * (X - mid)
            if self.options["sleep"]:
                time.sleep(self.options["sleep"])
            problem.evaluate(X)
            nit += 1
            if nit == 2 and run_index == self.options["fail_on_seed"]:
                raise ValueError("toy solver failure")
            if nit == 2 and run_index == self.options["kill_on_seed"]:
                os.kill(os.getpid(), signal.SIGKILL)
        if self.options["nit"]:
            return {"nit": {"inf": float("inf"), "nan": float("nan"), "neg": -1}.get(
                self.options["nit"], self.options["nit"]), "message": "done"}
        if os.environ.get("TOY_WARM_LOG"):  # which process warmed this variant before the run
            return {"nit": nit, "message": f"done; warmed in {_WARMED_IN[0] if _WARMED_IN else None}"}
        return {"nit": nit, "message": "done"}


class Misbehaving(Problem):
    """A sphere whose evaluation breaks the Problem contract in one chosen way (tests only)."""

    name: ClassVar[str] = "toy-bad"
    description: ClassVar[str] = "breaks the Problem contract in the way `mode` says"
    parameters: ClassVar[dict[str, Param]] = {
        "mode": Param("none", str, choices=("none", "negative-violation", "minus-inf", "nan-f",
                                            "nan-violation", "inf-violation", "shape", "garbage",
                                            "inf-feasible", "nan-everything")),
    }

    def _variables(self):
        return [Variable(f"x{i}", -1.0, 1.0) for i in range(2)]

    def _evaluate(self, X):
        mode = self.params["mode"]
        f = (X ** 2).sum(axis=1)
        v = np.zeros(len(X))
        if mode == "negative-violation":
            v = v - 0.5
        elif mode == "minus-inf":
            f = np.where(X[:, 0] < 0, -np.inf, f)
        elif mode == "nan-f":
            f = np.where(X[:, 0] < 0, np.nan, f)
        elif mode == "nan-violation":
            v = np.where(X[:, 0] < 0, np.nan, v)
        elif mode == "inf-violation":
            v = np.where(X[:, 0] < 0, np.inf, v)
        elif mode == "shape":
            return f[:, None] * np.ones((1, 3)), v
        elif mode == "garbage":
            return "not an array", v
        elif mode == "inf-feasible":
            f = np.full(len(X), np.inf)
        elif mode == "nan-everything":
            return np.full(len(X), np.nan), np.full(len(X), np.nan)
        return f, v


class ToySuite(Suite):
    """Two toy instances, the second with its own best-known value and budget."""

    name: ClassVar[str] = "toy-suite"
    description: ClassVar[str] = "toy-sphere at two scales and toy-constrained"
    precision: ClassVar[float] = 1e-4  # coarser than the default: stored in the manifest

    def instances(self):
        return [Instance("sphere-1", "toy-sphere", {"scale": 1.0}),
                Instance("sphere-3", "toy-sphere", {"scale": 3.0}, default_budget=90),
                Instance("disc", "toy-constrained", {"rhs": 1.0}, best_known=0.5, family="round")]
