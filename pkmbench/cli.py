"""The ``pkmbench`` command line."""

from __future__ import annotations

import hashlib
import json
import sys
import time
from pathlib import Path
from typing import Any

import click

from .errors import ConfigError, PkmbenchError
from .params import parse_assignment

__all__ = ["main", "cli"]


def _params(items: tuple[str, ...], what: str = "--param") -> dict[str, str]:
    out = {}
    for item in items:
        k, v = parse_assignment(item, what)
        out[k] = v
    return out


def _options(items: tuple[str, ...]) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    for item in items:
        key, value = parse_assignment(item, "--option")
        solver, dot, opt = key.rpartition(".")
        if not dot or not solver or not opt:
            raise ConfigError(f"malformed --option {item!r}; expected SOLVER.KEY=VALUE")
        out.setdefault(solver, {})[opt] = value
    return out


def _solver_list(text: str) -> list[str]:
    from . import solvers

    if text.strip() == "all":
        return [n for n, cls in solvers.load_all().items() if cls.available()]
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ConfigError(f"--solvers {text!r} is not accepted; expected all or A,B,...")
    for n in names:
        solvers.get(n)  # raises with close matches
    if len(set(names)) != len(names):
        raise ConfigError(f"--solvers {text!r} names a solver twice")
    return names


def _sweep(text: str | None) -> tuple[str, list[str]] | None:
    if text is None:
        return None
    key, values = parse_assignment(text, "--sweep")
    vals = [v.strip() for v in values.split(",") if v.strip()]
    if not vals:
        raise ConfigError(f"malformed --sweep {text!r}; expected KEY=V1,V2,...")
    return key, vals


class _Progress:
    """Runs done of total, current solver, elapsed; silent unless stderr is a terminal."""

    def __init__(self, total: int, reused: int) -> None:
        self.total, self.done = total, reused
        self.t0 = time.perf_counter()
        self.live = sys.stderr.isatty()

    def __call__(self, spec: Any, rec: dict[str, Any]) -> None:
        self.done += 1
        if self.live:
            el = time.perf_counter() - self.t0
            sys.stderr.write(f"\r  {self.done}/{self.total} runs  {spec.solver:<18} {el:7.1f} s elapsed ")
            sys.stderr.flush()

    def close(self) -> None:
        if self.live:
            sys.stderr.write("\n")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="pkmbench")
def cli() -> None:
    """Benchmark optimizers on parallel-kinematic-machine design problems."""


@cli.command("list")
@click.argument("kind", required=False, type=click.Choice(["problems", "solvers"]))
def list_cmd(kind: str | None) -> None:
    """List the registered problems and solvers with their parameters and options."""
    from . import problems, solvers

    for reg, attr in ((problems, "parameters"), (solvers, "options")):
        if kind and reg.kind + "s" != kind:
            continue
        click.echo(f"{reg.kind}s:")
        for name, cls in reg.load_all().items():
            avail = "" if getattr(cls, "available", lambda: True)() else "  [backend not installed]"
            click.echo(f"  {name}: {cls.description}{avail}")
            budget = getattr(cls, "default_budget", "n/a")
            if reg.kind == "solver":
                click.echo(f"      default budget: {budget if budget is not None else 'own termination'}")
            for key, p in getattr(cls, attr).items():
                click.echo(f"      {key} = {p.default!r}  ({p.domain()}) {p.doc}")
        for name, err in sorted(reg.failures.items()):
            click.echo(f"  {name}: FAILED TO LOAD: {err}")


def _default_out(problem: str, payload: dict[str, Any]) -> Path:
    h = hashlib.sha1(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:8]
    return Path("pkmbench-results") / f"{problem}-{h}"


def _run(problem: str, solvers_text: str, seeds: int, seed: int, budget: int | None,
         param: tuple[str, ...], option: tuple[str, ...], out: str | None, jobs: str,
         executor: str, scheduler: str | None, sweep: str | None, target: float | None,
         plots: bool, html: bool) -> None:
    from .executors import make_executor
    from .report import write_report
    from .runner import BenchmarkConfig, plan, run_benchmark
    from .store import ResultsStore

    config = BenchmarkConfig(problem=problem, solvers=_solver_list(solvers_text),
                             params=_params(param), options=_options(option), seeds=seeds,
                             master_seed=seed, budget=budget, sweep=_sweep(sweep))
    specs = plan(config)  # validates everything before the results directory is touched
    ex = make_executor(executor, jobs, scheduler)
    outdir = Path(out) if out else _default_out(
        problem, {"specs": sorted(s.run_id for s in specs)})
    store = ResultsStore(outdir)
    store.prepare({"command": " ".join(["pkmbench", *sys.argv[1:]]), "master_seed": seed,
                   "executor": ex.name, "jobs": str(jobs)})
    have = {r["run_id"] for r in store.records() if r["status"] == "ok"}
    todo = [s for s in specs if s.run_id not in have]
    reused = len(specs) - len(todo)
    if reused:
        click.echo(f"resuming in {outdir}: {reused} of {len(specs)} runs already stored are reused, "
                   f"{len(todo)} to run")
    progress = _Progress(len(specs), reused)
    try:
        run_benchmark(todo, store, ex, on_record=progress)
    except KeyboardInterrupt:
        progress.close()
        n = len({r["run_id"] for r in store.records()} & {s.run_id for s in specs})
        click.echo(f"interrupted: {n} of {len(specs)} runs are stored in {outdir}; "
                   "run the same command again to resume", err=True)
        sys.exit(130)
    progress.close()
    ids = {s.run_id for s in specs}
    failed = [r for r in store.records() if r["run_id"] in ids and r["status"] != "ok"]
    click.echo(write_report(outdir, target=target, html=html, plots=plots))
    click.echo(f"\n{len(specs)} runs ({len(failed)} failed); results in {outdir}")
    for r in failed[:5]:
        click.echo(f"  failed: {r['solver']} seed {r['seed']}: {r['message']}")


def _run_options(f: Any) -> Any:
    opts = [
        click.option("--problem", required=True, help="Registered problem name."),
        click.option("--solvers", "solvers_text", default="all", show_default=True,
                     help="all, or a comma-separated list of solver names."),
        click.option("--seeds", default=10, show_default=True, type=int, help="Runs per solver."),
        click.option("--seed", default=0, show_default=True, type=int, help="Master seed."),
        click.option("--budget", default=None, type=int,
                     help="Evaluation budget per run (default: each solver's own)."),
        click.option("--param", multiple=True, metavar="KEY=VALUE", help="Problem parameter."),
        click.option("--option", multiple=True, metavar="SOLVER.KEY=VALUE", help="Solver option."),
        click.option("--out", default=None, help="Results directory (default under ./pkmbench-results/)."),
        click.option("--jobs", default="1", show_default=True, help="Worker processes, or auto."),
        click.option("--executor", default="local", show_default=True,
                     type=click.Choice(["local", "dask"])),
        click.option("--scheduler", default=None, help="Dask scheduler address (with --executor dask)."),
        click.option("--target", default=None, type=float, help="Target f for ERT and fixed-target plots."),
        click.option("--plots/--no-plots", default=True, show_default=True),
        click.option("--html", is_flag=True, help="Also write a one-page report.html."),
    ]
    for o in reversed(opts):
        f = o(f)
    return f


@cli.command()
@_run_options
@click.option("--sweep", default=None, metavar="KEY=V1,V2,...",
              help="Run once for each value of one problem parameter.")
def run(**kw: Any) -> None:
    """Run problem x solvers x seeds, store every run, and report."""
    _run(**kw)


@cli.command()
@_run_options
@click.option("--sweep", required=True, metavar="KEY=V1,V2,...",
              help="The problem parameter and its values.")
def sweep(**kw: Any) -> None:
    """Optimize for each value of one problem parameter and tabulate the best designs (Table VI)."""
    _run(**kw)


@cli.command("eval")
@click.option("--problem", required=True)
@click.option("--param", multiple=True, metavar="KEY=VALUE")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.argument("x", nargs=-1, required=True)
def eval_cmd(problem: str, param: tuple[str, ...], as_json: bool, x: tuple[str, ...]) -> None:
    """Evaluate one design: objective, feasibility, violation and diagnostics."""
    from . import get_problem
    from .runner import json_safe

    p = get_problem(problem, **_params(param))
    values = []
    for v in x:
        try:
            values.append(float(v))
        except ValueError:
            raise ConfigError(f"design value {v!r} is not a number") from None
    d = p.diagnostics(values)  # checks the design's length
    if as_json:
        click.echo(json.dumps(json_safe({"problem": problem, "params": p.params, **d})))
        return
    for v, val in zip(p.variables, d["x"]):
        click.echo(f"{v.name:>12} = {val:.6g} {v.unit}")
    for key, val in d.items():
        if key != "x":
            click.echo(f"{key:>12} = {val}")


@cli.command()
@click.argument("directory", type=click.Path(file_okay=False))
@click.option("--target", default=None, type=float)
@click.option("--html", is_flag=True)
@click.option("--plots/--no-plots", default=True)
def report(directory: str, target: float | None, html: bool, plots: bool) -> None:
    """Re-render every table and plot of a results directory (runs nothing)."""
    from .report import write_report

    if not Path(directory).is_dir():
        raise ConfigError(f"results directory {directory!r} does not exist")
    click.echo(write_report(directory, target=target, html=html, plots=plots))


@cli.command()
@click.argument("directory", type=click.Path(file_okay=False))
@click.option("--format", "fmt", required=True, type=click.Choice(["iohprofiler", "csv"]))
@click.option("--out", default=None, help="Destination (default inside DIRECTORY).")
def export(directory: str, fmt: str, out: str | None) -> None:
    """Export the runs' traces for other tools (IOHanalyzer, spreadsheets)."""
    from .export import export_csv, export_iohprofiler
    from .store import ResultsStore

    records = ResultsStore(directory).records()
    if not records:
        raise ConfigError(f"{directory!r} holds no run records")
    if fmt == "iohprofiler":
        dest = export_iohprofiler(records, Path(out or Path(directory) / "iohprofiler"))
    else:
        dest = export_csv(records, Path(out or Path(directory) / "traces.csv"))
    click.echo(f"wrote {dest}")


@cli.command()
@click.argument("problem")
@click.argument("name", required=False)
@click.option("--param", multiple=True, metavar="KEY=VALUE", help="Problem parameter.")
@click.option("--arg", multiple=True, metavar="KEY=VALUE", help="Study argument.")
@click.option("--out", default="pkmbench-results/studies", show_default=True)
def study(problem: str, name: str | None, param: tuple[str, ...], arg: tuple[str, ...], out: str) -> None:
    """Run one of a problem's own studies (maps, workspace, Monte Carlo, ...); no NAME lists them."""
    from . import params as _p
    from . import problems

    cls = problems.get(problem)
    studies = getattr(cls, "studies", {})
    if name is None:
        for sname, st in studies.items():
            click.echo(f"{sname}: {st.description}")
            for key, p in st.args.items():
                click.echo(f"    {key} = {p.default!r}  ({p.domain()}) {p.doc}")
        return
    if name not in studies:
        from .errors import UnknownNameError

        raise UnknownNameError(f"study of {problem}", name, studies)
    st = studies[name]
    args = _p.resolve(st.args, _params(arg, "--arg"), f"study {name!r}")
    prob = cls(**_params(param))
    outdir = Path(out)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"--out {out!r} is not writable: {e.strerror or e}") from None
    click.echo(st.run(prob, outdir, **args))


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``pkmbench`` script; user errors exit 2 with one line on stderr."""
    try:
        cli.main(args=argv, prog_name="pkmbench", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("aborted", err=True)
        sys.exit(130)
    except click.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except PkmbenchError as e:
        click.echo(f"pkmbench: error: {e}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        sys.exit(130)
