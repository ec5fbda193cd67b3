"""Multistart scipy constrained local solvers: SLSQP, trust-constr, COBYQA, COBYLA.

Each start solves the formulation of `multistart` (the epigraph form ``min t s.t. V_j(x) <= t,
G(x) <= 0`` where the problem gives per-point values, ``min f s.t. G(x) <= 0`` otherwise, the
summed violation as the one constraint where the problem gives no ``G``) with one
`scipy.optimize.minimize` method; gradients are forward differences evaluated as one
population through the counted problem.
"""

from __future__ import annotations

import warnings
from typing import Any, ClassVar

import numpy as np

from pkmbench import Param, Solver

from .multistart import MULTISTART_OPTIONS, Formulation, multistart

__all__ = ["ScipySLSQP", "ScipyTrustConstr", "ScipyCOBYQA", "ScipyCOBYLA"]

_HOW = "multistart; the epigraph form on G and per-point values where given, else f s.t. G <= 0"


class _ScipyLocal(Solver):
    """Base: one scipy method inside `multistart`."""

    method: ClassVar[str] = ""
    requires: ClassVar[tuple[str, ...]] = ("scipy",)

    def warm(self) -> None:
        """Import scipy.optimize and scipy.stats.qmc before runs are forked."""
        import scipy.optimize  # noqa: F401
        import scipy.stats.qmc  # noqa: F401

    def _local(self, form: Formulation, z0: np.ndarray) -> int:
        raise NotImplementedError

    def _minimize(self, problem: Any, budget: int | None, rng: np.random.Generator) -> dict[str, Any]:
        from threadpoolctl import threadpool_limits

        # One BLAS thread in every library loaded by now. scipy's own OpenBLAS (libscipy_openblas,
        # not numpy's) is limited by the runner only if it was loaded before the runner's
        # threadpool_limits(1); numba loads it when it compiles a kernel (scipy.linalg.cython_lapack),
        # so without this its thread count, and with it SLSQP's record (its QP's BLAS sums round
        # differently with 1 and 2 threads), depended on whether a kernel was compiled or loaded
        # from numba's cache. Under load, threads also made trust-constr's QR 10x slower.
        with threadpool_limits(limits=1), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy's notes on infeasible or bounded starts: not errors
            return multistart(problem, budget, rng, self.options, self._local)


class ScipySLSQP(_ScipyLocal):
    """scipy SLSQP from each start, with finite-difference gradients of the formulation."""

    name: ClassVar[str] = "scipy-slsqp"
    description: ClassVar[str] = f"scipy SLSQP, {_HOW}"
    options: ClassVar[dict[str, Param]] = {
        **MULTISTART_OPTIONS,
        "ftol": Param(1e-12, float, 0.0, doc="SLSQP's precision goal on the objective"),
        "maxiter": Param(200, int, 1, doc="iterations per start"),
    }

    def _local(self, form: Formulation, z0: np.ndarray) -> int:
        from scipy.optimize import Bounds, minimize

        lo, hi = form.bounds()
        res = minimize(form.fun, z0, jac=form.grad, method="SLSQP", bounds=Bounds(lo, hi),
                       constraints=[{"type": "ineq", "fun": lambda z: -form.cons(z),
                                     "jac": lambda z: -form.jac(z)}],
                       options={"ftol": self.options["ftol"], "maxiter": self.options["maxiter"]})
        return int(res.nit)


class ScipyTrustConstr(_ScipyLocal):
    """scipy trust-constr (interior point for inequalities) from each start, BFGS Hessians."""

    name: ClassVar[str] = "scipy-trust-constr"
    description: ClassVar[str] = f"scipy trust-constr (interior point), {_HOW}"
    options: ClassVar[dict[str, Param]] = {
        **MULTISTART_OPTIONS,
        "gtol": Param(1e-10, float, 0.0), "xtol": Param(1e-10, float, 0.0),
        "maxiter": Param(200, int, 1, doc="iterations per start"),
    }

    def _local(self, form: Formulation, z0: np.ndarray) -> int:
        from scipy.optimize import BFGS, Bounds, NonlinearConstraint, minimize

        lo, hi = form.bounds()
        con = NonlinearConstraint(form.cons, -np.inf, 0.0, jac=form.jac, hess=BFGS())
        res = minimize(form.fun, z0, jac=form.grad, hess=BFGS(), method="trust-constr",
                       bounds=Bounds(lo, hi), constraints=[con],
                       options={"gtol": self.options["gtol"], "xtol": self.options["xtol"],
                                "maxiter": self.options["maxiter"]})
        return int(res.nit)


class ScipyCOBYQA(_ScipyLocal):
    """scipy COBYQA (derivative-free, quadratic models) from each start."""

    name: ClassVar[str] = "scipy-cobyqa"
    description: ClassVar[str] = f"scipy COBYQA (derivative-free), {_HOW}"
    options: ClassVar[dict[str, Param]] = {
        **MULTISTART_OPTIONS,
        "initial_tr_radius": Param(0.1, float, 0.0, 1.0, open_low=True, doc="in unit-box coordinates"),
        "final_tr_radius": Param(1e-9, float, 0.0, 1.0, open_low=True),
    }

    def _local(self, form: Formulation, z0: np.ndarray) -> int:
        from scipy.optimize import Bounds, NonlinearConstraint, minimize

        lo, hi = form.bounds()
        res = minimize(form.fun, z0, method="COBYQA", bounds=Bounds(lo, hi),
                       constraints=[NonlinearConstraint(form.cons, -np.inf, 0.0)],
                       options={"initial_tr_radius": self.options["initial_tr_radius"],
                                "final_tr_radius": self.options["final_tr_radius"],
                                "maxfev": 10**9, "maxiter": 10**9})
        return int(res.get("nit", 0))


class ScipyCOBYLA(_ScipyLocal):
    """scipy COBYLA (derivative-free, linear models) from each start."""

    name: ClassVar[str] = "scipy-cobyla"
    description: ClassVar[str] = f"scipy COBYLA (derivative-free), {_HOW}"
    options: ClassVar[dict[str, Param]] = {
        **MULTISTART_OPTIONS,
        "rhobeg": Param(0.1, float, 0.0, 1.0, open_low=True, doc="in unit-box coordinates"),
        "tol": Param(1e-9, float, 0.0, 1.0, open_low=True, doc="final trust radius"),
    }

    def _local(self, form: Formulation, z0: np.ndarray) -> int:
        from scipy.optimize import Bounds, minimize

        lo, hi = form.bounds()
        res = minimize(form.fun, z0, method="COBYLA", bounds=Bounds(lo, hi),
                       constraints=[{"type": "ineq", "fun": lambda z: -form.cons(z)}],
                       options={"rhobeg": self.options["rhobeg"], "tol": self.options["tol"],
                                "maxiter": 10**9})
        return int(res.get("nit", 0) or 0)
