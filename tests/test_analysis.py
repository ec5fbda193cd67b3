"""Cross-run and cross-instance analysis (pkmbench.analysis, frame, suiteplots) against hand computations
and published worked examples."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from pkmbench import ConfigError, analysis as an

INF = float("inf")


def rec(solver, instance, k, trace, nfev=100, status="ok", best_known=None, d=2, budget=100,
        options=None):
    """A format-2 record; ``fun`` is the trace's last value (None: nothing feasible)."""
    fun = trace[-1][1] if trace else None
    return {"format": 2, "run_id": f"{solver}|{instance}|{k}", "instance": instance,
            "problem": instance.split("[")[0], "params": {}, "solver": solver, "options": options or {},
            "run_index": k, "master_seed": 0, "budget": budget,
            "x": [0.5] * d if status == "ok" else None, "fun": fun, "feasible": fun is not None,
            "violation": 0.0, "nfev": nfev, "nit": 1, "wall_s": 0.1, "cpu_s": 0.1, "objective_s": 0.01,
            "status": status, "stop_reason": "budget" if status == "ok" else "failed", "message": "",
            "traceback": "", "trace": trace, "diagnostics": {}, "best_known": best_known, "versions": {}}


# --------------------------------------------------------------------------- ERT (issue 9 point 4)

def issue9_runs():
    """Issue 9's example: 4 ok runs, 2 of which hit the target, and 1 failed run of 250 evaluations.

    Old pkmbench (ok runs only): success 2/4 = 0.50, ERT = (105 + 405 + 600 + 600) / 2 = 855.
    Standard: success 2/5 = 0.40, ERT = (105 + 405 + 600 + 600 + 250) / 2 = 1960 / 2 = 980.
    """
    return [rec("S", "I", 0, [[1, 9.0], [105, 1.0]], 600),
            rec("S", "I", 1, [[1, 8.0], [405, 0.9]], 600),
            rec("S", "I", 2, [[1, 7.0], [300, 2.0]], 600),
            rec("S", "I", 3, [[1, 6.0]], 600),
            # failed after touching the target: still unsuccessful, with its 250 evaluations
            rec("S", "I", 4, [[1, 5.0], [200, 0.5]], 250, status="failed")]


def test_ert_counts_every_run_and_failed_runs_as_unsuccessful():
    e = an.ert(issue9_runs(), 1.0)
    assert e["runs"] == 5 and e["successes"] == 2
    assert e["success_rate"] == pytest.approx(0.40)
    assert e["ert"] == pytest.approx(980.0)
    assert e["evaluations"] == pytest.approx(1960.0)
    assert an.ert(issue9_runs()[:4], 1.0)["ert"] == pytest.approx(855.0)  # the old definition's number
    assert an.ert(issue9_runs(), 0.1)["ert"] == INF
    assert an.hit_evaluations([[3, 5.0], [10, 2.0]], 2.0) == 10.0
    assert an.hit_evaluations([[3, 5.0]], 2.0) is None


def test_ert_interval_simulated_restarts_match_the_geometric_law():
    # one run hits at 10, one fails after 100: a restarted run takes 10 + 100 K evaluations,
    # K ~ failures before the first success, P(K = k) = 0.5^(k + 1).  P(K <= 2) = 0.875 < 0.9 <=
    # P(K <= 3) = 0.9375, so the 90th percentile is 10 + 300 = 310 and the 10th is 10; the mean
    # of the law is 10 + 100 * 1 = 110 = ERT.
    runs = [rec("S", "I", 0, [[10, 1.0]], 10), rec("S", "I", 1, [[1, 5.0]], 100)]
    out = an.ert_interval(runs, 1.0, np.random.default_rng(1), samples=20000)
    assert out["ert"] == pytest.approx(110.0)
    assert (out["low"], out["high"]) == (10.0, 310.0)
    again = an.ert_interval(runs, 1.0, np.random.default_rng(1), samples=20000)
    assert again == out  # deterministic for a seeded Generator
    wide = an.ert_interval(runs, 1.0, np.random.default_rng(1), samples=20000, percentiles=(2.5, 97.5))
    assert (wide["low"], wide["high"]) == (10.0, 510.0)  # P(K <= 4) = 0.969 < 0.975 <= P(K <= 5)
    # resampling the two runs: (s, s) -> 10 w.p. 1/4, mixed -> 110 w.p. 1/2, (f, f) -> inf w.p. 1/4
    boot = an.ert_interval(runs, 1.0, np.random.default_rng(2), samples=4000, method="runs",
                           percentiles=(10, 50))
    assert (boot["low"], boot["high"]) == (10.0, 110.0)
    assert an.ert_interval(runs[1:], 1.0, np.random.default_rng(0))["low"] == INF
    with pytest.raises(ConfigError, match="method"):
        an.ert_interval(runs, 1.0, np.random.default_rng(0), method="bca")


# --------------------------------------------------------------------------- fixed budget

def test_fixed_budget_medians_and_iqr_by_hand():
    runs = [rec("S", "I", 0, [[5, 3.0], [20, 1.0]]),
            rec("S", "I", 1, [[50, 2.0]]),
            rec("S", "I", 2, [[1, 0.1]], 40, status="failed"),
            rec("S", "I", 3, [[1, 4.0], [100, 0.5]])]
    rows = an.fixed_budget(runs)  # budget 100: after 1, 10 and 100 evaluations
    assert [r["evaluations"] for r in rows] == [1, 10, 100]
    # after 1: [4, inf, inf, inf] (failed = inf) -> median and quartiles inf
    assert rows[0]["feasible"] == 1 and rows[0]["median"] == INF and rows[0]["q1"] == INF
    # after 10: sorted [3, 4, inf, inf]: median at position 1.5 touches inf; q1 at 0.75 = 3.75
    assert rows[1]["median"] == INF and rows[1]["q1"] == pytest.approx(3.75) and rows[1]["feasible"] == 2
    # after 100: sorted [0.5, 1, 2, inf]: median 1.5, q1 = 0.5 + 0.75 * 0.5, q3 at 2.25 -> inf
    assert rows[2]["median"] == pytest.approx(1.5) and rows[2]["q1"] == pytest.approx(0.875)
    assert rows[2]["q3"] == INF
    table = an.fixed_budget_table(runs + [rec("T", "I", 0, [[2, 7.0]])], fractions=(0.5,))
    # after 50: [1, 2, 4, inf] -> median 3
    assert {(r["solver"], r["median"]) for r in table} == {("S", 3.0), ("T", 7.0)}


# --------------------------------------------------------------------------- A12, Holm, Mann-Whitney

def test_a12_hand_example():
    # pairs of x = [1, 2, 3] with y = [2, 4]: x > y once (3 > 2), one tie (2 = 2), 4 times less
    assert an.a12([1, 2, 3], [2, 4]) == pytest.approx((1 + 0.5) / 6)
    assert an.a12([2, 4], [1, 2, 3]) == pytest.approx(1 - 0.25)
    assert an.a12([INF, INF], [INF, 1.0]) == pytest.approx((2 + 0.5 * 2) / 4)
    assert [an.a12_magnitude(a) for a in (0.5, 0.6, 0.3, 0.9)] == ["negligible", "small", "medium", "large"]


def test_holm_hand_example():
    # sorted: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03, 0.03 x 2 = 0.06, 0.04 x 1 = 0.04 -> max(0.06, 0.04)
    assert list(an.holm([0.01, 0.04, 0.03, 0.005])) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert list(an.holm([0.5, 0.6])) == pytest.approx([1.0, 1.0])


def _exact_mwu_p(x, y):
    """Two-sided exact permutation p of the rank sum, by enumerating every split of the pooled ranks."""
    pooled = np.concatenate([x, y])
    ranks = np.array([np.mean([i + 1 for i, v in enumerate(sorted(pooled)) if v == p]) for p in pooled])
    mean = len(x) * (len(pooled) + 1) / 2
    obs = abs(ranks[: len(x)].sum() - mean)
    splits = list(itertools.combinations(range(len(pooled)), len(x)))
    return sum(abs(ranks[list(s)].sum() - mean) >= obs - 1e-12 for s in splits) / len(splits)


def test_mann_whitney_small_tied_samples_are_exact():
    x, y = np.array([1.0, 1.0, 2.0]), np.array([2.0, 3.0, 3.0])
    assert an.mannwhitney_p(x, y) == pytest.approx(_exact_mwu_p(x, y))
    assert an.mannwhitney_p([1, 2, 3], [4, 5, 6]) == pytest.approx(2 / math.comb(6, 3))
    assert an.mannwhitney_p([INF, INF], [INF, INF]) == 1.0


def test_compare_to_best_says_when_no_test_can_reject():
    samples = {"A": [1.0, 2.0, 3.0], "B": [4.0, 5.0, 6.0], "C": [7.0, 8.0, INF], "D": [10.0]}
    out = an.compare_to_best(samples)
    assert out["best"] == "A" and out["m"] == 2
    # exact two-sided minimum for 3 vs 3 runs: 2 / C(6, 3) = 0.1; Holm over 2 comparisons: 0.2
    assert out["smallest_p"] == pytest.approx(0.2) and out["can_reject"] is False
    assert "0.2" in out["note"] and "alpha = 0.05" in out["note"] and "no test can reject" in out["note"]
    rows = {r["solver"]: r for r in out["rows"]}
    assert rows["B"]["p"] == pytest.approx(0.1) and rows["B"]["p_holm"] == pytest.approx(0.2)
    assert rows["B"]["a12"] == 1.0 and rows["B"]["magnitude"] == "large"
    assert rows["B"]["verdict"] == "not significantly different"
    assert rows["D"]["verdict"].startswith("no test") and rows["D"]["p"] is None  # one run: no verdict
    assert rows["A"]["verdict"] == "best"
    per = an.compare_per_instance([rec("S", "I", k, [[5, v]]) for k, v in enumerate((1.0, 2.0))]
                                  + [rec("T", "I", k, [[5, 3.0]], status=st) for k, st in enumerate(("ok", "failed"))])
    assert per["I"]["best"] == "S" and per["I"]["rows"][1]["a12"] == 1.0  # failed run: +inf, worst
    big = an.compare_to_best({"A": np.arange(8.0), "B": np.arange(8.0) + 10})
    assert big["smallest_p"] == pytest.approx(2 / math.comb(16, 8)) and big["can_reject"]
    assert big["rows"][1]["verdict"] == "worse"


# --------------------------------------------------------------------------- targets

def test_targets_relative_to_best_known_or_best_seen():
    recs = [rec("S", "known", 0, [[1, 3.0]], best_known=2.0),
            rec("S", "seen", 0, [[1, -3.0], [5, -4.0]]),
            rec("S", "zero", 0, [[1, 1.0]], best_known=0.0),
            rec("S", "beaten", 0, [[1, 0.5]], best_known=1.0),
            rec("S", "nothing", 0, [])]
    tg = an.instance_targets(recs, deltas=(1e-1, 1e-3))
    assert tg["known"]["source"] == "best known" and tg["known"]["targets"] == pytest.approx([2.2, 2.002])
    assert tg["seen"]["source"] == "best seen" and tg["seen"]["f_star"] == -4.0
    assert tg["seen"]["targets"] == pytest.approx([-3.6, -3.996])  # f* + delta |f*|
    assert tg["zero"]["absolute"] and tg["zero"]["targets"] == pytest.approx([0.1, 0.001])
    assert "absolute" in tg["zero"]["note"]
    assert tg["beaten"]["beaten"] and "below the best-known" in tg["beaten"]["note"]
    assert tg["nothing"]["targets"] == [] and tg["nothing"]["source"] == "none"
    given = an.instance_targets(recs, deltas=(1e-1,), best_known={"seen": -5.0})
    assert given["seen"]["source"] == "best known" and given["seen"]["targets"] == pytest.approx([-4.5])
    assert len(an.instance_targets(recs)["known"]["targets"]) == 6  # default 1e-1 ... 1e-6
    for bad in ((), (0.0,), (-1e-3,), (float("nan"),)):
        with pytest.raises(ConfigError, match="target precisions"):
            an.instance_targets(recs, deltas=bad)


# --------------------------------------------------------------------------- runtime ECDF

def ecdf_records():
    # I1: f* = 1 -> targets 1.1, 1.001; I2: f* = 10 -> targets 11, 10.01 (deltas 1e-1, 1e-3)
    return [rec("A", "I1", 0, [[1, 5.0], [10, 1.05], [100, 1.0]], best_known=1.0),  # 1.1 @10, 1.001 @100
            rec("A", "I1", 1, [[2, 1.0]], 30, status="failed", best_known=1.0),    # failed: never
            rec("A", "I2", 0, [[1, 10.005]], best_known=10.0),                     # both @1
            rec("B", "I1", 0, [[50, 1.1]], best_known=1.0),                        # 1.1 @50 (f <= target)
            rec("B", "I1", 1, [[5, 3.0]], best_known=1.0),                         # never
            rec("B", "I2", 0, [[20, 10.5]], best_known=10.0)]                      # 11 @20 only


def test_runtime_ecdf_and_auc_by_hand():
    out = an.runtime_ecdf(ecdf_records(), deltas=(1e-1, 1e-3), budgets=[1, 10, 20, 50, 100])
    assert out["max_budget"] == 100
    # A: each instance weighs 1/2; I1 has 2 targets x 2 runs (1/8 each), I2 2 targets x 1 run (1/4 each)
    # hit times: I1 10, 100, never, never; I2 1, 1
    a, b = out["solvers"]["A"], out["solvers"]["B"]
    assert a["ecdf"] == pytest.approx([0.5, 0.625, 0.625, 0.625, 0.75])
    # B: I1 50 (1/8), never x 3; I2 20 (1/4), never
    assert b["ecdf"] == pytest.approx([0, 0, 0.25, 0.375, 0.375])
    # AUC over log10 b in [0, 2], / 2: each hit t adds weight * (1 - log10(t) / 2)
    assert a["auc"] == pytest.approx(0.5 * 1 + 0.125 * 0.5 + 0.125 * 0)
    assert b["auc"] == pytest.approx(0.25 * (1 - math.log10(20) / 2) + 0.125 * (1 - math.log10(50) / 2))
    # the exact area agrees with a fine numerical integration of the step function
    fine = an.runtime_ecdf(ecdf_records(), deltas=(1e-1, 1e-3), budgets=np.geomspace(1, 100, 20001))
    u = np.linspace(0, 2, 20001)
    assert np.trapezoid(fine["solvers"]["B"]["ecdf"], u) / 2 == pytest.approx(b["auc"], abs=1e-3)
    assert a["instances"] == 2 and a["triples"] == 6


# --------------------------------------------------------------------------- data profiles

def profile_records():
    # I1: d = 1 (d + 1 = 2), f_L = 0 (best known); first feasible values 10, 6, 8 -> f_0 = 8
    # I2: d = 3 (d + 1 = 4), no best known: f_L = 2 (best seen); first values 5, 4 -> f_0 = 4.5
    return [rec("A", "I1", 0, [[1, 10.0], [4, 0.5], [8, 0.005]], best_known=0.0, d=1),
            rec("A", "I1", 1, [[2, 6.0], [6, 0.9]], best_known=0.0, d=1),
            rec("B", "I1", 0, [[3, 8.0], [40, 0.0]], best_known=0.0, d=1),
            rec("B", "I1", 1, [], 10, status="failed", best_known=0.0, d=1),
            rec("A", "I2", 0, [[1, 5.0], [12, 2.0]], d=3),
            rec("B", "I2", 0, [[1, 4.0], [2, 3.0], [100, 2.5]], d=3)]


def test_data_profiles_by_hand():
    alphas = [1, 2, 3, 4, 20, 25]
    out = an.data_profiles(profile_records(), alphas=alphas, weight="pair")
    assert out["f0"] == {"I1": 8.0, "I2": 4.5} and out["fL"] == {"I1": 0.0, "I2": 2.0}
    assert out["source"] == {"I1": "best known", "I2": "best seen"} and out["dimension"] == {"I1": 1, "I2": 3}
    # tau = 0.1: levels I1 0 + 0.1 * 8 = 0.8, I2 2 + 0.1 * 2.5 = 2.25
    #   A: I1 run 0 at 4 evals -> alpha 2, run 1 never (0.9 > 0.8), I2 at 12 -> alpha 3;  3 pairs
    #   B: I1 run 0 at 40 -> alpha 20, failed run never, I2 never (2.5 > 2.25);           3 pairs
    p = out["profiles"][0.1]
    assert p["A"] == pytest.approx([0, 1 / 3, 2 / 3, 2 / 3, 2 / 3, 2 / 3])
    assert p["B"] == pytest.approx([0, 0, 0, 0, 1 / 3, 1 / 3])
    # tau = 1e-3: levels 0.008 and 2.0025: A at 8 -> alpha 4 and at 12 -> alpha 3; B at 40 -> 20
    p = out["profiles"][1e-3]
    assert p["A"] == pytest.approx([0, 0, 1 / 3, 2 / 3, 2 / 3, 2 / 3])
    assert p["B"] == pytest.approx([0, 0, 0, 0, 1 / 3, 1 / 3])
    # instances weighted equally: A's I1 runs weigh 1/4 each, its I2 run 1/2
    inst = an.data_profiles(profile_records(), alphas=alphas, weight="instance")
    assert inst["profiles"][0.1]["A"] == pytest.approx([0, 0.25, 0.75, 0.75, 0.75, 0.75])


# --------------------------------------------------------------------------- ranking (Demšar 2006)

# Demšar (2006), "Statistical comparisons of classifiers over multiple data sets", JMLR 7:1-30,
# Table 6: AUC of C4.5, C4.5+m, C4.5+cf, C4.5+m+cf on 14 UCI data sets, with the ranks printed in
# parentheses. The ranks are used as the scores (rank 1 = best): the printed AUCs tie on
# "voting" (0.975, 0.975) where the paper ranks 2 and 3 from unrounded values.
DEMSAR_NAMES = ("C4.5", "C4.5+m", "C4.5+cf", "C4.5+m+cf")
DEMSAR_RANKS = {
    "adult (sample)": (4, 3, 2, 1), "breast cancer": (1, 2, 3, 4),
    "breast cancer wisconsin": (4, 1, 2, 3), "cmc": (4, 1, 3, 2), "ionosphere": (4, 2, 3, 1),
    "iris": (1, 2.5, 4, 2.5), "liver disorders": (3, 2, 4, 1), "lung cancer": (2.5, 2.5, 4, 1),
    "lymphography": (4, 3, 2, 1), "mushroom": (2.5, 2.5, 2.5, 2.5), "primary tumor": (4, 2.5, 1, 2.5),
    "rheum": (3, 2, 4, 1), "voting": (4, 1, 2, 3), "wine": (3, 1, 4, 2),
}


def test_friedman_and_post_hoc_reproduce_demsar_2006():
    """catches: Friedman without its tie correction (or the correction wrong), ranks of the raw scores
    instead of per instance, the post-hoc's SE, sign or Holm step wrong (per pair and vs control)."""
    scores = {d: dict(zip(DEMSAR_NAMES, r)) for d, r in DEMSAR_RANKS.items()}
    out = an.rank_solvers(scores=scores, control="C4.5")
    # section 3.2.4: average ranks 3.143, 2.000, 2.893, 1.964; chi2_F = 9.28; F_F = 3.69
    assert [out["mean_ranks"][n] for n in DEMSAR_NAMES] == pytest.approx([3.143, 2.000, 2.893, 1.964], abs=5e-4)
    t = out["test"]
    assert t["name"] == "Friedman" and t["chi2_demsar"] == pytest.approx(9.28, abs=5e-3)
    assert t["iman_davenport_F"] == pytest.approx(3.69, abs=5e-3)
    assert t["iman_davenport_p"] < 0.05  # "the critical value of F(3, 39) for alpha = 0.05 is 2.85"
    # Friedman with the tie correction, by hand: rank sums 44, 28, 40.5, 27.5 give chi2_F =
    # 12 / (N k (k + 1)) sum R_j^2 - 3 N (k + 1) = 1299/140; ties (t^3 - t): iris, lung cancer and
    # primary tumor 6 each, mushroom 60 -> C = 1 - 78 / (N k (k^2 - 1)) = 762/840; 1299/140 / C = 1299/127
    assert t["chi2_demsar"] == pytest.approx(1299 / 140, rel=1e-12)
    assert t["statistic"] == pytest.approx(1299 / 127, rel=1e-12)
    x = 1299 / 127  # chi2 with 3 degrees of freedom: sf(x) = erfc(sqrt(x/2)) + sqrt(2x/pi) exp(-x/2)
    assert t["p"] == pytest.approx(math.erfc(math.sqrt(x / 2)) + math.sqrt(2 * x / math.pi) * math.exp(-x / 2))
    # Nemenyi: CD = 2.569 sqrt(4 * 5 / (6 * 14)) = 1.25 at 0.05; 2.291 ... = 1.12 at 0.10
    assert out["cd"] == pytest.approx(1.25, abs=5e-3)
    assert an.rank_solvers(scores=scores, alpha=0.10)["cd"] == pytest.approx(1.12, abs=5e-3)
    # Holm against the control C4.5 (SE = 0.488): z = 2.416, 2.342, 0.512; p = 0.016, 0.019, 0.607;
    # Holm rejects the first two (p < alpha / i = 0.017, 0.025) and keeps the third (the paper's
    # 0.607 is from its rounded z; unrounded ranks give 0.608)
    vs = {v["solver"]: v for v in out["vs_control"]}
    assert [vs[n]["z"] for n in ("C4.5+m+cf", "C4.5+m", "C4.5+cf")] == pytest.approx([2.416, 2.342, 0.512], abs=5e-3)
    assert [vs[n]["p"] for n in ("C4.5+m+cf", "C4.5+m", "C4.5+cf")] == pytest.approx([0.016, 0.019, 0.607], abs=2e-3)
    assert [vs[n]["significant"] for n in ("C4.5+m+cf", "C4.5+m", "C4.5+cf")] == [True, True, False]
    # all pairs: no difference reaches Nemenyi's CD (largest 1.179 < 1.25); the z-test pairs with
    # Holm over 6 comparisons reject none either (smallest p 0.016 x 6 > 0.05)
    assert not any(p["significant"] for p in out["pairs"]) and len(out["pairs"]) == 6
    # each pair by hand: z = (R_a - R_b) / (N SE), SE = sqrt(20 / 84), p = erfc(|z| / sqrt 2);
    # Holm over 6: sorted p 0.0157 x 6 = 0.0943, 0.0192 x 5 = 0.0959, 0.0570 x 4 = 0.2282,
    # 0.0673 x 3 = 0.2018 -> 0.2282 (monotone), 0.608 x 2 -> 1, 0.942 -> 1
    sums = {"C4.5": 44, "C4.5+cf": 40.5, "C4.5+m": 28, "C4.5+m+cf": 27.5}
    holm6 = {("C4.5", "C4.5+cf"): 1.0, ("C4.5", "C4.5+m"): 0.0959, ("C4.5", "C4.5+m+cf"): 0.0943,
             ("C4.5+cf", "C4.5+m"): 0.2282, ("C4.5+cf", "C4.5+m+cf"): 0.2282, ("C4.5+m", "C4.5+m+cf"): 1.0}
    got = {(p["a"], p["b"]): p for p in out["pairs"]}
    assert set(got) == set(holm6)
    for (a, b), adj in holm6.items():
        z = (sums[a] - sums[b]) / 14 / math.sqrt(20 / 84)
        assert got[a, b]["z"] == pytest.approx(z, rel=1e-9)
        assert got[a, b]["p"] == pytest.approx(math.erfc(abs(z) / math.sqrt(2)), rel=1e-9)
        assert got[a, b]["p_holm"] == pytest.approx(adj, abs=5e-4)
    assert out["cd"] > 16.5 / 14  # the largest difference of mean ranks, C4.5 - C4.5+m+cf: 1.179


def test_ranking_from_records_failed_runs_rank_worst():
    recs = []
    for inst, vals in {"I1": (1.0, 2.0, 3.0), "I2": (5.0, 4.0, 6.0), "I3": (1.0, 1.5, None)}.items():
        for solver, v in zip("ABC", vals):
            for k in range(2):
                recs.append(rec(solver, inst, k, [[10, v]] if v is not None else [[10, 0.1]],
                                status="ok" if v is not None else "failed"))
    out = an.rank_solvers(recs)
    # I3: C failed (worst, despite its trace) -> ranks I1 (1,2,3), I2 (2,1,3), I3 (1,2,3)
    assert out["mean_ranks"] == pytest.approx({"A": 4 / 3, "B": 5 / 3, "C": 3.0})
    assert out["scores"]["I3"]["C"] == INF
    # hand-computed chi2: 12 * 3 / (3 * 4) * (16/9 + 25/9 + 9 - 3 * 4^2 / 4) = 3 * 14/9 = 4.667
    assert out["test"]["chi2_demsar"] == pytest.approx(14 / 3)
    two = an.rank_solvers([r for r in recs if r["solver"] != "C"])
    assert two["test"]["name"] == "Wilcoxon signed-rank" and "not applicable" in two["note"]
    one = an.rank_solvers([r for r in recs if r["instance"] == "I1"])
    assert one["test"] is None and "no test" in one["note"]


# --------------------------------------------------------------------------- records, frame, plots

def test_format1_records_are_read():
    old = {"run_id": "r", "problem": "toy", "params": {"w1": 0.6, "arc": "paper"}, "solver": "S",
           "options": {}, "seed": 3, "budget": None, "x": [0.0], "fun": 1.0, "feasible": True, "nfev": 9,
           "status": "ok", "trace": [[2, 1.0]]}
    r = an.normalize(old)
    assert r["run_index"] == 3 and r["instance"] == "toy[arc=paper,w1=0.6]" and r["best_known"] is None
    assert an.instance_name("p", {"a": 0.1234567891}) == "p[a=0.1234567891]"
    assert an.ert([old], 1.0)["ert"] == 2.0
    labels = an.solver_labels([rec("S", "I", 0, [], options={"c1": 1.5}), rec("S", "I", 1, [], options={"c1": 2.0}),
                               rec("T", "I", 0, [], budget=10), rec("T", "I", 1, [], budget=20),
                               rec("U", "I", 0, [], budget=10), rec("U", "J", 0, [], budget=20)])
    assert labels == ["S [c1=1.5]", "S [c1=2]", "T [budget=10]", "T [budget=20]", "U", "U"]


@pytest.mark.slow
def test_frame_load_and_back(tmp_path):
    from pkmbench.data import frame
    from pkmbench.data.store import ResultsStore

    store = ResultsStore(tmp_path)
    store.prepare({"command": "fixture"})
    recs = ecdf_records()
    recs[0]["params"] = {"w1": 0.6}
    for r in recs:
        store.append(r)
    df = frame.load(tmp_path)
    assert len(df) == len(recs) and list(df.columns[:5]) == ["run_id", "instance", "problem", "params", "solver"]
    assert df["trace"].iloc[0] == [[1, 5.0], [10, 1.05], [100, 1.0]]
    assert df["param.w1"].iloc[0] == 0.6 
    assert df["x"].iloc[1] is None and df["fun"].iloc[1] == 1.0
    back = frame.records_of(df)
    stored = {r["run_id"]: r for r in store.records()}
    for r in back:
        assert json.dumps(r, sort_keys=True) == json.dumps(an.normalize(stored[r["run_id"]]), sort_keys=True)
    # the analysis functions take the frame as they take the records
    assert an.runtime_ecdf(df, deltas=(1e-1, 1e-3))["solvers"]["A"]["auc"] == pytest.approx(0.5625)
    assert frame.load(tmp_path / "empty").empty


@pytest.mark.slow
def test_suite_plots_are_drawn(tmp_path):
    import matplotlib.image as mpimg

    from pkmbench.report import suiteplots

    recs = ecdf_records() + [rec("C", "I1", 0, [[3, 2.0]], best_known=1.0), rec("C", "I2", 0, [[3, 12.0]], best_known=10.0)]
    paths = suiteplots.make_suite_plots(recs, tmp_path, title="toy suite")
    assert {p.name for p in paths} == {f"{n}.{e}" for n in ("ecdf", "data-profiles", "cd-diagram")
                                       for e in ("png", "pdf")}
    for p in paths:
        if p.suffix == ".png":
            img = mpimg.imread(p)
            assert img.shape[0] > 200 and img[..., :3].std() > 0.05
        else:
            assert p.stat().st_size > 1000


# --------------------------------------------------------------------------- fair aggregation (issue 23)

def _two_family_records(copies):
    """Family X (problem 'px'): A best, then B, then C; family Y (problem 'py'): the reverse.
    X's instance is repeated ``copies`` times under other names (identical runs)."""
    out = []
    finals_x = {"A": 1.0, "B": 2.0, "C": 3.0}
    finals_y = {"A": 3.0, "B": 2.0, "C": 1.0}
    for c in range(copies):
        for s, f in finals_x.items():
            for k in range(3):
                r = rec(s, f"px[copy={c}]", k, [[1, 9.0], [10 * (1 + k) * int(f), f + 0.01 * k]],
                        best_known=1.0)
                out.append(r)
    for s, f in finals_y.items():
        for k in range(3):
            out.append(rec(s, "py", k, [[1, 9.0], [10 * (1 + k) * int(f), f + 0.01 * k]], best_known=1.0))
    for r in out:
        r["problem"] = r["instance"].split("[")[0]
    return out


def test_a_family_duplicated_three_times_ranks_as_once():
    """catches: cross-instance statistics that weight each instance (the default must be each
    family): with X copied three times, per-instance weighting gives A a mean rank of
    (1 + 1 + 1 + 3) / 4 = 1.5 instead of (1 + 3) / 2 = 2, and the ECDF/profiles lean to X."""
    once, thrice = _two_family_records(1), _two_family_records(3)
    r1, r3 = an.rank_solvers(once), an.rank_solvers(thrice)
    assert r1["mean_ranks"] == r3["mean_ranks"] == {"A": 2.0, "B": 2.0, "C": 2.0}
    assert r1["test"] == r3["test"] and r1["pairs"] == r3["pairs"] and r1["cd"] == r3["cd"]
    assert r3["weighting"] == "family" and "2 families" in r3["weighting_note"]
    per_inst = an.rank_solvers(thrice, weighting="instance")
    assert per_inst["mean_ranks"] == {"A": 1.5, "B": 2.0, "C": 2.5}  # hand: (1+1+1+3)/4, 2, (3+3+3+1)/4
    e1, e3 = an.runtime_ecdf(once), an.runtime_ecdf(thrice)
    for lab in "ABC":
        assert np.allclose(e1["solvers"][lab]["ecdf"], e3["solvers"][lab]["ecdf"])
        assert e1["solvers"][lab]["auc"] == pytest.approx(e3["solvers"][lab]["auc"])
    e3i = an.runtime_ecdf(thrice, weighting="instance")
    assert e3i["solvers"]["A"]["auc"] != pytest.approx(e3["solvers"]["A"]["auc"])
    p1, p3 = an.data_profiles(once), an.data_profiles(thrice)
    for tau in p1["taus"]:
        for lab in "ABC":
            assert np.allclose(p1["profiles"][tau][lab], p3["profiles"][tau][lab])
    # the same grouping given explicitly: three names, one family
    fam = {f"px[copy={c}]": "X" for c in range(3)} | {"py": "Y"}
    assert an.rank_solvers(thrice, families=fam)["mean_ranks"] == r1["mean_ranks"]
    assert an.family_warning(an.instance_families(thrice)) is not None  # 3 of 4 instances are px
    assert an.family_warning(an.instance_families(once)) is None


def test_general_friedman_equals_scipys_tie_corrected_test_on_instance_blocks():
    """catches: a hand-written Friedman statistic that drops or misapplies the tie correction."""
    from scipy.stats import friedmanchisquare

    rng = np.random.default_rng(3)
    scores = {f"I{i}": {s: float(v) for s, v in zip("ABCD", rng.integers(0, 3, 4))} for i in range(9)}
    out = an.rank_solvers(scores=scores, weighting="instance", precision=None)
    ref = friedmanchisquare(*[[scores[i][s] for i in scores] for s in "ABCD"])
    assert out["test"]["statistic"] == pytest.approx(ref.statistic, rel=1e-12)
    assert out["test"]["p"] == pytest.approx(ref.pvalue, rel=1e-10)


@pytest.mark.slow
def test_differences_below_the_finest_target_are_ties_in_ranks_and_tests():
    """catches: ranks and tests decided by differences no target can see (issue 23: medians
    0.970227 that differ in the 7th digit): B is A + 1e-9 |f*| on every run of 10 instances,
    exact comparison makes A rank 1 everywhere (Wilcoxon p = 0.002) and every per-instance
    Mann-Whitney test B worse."""
    recs = []
    for i in range(10):
        for k in range(6):
            f = 2.0 * (1 + 1e-3 * k)  # runs spread far above the tie distance 2e-6
            recs.append(rec("A", f"P{i}", k, [[1, 9.0], [50, f]], best_known=2.0))
            recs.append(rec("B", f"P{i}", k, [[1, 9.0], [50, f + 2e-9]], best_known=2.0))
    out = an.rank_solvers(recs)
    assert out["mean_ranks"] == {"A": 1.5, "B": 1.5}
    assert out["test"]["name"] == "Wilcoxon signed-rank" and out["test"]["p"] == 1.0
    exact = an.rank_solvers(recs, precision=None, weighting="instance")
    assert exact["mean_ranks"] == {"A": 1.0, "B": 2.0} and exact["test"]["p"] < 0.01  # the wrong reading
    for inst, comp in an.compare_per_instance(recs).items():
        rows = {r["solver"]: r for r in comp["rows"]}
        assert rows["A"]["mean_rank"] == rows["B"]["mean_rank"]
        other = next(r for r in comp["rows"] if r["verdict"] != "best")
        assert other["p"] == 1.0 and other["a12"] == 0.5 and other["verdict"] == "not significantly different"
    # a difference above the tolerance is still seen: 3e-6 > 1e-6 * 2
    far = [dict(r, trace=[[1, 9.0], [50, r["trace"][-1][1] + (4e-6 if r["solver"] == "B" else 0)]],
                fun=r["fun"] + (4e-6 if r["solver"] == "B" else 0)) for r in recs]
    assert an.rank_solvers(far)["mean_ranks"]["A"] == 1.0
    assert list(an.snap_ties([1.0, 1.0 + 5e-7, 1.0 + 1.5e-6, INF], 1e-6)) == [1.0, 1.0, 1.0 + 1.5e-6, INF]


def test_a_stored_directory_with_families_in_its_manifest_is_ranked_by_family_without_plugins(tmp_path):
    """catches: a family read from the suite registry or the plugin (issue 23: records carry no
    family key): three problems px0, px1, px2 of one family X, and py of family Y, none of them
    installed. With the manifest's families the ranks are family-weighted, A = (1 + 3) / 2 = 2;
    taking each problem as its own family (the fallback) gives A (1 + 1 + 1 + 3) / 4 = 1.5.
    Also catches a dimension lost when no run has a design and no plugin says it (py: d = 7)."""
    from pkmbench.data.manifest import instance_facts
    from pkmbench.data.store import ResultsStore
    from pkmbench.report import write_report

    recs = _two_family_records(3)
    for r in recs:
        if r["instance"].startswith("px"):
            r["problem"] = "px" + r["instance"][-2]  # px0, px1, px2: three problems, one family
        else:
            r["x"] = None  # no design stored: the dimension only in the manifest
    groups = [{"instance": i, "problem": p, "params": {}, "solver": s, "options": {}, "budget": 100,
               "family": "Y" if i == "py" else "X", "dimension": 7 if i == "py" else 2}
              for i, p, s in dict.fromkeys((r["instance"], r["problem"], r["solver"]) for r in recs)]
    store = ResultsStore(tmp_path / "res")
    store.prepare({"command": "pkmbench run (test)", "plan": {"groups": groups, "seeds": 3, "master_seed": 0}})
    for r in recs:
        store.append(r)
    facts = instance_facts(store.manifest())
    assert facts["py"] == {"family": "Y", "dimension": 7} and facts["px[copy=2]"]["family"] == "X"
    fam = {i: f["family"] for i, f in facts.items()}
    assert an.rank_solvers(store.records(), families=fam)["mean_ranks"] == {"A": 2.0, "B": 2.0, "C": 2.0}
    assert an.rank_solvers(store.records())["mean_ranks"]["A"] == 1.5  # the wrong reading, without them
    write_report(tmp_path / "res", plots=False)
    suite = json.loads((tmp_path / "res" / "summary.json").read_text())["suite"]
    assert suite["ranking"]["mean_ranks"] == {"A": 2.0, "B": 2.0, "C": 2.0}
    assert suite["families"] == {"px[copy=0]": "X", "px[copy=1]": "X", "px[copy=2]": "X", "py": "Y"}
    fams = (tmp_path / "res" / "families.csv").read_text().splitlines()
    assert any(ln.startswith("Y,1,7,") for ln in fams) and any(ln.startswith("X,3,2,") for ln in fams)


def test_a_run_stores_each_instances_family_and_dimension_for_the_report(toy, tmp_path):
    """`pkmbench run` writes what `instance_facts` reads: a suite instance's declared family (not its
    problem's name) and its dimension end up in the manifest, so the report ranks by that family.
    catches: plan_description without family and dimension (the reader then finds no facts in any
    manifest pkmbench writes and silently falls back to one family per problem)."""
    from pkmbench.data.manifest import instance_facts
    from pkmbench.data.store import ResultsStore
    from pkmbench.plugin.suite import Instance
    from pkmbench.run import BenchmarkConfig, execute_plan, plan
    from pkmbench.run.executors.make import make_executor

    insts = [Instance("s-a", "toy-sphere", family="spheres"), Instance("s-b", "toy-sphere", {"scale": 2.0}, family="spheres")]
    p = plan(BenchmarkConfig(insts, ["toy-random"], seeds=1, budget=5))
    execute_plan(p, tmp_path / "res", make_executor("local", 0), command="test",
                echo=lambda s: None)
    dim = p.instances[0].problem.dim
    facts = instance_facts(ResultsStore(tmp_path / "res").manifest())
    assert facts == {"s-a": {"family": "spheres", "dimension": dim}, "s-b": {"family": "spheres", "dimension": dim}}


def test_rank_solvers_from_scores_takes_f_star_by_the_one_rule_and_per_instance_precisions():
    """Scores only: f* is reference_value of best_known (the one f* rule), never the row's
    smallest score; precision may be given per instance.

    catches: the old second f* rule (the row's smallest median, 1000 here: tie distance 1e-3 ties
    A = 1000 and B = 1000.0005) when no f* is given (the rule's "none": the distance is 1e-6
    absolute, no tie); and a single precision for every instance (I2's 1e-3 must tie, I1's
    1e-6 must not, both with f* = 1000 given)."""
    scores = {"I1": {"A": 1000.0, "B": 1000.0005, "C": 2000.0},
              "I2": {"A": 1000.0, "B": 1000.0005, "C": 2000.0}}
    out = an.rank_solvers(scores=scores, weighting="instance")
    assert out["ranks"]["I1"] == {"A": 1.0, "B": 2.0, "C": 3.0}
    assert out["tolerance"]["I1"] == 1e-6
    given = an.rank_solvers(scores=scores, weighting="instance", best_known={"I1": 1000.0, "I2": 1000.0})
    assert given["ranks"]["I1"] == {"A": 1.5, "B": 1.5, "C": 3.0}  # 1e-6 * 1000 = 1e-3 >= 5e-4
    per = an.rank_solvers(scores=scores, weighting="instance", best_known={"I1": 1000.0, "I2": 1000.0},
                          precision={"I1": 1e-7, "I2": 1e-6})
    assert per["ranks"]["I1"] == {"A": 1.0, "B": 2.0, "C": 3.0}  # 1e-7 * 1000 = 1e-4 < 5e-4
    assert per["ranks"]["I2"] == {"A": 1.5, "B": 1.5, "C": 3.0}
    assert per["tolerance"] == pytest.approx({"I1": 1e-4, "I2": 1e-3})


def test_the_weighting_note_counts_each_familys_instances():
    """Families A (3 instances) and B (1): the caption every cross-instance statistic carries.

    catches: the old note "the 4 instances of a family share its weight", which gave the total
    count as if every family held that many (docs/local-vs-global.md: 4 instances in 3 families)."""
    from pkmbench.analysis.core import weighting_note

    fam = {"a1": "A", "a2": "A", "a3": "A", "b": "B"}
    assert weighting_note("family", fam) == ("Weighting: each of the 2 families weighs the same "
                                             "(A: 3 instances, B: 1 instance); a family's instances "
                                             "share its weight evenly.")
    assert weighting_note("instance", fam) == ("Weighting: each of the 4 instances weighs the same "
                                               "(2 families; per-instance weighting).")
    # one instance of one family (the new user's MO run: "each of the 1 families")
    assert weighting_note("family", {"x": "X"}) == ("Weighting: the one family weighs the same (X: 1 instance); "
                                                    "a family's instances share its weight evenly.")
    assert weighting_note("instance", {"x": "X"}) == ("Weighting: the one instance weighs the same "
                                                      "(1 family; per-instance weighting).")
