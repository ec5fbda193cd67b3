"""Core: registries, parameters, the counted problem, the runner and the store, with toy plugins."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import pkmbench
from pkmbench.run.counting import CountedProblem, ledger
from pkmbench.errors import BudgetExhausted, ConfigError, UnknownNameError
from pkmbench.run import BenchmarkConfig, execute, specs_for
from pkmbench.plugin import OptimizeResult

from conftest import invoke


@pytest.mark.slow
def test_import_is_cheap():
    """catches: a facade that imports the plugin surface (numpy) eagerly: the console script
    (`pkmbench._entry`) must set the BLAS pool sizes before numpy loads, or every forked run
    re-creates a spinning OpenBLAS worker per library (an isolated paper-pso run on crc-eai took
    0.11 s instead of 0.04 s); and a facade that imports a plugin or a backend."""
    code = ("import sys, pkmbench, pkmbench._entry; heavy = [m for m in ('numpy', 'pymoo', 'nevergrad', "
            "'pyswarms', 'matplotlib', 'scipy', 'pkmbench_problems', 'pkmbench_solvers') if m in sys.modules]; "
            "print(heavy); pkmbench.Problem; print([m for m in ('numpy', 'scipy') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[:2] == ["[]", "['numpy']"]  # numpy at the first use of a name


def test_builtins_come_from_entry_points():
    from importlib.metadata import entry_points

    eps = {ep.name: ep.value for ep in entry_points(group="pkmbench.problems")}
    assert eps["crc-eai"].startswith("pkmbench_problems.")
    assert "crc-eai" in pkmbench.problems.names()
    assert pkmbench.get_problem("crc-eai").dim == 4


def test_toy_plugins_load_through_entry_points(toy):
    assert {"toy-sphere", "toy-constrained"} <= set(pkmbench.problems.names())
    p = pkmbench.get_problem("toy-sphere", scale=2.0)
    ev = p.evaluate(np.array([[1.0, -2.0, 0.5, 3.0], [0.0, 0.0, 0.0, 0.0]]))
    assert ev.f.tolist() == [0.0, 2.0 * (1 + 4 + 0.25 + 9)]
    assert ev.violation.tolist() == [0.0, 0.0]


def test_broken_plugin_is_reported_and_skipped(toy, capsys):
    loaded = pkmbench.problems.load_all()
    assert "toy-broken" not in loaded and "toy-sphere" in loaded
    assert "broken on purpose" in pkmbench.problems.failures["toy-broken"]
    code, out, _ = invoke(capsys, "list", "problems")
    assert code == 0
    assert "toy-broken: FAILED TO LOAD: ImportError: this plugin is broken on purpose" in out
    assert "crc-eai:" in out and "toy-sphere:" in out


def test_unknown_name_lists_close_matches():
    with pytest.raises(UnknownNameError, match=r"unknown solver 'paper-psoo'; did you mean paper-pso"):
        pkmbench.get_solver("paper-psoo")


def test_registry_refuses_duplicates():
    from pkmbench.plugin.registry import Registry

    reg = Registry("problem", "pkmbench.none", pkmbench.Problem)

    class A(pkmbench.Problem):
        name = "a"

    class B(pkmbench.Problem):
        name = "a"

    reg.register(A)
    with pytest.raises(ValueError, match="already registered"):
        reg.register(B)


@pytest.mark.parametrize("value, message", [
    (2.0, r"w1: 2.0 is not accepted; expected a number in \[0, 1\]"),
    ("abc", r"w1='abc' is not accepted; expected a number in \[0, 1\]"),
])
def test_parameter_validation(value, message):
    with pytest.raises(ConfigError, match=message):
        pkmbench.get_problem("crc-eai", w1=value)


def test_unknown_parameter():
    with pytest.raises(ConfigError, match=r"unknown key 'w2' \(accepted: w1, workspace"):
        pkmbench.get_problem("crc-eai", w2=0.1)


def test_design_of_wrong_length():
    with pytest.raises(ConfigError, match=r"a design has 4 values \(alpha, a/S, b/S, l/S\), got 3"):
        pkmbench.get_problem("crc-eai").evaluate([1.0, 2.0, 3.0])


def test_counted_problem_enforces_budget_and_traces(toy):
    p = pkmbench.get_problem("toy-sphere")
    c = CountedProblem(p, budget=25)
    rng = np.random.default_rng(1)
    c.evaluate(rng.uniform(-5, 5, (10, 4)))
    c.evaluate(rng.uniform(-5, 5, (10, 4)))
    with pytest.raises(BudgetExhausted):
        c.evaluate(rng.uniform(-5, 5, (10, 4)))  # only 5 of these are evaluated
    assert c.nfev == 25
    with pytest.raises(BudgetExhausted):
        c.evaluate(rng.uniform(-5, 5, (1, 4)))
    assert c.nfev == 25
    nfevs, values = zip(*c.trace)
    assert list(nfevs) == sorted(nfevs) and all(np.diff(values) < 0)
    assert c.trace[-1][1] == c.fun == pytest.approx(float(p.evaluate(c.x).f[0]))


def test_trace_credits_the_first_design_reaching_a_value(toy):
    c = CountedProblem(pkmbench.get_problem("toy-sphere"))
    X = np.tile(pkmbench_center(), (4, 1)) + np.array([[1.5], [1.0], [1.0], [0.5]])
    c.evaluate(X)
    assert c.trace == [[1, 9.0], [2, 4.0], [4, 1.0]]


def test_one_design_at_a_time_gives_the_batch_trace_best_and_least_violation(toy):
    """The one-design path of the counter against the batch path, on the same sequence."""
    rng = np.random.default_rng(7)
    X = rng.uniform(-2.2, 2.2, (60, 2))  # some outside the box; x0 + x1 >= 1 cuts it: all kinds
    batch, single = (CountedProblem(pkmbench.get_problem("toy-constrained")) for _ in range(2))
    batch.evaluate(X[:30])
    batch.evaluate(X[30:])
    for x in X:
        single.evaluate(x)  # a (d,) design, promoted
    assert single.trace == batch.trace and len(batch.trace) >= 3
    assert single.fun == batch.fun and np.array_equal(single.x, batch.x)
    ls, lb = ledger(single), ledger(batch)
    assert ls.v_least == lb.v_least and np.array_equal(ls.x_least, lb.x_least)
    # and by hand: the trace is the running minimum of f over the feasible designs
    ev = pkmbench.get_problem("toy-constrained").evaluate(X)
    best, expected = np.inf, []
    for i, f in enumerate(ev.f):
        if f < best:
            best = f
            expected.append([i + 1, float(f)])
    assert batch.trace == expected


def pkmbench_center():
    import toyplug

    return toyplug.CENTER


def test_runner_never_credits_beyond_budget(toy):
    [spec] = specs_for("toy-sphere", "toy-random", budget=30,
                       options={"toy-random": {"batch": 7, "overshoot": True}})
    rec = execute(spec)
    assert rec["status"] == "ok" and rec["nfev"] == 30
    assert rec["stop_reason"] == "budget" and "budget" in rec["message"]
    assert rec["trace"][-1][0] <= 30


def test_same_seed_same_record_and_seeds_independent_of_other_runs(toy):
    a = specs_for("toy-sphere", ["toy-random"], seeds=3, master_seed=5)
    b = specs_for("toy-sphere", ["toy-random"], seeds=5, master_seed=5)
    ra, rb = execute(a[2]), execute(b[2])
    assert ra["x"] == rb["x"] and ra["trace"] == rb["trace"] and ra["run_id"] == rb["run_id"]
    assert execute(a[0])["x"] != ra["x"]
    other = specs_for("toy-sphere", ["toy-random"], seeds=3, master_seed=6)
    assert execute(other[2])["x"] != ra["x"]


def test_solver_exception_becomes_failed_record(toy):
    [spec] = specs_for("toy-sphere", ["toy-random"], options={"toy-random": {"fail_on_seed": 0}})
    rec = execute(spec)
    assert rec["status"] == "failed"
    assert rec["message"] == "ValueError: toy solver failure"
    assert "in _minimize" in rec["traceback"]
    assert rec["nfev"] == 20  # what it evaluated before failing is still counted
    json.dumps(rec, allow_nan=False)


def test_objective_exception_becomes_failed_record(toy):
    [spec] = specs_for("toy-sphere", ["toy-random"], params={"fail_above": 4.0})
    rec = execute(spec)
    assert rec["status"] == "failed" and "objective exploded" in rec["message"]
    assert rec["stop_reason"] == "failed"


def test_record_has_the_published_keys(toy):
    from pkmbench.data.schema import RECORD_KEYS

    [spec] = specs_for("toy-constrained", ["toy-random"])
    rec = execute(spec)
    assert tuple(rec) == RECORD_KEYS
    assert rec["versions"]["pkmbench"] == pkmbench.__version__
    assert rec["versions"]["solver"] == "toyplug==0.1" and rec["run_index"] == 0
    assert rec["feasible"] is True and rec["violation"] == 0.0
    assert rec["nfev"] == 200 and rec["wall_s"] >= rec["objective_s"] > 0
    assert pkmbench.get_problem("toy-constrained").evaluate(rec["x"]).f[0] == rec["fun"]


def test_infeasible_only_run_reports_least_violation(toy):
    [spec] = specs_for("toy-constrained", ["toy-random"], params={"rhs": 4.0}, budget=20)
    rec = execute(spec)
    assert rec["feasible"] is False and rec["fun"] is None and rec["violation"] > 0
    assert rec["trace"] == []
    p = pkmbench.get_problem("toy-constrained", rhs=4.0)
    assert p.evaluate(rec["x"]).violation[0] == pytest.approx(rec["violation"])


def test_minimize_returns_scipy_like_result(toy):
    res = pkmbench.minimize("toy-sphere", "toy-random", budget=50, master_seed=3, run_index=2)
    assert isinstance(res, OptimizeResult)
    # stopped by the budget: as in scipy, not a success
    assert res.nfev == 50 and not res.success and res.status == 1 and res.stop_reason == "budget"
    # the same run as run index 2 of `pkmbench run --seed 3`
    spec = specs_for("toy-sphere", "toy-random", seeds=3, master_seed=3, budget=50)[2]
    assert execute(spec)["fun"] == res.fun
    assert res.fun == res.history[-1][1]
    assert set(res) >= {"x", "fun", "nfev", "nit", "success", "status", "message", "history"}


def test_config_rejects_bad_counts():
    inst = [pkmbench.Instance("crc-eai", "crc-eai")]
    with pytest.raises(ConfigError, match="--seeds 0"):
        BenchmarkConfig(inst, ["paper-pso"], seeds=0)
    with pytest.raises(ConfigError, match="--budget -5"):
        BenchmarkConfig(inst, ["paper-pso"], budget=-5)
    with pytest.raises(ConfigError, match=r"--budget 1000000000000 is not accepted; expected own or an "
                                          r"integer in \[1, 100,000,000\]"):
        BenchmarkConfig(inst, ["paper-pso"], budget=10**12)


def test_registry_lookups_are_thread_safe(toy):
    from concurrent.futures import ThreadPoolExecutor

    pkmbench.problems.reset()
    pkmbench.solvers.reset()
    with ThreadPoolExecutor(8) as pool:
        names = list(pool.map(lambda _: pkmbench.get_problem("toy-sphere").name, range(32)))
    assert names == ["toy-sphere"] * 32


class _Scripted(pkmbench.Problem):
    """A 2-variable box [0, 1] x [-1, 2] whose _evaluate returns what the test scripts (or, by
    default, f = x0 + x1 and violation 0), recording the arrays it was given."""

    name = "scripted"

    def _variables(self):
        return [pkmbench.Variable("a", 0.0, 1.0), pkmbench.Variable("b", -1.0, 2.0)]

    def _evaluate(self, X):
        self.seen = X
        if getattr(self, "script", None) is not None:
            return self.script(X)
        return X[:, 0] + X[:, 1], np.zeros(len(X))


def test_box_check_at_every_population_size_matches_a_per_design_reference():
    """Populations of 3, 30, 1, 3 and 9,000 designs (the last beyond the tiled-bounds cache, 4,096 cells) with
    designs on the bounds, one ulp outside, NaN and -0.0 on a bound of 0, against a per-design
    Python reference of the box rule; and the plugin gets a copy, bit-equal to the in-box designs.
    catches: bounds tiled for an earlier population size reused, only one side of the box
    checked, NaN taken as inside, a bound itself counted as outside, the caller's array handed
    to the plugin, -0.0 turned into 0.0 on its way to the plugin.
    """
    p = _Scripted()
    lo, hi = [0.0, -1.0], [1.0, 2.0]
    special = np.array([[0.0, -1.0], [1.0, 2.0], [-0.0, 0.5], [np.nextafter(0.0, -1), 0.5],
                        [0.5, np.nextafter(2.0, 3)], [np.nan, 0.5], [0.5, -1.5], [2.0, 3.0]])
    rng = np.random.default_rng(3)
    for n in (3, 30, 1, 3, 9000):
        if n > len(special):  # every special design, among uniform ones around the box
            X = rng.permutation(np.vstack([special, rng.uniform(-0.2, 1.2, (n - len(special), 2)) * [1, 3]
                                           - [0, 1]]))
        else:
            X = special[-n:]
        ev = p.evaluate(X)
        for i, x in enumerate(X):
            inside = all(lo[k] <= x[k] <= hi[k] for k in range(2))  # False for NaN
            if inside:
                assert ev.violation[i] == 0.0 and ev.f[i] == x[0] + x[1]
            else:
                assert ev.f[i] == np.inf and ev.violation[i] > 0.0
    X = special[:3].copy()  # all inside (two on the bounds, -0.0 on the bound 0)
    p.evaluate(X)
    assert p.seen is not X and p.seen.tobytes() == X.tobytes() and np.signbit(p.seen[2, 0])
    p.seen[:] = 7.0  # a plugin that writes into its input does not reach the caller's array
    assert X.tobytes() == special[:3].tobytes()


def test_contract_checks_of_the_fast_path_refuse_and_repair_as_the_slow_path():
    """At 30 designs (the hot path): f = inf with violation 0, a finite f with violation > 0 and a
    negative or infinite violation are refused; NaN is repaired to infeasible; finite values whose
    sum overflows (1e308 each) are accepted unchanged.
    catches: the all-feasible shortcut accepting inf, the mixed check accepting a finite
    infeasible f, a negative violation let through, NaN credited, the finite-sum shortcut refusing
    a valid population.
    """
    from pkmbench.errors import ContractError

    p = _Scripted()
    X = np.tile([0.5, 0.5], (30, 1))
    zeros, ones = np.zeros(30), np.ones(30)

    def f_with(i, value, base=zeros):
        f = base.copy()
        f[i] = value
        return f

    bad = {
        "inf at violation 0": lambda X: (f_with(7, np.inf), zeros.copy()),
        "finite f where infeasible": lambda X: (f_with(3, 1.0, np.full(30, np.inf)), ones.copy()),
        "negative violation": lambda X: (zeros.copy(), f_with(5, -1e-300)),
        "infinite violation": lambda X: (np.full(30, np.inf), f_with(5, np.inf, ones)),
        "f = -inf": lambda X: (f_with(2, -np.inf), zeros.copy()),
    }
    for what, script in bad.items():
        p.script = script
        with pytest.raises(ContractError):
            p.evaluate(X)
    p.script = lambda X: (f_with(4, np.nan), zeros.copy())
    ev = p.evaluate(X)
    assert ev.f[4] == np.inf and ev.violation[4] == 1.0 and ev.violation.sum() == 1.0
    p.script = lambda X: (np.full(30, 1e308), zeros.copy())
    ev = p.evaluate(X)
    assert (ev.f == 1e308).all() and (ev.violation == 0.0).all()
    mixed = np.where(np.arange(30) % 3 == 0, np.inf, 2.0), np.where(np.arange(30) % 3 == 0, 0.5, 0.0)
    p.script = lambda X: (mixed[0].copy(), mixed[1].copy())
    ev = p.evaluate(X)
    assert ev.f.tolist() == mixed[0].tolist() and ev.violation.tolist() == mixed[1].tolist()


def test_one_fast_path_accepts_exactly_what_the_full_checks_accept_unchanged(monkeypatch):
    """Through both routes of the contract's fast path (`evaluate`'s hot path and `_checked`, the
    route of out-of-box and constrained calls), each scripted output gives the same outcome as the
    full checks alone (`_fast_valid` switched off): the same arrays bit for bit, or the same
    breach; an output accepted as is comes back as the plugin's own arrays (no copy on the hot path).

    Fails on the code before the fix (review finding J): the check was written twice, with no
    one helper (`_fast_valid`) to switch off. catches: a fast path that accepts what the full
    checks repair or refuse (NaN credited, -inf, inf at violation 0, a float32 or (n, 1) output
    taken as is), one route checking differently from the other.
    """
    from pkmbench.errors import ContractError
    from pkmbench.plugin import problem as problem_mod

    p = _Scripted()
    n = 30
    X = np.tile([0.5, 0.5], (n, 1))
    z, inf = np.zeros(n), np.full(n, np.inf)

    def put(base, i, value):
        a = np.array(base, dtype=float)
        a[i] = value
        return a

    mixed_f, mixed_v = np.where(np.arange(n) % 3 == 0, np.inf, 2.0), np.where(np.arange(n) % 3 == 0, 0.5, 0.0)
    cases = {  # name: (f, violation, accepted as is)
        "feasible": (np.arange(n, dtype=float), z, True),
        "mixed": (mixed_f, mixed_v, True),
        "all infeasible": (inf, np.ones(n), True),
        "-0.0 violation": (np.ones(n), put(z, 3, -0.0), True),
        "1e308 each": (np.full(n, 1e308), z, True),
        "NaN f": (put(z, 4, np.nan), z, False),
        "NaN violation": (z, put(z, 4, np.nan), False),
        "NaN f, infeasible": (put(mixed_f, 1, np.nan), mixed_v, False),
        "-inf f": (put(z, 2, -np.inf), z, False),
        "inf at violation 0": (put(z, 7, np.inf), z, False),
        "finite where infeasible": (put(inf, 3, 1.0), np.ones(n), False),
        "negative violation": (z, put(z, 5, -1e-300), False),
        "infinite violation": (inf, put(np.ones(n), 5, np.inf), False),
        "float32": (np.ones(n, dtype=np.float32), z, False),
        "column violation": (np.ones(n), z[:, None], False),
    }

    def outcome(call):
        try:
            f, v = call()
        except ContractError as e:
            return ("breach", str(e))
        return ("ok", np.asarray(f).tobytes(), np.asarray(v).tobytes())

    def routes(f, v):
        p.script = lambda X: (f.copy(), v.copy())
        hot = outcome(lambda: (lambda ev: (ev.f, ev.violation))(p.evaluate(X)))
        return hot, outcome(lambda: p._checked(X))

    for name, (f, v, as_is) in cases.items():
        with monkeypatch.context() as m:
            m.setattr(problem_mod, "_fast_valid", lambda out, n: False)
            full = routes(f, v)  # the full checks alone, through both routes
        assert full[0] == full[1], name
        assert routes(f, v) == full, name
        if as_is:  # the fast path took it: the plugin's arrays themselves
            fo, vo = f.copy(), v.copy()
            p.script = lambda X: (fo, vo)
            ev = p.evaluate(X)
            assert ev.f is fo and ev.violation is vo and p._checked(X)[0] is fo, name
        else:
            assert not problem_mod._fast_valid((f, v), n), name
