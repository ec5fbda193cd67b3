"""optuna's multi-objective samplers: NSGA-II and TPE (MOTPE), through ask and tell.

optuna is an optional extra (``pip install "pkmbench[optuna]"``); without it these solvers are not
available and ``pkmbench list`` says so.

Each run is an in-memory optuna study with one ``minimize`` direction per objective and one float
distribution per design variable (the box). Trials are asked ``batch`` at a time, their designs
evaluated as one population through the counted problem, then told in order.

How they use the violation: optuna's ``constraints_func`` returns ``(violation,)`` for each trial
(optuna's convention, ``c <= 0`` feasible, is the violation's: 0 exactly when feasible). NSGA-II then
uses constrained domination (a feasible trial dominates an infeasible one, infeasible ones compare by
their summed positive constraint values, i.e. by violation); TPE splits the trials into feasible ones
(ranked by non-domination and hypervolume contribution) and infeasible ones (ranked by violation)
before building its good/bad densities. The ``-g`` variant ``optuna-tpe-g``
returns the problem's constraint vector ``G`` instead (``(violation,)`` where it gives none); optuna
then sums the positive parts of ``G`` itself, so infeasible trials are ranked by that sum rather than
by the spec's violation (the same where the problem's violation is that sum), and feasibility is the
same (every ``g <= 0``). optuna needs finite values: an infeasible trial is told
``1e12 (1 + violation)`` in every objective, which the constrained ranking never compares against
a feasible one.

Seeded with an integer drawn from the run's Generator through the sampler's ``seed`` (optuna keeps
its own ``RandomState``). optuna's INFO log of every trial is silenced for the run (its verbosity is
restored afterwards).
"""

from __future__ import annotations

import warnings
from typing import Any, ClassVar

import numpy as np

from pkmbench import Param, Solver
from pkmbench.plugin import PENALTY

__all__ = ["OptunaMO", "OptunaNSGA2", "OptunaTPE", "OptunaTPEG"]


class OptunaMO(Solver):
    """An optuna multi-objective sampler through batched ask and tell (see the module)."""

    sampler: ClassVar[str] = ""
    #: tell ``constraints_func`` the problem's constraint vector G instead of ``(violation,)``
    feed_G: ClassVar[bool] = False
    multiobjective: ClassVar[bool] = True
    requires: ClassVar[tuple[str, ...]] = ("optuna",)

    def warm(self) -> None:
        """Import optuna (about 1 s) before runs are forked, so that no run's time includes it."""
        import optuna  # noqa: F401

    def _sampler(self, seed: int, constraints: Any) -> Any:
        raise NotImplementedError

    def _batch(self) -> int:
        return self.options["batch"]

    def _minimize(self, problem: Any, budget: int | None, rng: np.random.Generator) -> dict[str, Any]:
        import optuna
        from optuna.distributions import FloatDistribution

        total = budget if budget is not None else self.options["max_trials"]
        lb, ub = problem.lower, problem.upper
        n_obj = max(int(getattr(problem, "n_obj", 1)), 1)
        names = [f"x{i}" for i in range(problem.dim)]
        dists = {k: FloatDistribution(float(lo), float(hi)) for k, lo, hi in zip(names, lb, ub)}
        violation: dict[int, Any] = {}
        use_G = self.feed_G and problem.has_constraints
        seed = int(rng.integers(0, 2**31 - 1))
        verbosity = optuna.logging.get_verbosity()
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        done = nit = 0
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # optuna's ExperimentalWarning for constraints_func
                sampler = self._sampler(seed, (lambda t: violation[t.number]) if use_G
                                        else (lambda t: (violation[t.number],)))
                study = optuna.create_study(directions=["minimize"] * n_obj, sampler=sampler)
                while done < total:
                    m = min(self._batch(), total - done)
                    trials = [study.ask(dists) for _ in range(m)]
                    X = np.clip(np.array([[t.params[k] for k in names] for t in trials]), lb, ub)
                    ev = problem.evaluate(X, constraints=True) if use_G else problem.evaluate(X)
                    v = ev.violation
                    F = ev.f if ev.f.ndim == 2 else ev.f[:, None]
                    values = np.where((v > 0.0)[:, None], PENALTY * (1.0 + v)[:, None], F)
                    cons = ev.G.tolist() if use_G else v.tolist()
                    for t, vi, row in zip(trials, cons, values.tolist()):
                        violation[t.number] = vi
                        study.tell(t, row if n_obj > 1 else row[0])
                    done += m
                    nit += 1
        finally:
            optuna.logging.set_verbosity(verbosity)
        return {"nit": nit, "message": f"{done} trials told to {type(sampler).__name__}"}


class OptunaNSGA2(OptunaMO):
    """optuna's ``NSGAIISampler`` (its defaults: population 50, uniform crossover), one generation per batch."""

    name: ClassVar[str] = "optuna-nsga2"
    description: ClassVar[str] = "optuna NSGAIISampler, population 50; infeasible: constraints_func (violation,)"
    options: ClassVar[dict[str, Param]] = {
        "population_size": Param(50, int, 2, doc="NSGA-II population (asked and evaluated as one batch)"),
        "max_trials": Param(10_000, int, 1, doc="trials when the run has no budget"),
    }
    default_budget: ClassVar[int | None] = 5_000

    def _batch(self) -> int:
        return self.options["population_size"]

    def _sampler(self, seed: int, constraints: Any) -> Any:
        import optuna

        return optuna.samplers.NSGAIISampler(population_size=self.options["population_size"], seed=seed,
                                             constraints_func=constraints)


class OptunaTPE(OptunaMO):
    """optuna's ``TPESampler`` in its multi-objective form (MOTPE), 10 random start-up trials.

    TPE refits its densities at each ask, and its multi-objective ranking grows with the trials, so
    it is the slowest adapter here per evaluation: its default budget is 1,000 trials.
    """

    name: ClassVar[str] = "optuna-tpe"
    description: ClassVar[str] = "optuna TPESampler (MOTPE), batches of 10; infeasible: constraints_func (violation,)"
    options: ClassVar[dict[str, Param]] = {
        "batch": Param(10, int, 1, doc="trials asked before their designs are evaluated as one population"),
        "n_startup_trials": Param(10, int, 0, doc="random trials before TPE models the others"),
        "multivariate": Param(False, bool, doc="one joint density over the variables (optuna's default: one per variable)"),
        "max_trials": Param(1_000, int, 1, doc="trials when the run has no budget"),
    }
    default_budget: ClassVar[int | None] = 1_000

    def _sampler(self, seed: int, constraints: Any) -> Any:
        import optuna

        return optuna.samplers.TPESampler(n_startup_trials=self.options["n_startup_trials"], seed=seed,
                                          multivariate=self.options["multivariate"], constraints_func=constraints)


class OptunaTPEG(OptunaTPE):
    """`OptunaTPE` with ``constraints_func`` returning the problem's constraint vector ``G``."""

    name: ClassVar[str] = "optuna-tpe-g"
    description: ClassVar[str] = "optuna TPESampler (MOTPE), batches of 10; infeasible: constraints_func G (the constraint vector)"
    feed_G: ClassVar[bool] = True
