"""pyswarms GlobalBestPSO adapter (with its global-state and logging traps contained)."""

from __future__ import annotations

import logging
from typing import Any, ClassVar

import numpy as np

from pkmbench import Param, Solver
from pkmbench.plugin import penalty

from pkmbench.plugin import isolated_global_rng, quiet_imports

__all__ = ["PyswarmsPSO", "import_pyswarms", "isolated_global_rng", "iterations", "with_end_inertia"]

#: the budget without one given: 2,000 iterations of 30 particles
DEFAULT_BUDGET = 60_000


def import_pyswarms() -> Any:
    """Import pyswarms without its side effects.

    Every pyswarms ``Reporter`` (several are made on import, more by each optimizer)
    reconfigures the root logger with a console handler and a ``report.log`` file in
    the working directory. The import runs inside `pkmbench.plugin.quiet_imports` (a
    temporary directory; the logging set-up put back afterwards), and
    ``Reporter._setup_logger`` is then made a no-op, so later optimizers leave logging and
    the directory alone.
    """
    import sys

    if "pyswarms" in sys.modules and getattr(sys.modules["pyswarms"], "_pkmbench_quiet", False):
        return sys.modules["pyswarms"]
    with quiet_imports():
        import pyswarms
        from pyswarms.utils.reporter import Reporter
    Reporter._setup_logger = lambda self, path=None: None  # no root logger, no report.log
    for name in list(logging.Logger.manager.loggerDict):
        if name.startswith("pyswarms"):
            logging.getLogger(name).setLevel(logging.WARNING)
    pyswarms._pkmbench_quiet = True
    return pyswarms


def with_end_inertia(handler: Any, w_end: float) -> Any:
    """pyswarms' options handler, told the final inertia.

    ``GlobalBestPSO.optimize`` calls its handler without ``end_opts``, so
    ``lin_variation`` would always end at its built-in 0.4; this passes ``w_end``.
    """

    def call(start_opts: dict[str, float], **kwargs: Any) -> dict[str, float]:
        return handler(start_opts, end_opts={"w": w_end}, **kwargs)

    return call


def iterations(budget: int | None, n_particles: int) -> int:
    """Swarms to run for ``budget`` evaluations: ``GlobalBestPSO.optimize(iters=k)`` evaluates
    the swarm ``k`` times; a last, partial swarm is cut by the budget."""
    return max(1, -(-(budget or DEFAULT_BUDGET) // n_particles))


class PyswarmsPSO(Solver):
    """pyswarms' GlobalBestPSO: 30 particles, c1 = c2 = 2, inertia 0.9 -> 0.4 linearly.

    The inertia follows pyswarms' ``lin_variation`` options-handler strategy over the
    run's iterations (budget / particles, rounded up: the budget cuts a last partial
    swarm). Velocities clamped to +-(largest span); bounds by ``nearest`` (clamp),
    velocity of a clamped particle zeroed. The swarm is evaluated at once, clipped into
    the box (its uniform start can round one ulp past a bound). Infeasible designs get
    the finite static penalty ``1e12 (1 + violation)`` (pyswarms crashes on a first
    swarm that is all inf).
    Seeded through numpy's global state, isolated and restored (see
    `isolated_global_rng`). Stops at the budget (default 60,000 = 2,000 iterations).
    """

    name: ClassVar[str] = "pyswarms-pso"
    style_slot: ClassVar[int | None] = 4  # its colour in every report's figures
    description: ClassVar[str] = ("pyswarms GlobalBestPSO, w 0.9->0.4 (lin_variation); "
                                  "infeasible: penalty 1e12(1+violation)")
    options: ClassVar[dict[str, Param]] = {
        "n_particles": Param(30, int, 1), "c1": Param(2.0, float, 0.0), "c2": Param(2.0, float, 0.0),
        "w_start": Param(0.9, float), "w_end": Param(0.4, float),
    }
    default_budget: ClassVar[int | None] = DEFAULT_BUDGET
    requires: ClassVar[tuple[str, ...]] = ("pyswarms",)
    # it draws from numpy's global RNG (seeded and restored around the run), and its
    # import changes the cwd and the root logger

    def warm(self) -> None:
        """Import pyswarms (quietly, see `import_pyswarms`) before runs are forked."""
        import_pyswarms()
        import pyswarms.single  # noqa: F401

    def _minimize(self, problem: Any, budget: int | None, rng: np.random.Generator) -> dict[str, Any]:
        import_pyswarms()
        from pyswarms.single import GlobalBestPSO

        o = self.options
        n = o["n_particles"]
        iters = iterations(budget, n)
        lb, ub = problem.lower, problem.upper
        vmax = float(np.max(ub - lb))

        def cost(X: np.ndarray) -> np.ndarray:
            ev = problem.evaluate(np.clip(X, lb, ub))
            return penalty(ev.f, ev.violation)

        with isolated_global_rng(int(rng.integers(0, 2**32 - 1))):
            opt = GlobalBestPSO(
                n_particles=n, dimensions=problem.dim,
                options={"c1": o["c1"], "c2": o["c2"], "w": o["w_start"]},
                bounds=(lb.copy(), ub.copy()),
                velocity_clamp=(-vmax, vmax), bh_strategy="nearest", vh_strategy="zero",
                oh_strategy={"w": "lin_variation"},
            )
            opt.oh = with_end_inertia(opt.oh, o["w_end"])
            opt.optimize(cost, iters=iters, verbose=False)
        return {"nit": iters, "message": f"completed {iters} iterations"}
