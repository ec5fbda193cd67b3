"""The multi-objective analysis and report (issue 21.5): indicators against a hand-worked 2-D case,
runtime ECDF and ERT on hand-made records, and the report's table values on a tiny stored results
directory, checked against a separately written per-point computation."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest

from pkmbench.analysis import biobj as an
from pkmbench.data import biobj as mo


def rec(instance, solver, run_index, trace, F=None, X=None, status="ok", budget=2000, nfev=2000,
        problem="p", params=None):
    """A minimal multi-objective run record (format 2 keys the analysis reads)."""
    F = [] if F is None else [list(map(float, f)) for f in F]
    return {"run_id": f"{instance}-{solver}-{run_index}", "instance": instance, "problem": problem,
            "params": params or {}, "solver": solver, "options": {}, "budget": budget, "run_index": run_index,
            "status": status, "stop_reason": "budget" if status == "ok" else "failed", "nfev": nfev,
            "trace": trace, "fun": trace[-1][1] if trace else None, "feasible": bool(F), "x": None,
            "violation": 0.0, "wall_s": 0.1, "cpu_s": 0.1, "objective_s": 0.0, "nit": 1, "message": "",
            "traceback": "", "diagnostics": {}, "best_known": 0.0, "versions": {}, "n_obj": 2,
            "archive": {"F": F, "X": X, "nfev": list(range(1, len(F) + 1))}, "seed": None}


# ideal (1, 10), nadir (3, 30): normalised N = ((f1 - 1) / 2, (f2 - 10) / 20)
IDEAL, NADIR = (1.0, 10.0), (3.0, 30.0)
REF_N = np.array([[0.2, 0.6], [0.6, 0.2]])


def raw(N):
    N = np.asarray(N, dtype=float)
    return np.asarray(IDEAL) + N * (np.asarray(NADIR) - np.asarray(IDEAL))


def test_indicators_of_an_archive_against_a_hand_worked_reference_set():
    """Reference set N = {(0.2, 0.6), (0.6, 0.2)}: HV w.r.t. (1, 1) = 0.4 * 0.4 + 0.4 * 0.8 = 0.48.
    Archive {(0.4, 0.4)}: HV 0.36, so ΔHV = 0.12; IGD+ = mean(0.2, 0.2) = 0.2; eps+ = 0.2.
    Archive {(1.5, 0.5)} dominates nothing in the ROI: indicator = -distance = -0.5, ΔHV = 0.98.

    catches: IGD+/eps computed in raw units (0.4 and 4 here, not 0.2), a ΔHV with the wrong sign or
    without the reference value, the penalty outside the ROI dropped, an empty/failed run not inf."""
    ref = an.Reference(IDEAL, NADIR, raw(REF_N))
    assert ref.value == pytest.approx(0.48, abs=1e-12)
    got = an.run_indicators(rec("i", "s", 0, [[1, 0.12]], F=raw([[0.4, 0.4]])), ref)
    assert got["hv_diff"] == pytest.approx(0.12, abs=1e-12)
    assert got["igd_plus"] == pytest.approx(0.2, abs=1e-12)
    assert got["eps_add"] == pytest.approx(0.2, abs=1e-12)
    out = an.run_indicators(rec("i", "s", 0, [[1, 0.98]], F=raw([[1.5, 0.5]])), ref)
    assert out["hv_diff"] == pytest.approx(0.98, abs=1e-12)
    # the reference set itself: 0 for all three; a point beyond it: negative ΔHV
    same = an.run_indicators(rec("i", "s", 0, [[1, 0.0]], F=raw(REF_N)), ref)
    assert same["hv_diff"] == pytest.approx(0.0, abs=1e-12) and same["igd_plus"] == 0 and same["eps_add"] == 0
    better = an.run_indicators(rec("i", "s", 0, [[1, 0.0]], F=raw([[0.2, 0.2]])), ref)
    assert better["hv_diff"] == pytest.approx(0.48 - 0.64, abs=1e-12)
    assert better["eps_add"] == pytest.approx(0.0, abs=1e-12)  # max(0, -0.4) at both reference points
    for r in (rec("i", "s", 0, []), rec("i", "s", 0, [[1, 0.1]], F=raw([[0.4, 0.4]]), status="failed")):
        assert an.run_indicators(r, ref)["hv_diff"] == math.inf


def _ecdf_records():
    a = [rec("I1", "A", 0, [[10, 0.5], [100, 0.05], [1000, 0.005]]),
         rec("I1", "A", 1, [[50, 0.2]]),
         rec("I1", "A", 2, [[5, 0.001]], status="failed"),          # a failed run: never hits
         rec("I3", "A", 0, [[1, 0.001]], problem="q")]               # another family: hits all at 1
    return a


def test_ert_and_ecdf_on_hand_made_records():
    """I1 (family p), solver A, targets 0.1 and 0.01: run 0 hits them at 100 and 1000, run 1 never
    (2000 evaluations), run 2 failed (2000, never). ERT(0.1) = (100 + 2000 + 2000) / 1 = 4100,
    ERT(0.01) = (1000 + 4000) / 1 = 5000. I3 (family q): hit at 1. With each family weighing 1/2
    and I1's half split over 2 targets x 3 runs: ECDF(500) = 1/2 * 1/6 + 1/2 = 7/12, ECDF(1000) =
    1/2 * 2/6 + 1/2 = 2/3; per instance (each 1/2, the same here) and with the families merged.

    catches: a failed run counted as a success, ERT over successful runs only, the weighting
    dropped (plain triple fraction 5/8 at 500), the hit read as '<' rather than '<='."""
    recs = _ecdf_records()
    e = an.ert_table(recs, (0.1, 0.01))["I1"]["A"]
    assert [x["ert"] for x in e] == [4100.0, 5000.0]
    assert [x["successes"] for x in e] == [1, 1]
    ec = an.runtime_ecdf(recs, targets=(0.1, 0.01), budgets=[1, 99, 100, 500, 1000, 2000])
    np.testing.assert_allclose(ec["solvers"]["A"]["ecdf"], [0.5, 0.5, 7 / 12, 7 / 12, 2 / 3, 2 / 3])
    # the area: weighted mean of 1 - log10(t) / log10(2000) over the triples hit
    w1 = 0.5 / 6
    auc = w1 * (1 - 2 / math.log10(2000)) + w1 * (1 - 3 / math.log10(2000)) + 0.5 * 1.0
    assert ec["solvers"]["A"]["auc"] == pytest.approx(auc, rel=1e-12)
    # target exactly reached: 0.05 <= 0.05
    assert an.ert_table(recs, (0.05,))["I1"]["A"][0]["ert"] == 4100.0


def test_ecdf_weighs_families_then_instances():
    """Add I2 (family p, one run hitting both targets at 1). Per family: p's half is split over I1
    and I2, so ECDF(500) = 1/4 * 1/6 + 1/4 + 1/2 = 19/24; per instance (1/3 each): 1/18 + 2/3.

    catches: family weighting that splits by runs or ignores the family (13/18 for both)."""
    recs = _ecdf_records() + [rec("I2", "A", 0, [[1, 0.001]])]
    fam = an.runtime_ecdf(recs, targets=(0.1, 0.01), budgets=[500])
    ins = an.runtime_ecdf(recs, targets=(0.1, 0.01), budgets=[500], weighting="instance")
    assert fam["solvers"]["A"]["ecdf"][0] == pytest.approx(19 / 24)
    assert ins["solvers"]["A"]["ecdf"][0] == pytest.approx(13 / 18)


def test_the_grid_is_cocos_bbob_biobj_targets():
    """cocopp's bbob-biobj pprldmany_target_values: 10**0 ... 10**-5 in steps of 0.1, 0, then
    -10**-5 ... -10**-4 in steps of 0.2 (58 values). catches: a 0.2-step or a positive-only grid."""
    t = np.array(an.ECDF_TARGETS)
    assert len(t) == 58 and t[0] == 1.0 and t[50] == pytest.approx(1e-5) and t[51] == 0.0
    np.testing.assert_allclose(t[1:4], [10 ** -0.1, 10 ** -0.2, 10 ** -0.3])
    np.testing.assert_allclose(t[52:], [-1e-5, -10 ** -4.8, -10 ** -4.6, -10 ** -4.4, -10 ** -4.2, -1e-4])


# -------------------------------------------------------------------------- the report

def _hv2(N):
    """2-D hypervolume of normalised points w.r.t. (1, 1), by a per-point sweep (test oracle), after
    COCO's extreme-point rule (a coordinate at 0 with the other below 1 sets the other to 1)."""
    N = np.array(N, dtype=float)
    for i in (0, 1):
        hit = (np.abs(N[:, i]) < 1e-13) & (N[:, 1 - i] < 1)
        N[hit, 1 - i] = 1.0
    P = sorted(tuple(p) for p in N if p[0] < 1 and p[1] < 1)
    hv, best_y = 0.0, 1.0
    xs = [p[0] for p in P] + [1.0]
    for k, (x, y) in enumerate(P):
        best_y = min(best_y, y)
        hv += (xs[k + 1] - x) * (1 - best_y)
    return hv


def _igd_eps(A, R):
    igd = np.mean([min(np.linalg.norm(np.maximum(a - r, 0)) for a in A) for r in R])
    eps = max(min(max(a - r) for a in A) for r in R)
    return igd, eps


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """orthoglide-cube-biobj, two solvers x 3 runs, archives made from the reference set."""
    from pkmbench.plugin.registry import get_problem

    prob = get_problem("orthoglide-cube-biobj")
    ref = prob.pareto_reference()
    R = np.asarray(ref.points)
    ideal, nadir = np.asarray(ref.ideal), np.asarray(ref.nadir)
    span = nadir - ideal
    idx = np.linspace(0, len(R) - 1, 12).round().astype(int)
    X = [list(0.5 * (prob.lower + prob.upper))] * len(idx)
    d = tmp_path_factory.mktemp("mo")
    recs = []
    for k, shift in enumerate((0.01, 0.02, 0.05)):
        A = R[idx] + shift * span
        recs.append(rec("orthoglide-cube-biobj", "near", k, [[100, 0.5], [1500, 0.03 * (k + 1)]], F=A,
                        X=X, problem="orthoglide-cube-biobj", budget=2000))
        B = R[idx[::3]] + 0.2 * span
        recs.append(rec("orthoglide-cube-biobj", "far", k, [[800, 0.4 + k * 0.01]], F=B, X=X[:len(B)],
                        problem="orthoglide-cube-biobj", budget=2000))
    # measured against the installed reference set, as the runner records it
    for r in recs:
        r["pareto_reference"] = mo.CocoIndicator(ideal, nadir, R).reference_record
    with open(d / "runs.jsonl", "w") as fh:
        for r in recs:
            fh.write(json.dumps(r) + "\n")
    from pkmbench.report.build import write_report

    text = write_report(d, plots=False, html=True, run_ids="all")
    return d, recs, (ideal, nadir, R), text


def _csv(path):
    with open(path) as fh:
        return {row["solver"]: row for row in csv.DictReader(fh)}


def test_report_tables_hold_the_indicator_values(stored):
    """The indicators table's medians equal a per-point recomputation (COCO's HV difference in the
    normalised space, IGD+ and eps+ by their formulas); the ERT table holds the hand-read ERT.

    catches: the table fed by the record's own fun instead of the archive, columns swapped, medians
    over the wrong runs, unnormalised IGD+/eps, the MO records sent to the single-objective report."""
    d, recs, (ideal, nadir, R), text = stored
    norm = lambda F: (np.asarray(F) - ideal) / (nadir - ideal)  # noqa: E731
    ref_hv = _hv2(norm(R))
    rows = _csv(d / "indicators.csv")
    assert set(rows) == {"near", "far"}
    for solver in ("near", "far"):
        mine = [r for r in recs if r["solver"] == solver]
        dhv = sorted(ref_hv - _hv2(norm(r["archive"]["F"])) for r in mine)
        ie = [_igd_eps(norm(r["archive"]["F"]), norm(R)) for r in mine]
        row = rows[solver]
        assert float(row["ΔHV median"]) == pytest.approx(dhv[1], abs=2e-6)
        assert float(row["ΔHV best"]) == pytest.approx(dhv[0], abs=2e-6)
        assert float(row["IGD+ median"]) == pytest.approx(sorted(x[0] for x in ie)[1], abs=2e-5)
        assert float(row["eps+ median"]) == pytest.approx(sorted(x[1] for x in ie)[1], abs=2e-5)
    ert = _csv(d / "ert.csv")
    # target 1e-1: near hits at 1500 in all three runs -> 1500; far never -> inf (0/3)
    assert ert["near"]["ΔHV ≤ 0.1"] == "1.5e+03 (3/3)"
    assert ert["far"]["ΔHV ≤ 0.1"] == "inf (0/3)"
    assert ert["far"]["ΔHV ≤ 1"] == "800 (3/3)"
    fb = _csv(d / "fixed-budget.csv")
    assert fb["near"]["20 evals"] == "inf [inf, inf]" and fb["near"]["2000 evals"] == "0.06 [0.045, 0.075]"
    summ = json.loads((d / "biobj-summary.json").read_text())
    assert summ["instances"]["orthoglide-cube-biobj"]["solvers"]["near"]["runs"] == 3
    page = (d / "report.html").read_text()
    assert "Final indicators on orthoglide-cube-biobj" in page and "ERT per target" in page
    assert not (d / "summary.json").exists()  # no single-objective report of MO runs
    assert text.startswith("Verdict (multi-objective, final indicator difference ΔHV) on orthoglide-cube-biobj: "
                           "near is best")


# -------------------------------------------------------------------------- docs/biobj-results.md

def _results_module():
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "biobj_results.py"
    spec = importlib.util.spec_from_file_location("biobj_results", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["biobj_results"] = mod
    spec.loader.exec_module(mod)
    return mod


def test_biobj_results_page_is_generated_from_its_data(tmp_path):
    """Every block of docs/biobj-results.md equals what docs/data/biobj/ produces; a number changed
    in a block, or a number written outside one, fails the check, and --write restores the block.

    catches: a hand-edited result, a stale page after new data, prose quoting an unchecked number."""
    import shutil

    br = _results_module()
    assert br.run(br.ROOT) == []
    root = tmp_path / "repo"
    shutil.copytree(br.ROOT / "docs" / "data" / "biobj", root / "docs" / "data" / "biobj")
    text = (br.ROOT / br.PAGE).read_text()
    m = re.search(r"(<!-- biobj: \S+ ranking -->\n\|[^\n]*\n\|[^\n]*\n\| \S+ \| )(\d+\.\d\d)", text)
    assert m, "the page has a ranking block"
    planted = text[:m.start(2)] + f"{float(m.group(2)) + 0.5:.2f}" + text[m.end(2):]
    (root / "docs" / "biobj-results.md").write_text(planted)
    problems = br.run(root)
    assert len(problems) == 1 and "differs from what its data produce" in problems[0]
    assert br.run(root, write=True) == [] and (root / "docs" / "biobj-results.md").read_text() == text
    (root / "docs" / "biobj-results.md").write_text(text + "\nThe best solver needs 1234 evaluations.\n")
    assert any("'1234'" in p for p in br.run(root))


def test_a_mixed_directory_gets_both_reports(tmp_path):
    """Single-objective records (the toy of test_plots) and one MO run in one directory: the SO report
    at the top without the MO run, the MO report in biobj/ with its value.

    catches: a dispatch that drops one kind, or sends MO runs through the SO tables."""
    from test_plots import three_solvers

    from pkmbench.report.build import write_report

    so = three_solvers()
    mo_run = rec("orthoglide-cube-biobj", "near", 0, [[5, 0.3]], F=[[1.2, 9.0]], problem="orthoglide-cube-biobj")
    with open(tmp_path / "runs.jsonl", "w") as fh:
        for r in so + [mo_run]:
            fh.write(json.dumps(r) + "\n")
    text = write_report(tmp_path, plots=False, run_ids="all")
    top = json.loads((tmp_path / "summary.json").read_text())
    assert len(top["instances"]) == 1 and "orthoglide-cube-biobj" not in top["instances"]
    rows = _csv(tmp_path / "biobj" / "indicators.csv")
    assert list(rows) == ["near"] and rows["near"]["runs"] == "1"
    assert "Multi-objective runs (biobj/report.md)" in text


def test_png_only_reaches_every_kind_of_figure_and_removes_their_older_vector_files(tmp_path):
    """Two single-objective instances and one MO run in one directory, with an older report's vector
    files of each kind of figure planted (per instance, across instances at the top, MO in biobj/)
    and a user's own file beside them, reported with ``png_only``: PNG alone everywhere, the planted
    vector files of those figures gone, the user's file kept, the HTML pages and LaTeX documents
    showing the PNGs. (The default formats: the suite figures in tests/test_report.py's two-toy
    test, the MO ones in tests/test_mo_pages.py.)
    catches (the reviewer's mutants that passed every other test): png_only dropped from the mixed
    directory's second call, the stale-file removal missing for the suite or MO figures; a page or
    document pointing at a file that is gone."""
    import re

    from test_plots import three_solvers

    from pkmbench.report.build import write_report

    mo_run = rec("orthoglide-cube-biobj", "near", 0, [[5, 0.3]], F=[[1.2, 9.0]], problem="orthoglide-cube-biobj")
    with open(tmp_path / "runs.jsonl", "w") as fh:
        for r in three_solvers(1.0, solvers=("alpha", "beta")) + three_solvers(5.0, solvers=("alpha", "beta")) + [mo_run]:
            fh.write(json.dumps(r) + "\n")
    from pkmbench.data.schema import slug

    inst = [tmp_path / slug("toy-sphere[scale=1]"), tmp_path / slug("toy-sphere[scale=5]")]
    planted = [tmp_path / "ecdf.pdf", tmp_path / "data-profiles.pdf", tmp_path / "biobj" / "attainment.pdf",
               tmp_path / "biobj" / "biobj-ecdf.pdf", *[d / f"convergence.{e}" for d in inst for e in ("pdf", "svg")]]
    own = tmp_path / "biobj" / "my-notes.pdf"
    for f in [*planted, own]:
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text("older")

    def suffixes(d):
        return {f.suffix for f in d.glob("*") if f.suffix in (".png", ".pdf", ".svg")}

    write_report(tmp_path, run_ids="all", png_only=True, html=True, latex_doc=True)
    assert sorted(d for d in tmp_path.iterdir() if d.is_dir() and d.name.startswith("toy-sphere")) == inst
    assert [f for f in planted if f.exists()] == [] and own.exists()
    for d in [*inst, tmp_path]:
        assert suffixes(d) == {".png"}, d
    assert {f.name for f in (tmp_path / "biobj").glob("*.p*")} >= {"attainment.png", "biobj-ecdf.png", "my-notes.pdf"}
    assert {f.name for f in tmp_path.glob("*.png")} >= {"ecdf.png", "data-profiles.png"}
    for page in (tmp_path / "report.html", tmp_path / "biobj" / "report.html"):
        assert "data:image/svg" not in page.read_text() and "data:image/png;base64," in page.read_text()
    for doc in (tmp_path / "report-doc.tex", tmp_path / "biobj" / "report-doc.tex"):
        shown = re.findall(r"\\includegraphics\[[^]]*\]\{([^}]*)\}", doc.read_text())
        assert shown and all(s.endswith(".png") and (doc.parent / s).exists() for s in shown), shown


def test_the_mo_report_asks_a_third_party_plugin_in_an_isolated_child(tmp_path, capsys):
    """A third-party bi-objective problem (defined here, so not built in) records the process that
    constructs it and answers ``pareto_reference``: the MO report must ask it in a child process
    (`pkmbench.run.plan.plugin_call`), as the single-objective report does, and still compute the
    indicators from the reference it sends back; a plugin whose construction raises costs one
    WARNING line, not the report.

    catches: `write_biobj_report` constructing the plugin and calling ``pareto_reference`` in the
    report's own process (issue 20: a plugin that crashes, exits or hangs there ends or hangs the
    report with nothing written), or a reference lost on the way back (no indicators table)."""
    import os

    from pkmbench import ParetoReference, Problem, Variable
    from pkmbench.plugin.registry import problems

    pids = tmp_path / "pids"

    class ThirdPartyMO(Problem):
        name = "third-party-mo"
        description = "two objectives x0 and 1 - x0; infeasible: never"
        n_obj = 2
        parameters = {}

        def __init__(self, **params):
            super().__init__(**params)
            with open(pids, "a") as fh:
                fh.write(f"{os.getpid()}\n")

        def _variables(self):
            return [Variable("x0", 0.0, 1.0), Variable("x1", 0.0, 1.0)]

        def _evaluate(self, X):
            return np.column_stack([X[:, 0], 1.0 - X[:, 0]]), np.zeros(len(X))

        def pareto_reference(self):
            with open(pids, "a") as fh:
                fh.write(f"{os.getpid()}\n")
            return ParetoReference((0.0, 0.0), (1.0, 1.0), ((0.0, 1.0), (0.5, 0.5), (1.0, 0.0)), "by hand")

    class Broken(ThirdPartyMO):
        name = "third-party-mo-broken"

        def _variables(self):
            raise ValueError("injected")

    problems.register(ThirdPartyMO)
    problems.register(Broken)
    try:
        _third_party_reports(tmp_path, capsys, pids)
    finally:
        problems.reset()


def _third_party_reports(tmp_path, capsys, pids):
    import os

    from pkmbench.report.biobj import write_biobj_report

    recs = [rec("t", "s", k, [[10, 0.2]], F=[[0.5, 0.5]], X=[[0.5, 0.5]], problem="third-party-mo")
            for k in range(2)]
    write_biobj_report(tmp_path / "out", recs, plots=False)
    seen = {int(p) for p in pids.read_text().split()}
    assert seen and os.getpid() not in seen, seen
    assert (tmp_path / "out" / "indicators.csv").exists()  # the reference came back
    bad = [{**r, "problem": "third-party-mo-broken", "instance": "b"} for r in recs]
    write_biobj_report(tmp_path / "bad", bad, plots=False)
    err = [line for line in capsys.readouterr().err.splitlines() if "third-party-mo-broken" in line]
    assert err == ["WARNING: b: problem 'third-party-mo-broken': _variables() raised ValueError: injected; "
                   "reported without the plugin's extras"], err


def test_the_biobj_verdict_says_the_weighting_its_data_used():
    """The page's verdict on a ranking made with per-instance weighting must not say "each family
    weighted equally". catches: that phrase written into the verdict whatever the data's
    ``weighting`` (the ranking table's caption, from the data, would then contradict it)."""
    import copy
    from pathlib import Path

    mod = _results_module()
    root = Path(__file__).resolve().parent.parent
    d = copy.deepcopy(mod.load_data(root)["pkm-biobj"])
    assert "(each family weighted equally)" in mod.view_verdict(d)
    d["ranking"]["weighting"] = "instance"
    v = mod.view_verdict(d)
    assert "(each instance weighted equally)" in v and "family weighted" not in v


def test_the_docs_results_were_measured_against_the_reference_sets_shipped_now():
    """docs/biobj-results.md's numbers are indicator differences to each instance's reference set;
    `biobj_results.py --check` compares the page with its data only. This compares the data's
    reference sets (their size and COCO value) with the ones the installed plugins ship.

    catches: a rebuilt or updated reference set (benchmarks/build_reference_sets.py,
    check_reference_sets.py --update) left with docs whose ΔHV, ERT and ECDF were measured against
    the old one (it happened once: every number on the page was stale)."""
    import json
    from pathlib import Path

    import pkmbench
    from pkmbench.data.biobj import coco_archive_indicator

    data = json.loads((Path(__file__).parents[1] / "docs" / "data" / "biobj" / "pkm-biobj.json").read_text())
    suite = {i.name: i for i in pkmbench.get_suite("pkm-biobj").instances()}
    for name, inst in data["instances"].items():
        p = pkmbench.get_problem(suite[name].problem, **dict(suite[name].params))
        ref = p.pareto_reference()
        value = coco_archive_indicator(ref.points, ref.ideal, ref.nadir)
        assert inst["reference_points"] == len(ref.points), name
        assert inst["reference_value"] == float(f"{value:.8g}"), name
