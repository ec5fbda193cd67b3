"""Issue 11: suites, grids, option grids, reuse across commands, report --all, the Python API."""

from __future__ import annotations

import csv
import json
import statistics

import pytest
from conftest import invoke

import pkmbench


def _recs(out):
    return [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]


@pytest.mark.slow
def test_a_plugin_suite_is_listed_and_runs(toy, tmp_path, capsys):
    """catches: a suite missing from `list suites`, the budget precedence wrong (instance, then
    problem, then solver), an instance's best-known value not recorded or not used, per-instance
    summaries that group by problem (merging sphere-1 with sphere-3) or hold another's runs, and a
    manifest without each instance's family, dimension and the suite's precision."""
    code, text, _ = invoke(capsys, "list", "suites")
    assert code == 0
    assert "toy-suite: toy-sphere at two scales and toy-constrained" in text
    assert "sphere-3: family toy-sphere, d = " in text and "; toy-sphere(scale=3.0)" in text and "pkm:" in text
    out = tmp_path / "s"
    code, text, err = invoke(capsys, "run", "--suite", "toy-suite", "--solvers", "toy-random", "--seeds", "2",
                             "--no-plots", "--out", str(out))
    assert code == 0, err
    recs = _recs(out)
    assert sorted({r["instance"] for r in recs}) == ["disc", "sphere-1", "sphere-3"]
    # what the analysis needs to weight families and judge ties without the plugins: in the manifest
    from pkmbench.data.manifest import instance_facts

    facts = instance_facts(json.loads((out / "manifest.json").read_text()))
    dims = {n: pkmbench.get_problem(p, **kw).dim for n, p, kw in
            (("sphere-1", "toy-sphere", {"scale": 1.0}), ("disc", "toy-constrained", {"rhs": 1.0}))}
    assert facts["sphere-1"] == {"family": "toy-sphere", "dimension": dims["sphere-1"], "precision": 1e-4}
    assert facts["disc"] == {"family": "round", "dimension": dims["disc"], "precision": 1e-4}
    budgets = {r["instance"]: r["budget"] for r in recs}
    # the instance's own budget, else the problem's (none for the toys), else the solver's (200)
    assert budgets == {"sphere-1": 200, "sphere-3": 90, "disc": 200}
    assert all(r["best_known"] == 0.5 for r in recs if r["instance"] == "disc")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["instances"]["disc"]["f_star"] == 0.5
    # the problem knows no optimum; the instance's own value, recorded in its runs, is used
    assert summary["instances"]["disc"]["f_star_source"] == "best known"
    assert summary["instances"]["sphere-1"]["f_star_source"] == "best known"  # the problem's
    # each instance's own summary holds its own runs only (sphere-1 and sphere-3 share a problem)
    for inst in ("disc", "sphere-1", "sphere-3"):
        with open(out / inst / "summary.csv", newline="") as fh:
            [row] = list(csv.DictReader(fh))
        finals = [r["fun"] for r in recs if r["instance"] == inst]
        assert (row["solver"], int(row["budget"]), int(row["runs"])) == ("toy-random", budgets[inst], 2)
        assert float(row["best"]) == min(finals) and float(row["worst"]) == max(finals), inst
        assert float(row["median"]) == pytest.approx(statistics.median(finals), rel=1e-12)


@pytest.mark.slow
def test_grid_of_two_keys_is_the_cross_product_and_option_grids_are_variants(toy, tmp_path, capsys):
    out = tmp_path / "g"
    code, _, err = invoke(capsys, "run", "--problem", "toy-sphere", "--grid", "scale=1,2", "--grid",
                          "fail_above=5,6", "--solvers", "toy-random", "--option", "toy-random.batch=5,10",
                          "--seeds", "1", "--budget", "20", "--no-plots", "--out", str(out))
    assert code == 0, err
    recs = _recs(out)
    assert len(recs) == 2 * 2 * 2
    assert {r["instance"] for r in recs} == {f"toy-sphere[scale={s},fail_above={f}]"
                                             for s in (1, 2) for f in (5, 6)}
    assert {r["options"]["batch"] for r in recs} == {5, 10}
    rows = (out / "grid.csv").read_text().splitlines()
    assert rows[0].startswith("solver,scale,fail_above,x0")
    labels = {line.split(",")[0] for line in rows[1:]}
    assert labels == {"toy-random [batch=5]", "toy-random [batch=10]"}


@pytest.mark.slow
def test_more_seeds_and_another_solver_reuse_every_stored_run(toy, tmp_path, capsys):
    out = tmp_path / "r"
    base = ["run", "--suite", "toy-suite", "--no-plots", "--out", str(out)]
    invoke(capsys, *base, "--solvers", "toy-random", "--seeds", "2")
    first = {r["run_id"]: r for r in _recs(out)}
    code, text, _ = invoke(capsys, *base, "--solvers", "toy-random", "--seeds", "3")
    assert code == 0 and "6 of 9 runs already stored are reused; 3 to run" in text
    again = {r["run_id"]: r for r in _recs(out)}
    assert all(again[k] == v for k, v in first.items())  # nothing recomputed or changed
    # the report covers what the last command planned; --all covers everything
    code, _, _ = invoke(capsys, *base, "--solvers", "toy-random", "--seeds", "1")
    summary = json.loads((out / "summary.json").read_text())
    assert {r["runs"] for i in summary["instances"].values() for r in i["rows"]} == {1}
    code, _, _ = invoke(capsys, "report", str(out), "--all", "--no-plots")
    summary = json.loads((out / "summary.json").read_text())
    assert {r["runs"] for i in summary["instances"].values() for r in i["rows"]} == {3}


@pytest.mark.slow
def test_the_default_results_directory_is_stable(toy, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for seeds in ("1", "2"):
        code, _, err = invoke(capsys, "run", "--suite", "toy-suite", "--solvers", "toy-random", "--seeds", seeds,
                              "--no-plots")
        assert code == 0, err
    assert [p.name for p in (tmp_path / "pkmbench-results").iterdir()] == ["toy-suite"]
    assert len(_recs(tmp_path / "pkmbench-results" / "toy-suite")) == 6


@pytest.mark.slow
def test_python_benchmark_and_load(toy, tmp_path):
    df = pkmbench.benchmark("toy-random", problems="toy-sphere,toy-constrained", out=tmp_path / "py",
                            seeds=2, budget=30, report=False)
    assert len(df) == 4 and set(df["instance"]) == {"toy-sphere", "toy-constrained"}
    assert list(df["nfev"]) == [30] * 4 and all(isinstance(t, list) for t in df["trace"])
    again = pkmbench.load(tmp_path / "py")
    assert sorted(again["run_id"]) == sorted(df["run_id"])
    from pkmbench import analysis

    # the analysis functions take the frame as they take the records
    e_frame = analysis.ert(analysis.as_records(again[again["instance"] == "toy-sphere"]), 10.0)
    recs = [r for r in _recs(tmp_path / "py") if r["instance"] == "toy-sphere"]
    assert e_frame == analysis.ert(recs, 10.0)
    with pytest.raises(pkmbench.ConfigError, match="exactly one of suite= and problems="):
        pkmbench.benchmark("toy-random", out=tmp_path / "x")


def test_a_huge_plan_is_never_listed(toy):
    """--seeds 100000000 plans, counts and starts at once: nothing enumerates the runs up front."""
    import itertools

    from pkmbench.run import reuse_plan
    from pkmbench.run import BenchmarkConfig, plan

    p = plan(BenchmarkConfig([pkmbench.Instance("toy-sphere", "toy-sphere")], ["toy-random"], seeds=10**8))
    made = []
    specs = p.specs

    def counting():
        for spec in specs():
            made.append(spec.run_index)
            yield spec

    p.specs = counting
    info, todo = reuse_plan(p, {})
    first = list(itertools.islice(todo(), 3))
    assert p.count == 10**8 and info.todo == 10**8 and [s.run_index for s in first] == [0, 1, 2]
    assert made == [0, 1, 2]  # only the runs actually started were ever generated


@pytest.mark.slow
def test_runs_of_other_versions_are_not_reused_silently(toy, tmp_path, capsys):
    out = tmp_path / "v"
    args = ["run", "--problem", "toy-sphere", "--solvers", "toy-random", "--seeds", "3", "--budget", "30",
            "--no-plots", "--out", str(out)]
    assert invoke(capsys, *args)[0] == 0
    lines = (out / "runs.jsonl").read_text().splitlines()
    old = [json.loads(line) for line in lines]
    for r in old[:2]:  # two runs "made by" an older pkmbench
        r["versions"]["pkmbench"] = "0.0.1"
    (out / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in old))
    code, text, _ = invoke(capsys, *args, "--reuse-stale")
    assert code == 0 and "2 stale runs from other versions are kept (--reuse-stale)" in text
    assert "Note: runs of toy-random on toy-sphere were made by different" in text
    code, text, _ = invoke(capsys, *args)
    assert code == 0
    assert "1 of 3 runs already stored are reused; 2 stored runs are stale (made by other versions: " \
           "pkmbench 0.0.1 -> " in text and "2 to run" in text
    fresh = {r["run_id"]: r for r in _recs(out)}  # the later line wins
    assert all(r["versions"]["pkmbench"] == pkmbench.__version__ for r in fresh.values())
    code, text, _ = invoke(capsys, *args, "--rerun")
    assert code == 0 and len(_recs(out)) == 3 + 2 + 3


@pytest.mark.slow
def test_two_runs_on_one_directory_never_interleave(toy, tmp_path):
    """catches: a second run on a locked directory that does not refuse, a --wait that does not wait, a
    waiter that then re-runs stored runs. Event-based (issue 20): this test holds the lock itself, so
    no step depends on how long a run or an interpreter start takes on a loaded machine."""
    import os
    import subprocess
    import sys

    from pkmbench.data.store import ResultsStore

    out = tmp_path / "busy"
    cmd = [sys.executable, "-m", "pkmbench", "run", "--problem", "toy-sphere", "--solvers", "toy-random",
           "--seeds", "6", "--budget", "40", "--no-plots", "--out", str(out)]
    env = dict(os.environ)
    with ResultsStore(out).lock():  # another pkmbench run holds the directory (here: this process)
        refused = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
        waiting = subprocess.Popen(cmd + ["--wait"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   text=True, env=env)
        line = ""
        for line in waiting.stdout:  # blocks until the waiter says it waits (the event), or ends
            if "waiting for the pkmbench run" in line:
                break
    assert refused.returncode == 2
    assert f"is in use by another pkmbench run (pid {os.getpid()})" in refused.stderr
    assert "use --wait" in refused.stderr and len(refused.stderr.strip().splitlines()) == 1
    assert not (out / "runs.jsonl").exists() or not (out / "runs.jsonl").read_text()  # nothing ran meanwhile
    assert "waiting for the pkmbench run" in line
    out_w, _ = waiting.communicate(timeout=300)
    assert waiting.returncode == 0
    again = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert again.returncode == 0 and "6 of 6 runs already stored are reused; 0 to run" in again.stdout
    ids = [r["run_id"] for r in _recs(out)]
    assert len(ids) == 6 == len(set(ids))  # each run stored exactly once


def test_the_pkm_suite_is_diverse_and_pkm_02_is_kept():
    """catches: a pkm suite dominated by one family or of one dimension (issue 23: 6 of 8 instances
    crc-eai, all d = 4), instances without family or dimension in the listing, the 0.2 suite lost."""
    from pkmbench.plugin.suite import get_suite

    pkm = get_suite("pkm")
    insts = pkm.instances()
    fams = pkm.families()
    assert len(set(fams.values())) >= 5 and max(list(fams.values()).count(f) for f in fams.values()) * 2 <= len(insts)
    dims = {i.name: i.dimension() for i in insts}
    assert dims["hexapod-free-r-workspace"] == 26 and dims["hexapod-srh-home"] == 5
    assert dims["planar-3rpr-sym-workspace"] == 3 and dims["planar-3rpr-free-home"] == 10
    assert min(dims.values()) == 3 and max(dims.values()) == 26
    assert next(i for i in insts if i.name == "hexapod-free-home").budget() == 2000 * 20  # the instance's own
    lines = pkm.listing()
    assert len(lines) == len(insts) and "family hexapod, d = 26" in lines[7]
    old = get_suite("pkm-0.2")
    assert [i.name for i in old.instances()][:3] == ["crc-eai-arc-w0", "crc-eai-arc-w0.6", "crc-eai-arc-w1"]
    assert old.listing()[-1].startswith("WARNING: family crc-eai holds 6 of the 8 instances")
