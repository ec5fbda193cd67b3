"""Toy plugins for pkmbench's tests, registered through a dist-info's entry points."""

from __future__ import annotations

import os
import signal
import time
from typing import ClassVar

import numpy as np

from pkmbench import Param, Problem, Solver, Variable
from pkmbench.constraints import uniform

CENTER = np.array([1.0, -2.0, 0.5, 3.0])


class Sphere(Problem):
    name: ClassVar[str] = "toy-sphere"
    description: ClassVar[str] = "shifted sphere in 4-D, minimum 0 at (1, -2, 0.5, 3)"
    parameters: ClassVar[dict[str, Param]] = {
        "scale": Param(1.0, float, 0.0, open_low=True, doc="multiplies f"),
        "fail_above": Param(None, float, nullable=True, doc="raise when some x0 exceeds this"),
    }
    best_known: ClassVar[float | None] = 0.0

    def _variables(self):
        return [Variable(f"x{i}", -5.0, 5.0) for i in range(4)]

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
        return (X ** 2).sum(axis=1), v


class RandomSearch(Solver):
    name: ClassVar[str] = "toy-random"
    description: ClassVar[str] = "uniform random search in batches; infeasible: ignored"
    options: ClassVar[dict[str, Param]] = {
        "batch": Param(10, int, 1),
        "sleep": Param(0.0, float, 0.0, doc="seconds to sleep per batch"),
        "fail_on_seed": Param(-1, int, doc="raise on this run index"),
        "kill_on_seed": Param(-1, int, doc="SIGKILL own process on this run index"),
        "overshoot": Param(False, bool, doc="ignore the budget and keep asking"),
    }
    default_budget: ClassVar[int | None] = 200

    def _minimize(self, problem, budget, rng):
        run_index = rng.bit_generator.seed_seq.spawn_key[-1]  # the runner's k (tests only)
        nit = 0
        while self.options["overshoot"] or problem.remaining > 0:
            X = uniform(problem, rng, self.options["batch"])
            if self.options["sleep"]:
                time.sleep(self.options["sleep"])
            problem.evaluate(X)
            nit += 1
            if nit == 2 and run_index == self.options["fail_on_seed"]:
                raise ValueError("toy solver failure")
            if nit == 2 and run_index == self.options["kill_on_seed"]:
                os.kill(os.getpid(), signal.SIGKILL)
        return {"nit": nit, "message": "done"}
