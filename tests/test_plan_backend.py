"""A solver whose backend is not installed is refused when the benchmark is planned."""

from __future__ import annotations

import pytest

from pkmbench.errors import ConfigError
from pkmbench.plugin.registry import solvers
from pkmbench.plugin.suite import Instance
from pkmbench.run import BenchmarkConfig, plan


def test_a_solver_without_its_backend_is_one_line_before_anything_runs(monkeypatch):
    """The new user's finding: nlopt-slsqp without the nlopt extra was accepted, ran, and every run
    became a failed record ("No module named 'nlopt'"), exit 1. It is bad input: exit 2 (a
    ConfigError) naming the solver and the missing import, before anything is written.
    catches: a plan that does not look at `Solver.available()` (the runs then fail one by one)."""
    cls = solvers.get("scipy-de")
    monkeypatch.setattr(cls, "requires", ("scipy", "no_such_backend_xyz"))
    with pytest.raises(ConfigError, match=r"^solver 'scipy-de' needs 'no_such_backend_xyz', not installed "
                                          r"here: install 'no_such_backend_xyz', or choose another solver"):
        plan(BenchmarkConfig([Instance("d", "delta-cyl")], ["scipy-de"], seeds=1, budget=5))
    # a backend that pkmbench's metadata names in an extra: the pip command of that extra (the new
    # user's finding: "needs 'nlopt', 'scipy', which is not installed" named an installed package and no
    # command); catches: the installed requirement named, the extra not found in the metadata
    monkeypatch.setattr(cls, "requires", ("scipy", "nlopt.fake_submodule", "cma.fake_submodule"))
    with pytest.raises(ConfigError, match=r"needs 'nlopt.fake_submodule', 'cma.fake_submodule', not installed "
                                          r"here: pip install \"pkmbench\[nlopt,cma\]\", or choose"):
        plan(BenchmarkConfig([Instance("d", "delta-cyl")], ["scipy-de"], seeds=1, budget=5))
    monkeypatch.undo()
    assert plan(BenchmarkConfig([Instance("d", "delta-cyl")], ["scipy-de"], seeds=1, budget=5)).count == 1


def test_a_backend_reported_missing_by_available_alone_gets_a_plain_hint(monkeypatch):
    """A solver whose ``available()`` says no although every module it requires is found (a custom
    check, a broken install): the message names no empty list. catches: "needs , not installed here:
    install ," (the reviewer's finding)."""
    cls = solvers.get("scipy-de")
    monkeypatch.setattr(cls, "available", classmethod(lambda c: False))
    with pytest.raises(ConfigError, match=r"^solver 'scipy-de' needs its backend, not installed here: install its "
                                          r"backend, or choose another solver"):
        plan(BenchmarkConfig([Instance("d", "delta-cyl")], ["scipy-de"], seeds=1, budget=5))
