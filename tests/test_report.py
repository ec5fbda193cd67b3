"""Reports from stored records: tables (Markdown/CSV/LaTeX), statistics, ERT, plots, exports, HTML."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from pkmbench import stats
from pkmbench.export import export_csv, export_iohprofiler, read_iohprofiler
from pkmbench.report import write_report
from pkmbench.store import ResultsStore

from conftest import invoke


def _rec(solver, seed, fun, trace, nfev, status="ok", problem="toy-sphere", params=None):
    return {"run_id": f"{solver}-{seed}", "problem": problem, "params": params or {"scale": 1.0, "fail_above": None},
            "solver": solver, "options": {}, "seed": seed, "master_seed": 0, "budget": 100,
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


def test_ert_and_success_rate_by_hand():
    # target 2.0: A0 hits at 10, A1 never (100 spent), A2 at 20 -> (10 + 100 + 20) / 2
    e = stats.ert(A, 2.0)
    assert e["successes"] == 2 and e["success_rate"] == pytest.approx(2 / 3)
    assert e["ert"] == pytest.approx(65.0)
    assert stats.ert(B[:3], 2.0)["ert"] == float("inf")
    assert stats.hit_evaluations(A[0]["trace"], 4.0) == 10.0


def test_mann_whitney_holm_and_ranks_match_scipy():
    samples = {"A": np.array([1.0, 3.0, 0.5, 0.7, 0.9]), "B": np.array([2.5, 2.2, 2.9, 2.6, 2.4]),
               "C": np.array([2.0, 2.1, 0.4, 3.5, 2.3])}
    pairs = stats.pairwise_mannwhitney(samples)
    raw = {(p["a"], p["b"]): p["p"] for p in pairs}
    for (a, b), p in raw.items():
        assert p == pytest.approx(mannwhitneyu(samples[a], samples[b], alternative="two-sided").pvalue)
    # Holm by hand: sort p ascending, multiply by (m - rank), running max, cap 1
    ps = np.array([p["p"] for p in pairs])
    order = np.argsort(ps)
    expected = np.empty(3)
    run = 0
    for k, i in enumerate(order):
        run = max(run, (3 - k) * ps[i])
        expected[i] = min(1, run)
    assert [p["p_holm"] for p in pairs] == pytest.approx(expected)
    assert list(stats.holm([0.01, 0.04, 0.03])) == pytest.approx([0.03, 0.06, 0.06])
    ranks = stats.mean_ranks(samples)
    assert sum(ranks[k] * len(v) for k, v in samples.items()) == pytest.approx(15 * 16 / 2)
    assert ranks["A"] < ranks["C"] < ranks["B"]


def test_summary_tables_latex_and_published(results, capsys):
    code, text, err = invoke(capsys, "report", str(results), "--target", "2.0", "--html")
    assert code == 0, err
    summary = json.loads((results / "summary.json").read_text())
    a, b = summary["solvers"]["A"], summary["solvers"]["B"]
    assert (a["best"], a["worst"], a["median"]) == (0.5, 3.0, 1.0)
    assert a["std"] == pytest.approx(np.std([1.0, 3.0, 0.5], ddof=1))
    assert b["failed_runs"] == 1 and b["feasible_runs"] == 3 and b["runs"] == 4
    assert summary["statistics"]["ert"]["A"]["ert"] == pytest.approx(65.0)
    [comp] = summary["statistics"]["comparisons"]
    assert comp["best"] == "A" and comp["mean_ranks"]["A"] < comp["mean_ranks"]["B"]
    p = mannwhitneyu([1.0, 3.0, 0.5], [2.5, 2.2, 2.9], alternative="two-sided").pvalue
    assert comp["pairs"][0]["p"] == pytest.approx(p) and comp["pairs"][0]["p_holm"] == pytest.approx(p)
    assert ("B" in comp["not_significantly_worse"]) == (p >= 0.05)
    tex = (results / "table5.tex").read_text()
    envs = re.findall(r"\\(begin|end)\{(\w+)\}", tex)
    stack = []
    for kind, name in envs:
        if kind == "begin":
            stack.append(name)
        else:
            assert stack.pop() == name
    assert stack == [] and r"\toprule" in tex and r"\bottomrule" in tex
    body = tex.split(r"\midrule")[1].split(r"\bottomrule")[0]
    row_a = [l for l in body.splitlines() if l.startswith("A &")][0]
    assert r"\textbf{0.500000}" in row_a and "1.000000" in row_a  # best bold, median 1
    assert f"{a['mean']:.6f}" in row_a
    assert "caption" in tex and "toy-sphere" in tex and "seeds" in tex and "budget" in tex
    md = (results / "table5.md").read_text()
    assert "| A |" in md and "**0.500000**" in md
    html = (results / "report.html").read_text()
    assert "data:image/png;base64," in html and "<h2>Manifest</h2>" in html
    assert 'src="http' not in html and "src='http" not in html
    assert html.index("Manifest") > html.index("Table V")


def test_plots_from_known_traces(results):
    import matplotlib.image as mpimg

    from pkmbench import plots

    grid = np.array([1.0, 5.0, 10.0, 39.0, 40.0, 100.0])
    assert plots.best_so_far(A[0]["trace"], grid).tolist() == [5.0, 5.0, 2.0, 2.0, 1.0, 1.0]
    assert np.isnan(plots.best_so_far(A[2]["trace"], np.array([1.0]))[0])
    paths = plots.make_all(A + B[:3], results, target=2.0)
    assert {p.name for p in paths} == {"convergence.png", "distribution.png", "fixed-target.png"}
    for p in paths:
        img = mpimg.imread(p)
        assert img.shape[0] > 300 and img.shape[1] > 400
        assert img[..., :3].std() > 0.05
        assert p.with_suffix(".pdf").stat().st_size > 1000


def test_iohprofiler_export_reads_back(results):
    recs = ResultsStore(results).records()
    dest = export_iohprofiler(recs, results / "ioh")
    back = read_iohprofiler(dest)
    ok = [r for r in recs if r["status"] == "ok"]
    assert len(back) == len(ok)
    by = {(r["algorithm"], r["seed"]): r for r in back}
    for r in ok:
        b = by[(r["solver"], r["seed"])]
        assert b["evals"] == r["nfev"] and b["dimension"] == 4
        assert [list(t) for t in b["trace"][: len(r["trace"])]] == r["trace"]
        assert b["trace"][-1] == (r["nfev"], r["trace"][-1][1])  # the run's last evaluation
    index = json.loads(next(dest.glob("A/IOHprofiler_f*.json")).read_text())
    assert index["maximization"] is False and index["attributes"] == ["evaluations", "raw_y"]
    csv_path = export_csv(recs, results / "traces.csv")
    assert len(csv_path.read_text().splitlines()) == 1 + sum(len(r["trace"]) for r in recs)


def test_export_cli(results, capsys):
    code, text, _ = invoke(capsys, "export", str(results), "--format", "iohprofiler")
    assert code == 0 and (results / "iohprofiler").is_dir()
    code, _, err = invoke(capsys, "export", str(results / "nothing"), "--format", "csv")
    assert code == 2 and "holds no run records" in err


def test_published_results_beside_measured(tmp_path):
    store = ResultsStore(tmp_path)
    store.prepare({"command": "fixture"})
    import pkmbench

    params = pkmbench.get_problem("crc-eai").params
    for k, f in enumerate([1.0280, 1.0281, 1.0280]):
        store.append(_rec("paper-pso", k, f, [[10, f]], 100, problem="crc-eai", params=params))
    text = write_report(tmp_path, plots=False)
    assert "Published results beside the measured ones" in text
    assert "paper-pso: measured best 1.028000, published 1.0277: differs by +0.0003" in text
    rows = (tmp_path / "published.csv").read_text().splitlines()
    assert rows[0] == "solver,statistic,published,measured,measured - published"
    designs = (tmp_path / "published-designs.csv").read_text().splitlines()
    assert len(designs) == 11 and designs[5].startswith("Table IV set 5,0.877,5.0,2.9674,2.7805,1.0277,1.02802")
    assert "differ from the exact ones by +0.000323 to +0.000341" in text
    assert any(r.startswith("paper-pso,best,1.0277,1.028") for r in rows)


def test_sweep_table(tmp_path):
    store = ResultsStore(tmp_path)
    store.prepare({"command": "fixture"})
    import pkmbench

    for w1, f in ((0.0, 1.1), (0.5, 1.05)):
        params = pkmbench.get_problem("crc-eai", w1=w1).params
        rec = _rec("paper-pso", 0, f, [[10, f]], 100, problem="crc-eai", params=params)
        rec["run_id"] = f"w{w1}"
        rec["diagnostics"] = {"eta1": 0.9 + w1, "eta2": 1.2}
        store.append(rec)
    write_report(tmp_path, plots=False)
    # one solver per parameter set: nothing to compare (different w1 are different objectives)
    assert json.loads((tmp_path / "summary.json").read_text())["statistics"]["comparisons"] == []
    assert not (tmp_path / "stats.csv").exists()
    rows = (tmp_path / "table6.csv").read_text().splitlines()
    assert rows[0] == "solver,w1,alpha,a/S,b/S,l/S,f,max eta1,max eta2"
    assert rows[1].startswith("paper-pso,0.0,1.0,-2.0,0.5,3.0,1.1,0.9,1.2")


def test_iohprofiler_index_has_the_ioh_loggers_layout(results, tmp_path):
    import ioh

    f = ioh.get_problem(1, instance=1, dimension=4)
    log = ioh.logger.Analyzer(root=str(tmp_path / "ioh"), folder_name="ref", algorithm_name="rs")
    f.attach_logger(log)
    for x in np.random.default_rng(0).uniform(-5, 5, (5, 4)):
        f(x)
    f.reset()
    log.close()
    theirs = json.loads(next((tmp_path / "ioh" / "ref").glob("*.json")).read_text())
    dest = export_iohprofiler(ResultsStore(results).records(), tmp_path / "ours")
    ours = json.loads(next(dest.glob("A/*.json")).read_text())
    assert set(ours) == set(theirs)
    assert set(ours["scenarios"][0]) == set(theirs["scenarios"][0])
    assert set(ours["scenarios"][0]["runs"][0]) >= set(theirs["scenarios"][0]["runs"][0])
    assert set(ours["scenarios"][0]["runs"][0]["best"]) == set(theirs["scenarios"][0]["runs"][0]["best"])
    their_dat = (tmp_path / "ioh" / "ref" / theirs["scenarios"][0]["path"]).read_text().splitlines()
    our_dat = (dest / "A" / ours["scenarios"][0]["path"]).read_text().splitlines()
    assert our_dat[0] == their_dat[0] == "evaluations raw_y"
