"""Reuse keyed on what produced the numbers (issue 20, point 5): a changed plugin, another
numba or Python, and 0.2's records are never reused as if nothing had changed."""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import pytest

import pkmbench
from conftest import PLUGINS, invoke
from pkmbench.run import versions

MODEL = '''
import numpy as np
from pkmbench import Problem, Variable


class Sphere(Problem):
    name = "edit-sphere"
    description = "a plugin under development"
    default_budget = 10

    def _variables(self):
        return [Variable("x0", -1.0, 1.0), Variable("x1", -1.0, 1.0)]

    def _evaluate(self, X):
        return (X ** 2).sum(axis=1){change}, np.zeros(len(X))
'''


def _install(root: Path, change: str = "", record: str | None = None, direct_url: dict | None = None):
    """Write the plugin package ``editplug`` and its dist-info in ``root`` (put on sys.path)."""
    pkg = root / "editplug"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text(MODEL.format(change=change))
    info = root / "editplug-0.1.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: editplug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[pkmbench.problems]\nedit-sphere = editplug:Sphere\n")
    if record is not None:
        (info / "RECORD").write_text(record)
    if direct_url is not None:
        (info / "direct_url.json").write_text(json.dumps(direct_url))


def _fresh_process_state():
    """What a new pkmbench process starts from: the plugin re-imported, nothing cached.

    (Each pkmbench command is a new process; in-process, the module, the registries and
    the per-process caches of the versions are forgotten by hand.)"""
    sys.modules.pop("editplug", None)
    importlib.invalidate_caches()
    pkmbench.problems.reset()
    pkmbench.solvers.reset()
    versions._VERSIONS.clear()
    versions.source_hash.cache_clear()


@pytest.fixture
def editplug(tmp_path, monkeypatch):
    root = tmp_path / "src"
    root.mkdir()
    _install(root)
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.syspath_prepend(str(PLUGINS))  # toy-random, the solver
    _fresh_process_state()
    yield root
    sys.modules.pop("toyplug", None)
    _fresh_process_state()


def _run(capsys, out, *extra):
    code, text, err = invoke(capsys, "run", "--problem", "edit-sphere", "--solvers", "toy-random",
                             "--seeds", "2", "--budget", "10", "--jobs", "0", "--no-plots",
                             "--out", str(out), *extra)
    assert code == 0, err
    return text


def _latest(out):
    recs = {}
    for line in (out / "runs.jsonl").read_text().splitlines():
        r = json.loads(line)
        recs[r["run_id"]] = r
    return [recs[k] for k in sorted(recs, key=lambda k: recs[k]["run_index"])]


def test_a_changed_model_under_an_unchanged_version_is_run_again(editplug, tmp_path, capsys):
    """The README's plugin workflow: the model changes, its version does not.

    catches: 0.2's key of versions only (the old runs, f < 2, were reused beside new ones,
    f >= 1000, in one table), a hash that misses the package's files, a hash that is not
    deterministic (the unchanged plugin's runs must be reused)."""
    out = tmp_path / "res"
    _run(capsys, out)
    first = _latest(out)
    assert all(r["fun"] < 2.0 and r["versions"]["problem_source"] for r in first)
    _fresh_process_state()
    assert "2 of 2 runs already stored are reused" in _run(capsys, out)  # unchanged: reused

    _install(editplug, change=" + 1000.0")  # the model is edited in place, version 0.1 kept
    _fresh_process_state()
    text = _run(capsys, out)
    old_src, new_src = first[0]["versions"]["problem_source"], _latest(out)[0]["versions"]["problem_source"]
    assert old_src != new_src
    assert f"2 stored runs are stale (made by other versions: problem_source {old_src} -> {new_src}" in text
    assert [r["fun"] for r in _latest(out)] == pytest.approx([r["fun"] + 1000.0 for r in first])


def test_another_numba_python_or_a_0_2_record_is_stale_and_still_readable(editplug, tmp_path, capsys):
    """catches: numba, llvmlite or the Python version missing from the key (a record made
    under other ones reused), and 0.2's records (versions of pkmbench, plugins, numpy only)
    unreadable or reused silently; --reuse-stale still keeps them."""
    out = tmp_path / "res"
    _run(capsys, out)
    recs = _latest(out)
    recs[0]["versions"]["backends"]["numba"] = "0.0.1"
    recs[1]["versions"]["python"] = "2.7.18"
    old = dict(recs[0], run_index=2, run_id="")  # a 0.2 record of run 2
    old["versions"] = {"pkmbench": "0.2.0", "problem": "editplug==0.1", "solver": "toyplug==0.1",
                       "backends": {"numpy": recs[0]["versions"]["backends"]["numpy"]}}
    from pkmbench.run.plan import RunSpec

    old["run_id"] = RunSpec("edit-sphere", "edit-sphere", {}, "toy-random", recs[0]["options"], 2, 0,
                            10).run_id
    (out / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in (*recs, old)))
    _fresh_process_state()
    text = _run(capsys, out, "--seeds", "3", "--reuse-stale")
    assert "3 stale runs from other versions are kept (--reuse-stale); 0 to run" in text
    _fresh_process_state()
    from pkmbench.run.reuse import _version_diff

    now = versions.current_versions("edit-sphere", "toy-random")
    assert _version_diff(recs[1]["versions"], now) == f"python 2.7.18 -> {now['python']}"
    text = _run(capsys, out, "--seeds", "3")
    assert "3 stored runs are stale" in text and "numba 0.0.1 -> " in text and "3 to run" in text
    fresh = _latest(out)
    assert len(fresh) == 3 and all(r["versions"] == versions.current_versions("edit-sphere", "toy-random")
                                   for r in fresh)


@pytest.mark.parametrize("record, direct_url, hashed", [
    (None, None, True),  # a dist-info put on the path by hand: no installer, code may change
    ("editplug/__init__.py,,\n", {"url": "file:///src", "dir_info": {"editable": True}}, True),
    ("editplug/__init__.py,,\n", {"url": "file:///src", "dir_info": {}}, True),  # pip install ./src
    ("editplug/__init__.py,,\n", None, False),  # installed from a wheel: the version pins the code
    ("editplug/__init__.py,,\n", {"url": "https://x/editplug-0.1.tar.gz", "archive_info": {}}, False),
])
def test_which_installs_are_keyed_by_their_source(tmp_path, monkeypatch, record, direct_url, hashed):
    """The rule of docs/results-format.md on hand-made dist-infos.

    catches: an editable install recognised only by a missing RECORD (pip's editable installs
    have one; direct_url.json's dir_info says it), a local-directory install trusted like a wheel."""
    _install(tmp_path, record=record, direct_url=direct_url)
    monkeypatch.syspath_prepend(str(tmp_path))
    _fresh_process_state()
    try:
        key = versions._source_key("editplug==0.1", "editplug")
    finally:
        _fresh_process_state()
    assert (key is not None) == hashed


def test_the_source_hash_is_of_the_files_not_of_where_they_are(tmp_path, monkeypatch):
    """catches: a hash of absolute paths (a checkout moved or a worker's other path would make
    every run stale), of file order on disk, or of one file of a package only."""
    a, b = tmp_path / "a", tmp_path / "b"
    for root in (a, b):
        root.mkdir()
        _install(root)
        (root / "editplug" / "sub").mkdir()
        (root / "editplug" / "sub" / "model.py").write_text("K = 1\n")
    (b / "editplug" / "sub" / "__pycache__").mkdir()  # compiled files are not the source
    (b / "editplug" / "sub" / "__pycache__" / "model.cpython.pyc").write_bytes(b"\0junk")

    def hash_in(root):
        monkeypatch.syspath_prepend(str(root))
        _fresh_process_state()
        try:
            return versions.source_hash("editplug")
        finally:
            sys.path.remove(str(root))
            _fresh_process_state()

    ha, hb = hash_in(a), hash_in(b)
    assert ha == hb and len(ha) == 16
    (b / "editplug" / "sub" / "model.py").write_text("K = 2\n")
    assert hash_in(b) != ha
