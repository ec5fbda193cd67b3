"""The built wheel holds every module, under the namespaced names, and no bare top-level packages."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_contains_every_module_under_namespaced_names(tmp_path):
    # build from a clean copy: setuptools would reuse a stale build/ of the work tree
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns("build", "*.egg-info", ".venv*", ".git",
                                                             "__pycache__", "pkmbench-results"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"),
                    str(src)], check=True, capture_output=True, text=True, timeout=600)
    [wheel] = (tmp_path / "dist").glob("pkmbench-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = set()
    for folder, pkg in (("pkmbench", "pkmbench"), ("problems", "pkmbench_problems"), ("solvers", "pkmbench_solvers")):
        for f in (ROOT / folder).rglob("*.py"):
            expected.add(f"{pkg}/{f.relative_to(ROOT / folder).as_posix()}")
    assert expected - names == set()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"pkmbench", "pkmbench_problems", "pkmbench_solvers"}
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry_points).decode()
    assert "crc-eai = pkmbench_problems.crc_eai:CrcEai" in text
    assert "paper-pso = pkmbench_solvers.paper_pso:PaperPSO" in text
