"""Reports from stored records: tables (Markdown/CSV/LaTeX), statistics, ERT, plots, exports, HTML."""

from __future__ import annotations

import csv
import json
import math
import statistics

import pytest
from pkmbench.report import write_report
from pkmbench.data.store import ResultsStore

from conftest import invoke


def _rec(solver, seed, fun, trace, nfev, status="ok", problem="toy-sphere", params=None):
    return {"run_id": f"{solver}-{seed}", "problem": problem, "params": params or {"scale": 1.0, "fail_above": None},
            "solver": solver, "options": {}, "seed": seed, "master_seed": 0, "budget": 100,  # format 1
            "x": [1.0, -2.0, 0.5, 3.0], "fun": fun, "feasible": fun is not None, "violation": 0.0,
            "nfev": nfev, "nit": 1, "wall_s": 0.5, "cpu_s": 0.5, "objective_s": 0.1, "status": status,
            "message": "", "traceback": "", "trace": trace, "diagnostics": {}}


A = [_rec("A", 0, 1.0, [[1, 5.0], [10, 2.0], [40, 1.0]], 100),
     _rec("A", 1, 3.0, [[1, 4.0], [60, 3.0]], 100),
     _rec("A", 2, 0.5, [[5, 3.0], [20, 0.5]], 100)]
B = [_rec("B", 0, 2.5, [[1, 9.0], [30, 2.5]], 100),
     _rec("B", 1, 2.2, [[1, 6.0], [80, 2.2]], 100),
     _rec("B", 2, 2.9, [[3, 2.9]], 100),
     _rec("B", 3, None, [], 100, status="failed")]


@pytest.fixture
def results(tmp_path, toy):
    store = ResultsStore(tmp_path / "res")
    store.prepare({"command": "pkmbench run (fixture)"})
    for r in A + B:
        store.append(r)
    return tmp_path / "res"


@pytest.mark.slow
def test_summary_statistics_from_records_by_hand(results, capsys):
    """catches: std with ddof = 0 (1.0801 instead of 1.3229), a failed run left out of the ERT
    denominator, A12 reversed, the fixed-budget medians at the wrong evaluations, an HTML report
    that loads its images from the net."""
    code, text, err = invoke(capsys, "report", str(results), "--target", "2.0", "--html", "--png-only")
    assert code == 0, err
    summary = json.loads((results / "summary.json").read_text())
    [inst] = summary["instances"].values()
    a, b = inst["solvers"]["A"], inst["solvers"]["B"]
    assert (a["best"], a["worst"], a["median"]) == (0.5, 3.0, 1.0)
    # sample std by hand: mean 1.5, squared deviations 0.25 + 2.25 + 1 = 3.5, / (3 - 1) -> sqrt(1.75)
    assert a["std"] == pytest.approx(math.sqrt(1.75), rel=1e-12)
    assert b["failed_runs"] == 1 and b["feasible_runs"] == 3 and b["runs"] == 4
    st = inst["statistics"]["solvers"]
    # target 2.0: A0 hits at 10, A1 never (100 spent), A2 at 20 -> (10 + 100 + 20) / 2
    assert st["A"]["ert"] == pytest.approx(65.0) and st["A"]["success_rate"] == pytest.approx(2 / 3)
    # B never reaches 2.0; its failed run counts in the denominator
    assert st["B"]["success_rate"] == 0.0 and st["B"]["runs"] == 4 and st["B"]["ert"] is None
    # A12 of B against the best A by hand: B's finals (2.5, 2.2, 2.9, inf) vs A's (1, 3, 0.5):
    # B worse in 3+3+3 + 2+... pairs: (2.5: >1,>0.5, <3) (2.2: same) (2.9: same) (inf: all 3) -> 9 of 12
    assert inst["statistics"]["best"] == "A" and st["B"]["a12"] == pytest.approx(9 / 12)
    # 3 vs 4 runs, one comparison: the smallest two-sided p is 2 / C(7, 3) = 0.057 > 0.05
    assert inst["statistics"]["smallest_p"] == pytest.approx(2 / 35)
    assert "no test can reject" in inst["statistics"]["note"]
    assert st["B"]["verdict"] == "not significantly different"
    # fixed budget: median best-so-far at 1 % (1 evaluation), 10 % and 100 % of the budget 100
    fb = inst["fixed_budget"]["A"]["median_q1_q3"]
    assert fb[0][0] == 5.0          # at 1 evaluation: A0 5.0, A1 4.0, A2 none yet (inf) -> median 5
    assert fb[1][0] == 3.0          # at 10: 2.0, 4.0, 3.0 (A2's first value at 5)
    assert fb[2][0] == 1.0          # at 100: 1.0, 3.0, 0.5
    md = (results / "summary.md").read_text()
    assert "| A |" in md and "**0.500000**" in md
    html = (results / "report.html").read_text()
    assert "data:image/png;base64," in html
    assert 'src="http' not in html and "src='http" not in html


def test_a_page_not_asked_for_again_is_removed_and_the_terminal_says_so(results, capsys):
    """The new user's finding: ``pkmbench report DIR`` without --html removed the report.html of an
    earlier --html run without a word. It is still removed (it would show older records), and the
    terminal says so and how to get it back; the last line names the file to open.
    catches: a stale page kept, or removed silently."""
    (results / "report.html").write_text("<html>older</html>")
    (results / "report-doc.tex").write_text("older")
    code, text, err = invoke(capsys, "report", str(results), "--no-plots")
    assert code == 0, err
    assert not (results / "report.html").exists() and not (results / "report-doc.tex").exists()
    lines = text.splitlines()
    assert f"removed the older {results / 'report.html'} (it may show older records); --html writes it again" in lines
    assert f"removed the older {results / 'report-doc.tex'} (it may show older records); --latex-doc writes it again" in lines
    assert lines[-1] == f"report: {results / 'report.md'}"
    code, text, _ = invoke(capsys, "report", str(results), "--no-plots")
    assert "removed the older" not in text  # nothing to remove: no line


@pytest.mark.slow
def test_two_toy_problems_each_get_their_own_names_and_no_paper_words(toy, tmp_path, capsys):
    """catches: one problem's column names or paper words in another's files, the wrong f* source,
    (check_suite_tables, check_png) the suite tables' numbers and the suite figures, and a kind of
    figure missing its default formats (the suite figures forced to PNG: the reviewer's mutant M12)."""
    out = tmp_path / "two"
    code, text, err = invoke(capsys, "run", "--problem", "toy-sphere,toy-constrained", "--solvers",
                             "toy-random", "--seeds", "3", "--budget", "60", "--out", str(out))
    assert code == 0, err
    # the ranking table says how the instances weigh once (the reviewer: twice in its note)
    assert (out / "ranking.md").read_text().count("Weighting:") == 1
    # the default formats: per instance PNG, PDF and SVG; across instances PNG and PDF
    for d, kinds in [(out / "toy-sphere", {".png", ".pdf", ".svg"}), (out / "toy-constrained", {".png", ".pdf", ".svg"}),
                     (out, {".png", ".pdf"})]:
        figures = {}
        for f in d.glob("*"):
            if f.suffix in (".png", ".pdf", ".svg"):
                figures.setdefault(f.stem, set()).add(f.suffix)
        assert figures and all(v == kinds for v in figures.values()), (d, figures)
    sphere = (out / "toy-sphere" / "runs-toy-random.csv").read_text().splitlines()[0]
    disc = (out / "toy-constrained" / "runs-toy-random.csv").read_text().splitlines()[0]
    assert sphere == "run,x0,x1,x2,x3,f,nfev,stop,status"
    assert disc == "run,x0,x1,f,nfev,stop,status"
    every = "".join(p.read_text() for p in out.rglob("*") if p.suffix in (".md", ".tex", ".csv", ".html"))
    for word in ("crc-eai", "Table V", "Table VI", "Xu", "a/S", "eta1"):
        assert word not in every, word
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["instances"]) == {"toy-sphere", "toy-constrained"}
    assert summary["instances"]["toy-sphere"]["f_star_source"] == "best known"
    assert summary["instances"]["toy-constrained"]["f_star_source"] == "best seen"
    check_suite_tables(out, summary)
    for name, (width, aspect) in {"ecdf": ("column", 0.8), "data-profiles": ("page", 0.35)}.items():
        check_png(out / f"{name}.png", width, aspect)


def _restart_quantile_bounds(hits, fails, q):
    """Bounds on the q-quantile of 1000 simulated restarted runs (COCO's ERT bootstrap), by hand:
    a run is one hitting time plus K unsuccessful runs, P(K <= k) = 1 - (1 - p)^(k + 1), p the
    success rate; the empirical q-quantile lies, barring a 4-sigma sampling fluke, between the
    k at which that law passes q - 0.05 and the one at which it passes q + 0.05."""
    p = len(hits) / (len(hits) + len(fails))

    def k_at(level):
        return next(k for k in range(10_000) if 1 - (1 - p) ** (k + 1) >= level)

    return (min(hits) + k_at(q - 0.05) * min(fails, default=0),
            max(hits) + k_at(q + 0.05) * max(fails, default=0))


def check_suite_tables(out, summary):
    """ert-targets.csv and ranking.csv against the run records, recomputed by hand.

    catches: targets not f* + delta |f*| (absolute when f* = 0), success rate or ERT wrong, the ERT
    interval outside the restart law, the ECDF area not the mean of 1 - log10(t) / log10(budget)
    over the (instance, target, run) triples, the data profile's f0/level wrong."""
    recs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    by = {}
    for r in recs:
        by.setdefault(r["instance"], []).append(r)
    deltas = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
    f_star = {"toy-sphere": 0.0,  # the plugin's best known; the other: the best value seen
              "toy-constrained": min(f for r in by["toy-constrained"] for _, f in r["trace"])}
    assert {i: v["f_star"] for i, v in summary["instances"].items()} == f_star

    def hit(r, target):
        return next((n for n, f in r["trace"] if f <= target), None) if r["status"] == "ok" else None

    with open(out / "ert-targets.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["instance"], float(r["delta"])) for r in rows] == [
        (i, d) for i in sorted(by) for d in deltas]
    area, triples = 0.0, 0
    for row in rows:
        inst, delta, runs = row["instance"], float(row["delta"]), by[row["instance"]]
        fs = f_star[inst]
        target = delta if fs == 0 else fs + delta * abs(fs)
        assert float(row["target"]) == pytest.approx(target, rel=1e-12)
        hits = [h for h in (hit(r, target) for r in runs) if h is not None]
        fails = [r["nfev"] for r in runs if hit(r, target) is None]
        assert float(row["success"]) == pytest.approx(len(hits) / len(runs))
        if hits:
            assert float(row["ERT"]) == pytest.approx((sum(hits) + sum(fails)) / len(hits))
            for q, col in ((0.1, "ERT lo"), (0.9, "ERT hi")):
                lo, hi = _restart_quantile_bounds(hits, fails, q)
                assert lo <= float(row[col]) <= hi, (row, lo, hi)
        else:
            assert row["ERT"] == row["ERT lo"] == row["ERT hi"] == "inf"
        # the ECDF area: each instance weighs 1/2, each of its 6 targets 1/6, each run 1/3
        area += sum(1 - math.log10(h) / math.log10(60) for h in hits) / (2 * len(deltas) * len(runs))
        triples += len(runs)
    # data profiles: f0 = median of the runs' first feasible values, level fL + tau (f0 - fL);
    # solved by the largest budget = reached at all within the run (every pair weighs the same)
    solved = {}
    for tau in (0.1, 0.001):
        n = 0
        for inst, runs in by.items():
            f0 = statistics.median(r["trace"][0][1] for r in runs if r["trace"])
            level = f_star[inst] + tau * max(0.0, f0 - f_star[inst])
            n += sum(hit(r, level) is not None for r in runs)
        solved[tau] = n / len(recs)
    with open(out / "ranking.csv", newline="") as fh:
        [rank] = list(csv.DictReader(fh))
    assert rank["solver"] == "toy-random" and float(rank["mean rank"]) == 1.0  # the only solver
    assert float(rank["ECDF area"]) == pytest.approx(area, rel=1e-9) and triples == 36
    assert float(rank["solved tau=0.1"]) == pytest.approx(solved[0.1])
    assert float(rank["solved tau=0.001"]) == pytest.approx(solved[0.001])


def check_png(path, width, aspect):
    """A readable PNG at 200 dpi of the figure's paper size (tight bounding box: the legend beside
    the axes widens it, a title above heightens it), and not blank.

    catches: an empty or blank figure, a figure saved at the wrong size or dpi."""
    import matplotlib.image as mpimg

    from pkmbench.report.plots import figure_size

    img = mpimg.imread(path)
    w, h = (200 * v for v in figure_size(width, aspect))
    assert 0.9 * h <= img.shape[0] <= 1.3 * h and 0.9 * w <= img.shape[1] <= 1.5 * w, (path.name, img.shape)
    rgb = img[..., :3]
    assert rgb.std() > 0.05 and (rgb.min(axis=2) < 0.5).mean() > 0.01, path.name  # ink on 1 % of it


def test_published_results_beside_measured(tmp_path):
    store = ResultsStore(tmp_path)
    store.prepare({"command": "fixture"})
    import pkmbench

    params = pkmbench.get_problem("crc-eai").params
    for k, f in enumerate([1.0280, 1.0281, 1.0280]):
        rec = _rec("paper-pso", k, f, [[10, f]], 100, problem="crc-eai", params=params)
        rec["budget"] = None  # at its own termination, as the paper ran it
        store.append(rec)
    rec = _rec("scipy-de", 0, 0.99, [[10, 0.99]], 100, problem="crc-eai", params=params)
    store.append(rec)  # at a budget: shown, never judged against the paper
    text = write_report(tmp_path, plots=False)
    assert "Table V of Xu" in text
    assert "paper-pso: measured best 1.028000, published 1.0277: differs by +0.0003" in text
    assert "scipy-de" not in (tmp_path / "published.csv").read_text()  # the paper has no scipy-de
    rows = (tmp_path / "published.csv").read_text().splitlines()
    assert rows[0] == "solver,statistic,published,measured,measured - published"
    designs = (tmp_path / "published-designs.csv").read_text().splitlines()
    assert len(designs) == 11 and designs[5].startswith("Table IV set 5,0.877,5.0,2.9674,2.7805,1.0277,1.02802")
    assert "differ from the exact ones by +0.000323 to +0.000341" in (tmp_path / "published-designs.md").read_text()
    assert any(r.startswith("paper-pso,best,1.0277,1.028") for r in rows)


@pytest.mark.slow
def test_grid_table_and_per_instance_regret(tmp_path):
    store = ResultsStore(tmp_path)
    store.prepare({"command": "fixture"})
    import pkmbench

    for w1, f in ((0.0, 1.1), (0.5, 1.05)):
        params = pkmbench.get_problem("crc-eai", w1=w1).params
        rec = _rec("paper-pso", 0, f, [[10, f]], 100, problem="crc-eai", params=params)
        rec["run_id"] = f"w{w1}"
        rec["x"] = [0.5, 2.0, 3.0, 3.0]
        rec["diagnostics"] = {"eta1": 0.9 + w1, "eta2": 1.2}
        store.append(rec)
    write_report(tmp_path, plots=False)
    rows = (tmp_path / "grid.csv").read_text().splitlines()
    assert rows[0] == "solver,w1,alpha,a/S,b/S,l/S,f,eta1,eta2"
    assert rows[1].startswith("paper-pso,0,0.5,2.0,3.0,3.0,1.1,0.9,1.2")
    summary = json.loads((tmp_path / "summary.json").read_text())
    # each w1 is its own instance, with its own f* (never the other objective's):
    # w1 = 0.6 has no best known here (w1 = 0 and 0.5 are not certified), so the best seen
    fs = {v["params"]["w1"]: (v["f_star"], v["f_star_source"]) for v in summary["instances"].values()}
    assert fs[0.5] == (1.05, "best seen")
    assert fs[0.0][1] == "best known" and fs[0.0][0] == pytest.approx(1.053021533, abs=1e-9)


def _rec2(solver, k, fun, instance="toy-sphere", problem="toy-sphere", params=None):
    return {**_rec(solver, k, fun, [[1, 5.0], [50, fun]], 100, problem=problem, params=params),
            "format": 2, "run_id": f"{solver}-{instance}-{k}", "instance": instance, "run_index": k,
            "best_known": None, "versions": {}}


@pytest.mark.slow
def test_a_run_beating_the_best_known_value_is_warned_at_the_top_and_in_captions(tmp_path, toy):
    """catches: a run below the declared best-known value that stays silent (issue 23: targets and
    regret then use the wrong f*), a warning only deep in the report, noise (1e-12 below f* = 0,
    under the 1e-9 margin) flagged as a discovery, and a stale report.html left beside newer files."""
    store = ResultsStore(tmp_path / "res")
    store.prepare({"command": "pkmbench run (test)"})
    for k, f in enumerate([-1e-3, 0.5, 0.7]):
        store.append(_rec2("A", k, f))
    for k, f in enumerate([1.0, 1.2, 1.1]):
        store.append(_rec2("B", k, f))
    text = write_report(tmp_path / "res", html=True, plots=False)
    md = (tmp_path / "res" / "report.md").read_text().splitlines()
    top = [ln for ln in md[:8] if ln.strip()]
    assert top[1].startswith("**Verdict on toy-sphere: A is best") and "Holm" in top[1]
    assert top[2].startswith("**WARNING: on toy-sphere a run beat the declared best-known value")
    assert "-0.001" in top[2] and text.splitlines()[1].startswith("WARNING: on toy-sphere")
    html = (tmp_path / "res" / "report.html").read_text()
    assert html.index("class='warning'") < html.index("<nav")  # at the top, before the contents
    assert html.index("<p class='verdict'><strong>Verdict on toy-sphere: A is best") < html.index("class='warning'")
    summary = json.loads((tmp_path / "res" / "summary.json").read_text())
    st = summary["instances"]["toy-sphere"]["statistics"]
    assert summary["instances"]["toy-sphere"]["f_star"] == -1e-3  # the better value is used
    assert math.isclose(st["target"], -1e-3 + 1e-3 * 1e-3)  # and the target follows it
    for name in ("summary", "statistics", "fixed-budget"):
        assert "WARNING: a run reached -0.001" in (tmp_path / "res" / f"{name}.md").read_text()
    # noise is not a discovery; and without --html the old page is removed
    store2 = ResultsStore(tmp_path / "noise")
    store2.prepare({"command": "pkmbench run (test)"})
    for k, f in enumerate([-1e-12, 0.5, 0.7]):
        store2.append(_rec2("A", k, f))
    write_report(tmp_path / "noise", html=True, plots=False)
    assert (tmp_path / "noise" / "report.html").exists()
    write_report(tmp_path / "noise", html=False, latex_doc=True, plots=False)
    assert not (tmp_path / "noise" / "report.html").exists() and (tmp_path / "noise" / "report-doc.tex").exists()
    assert "WARNING" not in (tmp_path / "noise" / "report.md").read_text()


def test_verdict_and_cd_title_with_two_solvers_name_the_wilcoxon_test():
    """catches: a CD diagram of two solvers titled with Holm and Nemenyi's CD (the test run was
    Wilcoxon), and a verdict that calls a difference significant when no test is (Holm p >= 0.05)."""
    from pkmbench import analysis as an
    from pkmbench.report.build import verdict
    from pkmbench.report.suiteplots import cd_title

    scores = {f"I{i}": {"A": 1.0 + i, "B": 2.0 + i if i % 3 else 0.5 + i} for i in range(6)}
    rank = an.rank_solvers(scores=scores)
    title = cd_title(rank)
    assert "Wilcoxon signed-rank p = " in title and "Nemenyi" not in title and "Holm" not in title
    assert f"{rank['test']['p']:.3g}" in title and rank["test"]["p"] >= 0.05
    line = verdict([], {}, rank)
    assert line.startswith("Verdict: A has the best mean rank (1.33)") and "not significant" in line
    three = an.rank_solvers(scores={f"I{i}": {"A": 1.0, "B": 2.0, "C": 3.0} for i in range(8)})
    line3 = verdict([], {}, three)
    assert "A vs C" in line3 and "(Holm p < 0.05)" in line3  # 8 instances, A always first, C last
    assert "Nemenyi CD = " in cd_title(three)


def test_runs_differing_only_below_the_finest_target_tie_in_the_report_tables(tmp_path, toy):
    """catches: report statistics that compare final values exactly (issue 23: medians 0.970227
    that differ in the 7th digit decide ranks): B ends 5e-7 and 9e-7 above A's 0.5 on every run,
    below the finest target's width 1e-6 (f* = 0: absolute), so A and B tie. Exact comparison
    gives A every rank 1-6 (mean 3.5 vs 9.5) and an exact Mann-Whitney p = 2/924 = 0.0022."""
    store = ResultsStore(tmp_path / "res")
    store.prepare({"command": "pkmbench run (test)"})
    for k in range(6):
        store.append(_rec2("A", k, 0.5))
        store.append(_rec2("B", k, 0.5 + (5e-7 if k % 2 else 9e-7)))
    write_report(tmp_path / "res", plots=False)
    st = json.loads((tmp_path / "res" / "summary.json").read_text())["instances"]["toy-sphere"]["statistics"]
    a, b = st["solvers"]["A"], st["solvers"]["B"]
    assert a["mean_rank"] == b["mean_rank"] == 6.5  # all 12 values one tie: rank (1 + 12) / 2
    other = b if a["verdict"] == "best" else a
    assert other["p_holm"] == 1.0 and other["verdict"] == "not significantly different"
    with open(tmp_path / "res" / "statistics.csv", newline="") as fh:
        rows = {r["solver"]: r for r in csv.DictReader(fh)}
    assert float(rows["A"]["mean rank"]) == float(rows["B"]["mean rank"]) == 6.5
    assert {rows["A"]["vs best"], rows["B"]["vs best"]} == {"best", "n.s."}
    # the same rule as the analysis (one function): compare_per_instance agrees
    from pkmbench import analysis as an

    comp = an.compare_per_instance(ResultsStore(tmp_path / "res").records(), best_known={"toy-sphere": 0.0})
    assert {r["solver"]: r["mean_rank"] for r in comp["toy-sphere"]["rows"]} == {"A": 6.5, "B": 6.5}


def test_suite_ranking_uses_each_instances_own_tie_precision(tmp_path, toy):
    """Two instances whose stored plans give tie precisions 1e-3 and 1e-6: B ends 5e-4 above A on
    both, a tie at 1e-3 |f*| (f* = 1) only. The suite ranking ties A and B on I1 alone: mean ranks
    A (1.5 + 1) / 2 = 1.25, B (1.5 + 2) / 2 = 1.75.

    catches: a suite ranking with one precision for all instances (the old rule: the default 1e-6
    when the instances' precisions differ, giving A 1.0 and B 2.0), while the per-instance tables
    use each instance's own."""
    store = ResultsStore(tmp_path / "res")
    store.prepare({"command": "pkmbench run (test)", "plan": {"instances": {
        "I1": {"precision": 1e-3, "family": "F1"}, "I2": {"precision": 1e-6, "family": "F2"}}}})
    for inst in ("I1", "I2"):
        for k in range(3):
            for solver, f in (("A", 1.0), ("B", 1.0005), ("C", 2.0)):
                store.append(_rec2(solver, k, f, instance=inst,
                                   params={"scale": 1.0 if inst == "I1" else 2.0, "fail_above": None}))
    write_report(tmp_path / "res", plots=False, run_ids="all")  # the plan lists no run ids
    suite = json.loads((tmp_path / "res" / "summary.json").read_text())["suite"]
    assert suite["ranking"]["mean_ranks"] == pytest.approx({"A": 1.25, "B": 1.75, "C": 3.0})


@pytest.mark.parametrize("hook, how, words", [
    ("_variables", "raise", "problem 'fault-hook': _variables() raised ValueError: injected hook failure"),
    ("__init__", "segfault",
     "problem 'fault-hook': construction, reference() or best_known() crashed (SIGSEGV)"),
])
def test_a_third_party_plugin_failing_in_the_report_costs_one_line_not_the_report(tmp_path, capsys,
                                                                                   hook, how, words):
    """The report asks a third-party plugin (tests/faultplugins' fault-hook) for its variables,
    reference and best-known value in an isolated child: a raise or a segfault there is one
    WARNING line naming plugin and hook, and the report is written from the records (f* the
    best seen value, 0.25).

    catches: `_resolve` calling the plugin in the report's own process (the ValueError of
    ``_variables`` ended the report; a segfault would end the process) or a traceback instead
    of one line."""
    from pathlib import Path

    from conftest import installed_plugins

    with installed_plugins(Path(__file__).parent / "faultplugins", ("faultplug",)):
        store = ResultsStore(tmp_path / "res")
        store.prepare({"command": "pkmbench run (test)"})
        params = {"hook": hook, "how": how}
        for k, f in enumerate([0.25, 0.5]):
            store.append(_rec2("A", k, f, instance="h", problem="fault-hook", params=params))
        write_report(tmp_path / "res", plots=False)
    err = [line for line in capsys.readouterr().err.splitlines() if "fault-hook" in line]
    assert err == [f"WARNING: h: {words}; reported without the plugin's extras"], err
    summary = json.loads((tmp_path / "res" / "summary.json").read_text())
    inst = summary["instances"]["h"]
    assert inst["f_star"] == 0.25 and inst["f_star_source"] == "best seen"
    assert err[0] in summary["warnings"]  # and the report itself says it, at the top


def test_the_verdict_counts_a_tied_instance_as_nobodys_win():
    """catches: "best per instance: scipy-de on 6, paper-pso on 5" when one of the 11 was a tie
    (equal mean ranks on planar-3rpr-free-home: the per-instance 'best' label is only the first of
    the tied solvers), the win going to whichever name sorted first."""
    from pkmbench import analysis as an
    from pkmbench.report.build import verdict

    scores = {f"I{i}": {"A": 1.0, "B": 2.0} for i in range(3)}
    rank = an.rank_solvers(scores=scores)

    class Rep:  # the verdict reads only the instance's name
        def __init__(self, name):
            self.name = name

    stats = {"I0": {"best": "A", "solvers": {"A": {"mean_rank": 2.0}, "B": {"mean_rank": 5.0}}},
             "I1": {"best": "A", "solvers": {"A": {"mean_rank": 2.0}, "B": {"mean_rank": 5.0}}},
             "I2": {"best": "A", "solvers": {"A": {"mean_rank": 3.5}, "B": {"mean_rank": 3.5}}}}
    line = verdict([Rep(n) for n in stats], stats, rank)
    assert line.endswith("; best per instance (lowest mean rank of its runs' final values): A on 2, a tie on 1.")
