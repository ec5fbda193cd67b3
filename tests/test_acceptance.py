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
