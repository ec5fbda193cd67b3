"""End to end on crc-eai: the paper's benchmark and every solver, through the CLI."""

from __future__ import annotations

import json

from conftest import cli, invoke

KEYS = {"best", "worst", "mean", "median", "std", "total_time_s", "nfev", "feasible_runs"}


def test_paper_benchmark_and_reported_designs_reevaluate(tmp_path, capsys):
    out = tmp_path / "paper"
    code, text, err = invoke(capsys, "run", "--problem", "crc-eai", "--solvers", "paper-nms,paper-ga,paper-pso",
                             "--seeds", "10", "--jobs", "2", "--out", str(out))
    assert code == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["solvers"]) == {"paper-nms", "paper-ga", "paper-pso"}
    recs = [json.loads(l) for l in (out / "runs.jsonl").read_text().splitlines()]
    assert len(recs) == 30 and all(r["status"] == "ok" and r["feasible"] for r in recs)
    for name, row in summary["solvers"].items():
        assert KEYS <= set(row) and row["feasible_runs"] == 10
        code, text, _ = invoke(capsys, "eval", "--problem", "crc-eai", "--json", *map(repr, row["best_x"]))
        d = json.loads(text)
        assert d["feasible"] is True and d["fun"] == row["best"], name
    # the paper's PSO result is beaten: its printed 1.0277 is 1.02803 on the exact model
    assert summary["solvers"]["paper-pso"]["best"] < 1.0277
    assert "Published results beside the measured ones" in text or (out / "published.csv").exists()
    for f in ("convergence.png", "distribution.png", "table5.tex", "report.md"):
        assert (out / f).exists()


def test_all_solvers_complete_without_failure(tmp_path):
    res = cli("run", "--problem", "crc-eai", "--solvers", "all", "--seeds", "2", "--jobs", "2", "--no-plots",
              "--out", str(tmp_path / "all"), check=True, timeout=600)
    recs = [json.loads(l) for l in (tmp_path / "all" / "runs.jsonl").read_text().splitlines()]
    solvers = {r["solver"] for r in recs}
    assert len(solvers) == 11 and len(recs) == 22
    assert all(r["status"] == "ok" and r["feasible"] for r in recs), [r["message"] for r in recs if r["status"] != "ok"]
    assert all(r["budget"] is None or r["nfev"] <= r["budget"] for r in recs)
    assert res.stderr == ""  # no library noise
    assert "22 runs (0 failed)" in res.stdout


def test_sweep_table_vi(tmp_path, capsys):
    out = tmp_path / "sweep"
    code, text, err = invoke(capsys, "sweep", "--problem", "crc-eai", "--solvers", "paper-pso", "--sweep",
                             "w1=0,0.5,1", "--seeds", "2", "--no-plots", "--out", str(out))
    assert code == 0, err
    import csv

    rows = list(csv.DictReader(open(out / "table6.csv")))
    assert [float(r["w1"]) for r in rows] == [0.0, 0.5, 1.0]
    by = {float(r["w1"]): r for r in rows}
    # eps = eta2 at w1 = 0 and eta1 at w1 = 1, so f equals those maxima there
    assert float(by[0.0]["f"]) == float(by[0.0]["max eta2"])
    assert float(by[1.0]["f"]) == float(by[1.0]["max eta1"])
    # and f falls as the weight moves to eta1 (eta1 < eta2 everywhere)
    assert float(by[0.0]["f"]) > float(by[0.5]["f"]) > float(by[1.0]["f"])
    assert "Table VI" in text
    # Fig. 8 from the sweep's designs: one Monte Carlo row per w1, seeded, so repeatable
    code, text, err = invoke(capsys, "study", "crc-eai", "fig8", "--arg", f"results={out}", "--arg", "n=400",
                             "--out", str(tmp_path / "fig8"))
    assert code == 0, err
    fig8 = list(csv.DictReader(open(tmp_path / "fig8" / "fig8-pose-errors.csv")))
    assert [float(r["w1"]) for r in fig8] == [0.0, 0.5, 1.0]
    assert [float(r["f"]) for r in fig8] == [float(by[w]["f"]) for w in (0.0, 0.5, 1.0)]
    assert all(0.1 < float(r["mean_max_dp_mm"]) < 1.0 for r in fig8)
    assert (tmp_path / "fig8" / "fig8-pose-errors.png").exists()
    code, _, err = invoke(capsys, "study", "crc-eai", "fig8", "--arg", f"results={tmp_path / 'none'}",
                          "--out", str(tmp_path / "fig8"))
    assert code == 2 and "needs feasible crc-eai runs for at least two w1 values" in err
    code, _, err = invoke(capsys, "sweep", "--problem", "crc-eai", "--solvers", "paper-pso", "--sweep",
                          "w1=0,2", "--out", str(tmp_path / "bad"))
    assert code == 2 and "w1: 2.0 is not accepted" in err and not (tmp_path / "bad").exists()
