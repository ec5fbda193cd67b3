"""What determines a run's numbers; a stored run is reused only when it is equal.

The rule (docs/results-format.md, "When a stored run is reused"): the versions of
pkmbench, of the problem's and of the solver's distributions, of the numerical stack
(`STACK`: numpy, scipy, numba, llvmlite) and of the solver's own backends, the Python
version, and, for a plugin whose code can change under an unchanged version (an editable
or local-directory install, a distribution not installed by an installer, a module that
is only on ``sys.path``), a hash of its package's ``.py`` files.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
import platform
from pathlib import Path
from typing import Any

from .._version import __version__
from ..plugin.registry import problems, solvers

__all__ = ["current_versions", "source_hash", "STACK"]

#: the libraries whose versions every run's key holds, whether the plugins use them or not:
#: numpy (every problem), scipy (linear algebra and the SciPy solvers), numba and llvmlite
#: (the compiled kernels: another numba may compile another instruction order)
STACK: tuple[str, ...] = ("numpy", "scipy", "numba", "llvmlite")


@functools.lru_cache(maxsize=None)
def _dist_of_module(module: str) -> str:
    """``name==version`` of the distribution that ships ``module`` (``?`` when unknown)."""
    from importlib import metadata  # only when a version is first asked for

    top = module.split(".", 1)[0]
    dists = metadata.packages_distributions().get(top, [])
    for d in dists:
        try:
            return f"{d}=={metadata.version(d)}"
        except metadata.PackageNotFoundError:
            continue
    return f"{top}==?"


@functools.lru_cache(maxsize=None)
def _version_of(module: str) -> str | None:
    from importlib import metadata  # only when a version is first asked for

    try:
        return metadata.version(module)
    except metadata.PackageNotFoundError:
        mod = __import__(module) if module else None
        return getattr(mod, "__version__", None)


@functools.lru_cache(maxsize=None)
def _stack_version(module: str) -> str | None:
    """The installed version of ``module``'s distribution, without importing it (None: not installed)."""
    from importlib import metadata

    try:
        return metadata.version(module)
    except metadata.PackageNotFoundError:
        return None


def _installed_from_fixed_files(dist_name: str) -> bool:
    """Whether the distribution was installed by an installer from a wheel or an archive, so
    that its code changes only with a reinstall, hence (normally) with its version.

    False for an editable or local-directory install (``direct_url.json`` with ``dir_info``),
    for a distribution without a ``RECORD`` (not put there by an installer) and for one
    that cannot be found.
    """
    from importlib import metadata

    try:
        dist = metadata.distribution(dist_name)
    except metadata.PackageNotFoundError:
        return False
    try:
        direct = json.loads(dist.read_text("direct_url.json") or "{}")
    except ValueError:
        direct = {}
    if isinstance(direct, dict) and "dir_info" in direct:
        return False
    return dist.read_text("RECORD") is not None


def _package_files(top: str) -> tuple[Path, list[Path]] | None:
    """The root and the ``.py`` files of the top-level module or package ``top``."""
    try:
        spec = importlib.util.find_spec(top)
    except (ImportError, ValueError):
        return None
    if spec is None:
        return None
    if spec.submodule_search_locations:  # a package: every .py file beneath it
        roots = [Path(p) for p in spec.submodule_search_locations]
        files = []
        for root in roots:
            for dirpath, dirnames, filenames in os.walk(root):
                dirnames[:] = sorted(d for d in dirnames if d != "__pycache__" and not d.startswith("."))
                files += [Path(dirpath) / f for f in filenames if f.endswith(".py")]
        return (roots[0] if len(roots) == 1 else Path("/")), files
    if spec.origin and spec.origin.endswith(".py"):
        return Path(spec.origin).parent, [Path(spec.origin)]
    return None


@functools.lru_cache(maxsize=None)
def source_hash(top: str) -> str | None:
    """A SHA-256 (first 16 hex digits) of the ``.py`` files of the module or package ``top``.

    Deterministic: the files in sorted order of their paths relative to the package root,
    each as its relative path, a NUL, its bytes, a NUL. None when ``top`` has no ``.py``
    source (a compiled extension, not importable).
    """
    found = _package_files(top)
    if found is None:
        return None
    root, files = found
    h = hashlib.sha256()
    for f in sorted(files, key=lambda p: str(p.relative_to(root)) if p.is_relative_to(root) else str(p)):
        rel = str(f.relative_to(root)) if f.is_relative_to(root) else str(f)
        try:
            data = f.read_bytes()
        except OSError:
            data = b"<unreadable>"
        h.update(rel.encode() + b"\0" + data + b"\0")
    return h.hexdigest()[:16]


def _source_key(dist: str, module: str) -> str | None:
    """The plugin's source hash when its version alone does not pin its code, else None."""
    name = dist.split("==", 1)[0]
    if dist.endswith("==?") or not _installed_from_fixed_files(name):
        return source_hash(module.split(".", 1)[0])
    return None


def current_versions(problem: str, solver: str) -> dict[str, Any]:
    """What determines a run's numbers (see the module docstring), as a JSON-able dict.

    A stored run is reused only when this equals the ``versions`` it recorded.
    """
    key = (problem, solver, id(problems.get(problem)), id(solvers.get(solver)))
    if key not in _VERSIONS:
        _VERSIONS[key] = _versions(problem, solver)
    return _VERSIONS[key]


_VERSIONS: dict[tuple[Any, ...], dict[str, Any]] = {}


def _versions(problem: str, solver: str) -> dict[str, Any]:
    pcls, scls = problems.get(problem), solvers.get(solver)
    backends: dict[str, Any] = {mod: _stack_version(mod) for mod in STACK}
    for mod in getattr(scls, "requires", ()):
        try:
            backends[mod] = _version_of(mod)
        except Exception:  # a backend missing here: recorded as unknown
            backends[mod] = None
    pdist = problems.dists.get(problem) or _dist_of_module(pcls.__module__)
    sdist = solvers.dists.get(solver) or _dist_of_module(scls.__module__)
    out: dict[str, Any] = {"pkmbench": __version__, "python": platform.python_version(),
                           "problem": pdist, "solver": sdist, "backends": backends}
    psrc, ssrc = _source_key(pdist, pcls.__module__), _source_key(sdist, scls.__module__)
    if psrc is not None:
        out["problem_source"] = psrc
    if ssrc is not None:
        out["solver_source"] = ssrc
    return out
