"""The docs' benchmark results are generated from committed data and their claims hold (issue 23.5).

These tests run ``benchmarks/docs_claims.py`` on the committed docs and on planted copies; the
script needs only the standard library here, so they are fast.
"""

from __future__ import annotations

import importlib.util
import json
import re
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "benchmarks" / "docs_claims.py"


def _module():
    spec = importlib.util.spec_from_file_location("docs_claims", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["docs_claims"] = mod
    spec.loader.exec_module(mod)
    return mod


dc = _module()


def _tree(tmp_path: Path) -> Path:
    """A copy of the docs and their data in a tree of its own."""
    root = tmp_path / "repo"
    shutil.copytree(ROOT / "docs", root / "docs", ignore=shutil.ignore_patterns("*.png"))
    shutil.copy(ROOT / "README.md", root / "README.md")
    return root


def _data(p_holm: float) -> dict:
    """One instance, three solvers; pyswarms-pso's Holm p is given, pymoo-ga's is 0.004."""
    def solver(median, p, verdict, hits):
        return {"runs": 10, "failed": 0, "feasible": 10, "nfev": 15000.0, "best": median, "median": median,
                "worst": median, "f_at_10pct": median, "success": hits / 10, "successes": hits,
                "ert": 9000.0, "p_holm": p, "a12": 0.8, "verdict": verdict, "mean_rank": 10.0,
                "hits": {"0.001": hits}, "time_s": 1.0, "finals": [median] * 10}
    worse = "worse" if p_holm < 0.05 else "not significantly different"
    return {"name": "planted", "format": 1, "alpha": 0.05, "deltas": [1e-3], "command": "pkmbench run",
            "measured": {"runs": 30, "run_time_s": 3.0}, "instances": {"crc-eai": {
                "problem": "crc-eai", "family": "crc-eai", "dimension": 4, "f_star": 0.98507,
                "f_star_source": "best known", "target_delta": 1e-3, "best": "scipy-de", "m": 2,
                "can_reject": True, "solvers": {
                    "scipy-de": solver(0.98507, None, "best", 10),
                    "pyswarms-pso": solver(0.995, p_holm, worse, 2),
                    "pymoo-ga": solver(1.001, 0.004, "worse", 0)}}}}


def _plant(root: Path, data: dict, paragraph: str) -> None:
    (root / "docs" / "data" / "planted.json").write_text(json.dumps(data))
    with open(root / "docs" / "planted.md", "w") as fh:
        fh.write("# planted\n\n" + paragraph + "\n")


def test_committed_docs_pass_the_check(capsys):
    """The committed README and docs match their committed data, and every marked claim holds.

    catches: a table or sentence edited by hand, data re-extracted without --write, a claim that
    the new data no longer support, an unmarked "significantly" or "all runs" in a result paragraph."""
    assert dc.main(["--check"]) == 0, capsys.readouterr().out
    assert "every claim holds" in capsys.readouterr().out


def test_committed_data_are_small_and_say_how_they_were_measured():
    """Each data file names its command, machine and load; all of them together stay under 1 MB.

    catches: a results directory committed wholesale; timings without the machine or load."""
    files = sorted((ROOT / "docs" / "data").glob("*.json"))
    assert {p.stem for p in files} >= {"pkm", "pkm-0.2", "crc-eai", "best-known"}
    assert sum(p.stat().st_size for p in files) < 1_000_000
    for p in files:
        d = json.loads(p.read_text())
        kind = d.get("kind", "results")
        if kind == "best-known":  # the problems' declared values: no measurement, no machine
            assert d["command"].startswith("python benchmarks/docs_claims.py --extract-best-known "), d["command"]
            assert d["instances"] and all("f" in e and "how" in e for e in d["instances"].values())
            continue
        assert d["command"].startswith({"results": "pkmbench run ", "grid": "pkmbench sweep ",
                                        "timing": "python "}[kind]), (p.name, d["command"])
        m = d["measured"]
        assert m["cpu"] and m["cpu_count"] >= 1 and m["wall_s"] > 0
        assert re.fullmatch(r"[\d.]+, [\d.]+, [\d.]+", m["load_start"]), m
        assert re.fullmatch(r"[\d.]+, [\d.]+, [\d.]+", m["load_end"]), m


def test_planted_false_significance_claim_fails(tmp_path):
    """ "significantly worse" with Holm p = 0.075 is refused; the same sentence with p = 0.04 passes.

    catches: a checker that reads the raw p instead of the Holm one, compares with <= 0.1, or
    does not look at claims at all (the p = 0.04 twin shows the failure is the p-value's)."""
    root = _tree(tmp_path)
    text = ("pyswarms-pso is significantly worse than scipy-de "
            "<!-- claim: significant scipy-de pyswarms-pso in=planted -->.")
    _plant(root, _data(0.075), text)
    problems = dc.run(root)
    assert [p for p in problems if "planted.md" in p] == [
        "docs/planted.md:3: false claim 'significant scipy-de pyswarms-pso in=planted': "
        "pyswarms-pso vs scipy-de: Holm-adjusted p = 0.075, not below 0.05"]
    _plant(root, _data(0.04), text)
    assert not [p for p in dc.run(root) if "planted.md" in p]


def test_unmarked_significance_and_all_fail_the_lint(tmp_path):
    """A result paragraph saying "significantly worse" or "all runs" without a marker fails;
    "significant digits" (a non-result use) does not.

    catches: a lint that only checks marked sentences, so the README's old unmarked
    "everything else is significantly worse" (Holm p = 0.075 in its own table) would pass."""
    root = _tree(tmp_path)
    _plant(root, _data(0.075), "Every other solver is significantly worse.\n\n"
                               "On delta-cyl all 5 runs of scipy-de end within the target.\n\n"
                               "The values are printed with six significant digits.")
    got = [p for p in dc.run(root) if "planted.md" in p]
    assert got == ["docs/planted.md:3: 'significantly' in a sentence with neither a claim marker "
                   "nor a generated block",
                   "docs/planted.md:5: 'all 5 runs of scipy-de end within' in a sentence with neither a claim marker nor a "
                   "generated block"]


def test_all_solved_means_all(tmp_path):
    """ "all-solved" holds for 10 of 10 runs and fails for 2 of 10 (the issue's "4 of 5 is not all").

    catches: an all-claim checked against the success rate > 0 or the median run."""
    root = _tree(tmp_path)
    _plant(root, _data(0.075), "<!-- claim: all-solved scipy-de 1e-3 in=planted -->\n\n"
                               "<!-- claim: all-solved pyswarms-pso 1e-3 in=planted -->")
    got = [p for p in dc.run(root) if "planted.md" in p]
    assert got == ["docs/planted.md:5: false claim 'all-solved pyswarms-pso 1e-3 in=planted': on crc-eai "
                   "2 of 10 runs of pyswarms-pso reached f* + 1e-3 |f*|"]


def test_changed_number_in_a_generated_block_fails_and_write_restores_it(tmp_path):
    """One digit changed inside a generated table of the README fails the check, naming the block;
    --write puts the generated text back and the check passes again.

    catches: a check that only compares block names or counts, or a --write that leaves blocks stale."""
    root = _tree(tmp_path)
    readme = root / "README.md"
    text = readme.read_text()
    m = re.search(r"<!-- generated: crc-eai table -->\n.*?\| scipy-de \| [\d,]+ \| \**(\d\.\d{6})", text, re.S)
    assert m, "the README has a generated crc-eai table with scipy-de's best value"
    old = m.group(1)
    new = old[:-1] + str((int(old[-1]) + 1) % 10)
    readme.write_text(text[:m.start(1)] + new + text[m.end(1):])
    problems = dc.run(root)
    assert any("generated block 'crc-eai table' differs" in p and p.startswith("README.md:")
               for p in problems), problems
    dc.run(root, write=True)
    assert readme.read_text() == text
    assert dc.run(root) == []


def test_number_outside_generated_blocks_in_a_result_section_fails(tmp_path):
    """A hand-typed number in the README's equal-budget section fails; an identifier like pkm-0.2
    or a number inside a code span does not.

    catches: result numbers typed by hand next to the generated tables (the issue's stale 7.5 min)."""
    root = _tree(tmp_path)
    readme = root / "README.md"
    text = readme.read_text()
    anchor = "## Equal budgets: crc-eai, every solver\n\n"
    readme.write_text(text.replace(anchor, anchor + "The run took 7.5 min on `pkm-0.2 --seeds 5`.\n\n"))
    got = [p for p in dc.run(root) if "result section" in p]
    assert len(got) == 1 and "'7.5'" in got[0], got


def test_readme_lists_every_command_and_says_what_ci_installs():
    """catches (issue 23 point 6, both true of 0.2): a README command list that omits a command
    of the CLI (`pkmbench sweep` was missing), and a test command that does not say `.ci/run`
    also installs pdflatex and Chromium (without them the LaTeX and browser tests skip)."""
    from pkmbench.cli.main import cli

    readme = (ROOT / "README.md").read_text()
    block = readme.split("## What it does", 1)[1].split("```text", 1)[1].split("```", 1)[0]
    listed = {m.group(1) for m in re.finditer(r"^pkmbench ([a-z-]+)", block, re.M)}
    assert listed == set(cli.commands), sorted(set(cli.commands) ^ listed)
    setup = readme.split("## Set up", 1)[1].split("\n## ", 1)[0]
    assert setup.count("```bash") == 2  # the two set-up commands, and only those
    test_par = setup.split("Install and run the tests", 1)[1]
    assert ".ci/run" in test_par and "pdflatex" in test_par and "Chromium" in test_par
    ci = (ROOT / ".ci" / "run").read_text()
    assert "texlive-latex-base" in ci and "chromium" in ci  # what the README says is what it does


def test_a_timing_is_a_scripts_stored_output_with_machine_and_load(tmp_path):
    """catches (issue 23 point 6: docs/performance.md said 1.9 s for a run that took 48.6 s): a
    hand-typed time in a timing section of docs/performance.md, and a measured block that does not
    say its machine and load. ``--measure`` runs a command (here a one-line Python print, no
    benchmark), stores its output with the load average, and the ``output`` view renders both."""
    root = _tree(tmp_path)
    dc.measure("perf-planted", [sys.executable, "-c", "print('evaluate 1.23 us/design')"], root)
    d = json.loads((root / "docs" / "data" / "perf-planted.json").read_text())
    assert d["output"] == ["evaluate 1.23 us/design"] and d["exit_code"] == 0
    assert re.fullmatch(r"[\d.]+, [\d.]+, [\d.]+", d["measured"]["load_start"])
    block = dc.render("perf-planted output", dc.load_data(root))
    assert "load average (1, 5, 15 min) " + d["measured"]["load_start"] in block
    assert d["measured"]["cpu"] in block and "```text\nevaluate 1.23 us/design\n```" in block
    perf = root / "docs" / "performance.md"
    text = perf.read_text()
    anchor = "## Solver adapters (`python benchmarks/adapters.py`)\n\n"
    perf.write_text(text.replace(anchor, anchor + "A nevergrad-cma run takes 1.9 s.\n\n"))
    got = [p for p in dc.run(root) if "result section" in p]
    assert len(got) == 1 and got[0].startswith("docs/performance.md:") and "'1.9'" in got[0], got


def test_a_claim_marker_vouches_for_its_own_sentence_only(tmp_path):
    """A marked sentence followed by an unmarked "significantly worse" in the same paragraph fails
    on the second sentence; marking that sentence too makes the paragraph pass.

    catches: the old paragraph-wide exemption (one marker anywhere let every other sentence of the
    paragraph say "significant" or "all" unchecked)."""
    root = _tree(tmp_path)
    marked = "scipy-de has the lower median <!-- claim: less median scipy-de pymoo-ga in=planted -->."
    _plant(root, _data(0.04), marked + " Every other solver is significantly worse.")
    got = [p for p in dc.run(root) if "planted.md" in p]
    assert got == ["docs/planted.md:3: 'significantly' in a sentence with neither a claim marker "
                   "nor a generated block"], got
    _plant(root, _data(0.04), marked + " pyswarms-pso is significantly worse "
                              "<!-- claim: significant scipy-de pyswarms-pso in=planted -->.")
    assert [p for p in dc.run(root) if "planted.md" in p] == []


def test_planted_all_where_four_of_five_fails(tmp_path):
    """The reviewer's plant: "all stop at" (a quantifier before a verb, not before "runs") is
    caught unmarked; marked as all-solved on data where 4 of 5 runs reached the target it is a
    false claim; "each solver gets the same budget" (a description, no result verb) passes.

    catches: a trigger that fires only on "all ... solvers/runs" (it missed "all stop at
    0.970227", then true of 4 of 5 runs), and an all-claim checked against a majority."""
    root = _tree(tmp_path)
    data = _data(0.04)
    sv = data["instances"]["crc-eai"]["solvers"]["pyswarms-pso"]
    sv.update(runs=5, successes=4, success=0.8, hits={"0.001": 4})
    _plant(root, data, "The pyswarms-pso runs all stop at 0.995.\n\n"
                       "Each solver gets the same budget.\n\n"
                       "The pyswarms-pso runs all stop within the target "
                       "<!-- claim: all-solved pyswarms-pso 1e-3 in=planted -->.")
    got = [p for p in dc.run(root) if "planted.md" in p]
    assert got == ["docs/planted.md:3: 'all stop' in a sentence with neither a claim marker nor a "
                   "generated block",
                   "docs/planted.md:7: false claim 'all-solved pyswarms-pso 1e-3 in=planted': on "
                   "crc-eai 4 of 5 runs of pyswarms-pso reached f* + 1e-3 |f*|"], got


def test_claims_on_a_measured_scripts_output(tmp_path):
    """``output-has`` and ``output-every`` check a sentence against a --measure file's stored
    lines: "3/5" where the output says 3/5 holds, "5/5" fails, and "every free line has a gap
    above one" fails as soon as one free line's gap is 0.97.

    catches: a hand-typed count beside a measured table (docs/hexapod.md said "half the runs"
    where its table said 3/5), and an every-claim checked against one line only."""
    root = _tree(tmp_path)
    data = {"name": "m", "format": 1, "kind": "timing", "command": "python x.py", "exit_code": 0,
            "measured": {}, "output": ["tern 4000: within 1e-3 3/5, median gap 0.0008",
                                       "free 500: median gap 1.97", "free 4000: median gap 0.97"]}
    (root / "docs" / "data" / "m.json").write_text(json.dumps(data))
    (root / "docs" / "planted.md").write_text(
        "# planted\n\n"
        "Three of five <!-- claim: output-has ^tern\\s4000:.*1e-3\\s3/5 in=m -->.\n\n"
        "All five reach it <!-- claim: output-has ^tern\\s4000:.*1e-3\\s5/5 in=m -->.\n\n"
        "free never gets within one <!-- claim: output-every ^free median\\sgap\\s[1-9] in=m -->.\n")
    got = [p for p in dc.run(root) if "planted.md" in p]
    assert got == [
        "docs/planted.md:5: false claim 'output-has ^tern\\s4000:.*1e-3\\s5/5 in=m': no output line "
        "matches '^tern\\\\s4000:.*1e-3\\\\s5/5'",
        "docs/planted.md:7: false claim 'output-every ^free median\\sgap\\s[1-9] in=m': 1 of 2 lines "
        "matching '^free' do not match 'median\\\\sgap\\\\s[1-9]': free 4000: median gap 0.97"], got


def test_planted_wrong_numbers_in_the_new_blocks_and_value_claims_fail(tmp_path, capsys):
    """A digit changed in the crc-eai page's generated best-known table, a certification number of
    delta-cyl's best-known section changed in its sentence and its value claim together, and the same
    number changed in the sentence only: each makes ``--check`` exit 1 and is named; the committed
    pages pass.

    catches: a best-known table edited by hand; a value claim that does not compare the number with
    the stored output at its printed precision (8.1e-10 where the certification printed 8.0e-10);
    a result section whose typed numbers need no claim at all."""
    root = _tree(tmp_path)
    crc, delta = root / "docs" / "crc-eai.md", root / "docs" / "delta-cyl.md"
    text = crc.read_text()
    m = re.search(r"<!-- generated: best-known best-known problem=crc-eai -->\n.*?\| crc-eai-arc-w0\.6 \| (0\.98507\d+)",
                  text, re.S)
    assert m, "the crc-eai page has a generated best-known table with the arc w1 = 0.6 value"
    crc.write_text(text[:m.start(1)] + "0.98507100" + text[m.start(1) + 10:])
    dtext = delta.read_text()
    said = "ends 8.0e-10 above it\n   <!-- claim: output-value ^\\s+Nelder-Mead 8.0e-10 in=delta-cyl-certify -->"
    assert said in dtext
    delta.write_text(dtext.replace(said, said.replace("8.0e-10", "8.1e-10")))
    assert dc.main(["--check", "--root", str(root)]) == 1
    out = capsys.readouterr().out
    assert "docs/crc-eai.md:" in out and "generated block 'best-known best-known problem=crc-eai' differs" in out
    assert ("false claim 'output-value ^\\s+Nelder-Mead 8.1e-10 in=delta-cyl-certify': no number of the 1 "
            "lines matching '^\\\\s+Nelder-Mead' rounds to 8.1e-10") in out, out
    delta.write_text(dtext.replace("ends 8.0e-10 above it", "ends 8.1e-10 above it"))
    crc.write_text(text)
    got = dc.run(root)
    assert len(got) == 1 and got[0].startswith("docs/delta-cyl.md:") and "the number '8.1e-10'" in got[0], got


def test_value_claims_round_at_the_printed_precision():
    """``rounds_to`` and ``output-value``: 0.985070 is 0.9850700069869636 at six decimals, 0.985071
    is not; -1.07e-9 is the stored -1.07e-09 but 1.07e-9 (the wrong sign) is not; thousands
    separators count as digits; ``value`` walks keys and list indices.

    catches: a comparison by prefix (1.8396 'matching' 1.83967), an absolute tolerance that ignores
    how many digits the sentence prints, a check that drops the sign."""
    assert dc.rounds_to(0.9850700069869636, "0.985070") and not dc.rounds_to(0.9850700069869636, "0.985071")
    assert dc.rounds_to(-1.07e-09, "-1.07e-9") and not dc.rounds_to(-1.07e-09, "1.07e-9")
    assert dc.rounds_to(14689440.0, "14,689,440") and not dc.rounds_to(14689440.0, "14.7")
    out = {"output": ["  run 8: nfev  15000  f 0.9850700059311115      rel gap -1.07e-09  hit    3.2 s"]}
    assert dc.check_claim("output-value", [r"^\s+run\s8:", "-1.07e-9"], out, None) is None
    assert dc.check_claim("output-value", [r"^\s+run\s8:", "-1.08e-9"], out, None).startswith("no number of")
    data = {"instances": {"a": {"solvers": {"s": {"finals": [1.5, 2.25]}}}}}
    assert dc.check_claim("value", ["instances/a/solvers/s/finals/1", "2.25"], data, None) is None
    assert dc.check_claim("value", ["instances/a/solvers/s/finals/1", "2.4"], data, None) is not None


@pytest.mark.slow
def test_best_known_data_match_the_installed_problems():
    """docs/data/best-known.json is what the problems' ``best_known()`` return now (planar-3rpr
    left out: its best_known() takes about 2 s, it builds and evaluates its witnesses). Slow (about
    1.4 s on a quiet machine): most of it is loading the plugin registry.

    catches: a best-known value or witness changed in a problem (a new certification) without
    ``--extract-best-known``, which would leave the generated tables of the docs on the old value."""
    d = json.loads((ROOT / "docs" / "data" / "best-known.json").read_text())
    items = [i for i in d["suites"] if not i.startswith("planar-3rpr")]
    want = {k: v for k, v in d["instances"].items() if v["problem"] != "planar-3rpr"}
    got = json.loads(json.dumps(dc.best_known_table(items)))
    got = {k: v for k, v in got.items() if v["problem"] != "planar-3rpr"}
    assert got == want
