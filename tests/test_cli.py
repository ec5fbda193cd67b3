"""The command line: run, resume, report, eval, list, and every bad input."""

from __future__ import annotations

import csv
import json
import math
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import cli, invoke

TOY_RUN = ["run", "--problem", "toy-sphere", "--solvers", "toy-random", "--seeds", "4", "--no-plots"]


def _lines(path: Path) -> list[dict]:
    return [json.loads(l) for l in (path / "runs.jsonl").read_text().splitlines()]


@pytest.mark.slow
def test_run_writes_records_manifest_and_reports(toy, tmp_path, capsys):
    out = tmp_path / "res"
    code, text, err = invoke(capsys, *TOY_RUN, "--budget", "40", "--out", str(out))
    assert code == 0, err
    recs = _lines(out)
    assert len(recs) == 4 and {r["run_index"] for r in recs} == {0, 1, 2, 3}
    assert all(r["nfev"] == 40 and r["budget"] == 40 for r in recs)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["invocations"][0]["master_seed"] == 0
    assert {"python", "platform", "cpu", "packages"} <= set(manifest)
    assert "numpy" in manifest["packages"]
    summary = json.loads((out / "summary.json").read_text())
    row = summary["instances"]["toy-sphere"]["solvers"]["toy-random"]
    finals = sorted(r["fun"] for r in recs)
    assert row["best"] == finals[0] and row["worst"] == finals[-1]
    assert row["feasible_runs"] == 4 and row["nfev"] == 40
    assert row["median"] == pytest.approx((finals[1] + finals[2]) / 2)
    check_report_files(out, recs)
    assert "Final values on toy-sphere" in text and "toy-random" in text
    # no paper's words in a toy problem's report
    for word in ("Table V", "crc-eai", "Xu", "paper"):
        assert word not in (out / "report.md").read_text()


def _csv(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _median_at(recs: list[dict], e: int) -> float:
    """Median over the runs of the best value after ``e`` evaluations (inf before the first)."""
    return statistics.median(min((f for n, f in r["trace"] if n <= e), default=math.inf) for r in recs)


def check_report_files(out: Path, recs: list[dict]) -> None:
    """The report files of a 4-run toy run, read back and compared with the records by hand.

    catches: a statistic of the final values wrong (median as mean, std with ddof = 0), the
    per-run table's x, f or nfev not the record's (or rounded), the fixed-budget medians
    at the wrong evaluation counts, numbers in the TeX and Markdown tables that differ from
    the CSV ones, a success counted below the target's f <= 0.001."""
    finals = [r["fun"] for r in recs]
    hand = {"best": min(finals), "worst": max(finals), "mean": statistics.fmean(finals),
            "median": statistics.median(finals), "std": statistics.stdev(finals)}
    [row] = _csv(out / "summary.csv")
    assert (row["solver"], row["budget"], row["runs"], row["failed"], row["feasible"]) == (
        "toy-random", "40", "4", "0", "4")
    assert float(row["nfev/run"]) == 40.0
    assert float(row["time (s)"]) == pytest.approx(sum(r["wall_s"] for r in recs))
    for key, value in hand.items():
        assert float(row[key]) == pytest.approx(value, rel=1e-12), key
    # the per-run table: one row per record, full precision
    runs = _csv(out / "runs-toy-random.csv")
    assert [int(r["run"]) for r in runs] == sorted(r["run_index"] for r in recs)
    by_index = {r["run_index"]: r for r in recs}
    for r in runs:
        rec = by_index[int(r["run"])]
        assert [float(r[f"x{i}"]) for i in range(4)] == rec["x"] and float(r["f"]) == rec["fun"]
        assert (int(r["nfev"]), r["stop"], r["status"]) == (rec["nfev"], rec["stop_reason"], rec["status"])
    # fixed budget: the median best-so-far after 1 (1 % of 40, at least one), 4 and 40 evaluations
    [fb] = _csv(out / "fixed-budget.csv")
    for col, e in (("f at 1 %", 1), ("f at 10 %", 4), ("f at 100 %", 40)):
        assert fb[col].split(" (")[0] == f"{_median_at(recs, e):.6f}", col
    # target f* + 0.001 with f* = 0 (absolute): a run succeeds when its trace reaches 0.001
    [st] = _csv(out / "statistics.csv")
    successes = sum(any(f <= 0.001 for _, f in r["trace"]) for r in recs)
    assert float(st["success"]) == successes / 4 and float(st["mean rank"]) == 2.5  # ranks 1..4
    # the same numbers, to 6 decimals, in the TeX and Markdown tables
    shown = [f"{hand[k]:.6f}" for k in ("best", "worst", "mean", "median", "std")]
    tex_cells = [c.strip().removeprefix(r"\textbf{").removesuffix("}")
                 for line in (out / "summary.tex").read_text().splitlines() if line.startswith("toy-random &")
                 for c in line.removesuffix(r"\\").split("&")[1:]]
    assert tex_cells[-5:] == shown and tex_cells[:5] == ["40", "4", "0", "4", "40"]
    md = [line for line in (out / "report.md").read_text().splitlines() if line.startswith("| toy-random |")][0]
    assert [c.strip().strip("*") for c in md.strip("|").split("|")][-5:] == shown


@pytest.mark.slow
def test_rerun_resumes_without_recomputing(toy, tmp_path, capsys):
    out = tmp_path / "res"
    invoke(capsys, *TOY_RUN, "--out", str(out))
    before = (out / "runs.jsonl").read_text()
    code, text, _ = invoke(capsys, *TOY_RUN, "--seeds", "6", "--out", str(out))
    assert code == 0
    assert "4 of 6 runs already stored are reused; 2 to run" in text
    after = (out / "runs.jsonl").read_text()
    assert after.startswith(before) and len(after.splitlines()) == 6


@pytest.mark.slow
def test_killed_run_resumes_losing_only_runs_in_flight(toy, tmp_path):
    out = tmp_path / "res"
    args = [sys.executable, "-m", "pkmbench", "run", "--problem", "toy-sphere", "--solvers",
            "toy-random", "--seeds", "8", "--option", "toy-random.sleep=0.05", "--budget", "100",
            "--no-plots", "--out", str(out)]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline:
        if (out / "runs.jsonl").exists() and len((out / "runs.jsonl").read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = _lines(out)
    assert 2 <= len(kept) < 8
    res = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert f"{len(kept)} of 8 runs already stored are reused" in res.stdout
    final = _lines(out)
    assert len(final) == 8 and final[: len(kept)] == kept
    assert len({r["run_id"] for r in final}) == 8


@pytest.mark.slow
def test_report_rerenders_from_records_only(toy, tmp_path, capsys):
    out = tmp_path / "res"
    invoke(capsys, *TOY_RUN, "--out", str(out))
    first = json.loads((out / "summary.json").read_text())
    (out / "summary.json").unlink()
    code, text, _ = invoke(capsys, "report", str(out), "--no-plots")
    assert code == 0 and "Final values on toy-sphere" in text
    again = json.loads((out / "summary.json").read_text())
    assert again["instances"]["toy-sphere"]["rows"] == first["instances"]["toy-sphere"]["rows"]


def test_eval_json_and_text(capsys):
    code, text, _ = invoke(capsys, "eval", "--problem", "crc-eai", "--json", "0.877", "5", "2.9674", "2.7805")
    assert code == 0
    d = json.loads(text)
    assert round(d["fun"], 5) == 1.02803 and d["feasible"] is True
    code, text, _ = invoke(capsys, "eval", "--problem", "crc-eai", "0.3", "1.6", "4.5", "2.0")
    assert code == 0 and "feasible = False" in text and "fun = inf" in text


def test_list_shows_solvers_with_options(capsys):
    code, text, _ = invoke(capsys, "list", "solvers")
    assert code == 0
    for name in ("paper-nms", "paper-ga", "paper-pso", "scipy-nm", "pymoo-ga", "pyswarms-pso",
                 "nevergrad-ngopt", "nevergrad-cma", "nevergrad-de", "nevergrad-pso", "scipy-de"):
        assert f"  {name}: " in text
    assert "p_crossover = 0.8" in text and "stall_iters = 300" in text


BAD = [
    (["run", "--problem", "crc-ea", "--solvers", "paper-pso"], "unknown problem 'crc-ea'; did you mean crc-eai, crc-eai-biobj?"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-psx"], "unknown solver 'paper-psx'; did you mean paper-pso"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--param", "w1"], "malformed --param 'w1'; expected KEY=VALUE"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--param", "w1=1.5"], "w1: 1.5 is not accepted; expected a number in [0, 1]"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--param", "workspace=half"], "workspace: 'half' is not accepted; expected one of paper, full"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--option", "paper-pso.c1=-1"], "c1: -1.0 is not accepted"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--option", "c1=2"], "malformed --option 'c1=2'; expected SOLVER.KEY=VALUE"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--sweep", "w1=0.5,0.50"], "--grid w1: value '0.50' repeats '0.5'"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--budget", "10000000000"], "--budget 10000000000 is not accepted; expected own or an integer in [1, 100,000,000]"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--timeout", "-1"], "--timeout -1.0 is not accepted"),
    (["run", "--suite", "pkmx", "--solvers", "paper-pso"], "unknown suite 'pkmx'; did you mean pkm, pkm-0.2?"),
    (["run", "--solvers", "paper-pso"], "give exactly one of --problem"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--option", "paper-ga.q=0.1"], "--option for solver 'paper-ga', which is not among --solvers"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--jobs", "zero"], "--jobs 'zero' is not accepted"),
    (["eval", "--problem", "crc-eai", "1", "2", "3"], "a design has 4 values (alpha, a/S, b/S, l/S), got 3"),
    (["eval", "--problem", "crc-eai", "1", "2", "x", "3"], "design value 'x' is not a number"),
    # issue 20 point 10 (catches: 0.2 accepting nan/inf as an ERT target, click's 4-line usage error)
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--target", "nan"],
     "--target 'nan' is not accepted; expected a finite number"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--target", "-inf"],
     "--target '-inf' is not accepted; expected a finite number"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--seeds", "1e9"],
     "--seeds '1e9' is not accepted; expected a positive integer"),
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--seed", "-1"],
     "--seed '-1' is not accepted; expected a non-negative integer"),
    # catches: --timeout parsed by click's type=float (its 4-line usage error for a non-number)
    (["run", "--problem", "crc-eai", "--solvers", "paper-pso", "--timeout", "abc"],
     "--timeout 'abc' is not accepted; expected a number of seconds > 0"),
    # review finding G; fails on the code before the fix (click's type=int: its 4-line usage error)
    (["check", "paper-nms", "--budget", "abc"],
     "--budget 'abc' is not accepted; expected an integer >= 8 (evaluations per solver run"),
    (["check", "paper-nms", "--budget", "1.5"], "--budget '1.5' is not accepted; expected an integer >= 8"),
    # catches: pkmbench report --jobs passed to int() unchecked (a traceback) or 0 taken as one process
    (["report", ".", "--jobs", "0"], "--jobs '0' is not accepted; expected auto or an integer >= 1"),
    (["report", ".", "--jobs", "two"], "--jobs 'two' is not accepted; expected auto or an integer >= 1"),
    # the reviewer's: str.isdigit() accepts '²', which int() then refuses (a traceback)
    (["report", ".", "--jobs", "²"], "--jobs '²' is not accepted; expected auto or an integer >= 1"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[" ".join(a[3:]) or a[0] for a, _ in BAD])
def test_bad_input_one_clear_line_and_results_intact(tmp_path, capsys, args, message):
    out = tmp_path / "res"
    out.mkdir()
    (out / "runs.jsonl").write_text('{"run_id": "x"}\n')
    extra = ["--out", str(out)] if args[0] == "run" else []
    code, text, err = invoke(capsys, *args, *extra)
    assert code == 2
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1 and message in lines[0], err
    assert (out / "runs.jsonl").read_text() == '{"run_id": "x"}\n'
    assert sorted(p.name for p in out.iterdir()) == ["runs.jsonl"]


def test_non_writable_out(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    code, _, err = invoke(capsys, "run", "--problem", "crc-eai", "--solvers", "paper-nms", "--seeds", "1",
                          "--out", str(blocker / "sub"))
    assert code == 2 and f"--out '{blocker / 'sub'}' is not writable" in err
    assert blocker.read_text() == "not a directory"


@pytest.mark.slow
def test_progress_is_line_per_run_when_not_a_terminal(toy, tmp_path):
    res = cli(*TOY_RUN, "--out", str(tmp_path / "r"), check=True)
    lines = res.stderr.splitlines()
    assert "\r" not in res.stderr  # lines, not a live bar
    assert lines and all("runs" in line and "ETA" in line for line in lines), res.stderr
    assert lines[-1].startswith("  4/4 runs")  # the last run is always reported


@pytest.mark.slow
def test_python_dash_m_and_version():
    res = cli("--version", check=True)
    import pkmbench

    assert pkmbench.__version__ in res.stdout


# -- issue 20, points 6 and 10: write errors are exit 3 and leave no partial file; broken plugins --

def test_a_full_disk_during_the_report_is_one_line_exit_3_and_no_partial_file(toy, tmp_path, capsys):
    """The report is written again with a file-size limit (RLIMIT_FSIZE: every write past
    2000 bytes fails, as on a full disk): exit 3, one line, and every report file is either
    its previous complete version or absent, with no temporary file left.

    catches: 0.2's exit 1 ("some runs failed") with a traceback and a cut summary file
    (write_text leaves the bytes written so far), and a write helper leaving its temp file."""
    import resource

    out = tmp_path / "res"
    code, _, err = invoke(capsys, *TOY_RUN, "--seeds", "2", "--budget", "20", "--jobs", "0",
                          "--out", str(out))
    assert code == 0, err
    assert invoke(capsys, "report", str(out), "--no-plots")[0] == 0  # the text a report writes
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert len(before["summary.json"]) > 2000  # the limit cuts it
    old_sig = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    old_lim = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (2000, old_lim[1]))
    try:
        code, _, err = invoke(capsys, "report", str(out), "--no-plots")
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old_lim)
        signal.signal(signal.SIGXFSZ, old_sig)
    assert code == 3, err
    assert err.count("\n") == 1 and err.startswith("pkmbench: error: could not write the report"), err
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(after) == set(before)  # no temporary file left
    # each file is what it was (nothing half-written); a file written whole again is identical
    assert {k for k in after if after[k] != before[k]} <= {"manifest.json"}


def test_a_400_character_option_value_is_shortened_with_a_hash_in_file_names():
    """catches: a file name made of a whole label ("File name too long" after all runs), two
    long labels that differ only at their ends sharing a file, short slugs changed. (The cap was
    already in schema.slug when issue 20 point 6 was fixed; this test guards it.)"""
    from pkmbench.data.schema import slug

    long1, long2 = ("toy-random [nit=" + "a" * 400 + k + "]" for k in "xy")
    s1, s2 = slug(long1), slug(long2)
    assert len(s1) <= 96 and len(s2) <= 96 and s1 != s2
    assert s1.startswith("toy-random_nit_aaaa") and len(s1.rsplit("-", 1)[1]) == 8
    assert slug("pso [c1=1.5, w=0.7]") == "pso_c1_1.5_w_0.7"  # short ones as before


def _exit_registry(tmp_path, monkeypatch):
    """A solver registry of two entry points: toy-random and one whose module calls sys.exit(3)."""
    from pkmbench.plugin.registry import Registry
    from pkmbench.plugin.solver import Solver

    (tmp_path / "exitplug.py").write_text("import sys\nsys.exit(3)\n")
    info = tmp_path / "exitplug-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: exitplug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[pkmbench.test-exit-solvers]\nexit-solver = exitplug:Solver\ntoy-random = toyplug:RandomSearch\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "exitplug", raising=False)
    reg = Registry("solver", "pkmbench.test-exit-solvers", Solver)
    monkeypatch.setattr(sys.modules["pkmbench.cli.main"], "solvers", reg)
    return reg


def test_a_plugin_calling_sys_exit_at_import_is_listed_as_broken_and_the_rest_listed(
        toy, tmp_path, monkeypatch, capsys):
    """catches: the registry catching Exception only (0.2: ``pkmbench list`` stopped at the
    plugin with its exit status, the later solvers never listed)."""
    _exit_registry(tmp_path, monkeypatch)
    code, text, err = invoke(capsys, "list", "solvers")
    assert code == 0, err
    assert "  toy-random: " in text
    [broken] = [l for l in text.splitlines() if "exit-solver" in l]
    assert broken == "  exit-solver: FAILED TO LOAD: exitplug:Solver called sys.exit(3) when imported"


def test_solvers_all_runs_the_others_when_one_calls_sys_exit_at_import(toy, tmp_path, monkeypatch, capsys):
    """catches: 0.2's ``--solvers all`` exiting (rc 3 here, 1 there) with nothing run, and a
    broken plugin left out without a word."""
    _exit_registry(tmp_path, monkeypatch)
    out = tmp_path / "res"
    code, _, err = invoke(capsys, "run", "--problem", "toy-sphere", "--solvers", "all", "--seeds", "1",
                          "--budget", "10", "--no-plots", "--jobs", "0", "--out", str(out))
    assert code == 0, err
    assert [r["solver"] for r in _lines(out)] == ["toy-random"]
    notes = [l for l in err.splitlines() if "exit-solver" in l]
    assert notes == ["note: solver 'exit-solver' failed to load and is left out of --solvers all: "
                     "exitplug:Solver called sys.exit(3) when imported"]


def test_study_of_a_problem_without_studies_says_so(capsys):
    """catches: `pkmbench study P` printing nothing and exiting 0 for a problem with no studies
    (the 0.2 behaviour a newcomer took for a broken command)."""
    code, out, _ = invoke(capsys, "study", "delta-cyl-biobj")
    assert code == 0
    assert "has no studies" in out and "delta-cyl-biobj" in out
    code, out, _ = invoke(capsys, "study", "delta-cyl")
    assert out.startswith("kappa-maps: ")


def test_each_error_kind_has_its_own_exit_status(capsys, monkeypatch):
    """catches: a cluster that lost every worker reported as bad input (exit 2), or a write
    error as 2 instead of 3: the exit status comes from the error's kind (errors.py)."""
    import importlib

    cli_main = importlib.import_module("pkmbench.cli.main")
    from pkmbench.errors import ConfigError, StoreError
    from pkmbench.run.executors.dask import WorkersGone

    for err, status in ((ConfigError("bad value"), 2), (StoreError("disk full"), 3),
                        (WorkersGone("no Dask worker for 60 s"), 4)):
        def boom(**kw):
            raise err
        monkeypatch.setattr(cli_main, "_run", boom)
        code, _, errout = invoke(capsys, "run", "--problem", "crc-eai", "--solvers", "scipy-de")
        assert code == status, err
        assert errout.strip() == f"pkmbench: error: {err}"


def test_a_bug_in_the_report_code_is_a_traceback_and_exit_70_not_a_write_error(toy, tmp_path, capsys,
                                                                                 monkeypatch):
    """A ZeroDivisionError in the report code is a bug: its traceback, then one line saying the
    stored runs are kept, and exit status 70 (not 3, "could not write", nor 1, "runs failed").

    Fails on the code before the fix (review finding D): `_writing` turned any exception into
    "could not write the report", exit 3. catches: a bug hidden as a disk problem, the runs lost."""
    import pkmbench.report.build as build

    def broken(**kw):
        return 1 / 0

    monkeypatch.setattr(build, "write_report", broken)
    out = tmp_path / "res"
    code, _, err = invoke(capsys, *TOY_RUN, "--seeds", "2", "--budget", "20", "--jobs", "0",
                          "--out", str(out))
    assert code == 70, err
    assert "Traceback (most recent call last)" in err and "ZeroDivisionError: division by zero" in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("pkmbench: error: internal error (a bug in pkmbench) while writing the report")
    assert "the stored runs are kept" in last and "could not write" not in err
    assert len(_lines(out)) == 2 and all(r["status"] == "ok" for r in _lines(out))


def test_two_problems_studies_of_one_name_do_not_overwrite_each_other(capsys, tmp_path, monkeypatch):
    """catches: the default study folder shared by every problem (delta-cyl's and planar-3rpr's
    kappa-maps wrote the same kappa-maps.png, the second silently replacing the first)."""
    monkeypatch.chdir(tmp_path)
    for problem, args in (("delta-cyl", ["--arg", "radii=3", "--arg", "levels=1", "--arg", "step_deg=30"]),
                          ("planar-3rpr", ["--arg", "grid=5"])):
        code, _, err = invoke(capsys, "study", problem, "kappa-maps", *args)
        assert code == 0, err
    pngs = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("kappa-maps.png"))
    assert pngs == ["pkmbench-results/studies/delta-cyl/kappa-maps.png",
                    "pkmbench-results/studies/planar-3rpr/kappa-maps.png"]
