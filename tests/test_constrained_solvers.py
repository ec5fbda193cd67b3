"""The constrained solvers (solvers/multistart.py, scipy_local.py, nlopt_opt.py, pycma_opt.py) on hand-worked toys."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import pytest

from pkmbench import BudgetExhausted, Problem, Variable
from pkmbench.run.counting import CountedProblem
from pkmbench_solvers.multistart import Formulation
from pkmbench_solvers.nlopt_opt import NloptAUGLAG, NloptCCSAQ, NloptCOBYLA, NloptISRES, NloptSLSQP
from pkmbench_solvers.pycma_opt import PycmaAL
from pkmbench_solvers.scipy_local import ScipyCOBYLA, ScipyCOBYQA, ScipySLSQP, ScipyTrustConstr


class HalfPlane(Problem):
    """min (x0 - 2)^2 + (x1 - 1)^2 s.t. x0 + x1 <= 1 on [-3, 3]^2.

    Hand-worked: the unconstrained minimum (2, 1) violates the constraint, so it is active; the
    optimum is the projection of (2, 1) on x0 + x1 = 1: (2, 1) - (1, 1) = (1, 0), f* = 1 + 1 = 2.
    """

    name: ClassVar[str] = "test-half-plane"
    description: ClassVar[str] = "test toy"
    constraint_names = ("x0+x1<=1",)

    def _variables(self) -> list[Variable]:
        return [Variable("x0", -3.0, 3.0), Variable("x1", -3.0, 3.0)]

    def _constraints(self, X: np.ndarray) -> np.ndarray:
        return (X[:, 0] + X[:, 1] - 1.0)[:, None]

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = self._violation_of(self._constraints(X))
        return np.where(v > 0, np.inf, (X[:, 0] - 2) ** 2 + (X[:, 1] - 1) ** 2), v


def _values(X: np.ndarray) -> np.ndarray:
    return np.stack([(X[:, 0] - 1) ** 2 + X[:, 1] ** 2, (X[:, 0] + 1) ** 2 + X[:, 1] ** 2], axis=1)


class Minimax(Problem):
    """min max((x0 - 1)^2 + x1^2, (x0 + 1)^2 + x1^2) s.t. x1 >= 1/2 on [-2, 2]^2.

    Hand-worked: the max is (|x0| + 1)^2 + x1^2, smallest at x0 = 0 and the smallest feasible
    x1 = 1/2: f* = 1 + 1/4 = 1.25 at (0, 0.5), on the kink of the max (both values tie).
    """

    name: ClassVar[str] = "test-minimax"
    description: ClassVar[str] = "test toy"
    constraint_names = ("x1>=1/2",)

    def _variables(self) -> list[Variable]:
        return [Variable("x0", -2.0, 2.0), Variable("x1", -2.0, 2.0)]

    def _constraints(self, X: np.ndarray) -> np.ndarray:
        return (0.5 - X[:, 1])[:, None]

    def _pointwise(self, X: np.ndarray) -> np.ndarray:
        return _values(X)

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = self._violation_of(self._constraints(X))
        return np.where(v > 0, np.inf, _values(X).max(axis=1)), v


class MinimaxPlain(Minimax):
    """The same problem without its per-point values (so the solvers use the plain form)."""

    _pointwise = Problem._pointwise


def _run(solver, problem: Problem, budget: int, seed: int = 0) -> CountedProblem:
    cp = CountedProblem(problem, budget)
    try:
        solver.minimize(cp, budget, np.random.default_rng(seed))
    except BudgetExhausted:
        pass
    return cp


LOCAL = [ScipySLSQP, ScipyTrustConstr, ScipyCOBYQA, ScipyCOBYLA, NloptSLSQP, NloptCCSAQ, NloptCOBYLA,
         NloptAUGLAG]


@pytest.mark.parametrize("cls", LOCAL + [NloptISRES, PycmaAL], ids=lambda c: c.name)
def test_finds_active_constraint_optimum(cls):
    """Each adapter reaches the hand-worked optimum (1, 0), f* = 2, where the constraint is active.

    catches: a sign error in the constraint convention (c <= 0 vs scipy's/nlopt's >= 0; the
    solver would then stay at (2, 1) or in the wrong half), a Jacobian off by the unit-box scale,
    an objective continuation that is wrong at infeasible designs (plain form: no per-point values).
    """
    local = cls in LOCAL
    budget = {NloptAUGLAG: 600, NloptISRES: 2000, PycmaAL: 600, ScipyCOBYQA: 120, ScipyCOBYLA: 150}.get(cls, 250)
    cp = _run(cls(starts=2) if local else cls(), HalfPlane(), budget)
    # AUGLAG explores the infeasible side, where f is only continued; ISRES is stochastic (1e-2
    # at 2000 evaluations: near, not to the last digit); the margin G <= -1e-9 costs ~2e-9
    tol = {NloptAUGLAG: 1e-3, NloptISRES: 1e-2}.get(cls, 1e-7)
    assert cp.fun == pytest.approx(2.0, rel=tol, abs=tol)
    assert cp.x == pytest.approx([1.0, 0.0], abs=np.sqrt(tol) * 3)


def test_epigraph_matches_plain_form():
    """On a minimax toy whose optimum sits on the kink, the epigraph form (per-point values) reaches
    the hand-worked f* = 1.25 at (0, 0.5) to 1e-9, and the plain form (same problem, no values)
    reaches the same optimum (looser: its objective is not smooth there).

    catches: an epigraph that bounds the wrong values (V_j - t with the wrong sign, t not the
    objective), or t's Jacobian column missing; a plain form that differs from the epigraph's optimum.
    """
    epi = _run(ScipySLSQP(starts=2), Minimax(), 400)
    plain = _run(ScipySLSQP(starts=4), MinimaxPlain(), 600)
    assert epi.fun == pytest.approx(1.25, rel=1e-9)
    assert epi.x == pytest.approx([0.0, 0.5], abs=1e-6)
    assert plain.fun == pytest.approx(epi.fun, rel=1e-4)
    assert plain.x == pytest.approx(epi.x, abs=1e-2)


def test_finite_differences_counted():
    """A Jacobian at a new design costs exactly d + 1 counted evaluations (the design and its d
    perturbations, as one population); the objective, constraints and gradient at the same design
    then cost nothing more, and every design the model saw was counted.

    catches: FD evaluations bypassing the counted problem, a cache that re-evaluates the same
    design (counting it twice), or one keyed on something other than the design.
    """
    p = Minimax()
    cp = CountedProblem(p, None)
    form = Formulation(cp, "epigraph", None, 1e-7)
    z = np.array([0.3, 0.6, 2.0])
    J = form.jac(z)
    assert cp.nfev == p.dim + 1 == p.evaluated
    form.cons(z), form.fun(z), form.grad(z)
    assert cp.nfev == p.dim + 1
    # the Jacobian itself, against the hand derivative (unit-box coordinates: width 4 each)
    x0, x1 = -2 + 4 * 0.3, -2 + 4 * 0.6
    want = np.array([[2 * (x0 - 1) * 4, 2 * x1 * 4, -1], [2 * (x0 + 1) * 4, 2 * x1 * 4, -1], [0, -4, 0]])
    assert J == pytest.approx(want, rel=1e-5, abs=1e-5)


@pytest.mark.parametrize("cls", [ScipySLSQP, NloptISRES, PycmaAL], ids=lambda c: c.name)
def test_deterministic_and_seeded(cls):
    """Same seed: identical best design, value and count; another seed: other start designs.

    catches: a start sampler or backend seeded from anything but the run's Generator (the global
    numpy RNG, nlopt's clock seed, pycma's time seed).
    """
    kw = {"starts": 3} if cls is ScipySLSQP else {}
    a, b, c = (_run(cls(**kw), HalfPlane(), 300, seed) for seed in (5, 5, 6))
    assert (a.nfev, a.fun, a.trace) == (b.nfev, b.fun, b.trace)
    assert np.array_equal(a.x, b.x)
    assert a.trace != c.trace


@pytest.mark.parametrize("cls", [ScipySLSQP, ScipyCOBYLA, NloptSLSQP, NloptISRES, PycmaAL],
                         ids=lambda c: c.name)
def test_budget_respected(cls):
    """A budget of 37 is used exactly (the solvers restart while budget remains) and never exceeded.

    catches: FD populations or pycma populations that overrun the budget, a multistart that stops
    with budget left, or one that loops after the counted problem's stop.
    """
    p = Minimax()
    cp = _run(cls(), p, 37)
    assert cp.nfev == 37 == p.evaluated


# -- the "-g" variants of pymoo, optuna and nevergrad (the constraint vector instead of the violation) ----

class TwoCuts(Problem):
    """min (x0 - 2)^2 + (x1 - 1)^2 s.t. g1 = x0 + x1 - 1 <= 0, g2 = x0 - 0.8 <= 0 on [0, 3]^2, whose
    violation is ``max(g1, 0) + 1000 max(g2, 0)`` (a spec that weighs its terms, not the plain sum).

    Hand-worked: on x0 = 0.8, x0 + x1 = 1 gives (0.8, 0.2), f* = 1.2^2 + 0.8^2 = 2.08; KKT:
    -grad f = (2.4, 1.6) = 1.6 (1, 1) + 0.8 (1, 0), both multipliers positive, both constraints active.
    """

    name: ClassVar[str] = "test-two-cuts"
    description: ClassVar[str] = "test toy"
    constraint_names = ("x0+x1<=1", "x0<=0.8")

    def _variables(self) -> list[Variable]:  # feasible: about 5 % of the box
        return [Variable("x0", 0.0, 3.0), Variable("x1", 0.0, 3.0)]

    def _constraints(self, X: np.ndarray) -> np.ndarray:
        return np.stack([X[:, 0] + X[:, 1] - 1.0, X[:, 0] - 0.8], axis=1)

    def _violation_of(self, G: np.ndarray) -> np.ndarray:
        P = np.maximum(G, 0.0)
        return P[:, 0] + 1000.0 * P[:, 1]

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = self._violation_of(self._constraints(X))
        return np.where(v > 0, np.inf, (X[:, 0] - 2) ** 2 + (X[:, 1] - 1) ** 2), v


class _Recorded:
    """Keeps every population the problem evaluated (to compare two runs design by design)."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.seen: list[np.ndarray] = []

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.seen.append(X.copy())
        return super()._evaluate(X)


class TwoCutsSummed(TwoCuts):
    """The same problem with the plain sum of positive parts as its violation (and no vector)."""

    _constraints = Problem._constraints
    constraint_names = ()

    def _evaluate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        G = np.stack([X[:, 0] + X[:, 1] - 1.0, X[:, 0] - 0.8], axis=1)
        v = np.maximum(G, 0.0).sum(axis=1)
        return np.where(v > 0, np.inf, (X[:, 0] - 2) ** 2 + (X[:, 1] - 1) ** 2), v


def _g_pairs():
    from pkmbench_solvers.optuna_mo import OptunaTPE, OptunaTPEG
    from pkmbench_solvers.pymoo_ga import PymooGA, PymooGAG

    return [(PymooGAG, PymooGA, 150), (OptunaTPEG, OptunaTPE, 40)]


@pytest.mark.parametrize("pair", _g_pairs(), ids=lambda p: p[0].name)
def test_g_variant_ranks_by_the_constraint_vector(pair):
    """pymoo and optuna sum the positive parts of the constraints they are given. Fed with G, the
    ``-g`` variant on TwoCuts (violation weighted 1:1000) must follow exactly the run of today's
    variant on TwoCutsSummed (violation = the plain sum of G's positive parts, told as one number),
    and differ from today's variant on TwoCuts itself.

    catches: the ``-g`` variant still passing the summed violation (its run would equal today's on
    TwoCuts), G with a flipped sign or a column dropped or swapped with f (runs would differ).
    """
    g_cls, plain_cls, budget = pair
    rec = {name: type(name, (_Recorded, base), {})() for name, base in
           (("g", TwoCuts), ("twin", TwoCutsSummed), ("plain", TwoCuts))}
    _run(g_cls(), rec["g"], budget, seed=3)
    _run(plain_cls(), rec["twin"], budget, seed=3)
    _run(plain_cls(), rec["plain"], budget, seed=3)
    designs = {k: np.vstack(p.seen) for k, p in rec.items()}
    assert len(designs["g"]) == budget
    assert np.array_equal(designs["g"], designs["twin"])
    assert not np.array_equal(designs["g"], designs["plain"])


def test_nevergrad_cma_g_reaches_the_active_constraint_optimum():
    """nevergrad-cma-g, told G as nevergrad's constraint violation (> 0 violated), ends near the
    hand-worked optimum of HalfPlane, (1, 0) with f* = 2 on the constraint.

    catches: G told with the wrong sign (nevergrad would then penalise the feasible side and its
    mean would settle among infeasible designs, recording nothing near 2), an infinite loss at
    infeasible designs (nevergrad refuses to rank them: CMA's mean then wanders).
    """
    from pkmbench_solvers.nevergrad_opt import NevergradCMAG

    cp = _run(NevergradCMAG(), HalfPlane(), 300, seed=2)
    assert cp.fun == pytest.approx(2.0, rel=1e-2)
    assert cp.x == pytest.approx([1.0, 0.0], abs=0.1)


def _local_vs_global():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "local_vs_global.py"
    spec = importlib.util.spec_from_file_location("local_vs_global", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_local_vs_global_doc_is_generated_from_its_summary():
    """docs/local-vs-global.md's generated blocks are exactly what benchmarks/local_vs_global.py
    renders from the committed docs/data/local-vs-global/summary.json; a summary with one mean rank
    changed renders a different ranking block and reading.

    catches: a number or comparative sentence edited by hand in the page, a summary re-extracted
    without --write, a renderer that ignores the data it is given.
    """
    import copy
    import json

    mod = _local_vs_global()
    assert mod.check() == []
    s = json.loads(mod.SUMMARY.read_text())
    t = copy.deepcopy(s)
    worst = max(t["ranking"]["mean_ranks"], key=t["ranking"]["mean_ranks"].get)
    t["ranking"]["mean_ranks"][worst] = 0.5  # now the best
    a, b = mod.render(s), mod.render(t)
    assert a["ranking"] != b["ranking"] and a["reading"] != b["reading"]
    assert f"`{worst}` (0.50)" in b["reading"]


def test_scipy_local_solvers_run_on_one_blas_thread():
    """While scipy-slsqp solves, every BLAS library loaded in the process (scipy's own OpenBLAS too,
    which numba loads when it compiles a kernel, after the runner's limit) has one thread.

    catches: the run's record depending on the BLAS thread count: SLSQP on crc-eai at 2,000
    evaluations ended at 0.9957027941 with 1 thread and 0.9957028440 with 2.
    """
    from threadpoolctl import threadpool_info, threadpool_limits

    seen: list[int] = []

    class Spy(HalfPlane):
        def _evaluate(self, X):
            seen.extend(i["num_threads"] for i in threadpool_info())
            return super()._evaluate(X)

    import scipy.linalg  # noqa: F401  (scipy's BLAS loaded)

    with threadpool_limits(limits=2):  # as an unlimited library would be
        _run(ScipySLSQP(starts=1), Spy(), 30)
    assert seen and set(seen) == {1}


def test_pycma_writes_no_files(tmp_path, monkeypatch):
    """A pycma-al run leaves its working directory as it found it (review finding I).

    Fails on the code before the fix: ``ConstrainedFitnessAL(logging=False)`` still let pycma's
    ``AugmentedLagrangian`` build its loggers, which create an empty ``outcmaes/`` folder in the
    working directory. catches: any pycma logger (CMA-ES's or the Lagrangian's) left on.
    """
    monkeypatch.chdir(tmp_path)
    cp = _run(PycmaAL(), HalfPlane(), 120)
    assert cp.nfev == 120 and np.isfinite(cp.fun)  # the Lagrangian was used: a feasible design found
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_local_vs_global_reading_ties_medians_as_the_ranking_does():
    """f* = 2: a local median 1e-7 above the best global one is within 1e-6 |f*| (a tie for the
    ranking) and counts as "the best (or tied best)"; 1e-3 above does not.

    catches: the page's "best (or tied best)" compared exactly (<=), while the ranking it sits
    beside ties medians closer than the finest target; a tie precision other than the analysis's."""
    from pkmbench.analysis.core import FINEST_PRECISION

    mod = _local_vs_global()
    assert mod.TIE_PRECISION == FINEST_PRECISION

    def row(local):
        return {"f_star": 2.0, "solvers": {"L": {"median": local}, "G": {"median": 2.0}, "H": {"median": 3.0}}}

    assert mod._at_least_tied(row(2.0 + 1e-7), ["L"], ["G", "H"])
    assert not mod._at_least_tied(row(2.001), ["L"], ["G", "H"])
    assert mod._at_least_tied(row(1.5), ["L"], ["G", "H"])
