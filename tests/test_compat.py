"""The old import paths third-party plugins use keep working for one release, with a warning."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

OLD = {
    "pkmbench.constraints": ("pkmbench.plugin.constraints", "penalty"),
    "pkmbench.compiled": ("pkmbench.plugin.compiled", "load_kernel"),
    "pkmbench.globalrng": ("pkmbench.plugin.globalrng", "isolated_global_rng"),
    "pkmbench.study": ("pkmbench.plugin.study", "Study"),
    "pkmbench.plots": ("pkmbench.report.plots", "save"),
    "pkmbench.store": ("pkmbench.data.store", "ResultsStore"),
}


@pytest.mark.parametrize("old", sorted(OLD))
@pytest.mark.slow
def test_an_old_path_warns_once_and_is_the_new_module(old):
    """catches: a shim that copies names (monkeypatching the old path would not reach the code), one that
    stopped warning, or a removed path that third-party plugins still import. Run in a fresh
    interpreter, since the warning fires at the first import only."""
    new, name = OLD[old]
    code = (f"import warnings; warnings.simplefilter('error', DeprecationWarning)\n"
            f"try:\n    import {old}\nexcept DeprecationWarning as e:\n    print('warned:', e)\n"
            f"warnings.simplefilter('ignore')\nimport {old} as o, {new} as n\n"
            f"print(o is n, getattr(o, {name!r}) is getattr(n, {name!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert f"warned: {old} is deprecated and will be removed in 0.4; import {new} instead" in out
    assert out.strip().endswith("True True")


def test_internal_flat_paths_are_gone():
    """catches: the flat 31-module core coming back through shims of internal modules."""
    for gone in ("pkmbench.bench", "pkmbench.tables", "pkmbench.counting", "pkmbench.suite"):
        with pytest.raises(ModuleNotFoundError):
            importlib.import_module(gone)
