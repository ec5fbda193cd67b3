"""End to end on crc-eai through the CLI: the paper's benchmark, every solver at one budget, a grid."""

from __future__ import annotations

import itertools
import json
import math
import statistics

import pytest

import pkmbench
from conftest import invoke

#: the paper-mode Table V of pkmbench 0.1.0 (README of that release), 10 runs, master seed 0
TABLE_V_0_1 = {
    "paper-nms": {"best": 0.995703, "worst": 1.052676, "mean": 1.013644, "median": 0.998376, "std": 0.026593},
    "paper-ga": {"best": 1.025544, "worst": 1.052462, "mean": 1.038369, "median": 1.038703, "std": 0.009415},
    "paper-pso": {"best": 0.985070, "worst": 0.995703, "mean": 0.987374, "median": 0.985345, "std": 0.004324},
}


def _records(out):
    return [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]


@pytest.mark.slow
def test_paper_mode_reproduces_table_v_and_designs_reevaluate(tmp_path, capsys):
    out = tmp_path / "paper"
    code, text, err = invoke(capsys, "run", "--problem", "crc-eai", "--solvers", "paper-nms,paper-ga,paper-pso",
                             "--seeds", "10", "--budget", "own", "--jobs", "2", "--no-plots", "--out", str(out))
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    [inst] = summary["instances"].values()
    recs = _records(out)
    assert len(recs) == 30 and all(r["status"] == "ok" and r["feasible"] for r in recs)
    assert all(r["budget"] is None and r["stop_reason"] == "converged" for r in recs)
    for name, published in TABLE_V_0_1.items():
        row = inst["solvers"][name]
        for stat, value in published.items():
            assert round(row[stat], 6) == pytest.approx(value, abs=1.5e-6), (name, stat)
        code, out_eval, _ = invoke(capsys, "eval", "--problem", "crc-eai", "--json", *map(repr, row["best_x"]))
        d = json.loads(out_eval)
        assert d["feasible"] is True and d["fun"] == row["best"], name
    assert "Table V of Xu" in text  # the plugin's reference names the paper's table, not the core
    # paper mode is honest about cost: NMS stops after a few hundred evaluations, GA after 60,030
    assert "WARNING: at their own termination the solvers used" in (out / "summary.md").read_text()


def _ranks(values):
    """Average ranks, 1 = smallest (ties, inf included, share their mean rank)."""
    return [sum(w < v for w in values) + (sum(w == v for w in values) + 1) / 2 for v in values]


def _exact_p(x, y):
    """Two-sided exact Mann-Whitney p by enumerating every split of the pooled ranks."""
    pooled = list(x) + list(y)
    ranks = _ranks(pooled)
    mean = len(x) * (len(pooled) + 1) / 2
    obs = abs(sum(ranks[: len(x)]) - mean)
    splits = list(itertools.combinations(range(len(pooled)), len(x)))
    return sum(abs(sum(ranks[i] for i in sp) - mean) >= obs - 1e-12 for sp in splits) / len(splits)


def _holm(p):
    order = sorted(range(len(p)), key=p.__getitem__)
    out, running = [0.0] * len(p), 0.0
    for i, j in enumerate(order):
        running = max(running, min(1.0, (len(p) - i) * p[j]))
        out[j] = running
    return out


def hand_statistics(recs, target):
    """Per solver, from the run records alone: runs, successes, ERT to ``target``, the hitting
    times and the lengths of the unsuccessful runs; then the best solver (lowest mean rank of
    its finals among all finals pooled), A12 and Holm-adjusted exact p against it."""
    by = {}
    for r in recs:
        by.setdefault(r["solver"], []).append(r)
    out, finals = {}, {}
    for s, runs in by.items():
        hits, fails = [], []
        for r in runs:
            hit = next((n for n, f in r["trace"] if f <= target), None) if r["status"] == "ok" else None
            (hits if hit is not None else fails).append(hit if hit is not None else r["nfev"])
        out[s] = {"runs": len(runs), "successes": len(hits), "success_rate": len(hits) / len(runs),
                  "ert": (sum(hits) + sum(fails)) / len(hits) if hits else None, "hits": hits, "fails": fails}
        finals[s] = [r["fun"] if r["status"] == "ok" and r["feasible"] else math.inf for r in runs]
    names = sorted(finals)
    pooled = [v for n in names for v in finals[n]]
    ranks, i, mean_rank = _ranks(pooled), 0, {}
    for n in names:
        mean_rank[n] = sum(ranks[i:i + len(finals[n])]) / len(finals[n])
        i += len(finals[n])
    best = min(names, key=lambda n: (mean_rank[n], statistics.median(finals[n]), n))
    others = [n for n in names if n != best]
    for n, adj in zip(others, _holm([_exact_p(finals[n], finals[best]) for n in others])):
        pairs = [(x > y) + 0.5 * (x == y) for x in finals[n] for y in finals[best]]
        out[n]["a12"], out[n]["p_holm"] = sum(pairs) / len(pairs), adj
    return best, out


def check_statistics(st, recs):
    """The report's statistics equal the hand computation; the ERT interval follows the law of a
    restarted run (2 runs each): both successful -> the two hitting times are equally likely, so
    the 10 and 90 % points of 1000 simulated runs are the smaller and the larger; one success t
    and one failure of n evaluations -> t + K n, P(K = k) = 2^-(k+1): 10 % point t, 90 % point
    t + 3 n (P(K <= 2) = 0.875 < 0.9 <= P(K <= 3)), t + 2 n at a sampling extreme."""
    best, hand = hand_statistics(recs, st["target"])
    assert st["best"] == best
    for label, d in st["solvers"].items():
        h = hand[label]
        assert (d["runs"], d["successes"]) == (h["runs"], h["successes"]), label
        assert d["success_rate"] == pytest.approx(h["success_rate"])
        assert d["ert"] == (None if h["ert"] is None else pytest.approx(h["ert"])), label
        if not h["hits"]:
            assert d["ert_lo"] is None and d["ert_hi"] is None
        elif not h["fails"]:
            assert (d["ert_lo"], d["ert_hi"]) == (min(h["hits"]), max(h["hits"])), label
        else:
            [t], [n] = h["hits"], h["fails"]
            assert d["ert_lo"] == t and d["ert_hi"] is not None and t + 2 * n <= d["ert_hi"] <= t + 3 * n, (label, d)
        if label != best:
            assert d["a12"] == pytest.approx(h["a12"]) and d["p_holm"] == pytest.approx(h["p_holm"]), label
    return hand


#: the eleven population and simplex solvers of the equal-budget table (the constrained multistart
#: solvers have their own tests, tests/test_constrained_solvers.py; here they would double the time)
PAPER_ERA = ["nevergrad-cma", "nevergrad-de", "nevergrad-ngopt", "nevergrad-pso", "paper-ga", "paper-nms",
             "paper-pso", "pymoo-ga", "pyswarms-pso", "scipy-de", "scipy-nm"]


@pytest.mark.slow
def test_every_solver_at_one_budget(tmp_path, capsys):
    """Every solver on crc-eai at one budget; the statistics recomputed by hand from the records.

    catches: ERT over the successful runs only (mean hitting time), success rate over the
    successes, the ERT interval's percentiles or law wrong (e.g. the plain run bootstrap), A12
    reversed (best against other), Holm dropped (raw p), the wrong best solver; budget breaches;
    an unsuccessful run counted with the budget instead of the evaluations it used (paper-nms and
    scipy-nm converge before 400).

    NGOpt runs in batches of 200 instead of 30: it refits its metamodel once per batch (about
    0.25 CPU s each), which made it 95 % of this test's time; the budget stays 400 for every
    solver (the equal-budget rows and warning are part of what is checked), and the statistics'
    cases are the same as with 30 (none / one of two / both runs successful at the median target).
    NGOpt's own behaviour is tested in tests/test_solvers.py."""
    out = tmp_path / "all"
    code, text, err = invoke(capsys, "run", "--problem", "crc-eai", "--solvers", ",".join(PAPER_ERA), "--seeds", "2",
                             "--budget", "400", "--jobs", "2", "--no-plots", "--out", str(out),
                             "--option", "nevergrad-ngopt.num_workers=200")
    assert code == 0, err
    recs = _records(out)
    single = PAPER_ERA
    assert {r["solver"] for r in recs} == set(single) and len(recs) == 2 * len(single)
    assert all(r["status"] == "ok" and r["feasible"] for r in recs), [r["message"] for r in recs if r["status"] != "ok"]
    assert all(r["budget"] == 400 and r["nfev"] <= 400 for r in recs)
    assert all(r["stop_reason"] in ("converged", "budget") for r in recs)
    assert any(r["stop_reason"] == "converged" and r["nfev"] < 400 for r in recs)
    summary = json.loads((out / "summary.json").read_text())
    [inst] = summary["instances"].values()
    assert {row["budget"] for row in inst["rows"]} == {400}
    assert "WARNING: the budgets differ" not in (out / "summary.md").read_text()
    # the default target: f* + 1e-3 |f*|, f* the plugin's best-known value
    f_star = pkmbench.get_problem("crc-eai").best_known().f
    assert inst["statistics"]["target"] == pytest.approx(f_star + 1e-3 * abs(f_star), rel=1e-12)
    check_statistics(inst["statistics"], recs)
    # 2 runs each and 10 comparisons: no outcome can reach 0.05, and the report says so
    st = inst["statistics"]
    assert not st["can_reject"] and "no test can reject" in st["note"]
    fixed = (out / "fixed-budget.csv").read_text().splitlines()
    assert fixed[0] == "solver,budget,f at 1 %,f at 10 %,f at 100 %" and len(fixed) == 1 + len(single)
    # at 1e-3 of f* few runs succeed in 400 evaluations; at the median final value about half do,
    # which exercises every case of the ERT and its interval
    target = sorted(r["fun"] for r in recs)[len(recs) // 2]
    code, _, err = invoke(capsys, "report", str(out), "--target", repr(target), "--no-plots")
    assert code == 0, err
    [again] = json.loads((out / "summary.json").read_text())["instances"].values()
    st = again["statistics"]
    assert st["target"] == target
    hand = check_statistics(st, recs)
    assert sum(h["successes"] for h in hand.values()) >= len(recs) // 2


@pytest.mark.slow
def test_default_budget_is_equal_and_own_warns(tmp_path, capsys):
    out = tmp_path / "own"
    code, _, err = invoke(capsys, "run", "--problem", "crc-eai", "--solvers", "paper-nms,scipy-de", "--seeds", "1",
                          "--budget", "own", "--no-plots", "--out", str(out))
    assert code == 0, err
    assert "WARNING: the budgets differ between solvers" in (out / "summary.md").read_text()
    out = tmp_path / "eq"
    code, _, err = invoke(capsys, "run", "--problem", "crc-eai", "--solvers", "paper-nms,scipy-de", "--seeds", "1",
                          "--no-plots", "--out", str(out))
    assert code == 0, err
    budget = pkmbench.problems.get("crc-eai").default_budget
    assert {r["budget"] for r in _records(out)} == {budget}


@pytest.mark.slow
def test_grid_over_w1_gives_the_grid_table(tmp_path, capsys):
    out = tmp_path / "grid"
    code, text, err = invoke(capsys, "sweep", "--problem", "crc-eai", "--solvers", "paper-pso", "--sweep",
                             "w1=0,1", "--seeds", "2", "--budget", "own", "--no-plots", "--out", str(out),
                             "--option", "paper-pso.max_iter=60")
    assert code == 0, err
    rows = (out / "grid.csv").read_text().splitlines()
    assert rows[0] == "solver,w1,alpha,a/S,b/S,l/S,f,eta1,eta2" and len(rows) == 3
    for line in rows[1:]:
        cells = line.split(",")
        w1, f, eta1, eta2 = float(cells[1]), float(cells[6]), float(cells[7]), float(cells[8])
        assert f == pytest.approx(w1 * eta1 + (1 - w1) * eta2, rel=1e-9)
