"""pkmbench.testing: every built-in plugin conforms; each broken toy plugin fails with its sentence."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import pkmbench
from conftest import installed_plugins
from pkmbench.cli.plugins import check_cmd
from pkmbench.testing import (
    ConformanceError, NarrowToy, SphereToy, check, check_names, check_problem, check_solver,
    parametrize_with_checks, problem_checks, run_checks, solver_checks,
)

BAD = Path(__file__).parent / "badplugins"
BUDGET = 60  # evaluations per solver run on the toy problems: enough for every check, and fast
BUDGETS = {"nevergrad-ngopt": 30}  # refits a surrogate at each batch of 30 after the first
# the checks that run a solver several times, start a fresh interpreter or compile: CI runs them
# for every built-in, the quick local loop (-m "not slow") only the cheap ones
SLOW_CHECKS = {"check_solver_warm", "check_solver_cheap_import", "check_problem_cheap_import",
               "check_solver_reproducible", "check_solver_seeds_differ", "check_solver_stops_at_budget",
               "check_solver_improves", "check_solver_infeasible_start", "check_problem_picklable"}


def _declared(group: str) -> set[str]:
    """The entry-point names pyproject.toml declares in ``group``: the built-ins, read from the
    source tree (not from the installed metadata the registries read)."""
    text = (Path(__file__).parents[1] / "pyproject.toml").read_text()
    section = text.split(f'[project.entry-points."{group}"]', 1)[1].split("\n[", 1)[0]
    return set(re.findall(r"^([A-Za-z0-9][\w.+-]*) *=", section, re.M))


BUILTIN = {"problem": _declared("pkmbench.problems"), "solver": _declared("pkmbench.solvers")}


def _cases(kind: str):
    """One case per (plugin, check); a built-in missing from the registry is a failing case, so an
    empty or incomplete registry fails here instead of leaving nothing to run (a skip)."""
    reg = pkmbench.problems if kind == "problem" else pkmbench.solvers
    registered = set(reg.names())
    for name in sorted(BUILTIN[kind] - registered):
        yield pytest.param(name, "registered", f"built-in {kind} {name!r} is declared in pyproject.toml "
                           f"but not registered (reinstall: pip install -e .)", id=f"{name}-registered")
    for name in sorted(registered):
        try:
            checks = (list(problem_checks(name)) if kind == "problem"
                      else list(solver_checks(name, BUDGETS.get(name, BUDGET))))
        except pkmbench.PkmbenchError as e:  # registered, but fails to load
            yield pytest.param(name, "loads", str(e), id=f"{name}-loads")
            continue
        for cname, c in checks:
            marks = (pytest.mark.slow,) if cname in SLOW_CHECKS else ()
            yield pytest.param(name, cname, c, id=f"{name}-{cname}", marks=marks)


def test_every_builtin_is_registered():
    """catches: a registry that finds no entry point at all (every conformance case would vanish,
    which pytest reports as a skip) or misses one built-in (e.g. ``Registry.names`` dropping a
    name, or an entry point deleted from pyproject.toml's list while the plugin stays)."""
    assert len(BUILTIN["problem"]) >= 3 and len(BUILTIN["solver"]) >= 11  # the parse found them
    assert {"crc-eai", "delta-cyl", "orthoglide-cube"} <= BUILTIN["problem"]
    assert {"paper-nms", "paper-ga", "paper-pso", "scipy-nm", "scipy-de", "pymoo-ga", "pyswarms-pso",
            "nevergrad-ngopt", "nevergrad-cma", "nevergrad-de", "nevergrad-pso"} <= BUILTIN["solver"]
    assert set(pkmbench.problems.names()) >= BUILTIN["problem"]
    assert set(pkmbench.solvers.names()) >= BUILTIN["solver"]


@pytest.mark.parametrize("name, cname, c", list(_cases("problem")))
def test_builtin_problem_conforms(name, cname, c):
    """catches: a built-in problem breaking its contract, failing to load or not being registered."""
    if isinstance(c, str):
        pytest.fail(c)
    c()


@pytest.mark.parametrize("name, cname, c", list(_cases("solver")))
def test_builtin_solver_conforms(name, cname, c):
    """catches: a built-in solver breaking its contract, failing to load or not being registered."""
    if isinstance(c, str):
        pytest.fail(c)
    c()


# -- the toy problems of the solver checks ---------------------------------------------------
def test_toy_problems_values():
    s = SphereToy()
    ev = s.evaluate([[1.5, -2.0, 0.5], [0.0, 0.0, 0.0]])
    assert ev.f.tolist() == [0.0, 1.5 ** 2 + 2.0 ** 2 + 0.5 ** 2] and s.seen == 2
    n = NarrowToy()
    ev = n.evaluate([[3.0, -3.0], [3.0, -2.0], [0.0, 0.0]])
    assert ev.f[0] == 18.0 and ev.violation[0] == 0.0
    assert ev.f[1] == np.inf and ev.violation[1] == pytest.approx(0.5)  # distance 1 from the centre
    # the feasible disc is pi 0.25 / 100 of the box: 0.785 %
    X = np.random.default_rng(0).uniform(-5, 5, (200_000, 2))
    assert np.mean(n.evaluate(X).feasible) == pytest.approx(np.pi * 0.25 / 100, rel=0.05)


# -- the broken toy plugins ------------------------------------------------------------------
@pytest.fixture
def bad():
    """Register the broken plugins of tests/badplugins (a dist-info's entry points) for one test."""
    with installed_plugins(BAD, ("badplug", "badheavy")):
        yield


def _first_failure(name: str, kind: str) -> str:
    reg = pkmbench.problems if kind == "problem" else pkmbench.solvers
    with pytest.raises(ConformanceError) as info:
        if kind == "problem":
            check_problem(reg.get(name))
        else:
            check_solver(reg.get(name), BUDGET)
    assert isinstance(info.value, AssertionError)
    return str(info.value)


def _failed(name: str, kind: str) -> set[str]:
    return {r.check for r in run_checks(name, BUDGET) if r.kind == kind and not r.ok}


EXACT = {  # (name, kind) -> the first failure, word for word
    ("bad-negative-violation", "problem"):
        "problem 'bad-negative-violation': _evaluate returns a negative violation (-1.0 at design 0); "
        "it must be >= 0, and 0 exactly when the design is feasible.",
    ("bad-global-rng", "problem"):
        "problem 'bad-global-rng': building or evaluating it changes numpy's global random state "
        "(np.random); draw from a numpy Generator with a fixed seed instead.",
    ("bad-shape", "problem"):
        "problem 'bad-shape': _evaluate returns f of shape () for 23 designs; it must be (23,), "
        "one value per design.",
    # the witness (0, 0) misses x0 + x1 >= 1 by 1
    ("bad-best-known", "problem"):
        "problem 'bad-best-known': its best-known design (0.0, 0.0) is infeasible (violation 1.0).",
    ("bad-heavy-import", "problem"):
        "problem 'bad-heavy-import': importing its module badheavy also imports matplotlib; import a "
        "backend inside the function that uses it, so that `pkmbench list` stays fast.",
    ("bad-budget-ignorer", "solver"):
        "solver 'bad-budget-ignorer': it kept calling evaluate more than 50 times after the budget "
        "stop on the sphere toy problem; let BudgetExhausted propagate (never catch it) and stop at "
        "problem.remaining == 0.",
    ("bad-global-rng-solver", "solver"):
        "solver 'bad-global-rng-solver': a run changes numpy's global random state (np.random); draw "
        "every random number from the Generator passed to _minimize.",
    # 10 designs behind the counter's back, then the budget of 60 through it
    ("bad-uncounted", "solver"):
        "solver 'bad-uncounted': the model evaluated 70 designs of the sphere toy problem but the "
        "counted problem saw 60; evaluate only through the problem passed to _minimize.",
    ("bad-nit", "solver"):
        "solver 'bad-nit': _minimize returns nit = inf; it must be a finite integer >= 0.",
    ("bad-warm", "problem"):
        "problem 'bad-warm': warm() raised RuntimeError: kernel cache is read-only.",
    ("bad-warm-solver", "solver"):
        "solver 'bad-warm-solver': warm() raised RuntimeError: backend failed to compile.",
}

PATTERN = {  # (name, kind) -> the first failure, up to numbers drawn from the sample designs
    ("bad-finite-infeasible", "problem"):
        r"problem 'bad-finite-infeasible': _evaluate returns a finite f \((?P<f>[0-9.e-]+)\) at design "
        r"\d+, whose violation is (?P<v>[0-9.e-]+); an infeasible design must have f = inf\.",
    ("bad-nondeterministic", "problem"):
        r"problem 'bad-nondeterministic': it is not deterministic: evaluating the same designs twice "
        r"gave design 0 f = (?P<a>[0-9.e-]+) then (?P<b>[0-9.e-]+)\.",
    ("bad-unpicklable", "problem"):
        r"problem 'bad-unpicklable': it cannot be pickled \(\w+Error: .*lambda.*\); worker processes "
        r"and Dask need a picklable problem\.",
    ("bad-unseeded", "solver"):
        r"solver 'bad-unseeded': it is not reproducible: two runs from the same seed on the sphere toy "
        r"problem gave different fun \(.+ vs .+\); draw every random number from the Generator passed "
        r"to _minimize\.",
}


@pytest.mark.parametrize("name, kind", list(EXACT), ids=[n for n, _ in EXACT])
@pytest.mark.slow
def test_broken_plugin_fails_with_its_sentence(bad, name, kind):
    assert _first_failure(name, kind) == EXACT[name, kind]


@pytest.mark.parametrize("name, kind", list(PATTERN), ids=[n for n, _ in PATTERN])
def test_broken_plugin_fails_with_its_sentence_pattern(bad, name, kind):
    m = re.fullmatch(PATTERN[name, kind], _first_failure(name, kind))
    assert m, _first_failure(name, kind)
    if "v" in m.groupdict():  # the reported design really is infeasible with a finite f
        assert float(m["v"]) > 0 and np.isfinite(float(m["f"]))
    if "a" in m.groupdict():
        assert float(m["a"]) != float(m["b"])


ONLY = {  # one breach each: exactly these checks fail (the contract-gated ones are skipped)
    "bad-negative-violation": ("problem", {"check_problem_violation"}),
    "bad-finite-infeasible": ("problem", {"check_problem_infeasible_is_inf"}),
    "bad-unpicklable": ("problem", {"check_problem_picklable"}),
    "bad-best-known": ("problem", {"check_problem_best_known"}),
    "bad-heavy-import": ("problem", {"check_problem_cheap_import"}),
    "bad-budget-ignorer": ("solver", {"check_solver_stops_at_budget"}),
    "bad-unseeded": ("solver", {"check_solver_reproducible"}),
    "bad-warm": ("problem", {"check_problem_warm"}),  # catches: warm() not called, or its error swallowed
    "bad-warm-solver": ("solver", {"check_solver_warm"}),
}


@pytest.mark.parametrize("name", list(ONLY))
@pytest.mark.slow
def test_broken_plugin_fails_only_its_check(bad, name):
    kind, expected = ONLY[name]
    assert _failed(name, kind) == expected


def test_a_solver_going_around_the_counter_fails_every_run_it_makes(bad):
    """The runner itself fails a run that evaluated designs outside the counted problem, so
    every check that runs the solver fails, the dedicated check naming the breach."""
    failed = _failed("bad-uncounted", "solver")
    assert "check_solver_uses_counted_problem" in failed
    assert {"check_solver_reproducible", "check_solver_improves"} <= failed


def test_conforming_toy_passes_every_check_of_both_kinds(bad):
    results = run_checks("bad-good", BUDGET)
    assert {r.kind for r in results} == {"problem", "solver"}
    assert [r for r in results if not r.ok or r.skipped] == []
    check("bad-good", BUDGET)  # raises nothing


#: the checks that evaluate the problem, hence skipped once its output contract is broken
GATED = {"check_problem_promotes_design", "check_problem_no_global_rng", "check_problem_deterministic",
         "check_problem_batch_matches_single", "check_problem_diagnostics", "check_problem_best_known",
         "check_problem_picklable", "check_problem_warm"}


def test_gated_checks_are_skipped_after_a_broken_contract(bad):
    """catches: a gated check run anyway (or one missing from the gated list), a check that does not
    evaluate skipped too, and a skipped check counted as a failure (``ok`` false when skipped)."""
    results = {r.check: r for r in run_checks("bad-negative-violation", BUDGET)}
    assert {c for c, r in results.items() if r.skipped} == GATED
    assert {r.skipped for c, r in results.items() if c in GATED} == {"not run: check_problem_violation failed"}
    # the breach is the only failure: a skipped check neither passes nor fails
    assert {c for c, r in results.items() if not r.ok} == {"check_problem_violation"}
    assert all(r.error is None for r in results.values() if r.skipped)
    assert results["check_problem_cheap_import"].skipped is None  # does not evaluate: still run
    assert len(results) == 18


def test_check_by_name(bad):
    with pytest.raises(ConformanceError, match=r"problem 'bad-shape': _evaluate returns f of shape"):
        check("bad-shape")
    with pytest.raises(ConformanceError, match=r"solver 'bad-broken-entry' failed to load: AttributeError"):
        check("bad-broken-entry")
    with pytest.raises(pkmbench.UnknownNameError,
                       match=r"unknown problem or solver 'bad-shap'; did you mean bad-shape"):
        check("bad-shap")
    with pytest.raises(pkmbench.ConfigError, match=r"budget 3 is not accepted; expected an integer >= 8"):
        check("bad-good", budget=3)


PROBLEM_CHECK_NAMES = [
    "check_problem_attributes", "check_problem_default_budget", "check_problem_parameter_defaults",
    "check_problem_variables", "check_problem_shapes", "check_problem_violation",
    "check_problem_infeasible_is_inf", "check_problem_promotes_design", "check_problem_no_global_rng",
    "check_problem_deterministic", "check_problem_batch_matches_single", "check_problem_diagnostics",
    "check_problem_best_known", "check_problem_reference", "check_problem_studies",
    "check_problem_picklable", "check_problem_warm", "check_problem_cheap_import"]


def test_checks_accept_an_instance_with_its_parameters(bad):
    """catches: checks built from an instance that rebuild its class with the default parameters
    (``_subject`` dropping the instance's params), and a best_known check that fails on None.

    The witness (1, 1) with f = 2 is feasible for x0 + x1 >= rhs exactly when rhs <= 2: the
    best-known check passes on the class (rhs = 1) and on an instance with rhs = 2, and must
    fail on an instance with rhs = 3, where (1, 1) misses the constraint by 1."""
    from pkmbench import BestKnown

    good = pkmbench.problems.get("bad-good")
    check_problem(good(rhs=-0.5))  # best_known() is None for rhs <= 0

    class FixedWitness(good):
        def best_known(self):
            return BestKnown(2.0, (1.0, 1.0), "the optimum for rhs = 2 only", exact=True)

    def best_known_check(obj):
        checks = dict(problem_checks(obj))
        assert list(checks) == PROBLEM_CHECK_NAMES
        return checks["check_problem_best_known"]

    best_known_check(FixedWitness)()  # rhs = 1 by default
    best_known_check(FixedWitness(rhs=2.0))()
    with pytest.raises(ConformanceError, match=re.escape(
            "its best-known design (1.0, 1.0) is infeasible (violation 1.0).")):
        best_known_check(FixedWitness(rhs=3.0))()


def test_check_command_prints_one_line_per_check(bad):
    res = CliRunner().invoke(check_cmd, ["bad-unpicklable", "--budget", str(BUDGET)])
    assert res.exit_code == 1, res.output
    lines = res.output.splitlines()
    assert len(lines) == len(list(problem_checks("bad-unpicklable"))) + 1
    failed = [ln for ln in lines if "FAILED" in ln]
    assert len(failed) == 1
    assert re.fullmatch(r"check_problem_picklable +FAILED: problem 'bad-unpicklable': it cannot be "
                        r"pickled .*", failed[0])
    assert re.fullmatch(r"check_problem_shapes +ok", lines[4])
    assert lines[-1] == "18 checks on bad-unpicklable: 1 failed"

    res = CliRunner().invoke(check_cmd, ["bad-good", "--budget", str(BUDGET)])
    assert res.exit_code == 0, res.output
    assert res.output.splitlines()[-1] == "33 checks on bad-good: 0 failed"


def test_a_solver_passing_evaluate_keywords_conforms(bad):
    """catches: the checks' probe wrapper taking ``evaluate(X)`` only (0.2's signature): a solver
    passing ``constraints=`` / ``pointwise=`` explicitly failed check_solver_stops_at_budget with a
    TypeError although the runtime accepts them."""
    results = [r for r in run_checks("bad-keywords", BUDGET) if r.kind == "solver"]
    assert len(results) == len(check_names("solver")) == 15
    assert [(r.check, r.error) for r in results if not r.ok] == []


# -- one contract: what `pkmbench check` refuses is what the runtime refuses ---------------------
class _Contract(pkmbench.Problem):
    """min x0^2 + x1^2 s.t. x0 + x1 >= 0 on [-1, 1]^2, whose `_evaluate` breaks the contract as
    ``mode`` says (on the half of the box where x0 + x1 < 0, or at x0 < 0)."""

    name = "contract-probe"
    description = "breaks the contract as mode says; infeasible: f=inf"
    parameters = {"mode": pkmbench.Param("none", str)}

    def _variables(self):
        x1 = (0.0, 0.0) if self.params["mode"] == "fixed-variable" else (-1.0, 1.0)
        return [pkmbench.Variable("x0", -1.0, 1.0), pkmbench.Variable("x1", *x1)]

    def _evaluate(self, X):
        mode = self.params["mode"]
        v = np.maximum(-(X[:, 0] + X[:, 1]), 0.0)
        f = np.where(v > 0, np.inf, (X ** 2).sum(axis=1))
        left = X[:, 0] < 0
        if mode == "finite-infeasible":
            f = (X ** 2).sum(axis=1)
        elif mode == "negative-violation":
            v = np.where(left, -0.5, v)
        elif mode == "inf-violation":
            v = np.where(left, np.inf, v)
        elif mode == "minus-inf":
            f = np.where(left, -np.inf, f)
        elif mode == "inf-feasible":
            f = np.where(v == 0, np.inf, f)
        elif mode == "nan-f":
            f = np.where(left, np.nan, f)
        elif mode == "nan-violation":
            v = np.where(left, np.nan, v)
        elif mode == "column":
            return f[:, None], v[:, None]
        elif mode == "wrong-length":
            return f[:-1], v[:-1]
        return f, v


def _check_refuses(mode: str) -> bool:
    contract = ("check_problem_variables", "check_problem_shapes", "check_problem_violation",
                "check_problem_infeasible_is_inf")
    checks = dict(problem_checks(_Contract(mode="none")))  # built with a conforming mode first
    try:
        checks = dict(problem_checks(_Contract(mode=mode)))
    except pkmbench.PkmbenchError:
        return True
    try:
        for name in contract:
            checks[name]()
    except ConformanceError:
        return True
    return False


def _runtime_refuses(mode: str) -> bool:
    try:
        p = _Contract(mode=mode)
        X = p.lower + np.random.default_rng(1).random((40, 2)) * (p.upper - p.lower)
        p.evaluate(X)
    except pkmbench.ContractError:
        return True
    return False




@pytest.mark.parametrize("mode, refused", [
    ("none", False), ("nan-f", False), ("nan-violation", False), ("column", False), ("wrong-length", True),
    ("negative-violation", True), ("inf-violation", True), ("minus-inf", True), ("inf-feasible", True),
    pytest.param("finite-infeasible", True),
    pytest.param("fixed-variable", True),
])
def test_check_and_runtime_refuse_the_same_outputs(mode, refused):
    """One contract: `pkmbench check` fails a problem exactly when `Problem` refuses it at run time
    (ContractError: the run becomes a failed record) and NaN, counted infeasible by both, passes.

    catches: a check refusing NaN that the runtime accepts (the two contracts of 0.2), a check that
    lets a negative/inf violation, -inf or an inf f at a feasible design through, a check that
    refuses the (n, 1) columns the runtime accepts (or either accepting a wrong length), and (the two
    strict xfails, until problem.py refuses them too) the runtime repairing a finite f at an
    infeasible design or accepting a fixed variable lower == upper."""
    assert (_check_refuses(mode), _runtime_refuses(mode)) == (refused, refused)


# -- parametrize_with_checks ---------------------------------------------------------------------
def test_parametrize_with_checks_params(bad):
    """catches: a case missing or duplicated, ids not naming plugin and check, an xfail mark that is
    not strict (a stale mark would go unnoticed) or catches any exception (a crash of the check
    itself would pass as expected), and a misspelt xfail key accepted silently."""
    good, search = pkmbench.problems.get("bad-good"), pkmbench.solvers.get("bad-good")
    mark = parametrize_with_checks([good, search], xfail={"check_solver_improves": "a sampler"}, budget=BUDGET)
    assert mark.args[0] == "check"
    params = mark.args[1]
    assert [p.id for p in params] == ([f"bad-good-{n}" for n in check_names("problem")]
                                      + [f"bad-good-{n}" for n in check_names("solver")])
    assert len(params) == 18 + 15
    marked = {p.id: p.marks for p in params if p.marks}
    assert list(marked) == ["bad-good-check_solver_improves"]
    [xf] = marked["bad-good-check_solver_improves"]
    assert xf.name == "xfail" and xf.kwargs == {"reason": "a sampler", "strict": True, "raises": AssertionError}
    with pytest.raises(pkmbench.ConfigError, match=r"xfail names 'check_solver_improve', which is not a check"):
        parametrize_with_checks(good, xfail={"check_solver_improve": "typo"})
    with pytest.raises(pkmbench.ConfigError, match=r"xfail names 'check_solver_improves'"):
        parametrize_with_checks(good, xfail={"check_solver_improves": "a problem has no solver checks"})
    with pytest.raises(pkmbench.ConfigError, match=r"is not a pkmbench Problem or Solver"):
        parametrize_with_checks([good, 3])


@pytest.mark.slow
def test_parametrize_with_checks_in_a_plugins_test_suite(bad, tmp_path):
    """A plugin's own suite run by pytest: its breach marked xfail is an expected failure, a stale
    mark on a passing check fails the run (strict), every other check passes.

    catches: marks not reaching pytest (the breach would fail), a non-strict mark (XPASS would
    pass), checks bound to the wrong plugin (the conforming checks would fail or xfail)."""
    test = tmp_path / "test_plugin_suite.py"
    test.write_text(
        "import pkmbench\n"
        "from pkmbench.testing import parametrize_with_checks\n\n"
        "@parametrize_with_checks(pkmbench.problems.get('bad-warm'),\n"
        "                         xfail={'check_problem_warm': 'known', 'check_problem_studies': 'stale'})\n"
        "def test_conformance(check):\n"
        "    check()\n")
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rA", "-p", "no:cacheprovider", "-p",
                           "no:randomly", "-n", "0", str(test)], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)
    outcomes = {}
    for line in proc.stdout.splitlines():
        m = re.match(r"(PASSED|FAILED|XFAIL|XPASS|ERROR) \S+::test_conformance\[bad-warm-(\w+)\]", line)
        if m:
            outcomes[m[2]] = m[1]
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert outcomes.pop("check_problem_warm") == "XFAIL"
    assert outcomes.pop("check_problem_studies") == "FAILED"  # [XPASS(strict)]
    assert set(outcomes.values()) == {"PASSED"} and len(outcomes) == 16, proc.stdout


# -- the README's plugin example and docs/plugins.md --------------------------------------------
ROOT = Path(__file__).parents[1]


@pytest.mark.slow
def test_readme_plugin_example_passes_pkmbench_check(tmp_path):
    """The README's "Writing a plugin" code block, installed as a plugin through a registry entry
    (a dist-info's entry points), passes every check of `pkmbench check` for both its problem and
    its solver.

    catches: the README's old example (a finite f where the violation is positive, refused by
    check_problem_infeasible_is_inf), a solver example that overruns its budget or never improves,
    and an example that no longer imports from the public surface."""
    from conftest import installed_plugins

    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Writing a plugin", 1)[1].split("\n## ", 1)[0]
    [code] = re.findall(r"```python\n(.*?)```", section, re.S)
    (tmp_path / "readme_plugin.py").write_text(code)
    dist = tmp_path / "readme_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: readme-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[pkmbench.problems]\nmy-pkm = readme_plugin:MyPKM\n\n"
                                           "[pkmbench.solvers]\nmy-search = readme_plugin:MySearch\n")
    with installed_plugins(tmp_path, ("readme_plugin",)):
        results = run_checks("my-pkm", BUDGET) + run_checks("my-search", BUDGET)
    assert [r.kind for r in results] == ["problem"] * 18 + ["solver"] * 15
    assert [(r.check, r.error or r.skipped) for r in results if not r.ok or r.skipped] == []


def _plugin_docs():
    import importlib.util

    spec = importlib.util.spec_from_file_location("plugin_docs", ROOT / "benchmarks" / "plugin_docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_docs_plugins_page_is_what_the_script_generates():
    """catches: a docstring of the author's surface changed (or a name added to pkmbench.plugin's or
    pkmbench.testing's __all__) without running benchmarks/plugin_docs.py, and a hand edit inside
    the generated part."""
    docs = _plugin_docs()
    page = docs.PAGE.read_text()
    assert docs.render_page(page) == page, "docs/plugins.md is out of date: run python benchmarks/plugin_docs.py"
    for name in pkmbench.plugin.__all__ + pkmbench.testing.__all__:
        assert re.search(rf"^### `pkmbench\.(plugin|testing)\.{name}\b", page, re.M), name


def test_docs_plugins_describes_every_attribute_of_the_counted_problem():
    """The hand-written contract names every public attribute of the counted problem a solver gets.

    catches: an attribute added to (or renamed in) `CountedProblem` that the page's solver contract
    does not mention (the 0.2 README listed five of them; authors were left guessing)."""
    from pkmbench.run.counting import CountedProblem

    page = (ROOT / "docs" / "plugins.md").read_text()
    contract = page.split("## The solver contract", 1)[1].split("\n## ", 1)[0]
    public = sorted(n for n in dir(CountedProblem) if not n.startswith("_"))
    assert len(public) >= 16
    missing = [n for n in public if f"`{n}`" not in contract and f"`{n}(" not in contract]
    assert missing == []


def test_a_backend_that_writes_into_the_working_directory_on_import_leaves_it_alone(tmp_path, monkeypatch):
    """A solver whose backend, when imported, writes a file into the working directory and calls
    ``logging.config.dictConfig`` (pyswarms does both: ``report.log``, every existing handler of the
    root logger dropped, every existing logger disabled): its warm check imports it first, and the
    directory, the caller's handler and logger, and the root level are as they were. The backend
    lies in the working directory itself, found through ``''`` on ``sys.path`` (``python -c``, a
    notebook): the check must still import it.
    catches: the checks' backend import run in the caller's directory (a ``report.log`` in the
    repository, every INFO record of the test process written to it); the caller's handler not put
    back after dictConfig dropped it; a logger left disabled; the import failing silently because
    the temporary directory hid a backend found through ``''`` (the reviewer's finding)."""
    import logging

    here = tmp_path / "here"
    here.mkdir()
    (here / "pkmb_noisy_backend.py").write_text(
        "import logging.config, pathlib\n"
        "pathlib.Path('noisy.log').write_text('imported')\n"
        "logging.config.dictConfig({'version': 1, 'handlers': {'f': {'class': 'logging.FileHandler',"
        " 'filename': 'noisy.log'}}, 'root': {'handlers': ['f'], 'level': 'INFO'}})\n")
    monkeypatch.chdir(here)
    monkeypatch.setattr(sys, "path", ["", *sys.path])
    monkeypatch.setattr(sys, "dont_write_bytecode", True)  # the import's own __pycache__ (CI writes bytecode)
    mine, lib_logger = logging.NullHandler(), logging.getLogger("pkmb.some.library")
    root = logging.getLogger()
    root.addHandler(mine)
    try:
        class Noisy(pkmbench.Solver):
            name = "noisy-backend"
            description = "random search; infeasible: penalty"
            requires = ("pkmb_noisy_backend",)

            def _minimize(self, problem, budget, rng):
                problem.evaluate(problem.lower + rng.random((budget, problem.dim)) * (problem.upper - problem.lower))
                return {}

        before = (list(root.handlers), root.level)
        [warm] = [c for name, c in solver_checks(Noisy, BUDGET) if name == "check_solver_warm"]
        warm()
        assert "pkmb_noisy_backend" in sys.modules  # it was imported, from the working directory ...
        assert sorted(p.name for p in here.iterdir()) == ["pkmb_noisy_backend.py"]  # ... and left nothing
        assert (list(root.handlers), root.level) == before and mine in root.handlers
        assert not lib_logger.disabled and sys.path[0] == ""
    finally:
        root.removeHandler(mine)
        sys.modules.pop("pkmb_noisy_backend", None)
