"""pkmbench new-plugin: name checks, the generated package, and (CI's scaffold test) a real install."""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import json
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from click.testing import CliRunner

import pkmbench
from conftest import invoke
from pkmbench.cli.plugins import new_plugin_cmd
from pkmbench.testing import check_problem, check_solver

# one name per process: two test sessions at once must not uninstall each other's plugin
PREFIX = "pkmbench-scaffold-e2e-"
DIST = f"{PREFIX}{os.getpid()}"
NAME, SOLVER = f"scaffold-e2e-pkm-{os.getpid()}", f"scaffold-e2e-search-{os.getpid()}"


@pytest.mark.parametrize("args, line", [
    (["--problem", "My_PKM"], "--problem 'My_PKM' is not accepted; expected lowercase letters and "
                              "digits in hyphen-separated words, starting with a letter (e.g. my-pkm)"),
    (["--problem", "tst-pkm", "--solver", "-x"], "--solver '-x' is not accepted; expected lowercase "
                                                "letters and digits in hyphen-separated words, starting "
                                                "with a letter (e.g. my-pkm)"),
    (["--problem", "crc-eai"], "--problem 'crc-eai' is already registered by an installed plugin; "
                               "choose another name"),
    (["--problem", "tst-pkm", "--solver", "scipy-nm"], "--solver 'scipy-nm' is already registered by "
                                                      "an installed plugin; choose another name"),
    (["--problem", "tst-pkm", "--package", "numpy"], "--package 'numpy' is already importable in this "
                                                    "environment; pass --package NAME"),
], ids=["problem-syntax", "solver-syntax", "problem-taken", "solver-taken", "package-taken"])
def test_bad_names_are_one_line(capsys, tmp_path, args, line):
    code, out, err = invoke(capsys, "new-plugin", str(tmp_path / "plug"), *args)
    assert (code, out, err) == (2, "", f"pkmbench: error: {line}\n")
    assert not (tmp_path / "plug").exists()


def test_bad_paths_are_one_line(capsys, tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    (tmp_path / "afile").write_text("")
    (tmp_path / "9lives").mkdir()  # empty: fine as a place, but not as a package name
    for path, line in [
        ("full", f"PATH {str(tmp_path / 'full')!r} is not empty; expected a new or empty directory"),
        ("afile", f"PATH {str(tmp_path / 'afile')!r} is a file; expected a new or empty directory"),
        ("9lives", "the package name '9lives' derived from PATH '9lives' is not accepted; expected a "
                   "Python import name of lowercase letters, digits and underscores (pass --package NAME)"),
    ]:
        code, out, err = invoke(capsys, "new-plugin", str(tmp_path / path), "--problem", "tst-pkm")
        assert (code, err) == (2, f"pkmbench: error: {line}\n")
    assert [p.name for p in (tmp_path / "full").iterdir()] == ["notes.txt"]


@pytest.mark.slow
def test_generated_package_without_solver(tmp_path, monkeypatch):
    root = tmp_path / "My-Plugin"
    res = CliRunner().invoke(new_plugin_cmd, [str(root), "--problem", "tst-pkm"])
    assert res.exit_code == 0, res.output
    files = sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())
    assert files == ["README.md", "pyproject.toml", "src/my_plugin/__init__.py",
                     "src/my_plugin/problem.py", "tests/test_conformance.py"]
    meta = tomllib.loads((root / "pyproject.toml").read_text())
    assert meta["project"]["name"] == "my-plugin"
    assert meta["build-system"]["build-backend"] == "setuptools.build_meta"
    assert any(d.startswith("pkmbench") for d in meta["project"]["dependencies"])
    assert meta["project"]["entry-points"] == {"pkmbench.problems": {"tst-pkm": "my_plugin.problem:TstPkm"}}

    # the entry point names a class that exists, conforms, and computes the skeleton's model
    monkeypatch.syspath_prepend(str(root / "src"))
    module = importlib.import_module("my_plugin.problem")
    try:
        cls = module.TstPkm
        assert cls.name == "tst-pkm" and cls.default_budget == 2000
        check_problem(cls)
        p = cls(load=2.0)
        assert p.best_known() is None
        ev = p.evaluate([[1.0, 1.0], [0.5, 1.5], [3.0, 3.0]])
        # by hand: load (a^2 + b^2) = 4 and 36; a b = 0.75 misses a b >= 1 by 0.25
        assert ev.f.tolist() == [4.0, np.inf, 36.0]
        assert ev.violation.tolist() == [0.0, 0.25, 0.0]
        assert p.diagnostics([2.0, 1.0])["margin"] == 1.0
    finally:
        for mod in ("my_plugin", "my_plugin.problem"):
            sys.modules.pop(mod, None)


@pytest.mark.slow
def test_generated_solver_conforms(tmp_path, monkeypatch):
    root = tmp_path / "plug"
    res = CliRunner().invoke(new_plugin_cmd, [str(root), "--problem", "tst-pkm", "--solver", "tst-search",
                                              "--package", "my_search_plugin"])
    assert res.exit_code == 0, res.output
    meta = tomllib.loads((root / "pyproject.toml").read_text())
    assert meta["project"]["entry-points"]["pkmbench.solvers"] == {
        "tst-search": "my_search_plugin.solver:TstSearch"}
    monkeypatch.syspath_prepend(str(root / "src"))
    try:
        from my_search_plugin.problem import TstPkm
        from my_search_plugin.solver import TstSearch

        check_solver(TstSearch, budget=40)
        res = pkmbench.minimize(TstPkm(), TstSearch(batch=7), 40)
        assert (res.nfev, res.nit) == (40, 6)  # 40 = 5 batches of 7 and one of 5
    finally:
        for mod in ("my_search_plugin", "my_search_plugin.problem", "my_search_plugin.solver"):
            sys.modules.pop(mod, None)


# -- CI's scaffold test: the package installs, registers, runs, and passes its own tests --------
def _pip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pip", *args], capture_output=True, text=True,
                          timeout=600)


def _build_flags() -> list[str]:
    """Build in this environment when it can build a wheel (no download); else isolated."""
    import setuptools

    major, minor = (int(x) for x in setuptools.__version__.split(".")[:2])
    if importlib.util.find_spec("wheel") is not None or (major, minor) >= (70, 1):
        return ["--no-build-isolation"]
    return []


def _py(*args: str, cwd=None, path=None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if path is not None:  # the scaffold installed into a folder of its own (see `installed`)
        env["PYTHONPATH"] = os.pathsep.join([str(path), env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=600,
                          env=env)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _uninstall_leftovers() -> None:
    """Uninstall scaffolds left installed by test sessions that were killed."""
    for dist in importlib.metadata.distributions():
        name = dist.metadata["Name"] or ""
        pid = name[len(PREFIX):]
        if name.startswith(PREFIX) and pid.isdigit() and (int(pid) == os.getpid() or not _alive(int(pid))):
            _pip("uninstall", "-y", name)


@pytest.fixture
def installed(tmp_path):
    """The scaffolded plugin, pip-installed into a folder of its own (``--target``), which the
    test's subprocesses put on their path. The shared environment never sees it, so tests
    running at the same time (``--solvers all``, ``pkmbench list``) are not affected."""
    _uninstall_leftovers()
    root = tmp_path / DIST
    res = CliRunner().invoke(new_plugin_cmd, [str(root), "--problem", NAME, "--solver", SOLVER])
    assert res.exit_code == 0, res.output
    target = tmp_path / "site"
    proc = _pip("install", "--no-deps", *_build_flags(), "--target", str(target), str(root))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return root, target


@pytest.mark.slow
def test_scaffolded_plugin_installs_runs_and_passes_its_tests(installed, tmp_path):
    installed, site = installed
    listed = _py("-m", "pkmbench", "list", path=site)
    assert listed.returncode == 0, listed.stderr
    lines = listed.stdout.splitlines()
    assert any(ln.startswith(f"  {NAME}: ") for ln in lines), listed.stdout
    assert any(ln.startswith(f"  {SOLVER}: ") for ln in lines), listed.stdout
    assert not [ln for ln in lines if "scaffold-e2e" in ln and "FAILED" in ln]

    out = tmp_path / "results"
    run = _py("-m", "pkmbench", "run", "--problem", NAME, "--solvers", SOLVER, "--seeds", "2",
              "--budget", "100", "--out", str(out), "--no-plots", path=site)
    assert run.returncode == 0, run.stdout + run.stderr
    records = [json.loads(ln) for ln in (out / "runs.jsonl").read_text().splitlines()]
    assert len(records) == 2 and {r["status"] for r in records} == {"ok"}
    for r in records:
        assert r["nfev"] == 100 and r["feasible"]
        assert 2.0 <= r["fun"] < 8.0  # 2 is the skeleton's optimum; (2, 1.5) alone gives 6.25

    own = _py("-m", "pytest", "-q", "-p", "no:cacheprovider", cwd=installed, path=site)
    assert own.returncode == 0, own.stdout + own.stderr
    assert " passed" in own.stdout and "failed" not in own.stdout

    checked = _py("-m", "pkmbench", "check", NAME, path=site)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert checked.stdout.splitlines()[-1] == f"18 checks on {NAME}: 0 failed"
