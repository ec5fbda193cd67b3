"""The built wheel holds every module, under the namespaced names, and no bare top-level packages."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _local_setuptools_builds() -> bool:
    """Whether this environment's setuptools meets pyproject.toml's build requirement (a venv made
    with ``--upgrade-deps`` has the latest; Python 3.11's plain venv has 65.5, which refuses the
    SPDX ``license`` string, and 3.12's none)."""
    import re
    from importlib.metadata import PackageNotFoundError, version

    need = re.search(r'requires = \["setuptools>=(\d+)', (ROOT / "pyproject.toml").read_text())
    try:
        have = int(version("setuptools").split(".")[0])
    except PackageNotFoundError:
        return False
    return need is not None and have >= int(need.group(1))


@pytest.mark.slow
def test_wheel_contains_every_module_under_namespaced_names(tmp_path):
    """The wheel holds every .py file under pkmbench/, problems/, solvers/ at its namespaced name,
    no other top-level package, and the entry points.

    catches: a subpackage missing from the explicit `packages` list, a package-dir mapping that
    installs `problems` / `solvers` bare, entry points dropped from the metadata.

    Built without build isolation when this environment's setuptools meets the build requirement
    (the test command's venv, made with ``--upgrade-deps``; pip would otherwise make a fresh
    environment and install setuptools into it: 3.9 against 1.4 CPU s, 49 against 17 s under
    load); the isolated build, what `pip install -e .` runs, uses the same latest setuptools.
    """
    # build from a clean copy: setuptools would reuse a stale build/ of the work tree
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns("build", "*.egg-info", ".venv*", ".git",
                                                             "__pycache__", "pkmbench-results"))
    isolation = ["--no-build-isolation"] if _local_setuptools_builds() else []
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-q",
                    "-w", str(tmp_path / "dist"), str(src)], check=True, capture_output=True, text=True, timeout=600)
    [wheel] = (tmp_path / "dist").glob("pkmbench-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = set()
    for folder, pkg in (("pkmbench", "pkmbench"), ("problems", "pkmbench_problems"), ("solvers", "pkmbench_solvers")):
        for f in (ROOT / folder).rglob("*.py"):
            expected.add(f"{pkg}/{f.relative_to(ROOT / folder).as_posix()}")
    assert expected - names == set()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"pkmbench", "pkmbench_problems", "pkmbench_solvers"}
    metadata = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert "License-Expression: BSD-3-Clause" in metadata.splitlines()  # the SPDX form (setuptools >= 77)
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)  # the text BSD-3 asks to ship
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry_points).decode()
    assert "crc-eai = pkmbench_problems.crc_eai:CrcEai" in text
    assert "paper-pso = pkmbench_solvers.paper_pso:PaperPSO" in text
