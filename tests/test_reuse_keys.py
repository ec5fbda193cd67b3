"""Reuse keyed on what produced the numbers (issue 20, point 5): a changed plugin, another
numba or Python, and 0.2's records are never reused as if nothing had changed."""

from __future__ import annotations

import hashlib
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
    versions.clear_caches()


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


def _digest(root: Path, rels: list[str]) -> str:
    """The documented source hash, written out: SHA-256 over the files sorted by their path
    relative to ``root``, each as that path, a NUL, its bytes, a NUL; first 16 hex digits."""
    h = hashlib.sha256()
    for rel in sorted(rels):
        h.update(rel.encode() + b"\0" + (root / rel).read_bytes() + b"\0")
    return h.hexdigest()[:16]


def test_the_core_is_keyed_by_its_own_files_unless_installed_from_fixed_files(monkeypatch):
    """In an editable install only pkmbench's version (0.3.0.dev0) was keyed, so an edit of the
    core's counting or evaluation code reused stale runs. Fails on the code before the fix
    (review finding C: no ``pkmbench_source`` key).

    catches: the core's files not hashed in an editable, local or RECORD-less install, hashed
    under a wheel install (every upgrade-free run made stale by nothing), a stored run of other
    core code reused, a hash of some of the core's files only."""
    from pkmbench.run.reuse import _decision, _version_diff

    root = Path(pkmbench.__file__).parent
    rels = [p.relative_to(root).as_posix() for p in root.rglob("*.py")
            if "__pycache__" not in p.parts and not any(q.startswith(".") for q in p.relative_to(root).parts)]
    assert "run/counting.py" in rels and "plugin/problem.py" in rels
    for fixed in (False, True):
        versions.clear_caches()
        monkeypatch.setattr(versions, "_installed_from_fixed_files", lambda name: fixed)
        now = versions.current_versions("crc-eai", "scipy-de")
        monkeypatch.undo()
        versions.clear_caches()
        if fixed:
            assert "pkmbench_source" not in now
        else:
            assert now["pkmbench_source"] == _digest(root, rels)
            old = dict(now, pkmbench_source="0" * 16)  # a run made by other core code, same version
            rec = {"problem": "crc-eai", "solver": "scipy-de", "status": "ok", "versions": old}
            monkeypatch.setattr(versions, "_installed_from_fixed_files", lambda name: fixed)
            assert _decision(rec, False, False) == "stale"
            assert _decision(dict(rec, versions=now), False, False) == "reuse"
            monkeypatch.undo()
            versions.clear_caches()
            assert _version_diff(old, now) == f"pkmbench_source {'0' * 16} -> {now['pkmbench_source']}"


MULTI = {  # a plugin package with several plugins, a shared private module and cross-imports
    "__init__.py": "",
    "_shared.py": "K = 1\n",
    "a/__init__.py": "from .problem import A\n",
    "a/problem.py": "from .._shared import K\n\n\nclass A:\n    k = K\n",
    "a/deep/__init__.py": "",
    "a/deep/x.py": "X = 1\n",
    "b/__init__.py": "",
    "b/problem.py": "import numpy as np\nfrom multiplug.c.model import M\n",  # absolute import of c
    "c/__init__.py": "",
    "c/model.py": "M = 1\n",
    "d/__init__.py": "",
    "d/problem.py": "from .. import (\n    _shared,\n    c,\n)\n",  # relative, over several lines
    "a/reference.json": "{}\n",  # package data its code may load (a stored reference set)
}


def test_a_plugin_is_keyed_by_its_own_subpackage_the_shared_modules_and_what_it_imports(tmp_path,
                                                                                        monkeypatch):
    """The hash of a plugin covers the top-level package's own modules, its subpackage and the
    subpackages it imports; an edit elsewhere leaves its stored runs reusable. Fails on the code
    before the fix (review finding C: one hash of the whole top-level package, so editing
    hexapod/ made crc-eai's runs stale).

    catches: a hash of the whole package, one that misses the shared private modules, a
    nested folder of the plugin's subpackage, a subpackage imported absolutely or relatively, or
    the subpackage's data files (a rebuilt reference set under an unchanged version and code)."""
    for rel, text in MULTI.items():
        (tmp_path / "multiplug" / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "multiplug" / rel).write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))

    def keys():
        versions.clear_caches()
        return {p: versions._source_key("multiplug==?", f"multiplug.{p}.problem") for p in "abd"}

    first = keys()
    shared = ["__init__.py", "_shared.py"]
    assert first["a"] == _digest(tmp_path / "multiplug", shared + [r for r in MULTI if r.startswith("a/")])
    assert first["b"] == _digest(tmp_path / "multiplug", shared + [r for r in MULTI if r[0] in "bc"])
    assert first["d"] == _digest(tmp_path / "multiplug", shared + [r for r in MULTI if r[0] in "dc"])

    def edit(rel):
        with open(tmp_path / "multiplug" / rel, "a") as fh:
            fh.write("# edited\n")
        return keys()

    steps = [("b/problem.py", "b"), ("c/model.py", "bd"), ("a/deep/x.py", "a"), ("_shared.py", "abd"),
             ("a/reference.json", "a")]
    before = first
    for rel, changed in steps:
        after = edit(rel)
        assert {p for p in "abd" if after[p] != before[p]} == set(changed), rel
        before = after
    versions.clear_caches()


def test_the_builtin_problems_are_keyed_each_by_its_own_subpackage():
    """catches: crc-eai's key covering hexapod/ (an edit of hexapod made crc-eai's runs stale),
    or missing the shared compiled-kernel loader _kernels.py or its own kernel.py."""
    versions.clear_caches()
    root, files = versions.plugin_files("pkmbench_problems.crc_eai.problem")
    rels = {f.relative_to(root).as_posix() for f in files}
    assert {"_kernels.py", "_sym3.py", "crc_eai/kernel.py", "crc_eai/problem.py"} <= rels
    assert {r.split("/")[0] for r in rels if "/" in r} == {"crc_eai"}
    assert "crc_eai/biobj_reference.npz" in rels  # the bi-objective instances' reference sets
    assert versions.plugin_files("pkmbench_problems.crc_eai.biobj")[1] == files  # one unit
