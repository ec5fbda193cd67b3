"""pycma (the reference CMA-ES) with its augmented-Lagrangian constraint handling, ``cma.ConstrainedFitnessAL``."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from pkmbench import Param, Solver
from pkmbench.plugin import scratch_cwd

from .multistart import evaluate

__all__ = ["PycmaAL"]


class PycmaAL(Solver):
    """pycma's CMA-ES on the unit box (``bounds``, its BoundTransform), constraints by ``ConstrainedFitnessAL``.

    The fitness the augmented Lagrangian wraps is ``max_j V_j`` (finite everywhere) where the
    problem gives per-point values; otherwise ``f`` where feasible and, at an infeasible design,
    the largest finite ``f`` seen in the run (0 before any), so that the Lagrangian terms of ``G``
    (the summed violation where the problem gives no ``G``) decide among infeasible designs.
    Each population is evaluated as one counted call. Normal draws come from the run's
    Generator (pycma's ``randn`` option; its ``seed`` is left unused). When CMA-ES stops by its own
    criteria and budget remains, it restarts from a new uniform design.

    The run works in a temporary working directory (pycma's Lagrangian makes an empty
    ``outcmaes/`` folder there) and restores the previous one when it ends. The working directory
    is the process's: pkmbench gives each run a process of its own, but in-process use
    (``--jobs 0``, ``pkmbench.minimize`` from a threaded program) sees the change while it runs.
    """

    name: ClassVar[str] = "pycma-al"
    description: ClassVar[str] = ("pycma CMA-ES, bounds by BoundTransform, constraint vector G (else the "
                                  "violation) by its augmented Lagrangian ConstrainedFitnessAL")
    options: ClassVar[dict[str, Param]] = {
        "sigma0": Param(0.3, float, 0.0, 1.0, open_low=True, doc="initial step, in unit-box coordinates"),
        "popsize": Param(0, int, 0, doc="0: pycma's default 4 + 3 ln d"),
        "restarts": Param(True, bool, doc="restart while budget remains after pycma stops"),
        "tolfun": Param(1e-12, float, 0.0), "tolx": Param(1e-12, float, 0.0),
    }
    requires: ClassVar[tuple[str, ...]] = ("cma",)

    def warm(self) -> None:
        """Import cma before runs are forked."""
        import cma  # noqa: F401

    def _minimize(self, problem: Any, budget: int | None, rng: np.random.Generator) -> dict[str, Any]:
        import warnings

        import cma

        # pycma 4.6's AugmentedLagrangian builds file loggers in its constructor even under
        # ConstrainedFitnessAL(logging=False), and each creates an empty ``outcmaes/`` folder in
        # the working directory: the run works in a temporary one, so the user's is left as it was
        # (public means only; the numbers do not depend on the directory)
        with scratch_cwd("pkmbench-pycma-"), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pycma's notes (flat fitness, restarts) are not errors
            return self._run(cma, problem, budget, rng)

    def _run(self, cma: Any, problem: Any, budget: int | None, rng: np.random.Generator) -> dict[str, Any]:
        d, lo, hi = problem.dim, problem.lower, problem.upper
        w = np.where(hi > lo, hi - lo, 1.0)
        use_G, use_V = problem.has_constraints, problem.has_pointwise
        cache: dict[bytes, tuple[float, np.ndarray]] = {}
        state = {"fmax": 0.0}

        def x_of(U: np.ndarray) -> np.ndarray:
            return np.clip(lo + np.asarray(U, dtype=float) * w, lo, hi)

        def fill(U: np.ndarray) -> None:
            U = np.atleast_2d(np.asarray(U, dtype=float))
            new = [i for i, u in enumerate(U) if u.tobytes() not in cache]
            if not new:
                return
            ev = evaluate(problem, x_of(U[new]), use_G, use_V)
            fin = ev.f[np.isfinite(ev.f)]
            if fin.size:
                state["fmax"] = max(state["fmax"], float(fin.max()))
            for j, i in enumerate(new):
                if use_V:
                    val = float(ev.values[j].max())
                else:
                    val = float(ev.f[j]) if np.isfinite(ev.f[j]) else np.nan  # filled in at lookup
                cache[U[i].tobytes()] = (val, ev.G[j] if use_G else ev.violation[j:j + 1])

        def fun(u: np.ndarray) -> float:
            fill(u)
            val = cache[np.asarray(u, dtype=float).tobytes()][0]
            return state["fmax"] if np.isnan(val) else val

        def cons(u: np.ndarray) -> np.ndarray:
            fill(u)
            return cache[np.asarray(u, dtype=float).tobytes()][1]

        o = self.options
        nit, restarts = 0, 0
        while True:
            left = problem.remaining
            if left <= 0:
                break
            opts = {"bounds": [0.0, 1.0], "seed": np.nan, "verbose": -9, "verb_log": 0, "verb_disp": 0,
                    "randn": lambda *shape: rng.standard_normal(shape),
                    "tolfun": o["tolfun"], "tolx": o["tolx"]}
            if np.isfinite(left):
                opts["maxfevals"] = int(left)
            if o["popsize"]:
                opts["popsize"] = o["popsize"]
            es = cma.CMAEvolutionStrategy(rng.uniform(0.0, 1.0, d), o["sigma0"], opts)
            cfun = cma.ConstrainedFitnessAL(fun, cons, find_feasible_first=True, logging=False)
            cfun.initialize(d)
            while not es.stop():
                U = np.array(es.ask())
                cache.clear()
                fill(U)
                es.tell(list(U), [cfun(u) for u in U])
                cfun.update(es)
                nit += 1
            if not o["restarts"] or budget is None:
                break
            restarts += 1
        return {"nit": nit, "message": f"pycma stopped {restarts + 1} time(s)"}
