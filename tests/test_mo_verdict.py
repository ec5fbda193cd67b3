"""The multi-objective report's verdict follows the single-objective verdict's rule (issue 21):
with two solvers across instances the Wilcoxon signed-rank p decides, per instance the
Holm-adjusted Mann-Whitney comparison with the best, through the one shared function."""

from __future__ import annotations

import numpy as np
from scipy import stats as ss

from pkmbench.analysis import biobj as an
from pkmbench.report import biobj as rb


def _entry(vals):
    """An `indicator_table` entry with these final hv_diff values (the fields the ranking reads)."""
    vals = [float(v) for v in vals]
    return {"runs": len(vals), "failed": 0, "run_index": list(range(len(vals))), "hv_diff": vals,
            "igd_plus": vals, "eps_add": vals, "size": [1] * len(vals),
            "stats": {"hv_diff": {"median": float(np.median(vals))}}}


NO_ECDF = {"solvers": {}}


def test_two_solvers_across_instances_are_judged_by_wilcoxon_not_by_the_post_hoc():
    """A beats B on each of 5 instances (5 families). By hand: Wilcoxon signed-rank on 5 pairs of
    one sign has exact p = 2 / 2^5 = 0.0625 (not significant), while the Holm post-hoc z-test on
    the mean ranks gives z = 1 / sqrt(2 * 3 / (6 * 5)) = 2.236, p = 0.025 (significant). The
    single-objective verdict reports the Wilcoxon test for two solvers, so must this one.

    catches: the verdict of the code before (it counted the post-hoc pairs: "1 of 1 pairs differ
    significantly (Holm p < 0.05)"), i.e. two rules for one question."""
    table = {f"i{k}": {"A": _entry([0.010, 0.011, 0.012]), "B": _entry([0.10, 0.11, 0.12])} for k in range(5)}
    rk = an.rank(table, {i: i for i in table})
    assert ss.wilcoxon([1.0] * 5, [2.0] * 5).pvalue == 0.0625        # the independent value
    assert rk["pairs"][0]["p_holm"] < 0.05                            # the post-hoc disagrees
    line = rb._verdict(rk, NO_ECDF, table)
    assert "A has the best mean rank (1.00) over 5 instances" in line
    assert "the difference is not significant (Wilcoxon signed-rank p = 0.0625 >= 0.05)" in line
    assert "Holm" not in line and "best per instance (lowest mean rank of its runs' final values): A on 5" in line


def test_one_instance_is_judged_by_mann_whitney_against_the_best():
    """One instance, 5 runs each, A's all better: exact two-sided Mann-Whitney p = 2 / C(10, 5) =
    0.0079 < 0.05, so B is significantly worse; C within 1e-5 (the finest target) of A ties.

    catches: the old verdict's "no test" for one instance (the ranking needs 2 blocks), and a
    per-instance rule without the finest-target ties (C would then be "worse" or "best")."""
    a = [0.010, 0.011, 0.012, 0.013, 0.014]
    table = {"only": {"A": _entry(a), "B": _entry([0.2, 0.21, 0.22, 0.23, 0.24]),
                      "C": _entry([v + 2e-6 for v in a])}}
    rk = an.rank(table, {"only": "only"})
    line = rb._verdict(rk, NO_ECDF, table)
    assert 2 / 252 < 0.05
    assert line.startswith("Verdict (multi-objective, final indicator difference ΔHV) on only: A is best")
    assert "significantly worse (Holm p < 0.05): B" in line
    assert "not significantly different (Holm p >= 0.05): C" in line


def test_the_rule_is_the_single_objective_function_itself(monkeypatch):
    """catches: a copy of the single-objective verdict in the MO report (a change of the rule in
    pkmbench.report.build would then leave the MO verdict behind)."""
    import pkmbench.report
    from pkmbench.report import build

    assert pkmbench.report.verdict is build.verdict
    table = {"i0": {"A": _entry([0.1, 0.2]), "B": _entry([0.3, 0.4])}}
    monkeypatch.setattr(pkmbench.report, "verdict", lambda reps, stats, rank=None, alpha=0.05:
                        f"Verdict: shared rule on {[r.name for r in reps]}, best {stats['i0']['best']}.")
    line = rb._verdict(an.rank(table, {"i0": "i0"}), NO_ECDF, table)
    assert line == "Verdict (multi-objective, final indicator difference ΔHV): shared rule on ['i0'], best A."


def test_too_few_runs_and_equal_ecdf_areas_are_said_as_they_are():
    """Two runs each (the new user's crc-eai-biobj run): the smallest two-sided Mann-Whitney p for 2
    against 2 is 2 / C(4, 2) = 0.333, so no test can reach 0.05 and the verdict says more runs are
    needed; two solvers with the same ECDF area (0.000: no target reached) are not a "largest".
    catches: the verdict naming the alphabetically last of equal areas ("largest runtime-ECDF area:
    weighted-sum (0.000)" beside nsga2's 0.000), and "not significantly different" said as if a test
    could have told."""
    table = {"only": {"A": _entry([0.010, 0.011]), "B": _entry([0.2, 0.21])}}
    rk = an.rank(table, {"only": "only"})
    zero = {"solvers": {"A": {"auc": 0.0}, "B": {"auc": 0.0}}}
    line = rb._verdict(rk, zero, table)
    assert 2 / 6 > 0.05
    assert "not significantly different (Holm p >= 0.05): B (with these run counts no test can reach" in line
    assert line.endswith("; no solver reached a runtime-ECDF target (every area 0.000).")
    shared = {"solvers": {"A": {"auc": 0.41234}, "B": {"auc": 0.41199}, "C": {"auc": 0.2}}}
    assert rb._verdict(rk, shared, table).endswith("; largest runtime-ECDF area 0.412, shared by A, B.")
    one = {"solvers": {"A": {"auc": 0.2}, "B": {"auc": 0.5}}}
    assert rb._verdict(rk, one, table).endswith("; largest runtime-ECDF area: B (0.500).")


def test_equal_mean_ranks_name_no_best_solver():
    """The reviewer's finding: with every run failed (44 of 44 on the pkm suite) every solver has
    the same mean rank, and the verdict named the alphabetically first as best. It now says they
    tie. catches: a tie broken by name."""
    from pkmbench.report import verdict

    rank = {"mean_ranks": {"b-solver": 1.5, "a-solver": 1.5}, "instances": ["i1", "i2"],
            "families": {"i1": "f", "i2": "g"}, "weighting": "family", "test": {}, "pairs": []}
    line = verdict([], {}, rank)
    assert line.startswith("Verdict: all 2 solvers tie (mean rank 1.50 each over 2 instances in 2 families")
    assert "a-solver" not in line and "best mean rank" not in line
