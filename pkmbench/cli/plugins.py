"""The plugin author's commands: ``pkmbench new-plugin`` and ``pkmbench check``."""

from __future__ import annotations

from typing import Any

import click

from ..errors import ConfigError

__all__ = ["check_cmd", "new_plugin_cmd"]


def _check_budget(ctx: Any, param: Any, text: str | None) -> int | None:
    """``--budget`` of ``check`` in one line (`ConfigError`, exit 2), not click's four-line
    usage error, as the run command's options."""
    if text is None:
        return None
    from ..testing._core import SMALL_BUDGET

    try:
        value = int(str(text).strip())
    except ValueError:
        value = None
    if value is None or value < SMALL_BUDGET + 1:
        raise ConfigError(f"--budget {text!r} is not accepted; expected an integer >= {SMALL_BUDGET + 1} "
                          "(evaluations per solver run on the toy problems), e.g. --budget 150")
    return value


@click.command("check")
@click.argument("name")
@click.option("--budget", default=None, callback=_check_budget, metavar="N",
              help="Evaluations per solver run on the toy problems (default 150).")
def check_cmd(name: str, budget: int | None) -> None:
    """Run the conformance checks on the installed problem or solver NAME.

    Prints one line per check (ok, FAILED with the breach, or skipped when a check it
    depends on failed). Exit status 1 when any check failed.
    """
    from ..testing.checks import DEFAULT_BUDGET, run_checks

    results = run_checks(name, DEFAULT_BUDGET if budget is None else budget)
    width = max(len(r.check) for r in results)
    for r in results:
        state = "ok" if r.ok and not r.skipped else (f"skipped ({r.skipped})" if r.ok
                                                      else f"FAILED: {r.error}")
        click.echo(f"{r.check:<{width}}  {state}")
    failed = sum(not r.ok for r in results)
    click.echo(f"{len(results)} checks on {name}: {failed} failed")
    if failed:
        raise SystemExit(1)


@click.command("new-plugin")
@click.argument("path", type=click.Path(file_okay=True, dir_okay=True))
@click.option("--problem", "problem", required=True, metavar="NAME",
              help="Registered name of the new problem, e.g. my-pkm.")
@click.option("--solver", default=None, metavar="NAME", help="Also write a solver skeleton of this name.")
@click.option("--package", default=None, metavar="NAME",
              help="Import name of the package (default: PATH's last part, '-' as '_').")
def new_plugin_cmd(path: str, problem: str, solver: str | None, package: str | None) -> None:
    """Write an installable plugin package at PATH whose problem already runs.

    PATH must be new or empty. The package registers its problem (and solver) through
    the entry points pkmbench.problems / pkmbench.solvers and has a conformance test.
    """
    from ..testing.scaffold import new_plugin

    layout = new_plugin(path, problem=problem, solver=solver, package=package)
    click.echo(f"wrote the plugin package {layout.distribution} in {layout.root}:")
    for rel in sorted(layout.files()):
        click.echo(f"  {rel}")
    click.echo("next:\n"
               f"  pip install -e \"{layout.root}[test]\"\n"
               f"  pkmbench check {problem}\n"
               f"  python -m pytest {layout.root}")
