"""The core's layers point down, and no package has an import cycle (issue 19)."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pkmbench", "pkmbench_problems", "pkmbench_solvers")


def _cycles(graph: grimp.ImportGraph, modules: set[str]) -> list[list[str]]:
    """Strongly connected components of size > 1 (Tarjan), i.e. import cycles between modules."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]
    sys.setrecursionlimit(10_000)

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.find_modules_directly_imported_by(v) & modules:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for m in sorted(modules):
        if m not in index:
            visit(m)
    return out


def test_no_import_cycle_in_the_three_packages():
    """catches: any module pair (or longer loop) importing each other, e.g. 0.2's analysis <-> frame,
    bench <-> report, crc_eai/problem <-> studies. A package's __init__ re-exporting its own
    submodules is not a cycle between modules, so packages' __init__ files are left out."""
    graph = grimp.build_graph(*PACKAGES, exclude_type_checking_imports=True)
    modules = {m for m in graph.modules if not any(m == p for p in PACKAGES)}
    # an __init__ that re-exports its children makes package <-> child "cycles" by construction
    inits = {m for m in modules if (ROOT / "pkmbench" / Path(*m.split(".")[1:]) / "__init__.py").exists()}
    assert _cycles(graph, modules - inits) == []


@pytest.mark.slow
def test_no_submodule_imports_the_package_facade():
    """catches: `from pkmbench import X` (or `from .. import X` reaching pkmbench) inside pkmbench/,
    which ties every layer to the facade's imports (0.2 had 14 such lazy imports)."""
    bad = []
    for path in (ROOT / "pkmbench").rglob("*.py"):
        if path.name == "__init__.py" and path.parent.name == "pkmbench":
            continue
        parts = path.relative_to(ROOT).with_suffix("").parts
        package = parts[:-1] if path.name != "__init__.py" else parts[:-1]
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package[: len(package) - node.level + 1]
                    target = ".".join(base) + ("." + node.module if node.module else "")
                else:
                    target = node.module or ""
                if target == "pkmbench" and not _in_template(path, node):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert bad == []


def _in_template(path: Path, node: ast.AST) -> bool:
    return False


@pytest.fixture()
def planted(tmp_path):
    """A copy of the project's code whose data layer imports the report layer (an upward import)."""
    dst = tmp_path / "copy"
    for name in ("pkmbench", "problems", "solvers"):
        shutil.copytree(ROOT / name, dst / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", dst / "pyproject.toml")
    return dst


def _lint(where: Path, pythonpath: Path) -> subprocess.CompletedProcess:
    import os

    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    lint = Path(sys.executable).with_name("lint-imports")
    return subprocess.run([str(lint), "--no-cache"], cwd=where, env=env, capture_output=True, text=True)


@pytest.mark.slow
def test_import_linter_passes_and_a_planted_upward_import_fails_it(planted, tmp_path):
    """catches: a contract that checks nothing (wrong root package, layers listed bottom-up, a
    missing layer): the planted import from pkmbench.data up to pkmbench.report must break it."""
    # the copies import as pkmbench / pkmbench_problems / pkmbench_solvers from a path of links
    names = tmp_path / "names"
    names.mkdir()
    for link, folder in (("pkmbench", "pkmbench"), ("pkmbench_problems", "problems"),
                         ("pkmbench_solvers", "solvers")):
        (names / link).symlink_to(planted / folder)
    clean = _lint(planted, names)
    assert clean.returncode == 0, clean.stdout + clean.stderr
    schema = planted / "pkmbench" / "data" / "schema.py"
    schema.write_text(schema.read_text() + "\nfrom ..report import tables as _planted  # noqa\n")
    broken = _lint(planted, names)
    assert broken.returncode != 0
    assert "pkmbench.data is not allowed to import pkmbench.report" in broken.stdout


def test_the_counted_problem_offers_everything_the_solver_surface_promises():
    """The plugin layer describes what a solver receives as a protocol (`CountedView`), so that it
    need not import the runner; the runner's counted problem must implement all of it.

    catches: a property renamed or dropped in `CountedProblem` while the author's surface (and
    docs/plugins.md, generated from it) still promises it.
    """
    import typing

    from pkmbench.plugin import CountedView
    from pkmbench.run.counting import CountedProblem
    from pkmbench.testing.toys import SphereToy

    members = [m for m in typing.get_protocol_members(CountedView)] if hasattr(typing, "get_protocol_members") \
        else [m for m in vars(CountedView) if not m.startswith("_")]
    assert {"evaluate", "nfev", "remaining", "lower", "budget"} <= set(members)
    counted = CountedProblem(SphereToy(), budget=5)
    missing = [m for m in members if not hasattr(counted, m)]
    assert missing == []
    assert isinstance(counted, CountedView)
