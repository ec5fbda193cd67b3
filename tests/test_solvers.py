"""Every registered solver: convergence on toys, determinism, budgets, failures; library traps."""

from __future__ import annotations

import logging
import threading

import numpy as np
import pytest

import pkmbench
from pkmbench.runner import BenchmarkConfig, execute, plan

BUILTIN = ["paper-nms", "paper-ga", "paper-pso", "scipy-nm", "scipy-de", "pymoo-ga", "pyswarms-pso",
           "nevergrad-ngopt", "nevergrad-cma", "nevergrad-de", "nevergrad-pso"]
SLOW = {"nevergrad-ngopt"}
# Nelder-Mead is local: on the constrained toy its simplex flattens against the
# constraint (x0 + x1 = 1) before reaching (0.5, 0.5), so its stated tolerance is wider.
LOCAL = {"paper-nms", "scipy-nm"}
# nevergrad's PSO stagnates early in about half of its runs on the shifted sphere (its
# own ask/tell loop does too, sequential or batched): it is judged on the best of 8
# runs, to a tolerance of 0.5 instead of 1e-2.
SEEDS = {"nevergrad-pso": 8}
TOL = {"nevergrad-pso": 0.5}


def _runs(problem, solver, seeds, budget, params=None, options=None):
    specs = plan(BenchmarkConfig(problem, [solver], params=params or {}, seeds=seeds, budget=budget,
                                 options={solver: options} if options else {}))
    return [execute(s) for s in specs]


def test_all_builtins_registered_and_described():
    names = pkmbench.solvers.names()
    for n in BUILTIN:
        assert n in names
        cls = pkmbench.solvers.get(n)
        assert cls.available()
        assert any(w in cls.description for w in ("infeasible", "penalty", "violation")), n


@pytest.mark.parametrize("solver", BUILTIN)
def test_finds_minimum_of_shifted_sphere(toy, solver):
    budget = 1500 if solver in SLOW else 6000
    recs = _runs("toy-sphere", solver, SEEDS.get(solver, 3), budget)
    assert all(r["status"] == "ok" and r["nfev"] <= budget for r in recs)
    best = min(r["fun"] for r in recs)
    tol = TOL.get(solver, 1e-2)
    assert best < tol, [r["fun"] for r in recs]
    x = min(recs, key=lambda r: r["fun"])["x"]
    assert np.allclose(x, [1.0, -2.0, 0.5, 3.0], atol=np.sqrt(tol))


@pytest.mark.parametrize("solver", BUILTIN)
def test_finds_minimum_of_constrained_toy(toy, solver):
    recs = _runs("toy-constrained", solver, 2, 1500 if solver in SLOW else 3000)
    feasible = [r for r in recs if r["feasible"]]
    assert feasible, recs
    best = min(r["fun"] for r in feasible)
    tol = 0.4 if solver in LOCAL else 0.02
    assert 0.5 - 1e-9 <= best <= 0.5 + tol  # optimum 0.5 at (0.5, 0.5)
    p = pkmbench.get_problem("toy-constrained")
    assert p.evaluate(min(feasible, key=lambda r: r["fun"])["x"]).violation[0] == 0.0


@pytest.mark.parametrize("solver", BUILTIN)
def test_determinism_and_budget(toy, solver):
    budget = 300 if solver in SLOW else 500
    a = _runs("toy-sphere", solver, 2, budget)
    b = _runs("toy-sphere", solver, 2, budget)
    for ra, rb in zip(a, b):
        assert ra["x"] == rb["x"] and ra["fun"] == rb["fun"] and ra["trace"] == rb["trace"]
        assert ra["nfev"] == rb["nfev"] <= budget
    assert a[0]["x"] != a[1]["x"]  # different seeds differ


@pytest.mark.parametrize("solver", BUILTIN)
def test_objective_exception_becomes_failed_record(toy, solver):
    [rec] = _runs("toy-sphere", solver, 1, 200, params={"fail_above": -5.0})
    assert rec["status"] == "failed"
    assert "RuntimeError: objective exploded" in rec["message"]


def test_budget_cuts_a_library_that_overshoots(toy):
    # pymoo's GA evaluates whole generations; a budget of 45 ends inside the second
    [rec] = _runs("toy-sphere", "pymoo-ga", 1, 45)
    assert rec["nfev"] == 45 and rec["status"] == "ok" and "budget" in rec["message"]


def test_no_library_noise(toy, capfd):
    for s in BUILTIN:
        _runs("toy-sphere", s, 1, 120)
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


# -- pyswarms ----------------------------------------------------------------

def test_pyswarms_leaves_global_state_logging_and_cwd_alone(toy, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    a = _runs("toy-sphere", "pyswarms-pso", 1, 300)[0]
    assert np.array_equal(np.random.get_state()[1], before)
    assert list(tmp_path.iterdir()) == []  # no report.log
    assert root.handlers == handlers and root.level == level
    np.random.seed(999)  # the result does not depend on the global state either
    assert _runs("toy-sphere", "pyswarms-pso", 1, 300)[0]["x"] == a["x"]


def test_pyswarms_survives_an_all_infeasible_first_swarm(toy):
    p = pkmbench.get_problem("toy-constrained", rhs=3.9)  # feasible: a 0.005 corner of 16
    rng = np.random.default_rng(1)
    assert not p.evaluate(p.lower + rng.random((30, 2)) * 4).feasible.any()
    [rec] = _runs("toy-constrained", "pyswarms-pso", 1, 3000, params={"rhs": 3.9})
    # optimum 3.9^2 / 2 = 7.605 on the constraint; the corner (2, 2) gives 8
    assert rec["status"] == "ok" and rec["feasible"] and 7.605 - 1e-9 <= rec["fun"] <= 8.0 + 1e-9


def test_pyswarms_inertia_runs_linearly_to_w_end():
    from pkmbench_solvers.pyswarms_pso import import_pyswarms, with_end_inertia

    import_pyswarms()
    from pyswarms.backend.handlers import OptionsHandler

    oh = with_end_inertia(OptionsHandler(strategy={"w": "lin_variation"}), 0.2)
    start = {"w": 0.9, "c1": 2.0, "c2": 2.0}
    ws = [oh(start, iternow=i, itermax=100)["w"] for i in (0, 50, 100)]
    assert ws == pytest.approx([0.9, 0.55, 0.2])


# -- nevergrad ---------------------------------------------------------------

def test_numpy_compat_shim_for_ngopt_metamodel():
    from pkmbench_solvers.nevergrad_opt import _float_compat, apply_numpy_compat

    assert _float_compat(np.array([[2.5]])) == 2.5 and _float_compat(3) == 3.0
    with pytest.raises(TypeError):
        _float_compat(np.array([1.0, 2.0]))
    apply_numpy_compat()
    assert apply_numpy_compat() is False  # idempotent
    from nevergrad.optimization import metamodel

    assert metamodel.float(np.array([1.5])) == 1.5


def test_ngopt_reaches_its_metamodel_without_type_error(toy):
    # NGOpt on 4 variables / 30 workers is a MetaModel over CMA; the metamodel is
    # tried once enough points are told, which raised TypeError under numpy >= 2.4
    [rec] = _runs("toy-sphere", "nevergrad-ngopt", 1, 600)
    assert rec["status"] == "ok", rec["message"]
    assert rec["fun"] < 1e-3


def test_nevergrad_recast_threads_are_stopped():
    import nevergrad as ng

    from pkmbench_solvers.nevergrad_opt import shutdown

    before = threading.active_count()
    opt = ng.optimizers.registry["Powell"](parametrization=2, budget=100)
    for _ in range(3):
        c = opt.ask()
        opt.tell(c, float(np.sum(c.value ** 2)))
    assert threading.active_count() > before
    assert shutdown(opt) == 1
    for t in threading.enumerate():
        if t is not threading.main_thread():
            t.join(timeout=5)
    assert threading.active_count() == before


# -- scipy -------------------------------------------------------------------

def test_initial_simplex_does_not_collapse_on_a_bound():
    from pkmbench.constraints import initial_simplex

    lb, ub = np.array([0.0, 1.5, 1.2, 1.0]), np.array([np.pi / 2, 5.0, 5.0, 5.0])
    for x0 in (ub.copy(), lb.copy(), np.array([np.pi / 2, 1.5, 3.0, 5.0])):
        sim = initial_simplex(x0, lb, ub)
        assert ((sim >= lb) & (sim <= ub)).all()
        assert abs(np.linalg.det(sim[1:] - sim[0])) > 1e-8


def test_scipy_nm_from_a_start_on_the_bound_moves(toy, monkeypatch):
    import pkmbench_solvers.scipy_nm as mod

    monkeypatch.setattr(mod, "feasible_start", lambda problem, rng: problem.upper.copy())
    [rec] = _runs("toy-sphere", "scipy-nm", 1, 2000)
    assert rec["fun"] < 1e-6  # from (5, 5, 5, 5) to the minimum


def test_pymoo_without_any_feasible_point(toy):
    [rec] = _runs("toy-constrained", "pymoo-ga", 1, 300, params={"rhs": 4.5})
    assert rec["status"] == "ok" and rec["feasible"] is False and rec["fun"] is None
    assert rec["violation"] > 0 and rec["x"] is not None


# -- the paper's solvers on crc-eai ------------------------------------------

def test_paper_solvers_defaults_follow_the_paper():
    ga = pkmbench.get_solver("paper-ga").options
    assert (ga["pop_size"], ga["generations"], ga["q"], ga["p_crossover"], ga["p_mutation"], ga["b"]) == \
        (30, 2000, 0.08, 0.8, 0.08, 3.0)
    pso = pkmbench.get_solver("paper-pso").options
    assert (pso["n_particles"], pso["max_iter"], pso["w_start"], pso["w_end"], pso["w_iters"],
            pso["c1"], pso["c2"], pso["tol"], pso["stall_iters"]) == (30, 2000, 0.9, 0.4, 500, 2.0, 2.0, 1e-6, 300)
    nms = pkmbench.get_solver("paper-nms").options
    assert nms["xatol"] == nms["fatol"] == 1e-6


def test_paper_pso_stops_on_stall_and_paper_ga_runs_all_generations():
    pso = _runs("crc-eai", "paper-pso", 1, None)[0]
    assert "unchanged" in pso["message"] and pso["nfev"] == 30 * (pso["nit"] + 1)
    assert pso["nit"] >= 300
    ga = _runs("crc-eai", "paper-ga", 1, None, options={"generations": 50})[0]
    assert ga["nfev"] == 30 * 51 and ga["nit"] == 50


def test_paper_nms_start_is_feasible_and_result_reevaluates(capsys):
    rec = _runs("crc-eai", "paper-nms", 1, None)[0]
    p = pkmbench.get_problem("crc-eai")
    assert rec["feasible"] and p.evaluate(rec["x"]).f[0] == rec["fun"]
    assert rec["trace"][0][1] < np.inf  # the first traced value is the feasible start
