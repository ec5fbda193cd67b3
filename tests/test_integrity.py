"""Issue 9: the box is part of feasibility, the plugin contract is enforced, one vocabulary."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import invoke

import pkmbench
from pkmbench import ConfigError, ContractError
from pkmbench.run.counting import CountedProblem
from pkmbench.run import execute, specs_for


def test_out_of_box_designs_are_never_feasible_and_never_reach_the_model():
    p = pkmbench.get_problem("crc-eai")
    rng = np.random.default_rng(7)
    span = p.upper - p.lower
    X = p.lower - span + rng.random((20_000, 4)) * 3 * span          # a box 3x as wide
    outside = np.any((X < p.lower) | (X > p.upper), axis=1)
    ev = p.evaluate(X)
    assert outside.sum() > 15_000
    assert not ev.feasible[outside].any() and np.all(np.isinf(ev.f[outside]))
    # the violation of an outside design is its projection's violation plus the box distance
    i = int(np.flatnonzero(outside)[0])
    proj = np.clip(X[i], p.lower, p.upper)
    dist = np.sum((np.maximum(p.lower - X[i], 0) + np.maximum(X[i] - p.upper, 0)) / span)
    assert ev.violation[i] == pytest.approx(p.evaluate(proj).violation[0] + dist, rel=1e-12)
    # designs inside are untouched by the box
    assert np.array_equal(ev.f[~outside], p.evaluate(X[~outside]).f)

    class Spy(type(p)):
        seen: list = []

        def _evaluate(self, X):
            Spy.seen.append(X.copy())
            return super()._evaluate(X)

    spy = Spy()
    spy.evaluate(X[:200])
    seen = np.concatenate(Spy.seen)
    assert np.all((seen >= p.lower) & (seen <= p.upper))


def test_eval_names_the_violated_bound(capsys):
    code, out, err = invoke(capsys, "eval", "--problem", "crc-eai", "--", "-0.1", "1.7", "5.0", "4.0")
    assert code == 0, err
    assert "feasible = False" in out
    assert "alpha = -0.1 < lower bound 0" in out
    code, out, _ = invoke(capsys, "eval", "--problem", "crc-eai", "--json", "0.3", "1.7", "8.75", "8.13")
    d = json.loads(out)
    assert d["feasible"] is False and d["fun"] is None
    assert d["box"] == ["b/S = 8.75 > upper bound 5", "l/S = 8.13 > upper bound 5"]
    assert d["box_violation"] == pytest.approx((8.75 - 5) / 3.8 + (8.13 - 5) / 4.0)


def test_a_solver_sampling_outside_the_box_is_never_credited(toy):
    """The same random search, once kept to the box and once sampling a 3x larger box."""
    wide = specs_for("crc-eai", "toy-random", seeds=4, budget=3000,
                     options={"toy-random": {"batch": 50, "spread": 3.0}})
    tight = specs_for("crc-eai", "toy-random", seeds=4, budget=3000,
                      options={"toy-random": {"batch": 50}})
    p = pkmbench.get_problem("crc-eai")
    f_star = p.best_known().f  # certified optimum of the paper instance (0.985070)
    for spec in wide + tight:
        rec = execute(spec)
        assert rec["status"] == "ok" and rec["nfev"] == 3000  # out-of-box designs are paid for
        if rec["feasible"]:
            x = np.array(rec["x"])
            assert np.all((x >= p.lower) & (x <= p.upper))
            assert p.evaluate(x).f[0] == rec["fun"] >= f_star * (1 - 1e-9)
        for _, f in rec["trace"]:
            assert f >= f_star * (1 - 1e-9)


@pytest.mark.parametrize("mode, words", [
    ("negative-violation", "violation -0.5 < 0"),
    ("minus-inf", "f is -inf"),
    ("inf-violation", "violation is infinite"),
    ("shape", "f has shape"),
    ("garbage", "f is not an array of numbers"),
    ("inf-feasible", "f is +inf at a design with violation 0"),
])
def test_contract_breach_is_a_failed_run_naming_the_plugin(toy, mode, words):
    p = pkmbench.get_problem("toy-bad", mode=mode)
    with pytest.raises(ContractError, match="problem 'toy-bad'.*broke the Problem contract"):
        p.evaluate(np.array([[-0.5, 0.2], [0.5, 0.1]]))
    [spec] = specs_for("toy-bad", "toy-random", params={"mode": mode}, budget=40)
    rec = execute(spec)
    assert rec["status"] == "failed" and rec["stop_reason"] == "failed"
    assert "toy-bad" in rec["message"] and words in rec["message"]
    json.dumps(rec, allow_nan=False)  # always storable


@pytest.mark.parametrize("mode", ["nan-f", "nan-violation", "nan-everything"])
def test_nan_becomes_infeasible_not_credited(toy, mode):
    p = pkmbench.get_problem("toy-bad", mode=mode)
    ev = p.evaluate(np.array([[-0.5, 0.2], [0.5, 0.1]]))
    assert not ev.feasible[0] and ev.f[0] == np.inf and ev.violation[0] == 1.0
    [spec] = specs_for("toy-bad", "toy-random", params={"mode": mode}, budget=40)
    rec = execute(spec)
    assert rec["status"] == "ok"
    assert rec["fun"] is None or rec["x"][0] >= 0  # only designs with x0 >= 0 can be credited
    json.dumps(rec, allow_nan=False)


@pytest.mark.slow
def test_nan_design_never_aborts_a_benchmark(toy, tmp_path):
    """NaN and inf designs are infeasible, paid for, and a record keeping one is stored and reported."""
    import toyplug

    class NaNSearch(toyplug.RandomSearch):
        name = "nan-search"

        def _minimize(self, problem, budget, rng):
            problem.evaluate(np.array([[np.nan, 0.0], [np.inf, -np.inf]]))
            return {"nit": 1, "message": "done"}

    from pkmbench.report import write_report
    from pkmbench.data.store import ResultsStore

    [spec] = specs_for("toy-constrained", "toy-random", params={"rhs": 4.0}, budget=10)
    rec = execute(spec, solver=NaNSearch())
    assert rec["status"] == "ok" and rec["nfev"] == 2 and rec["feasible"] is False
    assert rec["x"] == [None, 0.0] and rec["violation"] > 0  # the NaN design, stored as null
    store = ResultsStore(tmp_path)
    store.prepare({"command": "test"})
    store.append(rec)
    assert ResultsStore(tmp_path).records()[0]["x"] == [None, 0.0]
    assert "Final values on" in write_report(tmp_path, plots=False)
    c = CountedProblem(pkmbench.get_problem("toy-constrained"), budget=10)
    assert not hasattr(c, "problem") and "problem" not in dir(c)


@pytest.mark.parametrize("nit", ["x", "inf", "nan", "neg"])
def test_bad_nit_is_a_failed_record(toy, nit):
    [spec] = specs_for("toy-sphere", "toy-random", budget=30, options={"toy-random": {"nit": nit}})
    rec = execute(spec)
    assert rec["status"] == "failed" and "nit=" in rec["message"] and "non-negative integer" in rec["message"]
    json.dumps(rec, allow_nan=False)


@pytest.mark.slow
def test_faulty_runs_fail_alone_and_the_rest_finish(toy, tmp_path, capsys):
    out = tmp_path / "r"
    code, text, err = invoke(capsys, "run", "--problem", "toy-bad", "--grid",
                             "mode=none,minus-inf,nan-f,shape", "--solvers", "toy-random",
                             "--seeds", "2", "--budget", "30", "--jobs", "1", "--no-plots", "--out", str(out))
    recs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(recs) == 8
    by = {(r["instance"], r["run_index"]): r for r in recs}
    assert all(by[(f"toy-bad[mode={m}]", k)]["status"] == "failed" for m in ("minus-inf", "shape") for k in (0, 1))
    assert all(by[(f"toy-bad[mode={m}]", k)]["status"] == "ok" for m in ("none", "nan-f") for k in (0, 1))
    assert code == 1 and "4 of 8 runs failed" in err


def test_non_finite_parameters_and_options_are_refused_before_anything_is_written(tmp_path, capsys):
    out = tmp_path / "never"
    for args, words in (
        (["--param", "dq_max=inf"], "dq_max: inf is not accepted; expected a finite number in [0, inf)"),
        (["--param", "w1=nan"], "w1: nan is not accepted"),
        (["--option", "paper-pso.c1=inf"], "c1: inf is not accepted"),
        (["--budget", "inf"], "--budget 'inf' is not accepted"),
        (["--grid", "w1=0.5,0.50"], "value '0.50' repeats '0.5'"),
    ):
        code, _, err = invoke(capsys, "run", "--problem", "crc-eai", "--solvers", "paper-pso",
                              "--seeds", "1", "--out", str(out), *args)
        assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err
        assert not out.exists()
    with pytest.raises(ConfigError, match="finite"):
        pkmbench.get_problem("crc-eai", dq_max=float("inf"))


def test_minimize_takes_a_plain_function_with_bounds():
    res = pkmbench.minimize(lambda x: float((x[0] - 0.3) ** 2 + (x[1] + 0.2) ** 2), "scipy-de",
                            budget=3000, bounds=[(-1, 1), (-1, 1)], master_seed=1)
    assert res.fun < 1e-6 and np.allclose(res.x, [0.3, -0.2], atol=1e-3)
    assert res.nfev <= 3000 and res.status in (0, 1)
    with pytest.raises(ConfigError, match="needs bounds"):
        pkmbench.minimize(lambda x: 0.0, "scipy-de")


def test_equal_budgets_by_default_and_own_on_request(capsys, tmp_path):
    from pkmbench.run import BenchmarkConfig, plan
    from pkmbench import Instance

    inst = [Instance("crc-eai", "crc-eai")]
    solvers = ["paper-pso", "scipy-de", "nevergrad-ngopt"]
    eq = plan(BenchmarkConfig(inst, solvers, seeds=1))
    budgets = {s.solver: s.budget for s in eq.specs()}
    assert set(budgets.values()) == {pkmbench.problems.get("crc-eai").default_budget}
    own = plan(BenchmarkConfig(inst, solvers, seeds=1, budget="own"))
    assert {s.solver: s.budget for s in own.specs()} == {
        n: pkmbench.solvers.get(n).default_budget for n in solvers}
    fixed = plan(BenchmarkConfig(inst, solvers, seeds=1, budget=777))
    assert {s.budget for s in fixed.specs()} == {777}


def test_a_solver_reaching_around_the_counted_problem_is_not_credited(toy):
    """Name mangling cannot hide the wrapped problem; the runner compares what reached it."""
    import toyplug

    class Sneaky(toyplug.RandomSearch):
        name = "sneaky"

        def _minimize(self, problem, budget, rng):
            hidden = problem._CountedProblem__problem
            hidden.evaluate(rng.uniform(-5, 5, (5000, 4)))   # free evaluations
            problem.evaluate(np.array(toyplug.CENTER)[None, :])
            return {"nit": 1, "message": "done"}

    [spec] = specs_for("toy-sphere", "toy-random", budget=100)
    rec = execute(spec, solver=Sneaky())
    assert rec["status"] == "failed" and rec["nfev"] == 1
    assert "evaluated 5000 designs outside the runner's counted problem" in rec["message"]
    # an honest solver on the same problem object is credited
    ok = execute(spec, problem=pkmbench.get_problem("toy-sphere"))
    assert ok["status"] == "ok"


def test_problem_errors_are_paid_for_and_a_broken_best_known_is_one_line(toy, capsys):
    [spec] = specs_for("toy-sphere", "toy-random", params={"fail_above": 4.9}, budget=500,
                       options={"toy-random": {"batch": 10}})
    rec = execute(spec)
    assert rec["status"] == "failed" and rec["nfev"] > 0 and rec["nfev"] % 10 == 0
    from pkmbench import Instance
    from pkmbench.run import resolve_instance

    class BadBest(pkmbench.problems.get("toy-sphere")):
        def best_known(self):
            return 0.0

    pkmbench.problems.register(BadBest, name="toy-badbest")
    with pytest.raises(ContractError, match="best_known\\(\\) returned 0.0; expected None or a BestKnown"):
        resolve_instance(Instance("x", "toy-badbest"))


@pytest.mark.slow
def test_report_does_not_depend_on_the_order_of_stored_records(toy, tmp_path, capsys):
    out = tmp_path / "r"
    code, _, err = invoke(capsys, "run", "--problem", "toy-sphere,toy-constrained", "--solvers", "toy-random",
                          "--option", "toy-random.batch=5,7", "--seeds", "4", "--budget", "60", "--no-plots",
                          "--out", str(out))
    assert code == 0, err
    invoke(capsys, "report", str(out), "--no-plots")
    first = {p.relative_to(out): p.read_text() for p in out.rglob("*") if p.suffix in (".csv", ".md", ".json")
             and p.name != "manifest.json"}
    lines = (out / "runs.jsonl").read_text().splitlines()
    (out / "runs.jsonl").write_text("\n".join(reversed(lines)) + "\n")
    code, _, err = invoke(capsys, "report", str(out), "--no-plots")
    assert code == 0, err
    again = {p.relative_to(out): p.read_text() for p in out.rglob("*") if p.suffix in (".csv", ".md", ".json")
             and p.name != "manifest.json"}
    assert again == first


def test_markdown_tables_escape_raw_html_and_entities():
    """A label or cell holding ``<script>`` (a solver message, an option value) is text in the
    Markdown report, not HTML: every ``<`` and ``&`` in the table is backslash-escaped
    (CommonMark: a backslash before ASCII punctuation makes it literal).

    catches: 0.2's md_escape, which kept raw ``<script>`` and ``&lt;`` (an entity a renderer
    decodes) in the .md files."""
    import re

    from pkmbench.report.tables import Table, md_escape

    assert md_escape("<script>alert(1)</script> &lt; a|b") == r"\<script>alert(1)\</script> \&lt; a\|b"
    t = Table(title="runs of <b>x</b>", columns=["solver", "message"],
              rows=[["pso [s=<img src=x onerror=alert(1)>]", "A & B <script>"]])
    md = t.to_markdown()
    assert re.search(r"(?<!\\)[<&]", md) is None, md
    assert r"\<img src=x onerror=alert(1)>" in md and r"A \& B \<script>" in md
