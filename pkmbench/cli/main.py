"""The ``pkmbench`` command line."""

from __future__ import annotations

import errno
import json
import math
import re
import sys
from dataclasses import dataclass
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click

from ..errors import ConfigError, PkmbenchError, StoreError, UnknownNameError
from ..plugin.params import parse_assignment
from ..plugin.registry import get_problem, problems, solvers
from ..plugin.suite import get_suite, suites

__all__ = ["main", "cli"]


def _params(items: tuple[str, ...], what: str = "--param") -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items:
        k, v = parse_assignment(item, what)
        if k in out:
            raise ConfigError(f"{what} {k} is given twice")
        out[k] = v
    return out


def _solver_list(text: str, instances: list[Any] = ()) -> list[str]:
    if text.strip() == "all":  # every installed solver made for the planned instances' objectives
        n_objs = {int(i.build().n_obj) for i in instances} or {1}
        loaded = solvers.load_all()
        for name, err in sorted(solvers.failures.items()):  # one line each; the others run
            click.echo(f"note: solver {name!r} failed to load and is left out of --solvers all: {err}",
                       err=True)
        if n_objs == {1}:  # single-objective instances: the single-objective solvers
            return [n for n, cls in loaded.items() if cls.available() and not cls.multiobjective]
        return [n for n, cls in loaded.items() if cls.available() and cls.multiobjective
                and (1 not in n_objs or cls.singleobjective)]
    names = [s.strip() for s in text.split(",") if s.strip()]
    if not names:
        raise ConfigError(f"--solvers {text!r} is not accepted; expected all or A,B,...")
    for n in names:
        solvers.get(n)  # raises with close matches
    if len(set(names)) != len(names):
        raise ConfigError(f"--solvers {text!r} names a solver twice")
    return names


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="pkmbench")
def cli() -> None:
    """Benchmark optimizers on parallel-kinematic-machine design problems."""


@cli.command("list")
@click.argument("kind", required=False, type=click.Choice(["problems", "solvers", "suites"]))
def list_cmd(kind: str | None) -> None:
    """List the registered problems, solvers and suites with their parameters and options."""
    for reg in (problems, solvers, suites):
        if kind and reg.kind + "s" != kind:
            continue
        click.echo(f"{reg.kind}s:")
        for name, cls in reg.load_all().items():
            avail = ""
            if not getattr(cls, "available", lambda: True)():
                from ..run.plan import install_hint

                avail = f"  [backend not installed: {install_hint(cls)}]"
            click.echo(f"  {name}: {cls.description}{avail}")
            if reg.kind == "suite":
                try:
                    for line in cls().listing():  # each instance's family, dimension and budget
                        click.echo(f"      {line}")
                except Exception as e:  # a broken suite is listed, not fatal
                    click.echo(f"      instances failed: {type(e).__name__}: {e}")
                continue
            budget = getattr(cls, "default_budget", None)
            if reg.kind == "solver":
                click.echo(f"      own budget (--budget own): "
                           f"{budget if budget is not None else 'own termination'}")
            else:
                click.echo("      default budget: " + (str(budget) if budget is not None else
                                                     "none for the class (an instance may set its own; "
                                                     "the suites list theirs)"))
            attr = "options" if reg.kind == "solver" else "parameters"
            for key, p in getattr(cls, attr).items():
                click.echo(f"      {key} = {p.default!r}  ({p.domain()}) {p.doc}")
        for name, err in sorted(reg.failures.items()):
            click.echo(f"  {name}: FAILED TO LOAD: {err}")


def _values(text: str, what: str) -> tuple[str, list[str]]:
    key, values = parse_assignment(text, what)
    vals = [v.strip() for v in values.split(",")]
    if not vals or any(not v for v in vals):
        raise ConfigError(f"malformed {what} {text!r}; expected KEY=V1,V2,...")
    return key, vals


def _grid(grid: tuple[str, ...], sweep: str | None) -> list[tuple[str, list[str]]]:
    items = [_values(g, "--grid") for g in grid]
    if sweep is not None:
        items.append(_values(sweep, "--sweep"))
    return items


def _option_grid(items: tuple[str, ...]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, value = parse_assignment(item, "--option")
        solver, dot, opt = key.rpartition(".")
        if not dot or not solver or not opt:
            raise ConfigError(f"malformed --option {item!r}; expected SOLVER.KEY=VALUE[,VALUE2,...]")
        vals = [v.strip() for v in value.split(",")]
        if opt in out.get(solver, {}):
            raise ConfigError(f"--option {solver}.{opt} is given twice")
        out.setdefault(solver, {})[opt] = vals if len(vals) > 1 else vals[0]
    return out


def _integer(what: str, expected: str, low: int | None = None) -> Any:
    """A click callback parsing an integer option in one line (`ConfigError`, exit 2), not
    click's four-line usage error."""
    def parse(ctx: Any, param: Any, text: str | None) -> int | None:
        if text is None or isinstance(text, int):
            return text
        try:
            value = int(str(text).strip())
        except ValueError:
            value = None
        if value is None or (low is not None and value < low):
            raise ConfigError(f"{what} {text!r} is not accepted; expected {expected}")
        return value
    return parse


def _finite_target(ctx: Any, param: Any, text: str | None) -> float | None:
    """``--target``: a finite number; ``nan``, ``inf`` and non-numbers are refused in one line."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ConfigError(f"--target {text!r} is not accepted; expected a finite number (the "
                          "absolute f that ERT counts a run as reaching), e.g. --target 0.01")
    return value


def _seconds(ctx: Any, param: Any, text: str | None) -> float | None:
    """``--timeout`` as a number in one line (`ConfigError`, exit 2), not click's usage error;
    its range (> 0) is checked with the other limits in `_run`."""
    if text is None or isinstance(text, float):
        return text
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f"--timeout {text!r} is not accepted; expected a number of seconds > 0") from None


#: exit status of a bug in pkmbench's own report or export code (sysexits' EX_SOFTWARE):
#: not 1 ("some runs failed"), not 3 ("could not write": the disk, the store)
INTERNAL_ERROR_STATUS = 70


class _InternalError(PkmbenchError):
    """An exception of pkmbench's report or export code that is not a write error: a bug."""

    exit_status = INTERNAL_ERROR_STATUS


@contextmanager
def _writing(what: str, where: Any) -> Iterator[None]:
    """Turn a failed write of the report or an export into one line and exit status 3.

    A `PkmbenchError` passes through with its own status (bad input 2, the store's
    `StoreError` 3); an `OSError` (full disk, read-only, a name too long) becomes a
    `StoreError`: the report could not be written, the stored runs are untouched. Any other
    exception is a bug of the report's code, not a write error: its traceback is printed and
    it exits with `INTERNAL_ERROR_STATUS` (70), the last line saying that the stored runs are
    kept (exit 1 stays "runs failed").
    """
    try:
        yield
    except PkmbenchError:
        raise
    except OSError as e:
        reason = "the disk is full" if e.errno == errno.ENOSPC else (e.strerror or str(e))
        name = f" ({e.filename})" if getattr(e, "filename", None) else ""
        raise StoreError(f"could not write {what} in {where}{name}: {reason}; the stored runs are "
                         "kept (pkmbench report DIR writes it again)") from None
    except Exception as e:
        import traceback

        traceback.print_exc()
        text = " ".join(f"{type(e).__name__}: {e}".split())[:300]
        raise _InternalError(f"internal error (a bug in pkmbench) while writing {what} in {where}: "
                             f"{text}; the stored runs are kept (pkmbench report DIR writes it again "
                             "once fixed); please report it") from None


def _budget(text: str | None) -> int | str | None:
    if text is None:
        return None
    t = text.strip().lower()
    if t == "own":
        return "own"
    from ..run.plan import MAX_BUDGET

    try:
        value = float(t)
        if not value.is_integer():
            raise ValueError
        return int(value)
    except (ValueError, OverflowError):
        raise ConfigError(f"--budget {text!r} is not accepted; expected own or an integer in "
                          f"[1, {MAX_BUDGET:,}]") from None


def _instances(problem: str | None, suite: str | None, param: tuple[str, ...],
               grid: list[tuple[str, list[str]]], timeout: float | None = None,
               memory_mb: int | None = None) -> list[Any]:
    from ..run.plan import problem_instances

    if (problem is None) == (suite is None):
        raise ConfigError("give exactly one of --problem NAME[,NAME...] and --suite NAME")
    if suite is not None:
        if param or grid:
            raise ConfigError("--param, --grid and --sweep apply to --problem, not to --suite")
        return get_suite(suite).instances()
    names = [n.strip() for n in problem.split(",") if n.strip()]
    if not names or len(set(names)) != len(names):
        raise ConfigError(f"--problem {problem!r} is not accepted; expected NAME or NAME,NAME,... "
                          "(each once)")
    return problem_instances(names, _params(param), grid, timeout=timeout, memory_mb=memory_mb)


def _run(problem: str | None, suite: str | None, solvers_text: str, seeds: int, seed: int,
         budget: str | None, param: tuple[str, ...], grid: tuple[str, ...], sweep: str | None,
         option: tuple[str, ...], out: str | None, jobs: str, executor: str, scheduler: str | None,
         timeout: float | None, max_memory: int | None, wait: bool, rerun: bool, reuse_stale: bool,
         **report: Any) -> None:
    """``pkmbench run`` and ``sweep``; ``report``: `write_report`'s options (``target``, ``plots``,
    ``html``, ``latex_doc``, ``png_only``)."""
    from ..run.benchmark import default_out, execute_plan
    from ..run.executors import make_executor
    from ..report.build import write_report
    from ..report.render import Renderer
    from ..run.plan import BenchmarkConfig, plan

    if rerun and reuse_stale:
        raise ConfigError("--rerun and --reuse-stale contradict each other; give one")
    _check_figure_options(report["plots"], report["png_only"])
    if timeout is not None and not (timeout > 0):
        raise ConfigError(f"--timeout {timeout!r} is not accepted; expected a number of seconds > 0")
    if max_memory is not None and max_memory < 16:
        raise ConfigError(f"--max-memory {max_memory!r} is not accepted; expected megabytes >= 16")
    instances = _instances(problem, suite, param, _grid(grid, sweep), timeout=timeout, memory_mb=max_memory)
    config = BenchmarkConfig(instances=instances, solvers=_solver_list(solvers_text, instances),
                             options=_option_grid(option), seeds=seeds, master_seed=seed,
                             budget=_budget(budget), name=f"suite {suite}" if suite else problem,
                             precision=get_suite(suite).precision if suite else None)
    # validates everything before the results directory is touched; plugin code runs isolated
    p = plan(config, timeout=timeout, memory_mb=max_memory)
    ex = make_executor(executor, jobs, scheduler, timeout=timeout, memory_mb=max_memory)
    names = sorted({i.problem for i in instances}, key=[i.problem for i in instances].index)
    outdir = Path(out) if out else default_out(suite, names)
    # the figures' helper process, made now so that its imports overlap the runs (report/render.py);
    # scipy.stats, which the report needs here anyway, first: the helper inherits it
    # (only the single-objective report draws through it: a plan of MO instances only needs none)
    report_jobs = _report_jobs(jobs) if report["plots"] and any(i.problem.n_obj == 1 for i in p.instances) else 1
    if report_jobs > 1:
        import scipy.stats  # noqa: F401
    with Renderer(report_jobs) as renderer:
        res = execute_plan(p, outdir, ex, command=" ".join(["pkmbench", *sys.argv[1:]]), wait=wait,
                           rerun=rerun, reuse_stale=reuse_stale, echo=click.echo, progress=_progress())
        if res["interrupted"]:
            click.echo(f"interrupted: {res['stored']} of {res['planned']} runs are stored in {outdir}; "
                       "run the same command again to resume", err=True)
            sys.exit(130)
        with _writing("the report", outdir):
            text = write_report(path=outdir, run_ids=res["ids"], renderer=renderer, **report)
    click.echo(text)
    failed = res["failed"]
    click.echo(f"\n{res['planned']} runs ({len(failed)} failed); results in {outdir}; "
               f"report: {_report_file(outdir, report['html'])}")
    for r in failed[:5]:
        click.echo(f"  failed: {r['instance']} {r['solver']} run {r['run_index']}: "
                   f"[{r.get('stop_reason')}] {r['message']}")
    if failed:
        click.echo(f"exit status 1: {len(failed)} of {res['planned']} runs failed", err=True)
        sys.exit(1)


def _report_jobs(jobs: str) -> int:
    """Processes that draw the report's figures: the cores ``--jobs`` gave the runs (``auto``: every
    usable core; ``0`` or ``1``: this process alone), never more than are usable."""
    from ..run.executors import usable_cores

    n = usable_cores() if jobs == "auto" else int(jobs)
    return max(1, min(n, usable_cores()))


def _report_file(outdir: Path, html: bool) -> Path:
    """The file a reader opens first: report.html when asked for, else report.md."""
    return Path(outdir) / ("report.html" if html else "report.md")


def _check_figure_options(plots: bool, png_only: bool) -> None:
    if png_only and not plots:
        raise ConfigError("--png-only and --no-plots contradict each other (--no-plots draws no figure); give one")


def _report_jobs_option(ctx: Any, param: Any, text: str) -> int:
    """``pkmbench report --jobs``: auto or an integer >= 1, as `_report_jobs` counts it."""
    value = text.strip()
    if value != "auto" and not (re.fullmatch(r"[0-9]+", value) and int(value) >= 1):
        raise ConfigError(f"--jobs {text!r} is not accepted; expected auto or an integer >= 1")
    return _report_jobs(value)


def _progress() -> Any:
    from .progress import Progress

    return Progress()


_PNG_ONLY = click.option("--png-only", is_flag=True,
                         help="Write the figures as PNG only, in less time: no PDF or SVG, and the "
                              "older PDF and SVG files of these figures are removed (report.html and "
                              "report-doc.tex then show the PNGs).")


def _run_options(f: Any) -> Any:
    opts = [
        click.option("--problem", default=None, help="Problem name(s): NAME or NAME,NAME,..."),
        click.option("--suite", default=None, help="A registered suite (pkmbench list suites)."),
        click.option("--solvers", "solvers_text", default="all", show_default=True,
                     help="all, or a comma-separated list of solver names."),
        click.option("--seeds", default="10", show_default=True,
                     callback=_integer("--seeds", "a positive integer (runs per solver and "
                                       "instance), e.g. --seeds 10", 1),
                     help="Runs per solver and instance (run indices 0..N-1)."),
        click.option("--seed", default="0", show_default=True,
                     callback=_integer("--seed", "a non-negative integer (the master seed)", 0),
                     help="Master seed: run k draws from SeedSequence(MASTER, spawn_key=(k,))."),
        click.option("--budget", default=None, metavar="N|own",
                     help="Evaluations per run for every solver (default: each instance's default "
                          "budget); own: each solver's own termination or default budget."),
        click.option("--param", multiple=True, metavar="KEY=VALUE", help="Problem parameter."),
        click.option("--grid", multiple=True, metavar="KEY=V1,V2,...",
                     help="Problem parameter values; repeated: their cross product."),
        click.option("--option", multiple=True, metavar="SOLVER.KEY=V1[,V2,...]",
                     help="Solver option; several values: one variant each."),
        click.option("--out", default=None,
                     help="Results directory (default: ./pkmbench-results/<suite or problems>)."),
        click.option("--jobs", default="1", show_default=True,
                     help="Runs at once, each in its own process; auto = usable cores; 0 = in this "
                          "process (debugging only: not isolated)."),
        click.option("--executor", default="local", show_default=True,
                     type=click.Choice(["local", "dask"])),
        click.option("--scheduler", default=None, help="Dask scheduler address (with --executor dask)."),
        click.option("--timeout", default=None, callback=_seconds, metavar="SECONDS",
                     help="Wall-clock seconds per run; a run over it is killed (stop reason timeout)."),
        click.option("--max-memory", default=None, metavar="MB",
                     callback=_integer("--max-memory", "an integer number of megabytes >= 16"),
                     help="Address-space limit per run process."),
        click.option("--wait", is_flag=True, help="Wait for another run using --out to finish."),
        click.option("--rerun", is_flag=True, help="Run everything again, ignoring stored runs."),
        click.option("--reuse-stale", is_flag=True,
                     help="Reuse stored runs made by other pkmbench/plugin/backend versions."),
        click.option("--target", default=None, callback=_finite_target,
                     help="Absolute target f for ERT (default: 1e-3 relative to each instance's f*)."),
        click.option("--plots/--no-plots", default=True, show_default=True, help="Draw the figures."),
        click.option("--html", is_flag=True,
                     help="Also write a one-page report.html (without it, an older one is removed)."),
        click.option("--latex-doc", is_flag=True, help="Also write report-doc.tex, one compilable document."),
        _PNG_ONLY,
    ]
    for o in reversed(opts):
        f = o(f)
    return f


@cli.command()
@_run_options
@click.option("--sweep", default=None, metavar="KEY=V1,V2,...",
              help="One problem parameter's values (the one-key case of --grid).")
def run(**kw: Any) -> None:
    """Run instances x solvers x runs, store every run, and report.

    Exit status: 0 when every planned run is ok, 1 when some failed (the report is
    written all the same), 2 for bad input (before anything is written), 3 when the runs
    or the report could not be written (an OSError or the store's error: one line saying what
    is stored), 70 for a bug in pkmbench's report code (any other exception while writing the
    report: its traceback, then one line saying that the stored runs are kept), 4 when a Dask cluster
    has had no worker for ``no_worker_wait`` seconds (stored runs are kept; the same command
    resumes), 130 when interrupted by SIGINT (Ctrl-C) or SIGTERM, in any phase (start-up, runs,
    report): the last line says how many runs are stored, the runs' processes are gone, and the
    same command again resumes.
    """
    _run(**kw)


@cli.command()
@_run_options
@click.option("--sweep", required=True, metavar="KEY=V1,V2,...",
              help="The problem parameter and its values.")
def sweep(**kw: Any) -> None:
    """Optimize for each value of one problem parameter and tabulate the best designs (grid table)."""
    _run(**kw)


@cli.command("eval", context_settings={"ignore_unknown_options": True})
@click.option("--problem", required=True)
@click.option("--param", multiple=True, metavar="KEY=VALUE")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.argument("x", nargs=-1, required=True)
def eval_cmd(problem: str, param: tuple[str, ...], as_json: bool, x: tuple[str, ...]) -> None:
    """Evaluate one design: objective, feasibility, violation and diagnostics."""
    from ..data.schema import json_safe

    from ..run.plan import builtin, plugin_call

    values = []
    for v in x:
        try:
            values.append(float(v))
        except ValueError:
            raise ConfigError(f"design value {v!r} is not a number") from None
    kw = _params(param)
    # plugin code: a third-party problem is built and evaluated in an isolated child
    p, d = plugin_call(_evaluate_one, problem, kw, values, trusted=builtin(problems.get(problem)),
                       what=f"problem {problem!r}", hook="evaluate")
    if as_json:
        click.echo(json.dumps(json_safe({"problem": problem, "params": p.params, **d})))
        return
    for (vname, unit), val in zip(p.variables, d["x"]):
        click.echo(f"{vname:>12} = {val:.10g} {unit}")
    for key, val in d.items():
        if key == "box":
            click.echo(f"{'outside box':>12} : " + "; ".join(val))
        elif key != "x":
            click.echo(f"{key:>12} = {val}")


@cli.command()
@click.argument("directory", type=click.Path(file_okay=False))
@click.option("--target", default=None, callback=_finite_target,
              help="Absolute target f for ERT (default: 1e-3 relative to each instance's f*).")
@click.option("--all", "everything", is_flag=True,
              help="Report every stored run (default: the runs the last run command planned).")
@click.option("--html", is_flag=True, help="Also write a one-page report.html (without it, an older one is removed).")
@click.option("--latex-doc", is_flag=True, help="Also write report-doc.tex, one compilable document.")
@click.option("--plots/--no-plots", default=True, show_default=True, help="Draw the figures.")
@_PNG_ONLY
@click.option("--jobs", default="auto", show_default=True, callback=_report_jobs_option, metavar="N|auto",
              help="Processes that draw the figures (auto: the usable cores); the files are the same "
                   "with any number.")
def report(directory: str, target: float | None, everything: bool, html: bool, latex_doc: bool,
           plots: bool, png_only: bool, jobs: int) -> None:
    """Re-render every table and plot of a results directory (runs nothing).

    Exit status 3 when a file could not be written (one line), 70 for a bug in the report
    code (its traceback, then one line); the stored runs are never touched.
    """
    from ..report.build import write_report

    _check_figure_options(plots, png_only)
    if not Path(directory).is_dir():
        raise ConfigError(f"results directory {directory!r} does not exist")
    with _writing("the report", directory):
        text = write_report(directory, target=target, html=html, plots=plots, latex_doc=latex_doc,
                            run_ids="all" if everything else None, png_only=png_only, jobs=jobs)
    click.echo(text)
    click.echo(f"\nreport: {_report_file(Path(directory), html)}")


@cli.command()
@click.argument("directory", type=click.Path(file_okay=False))
@click.option("--format", "fmt", required=True, type=click.Choice(["iohprofiler", "csv"]))
@click.option("--out", default=None, help="Destination (default inside DIRECTORY).")
def export(directory: str, fmt: str, out: str | None) -> None:
    """Export the runs' traces for other tools (IOHanalyzer, spreadsheets)."""
    from ..data.export import export_csv, export_iohprofiler
    from ..data.store import ResultsStore

    records = ResultsStore(directory).records()
    if not records:
        raise ConfigError(f"{directory!r} holds no run records")
    with _writing("the export", out or directory):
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
@click.option("--out", default=None,
              help="Destination folder (default: pkmbench-results/studies/PROBLEM, one folder per problem, "
                   "so that two problems' studies of one name do not overwrite each other).")
def study(problem: str, name: str | None, param: tuple[str, ...], arg: tuple[str, ...], out: str | None) -> None:
    """Run one of a problem's own studies (maps, workspace, Monte Carlo, ...); no NAME lists them."""
    from ..plugin import params as _p
    cls = problems.get(problem)
    studies = getattr(cls, "studies", {})
    if name is None:
        if not studies:
            click.echo(f"problem {problem!r} has no studies (a problem plugin declares them in its "
                       "`studies` attribute: see docs/plugins.md)")
            return
        for sname, st in studies.items():
            click.echo(f"{sname}: {st.description}")
            for key, p in st.args.items():
                click.echo(f"    {key} = {p.default!r}  ({p.domain()}) {p.doc}")
        return
    if name not in studies:
        raise UnknownNameError(f"study of {problem}", name, studies)
    st = studies[name]
    args = _p.resolve(st.args, _params(arg, "--arg"), f"study {name!r}")
    from ..data.schema import slug

    outdir = Path(out) if out is not None else Path("pkmbench-results") / "studies" / slug(problem)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"--out {str(outdir)!r} is not writable: {e.strerror or e}") from None
    from ..run.plan import builtin, plugin_call

    # plugin code: a third-party study runs in an isolated child (one line if it crashes)
    click.echo(plugin_call(_run_study, problem, _params(param), name, args, str(outdir),
                           trusted=builtin(cls), what=f"problem {problem!r}", hook=f"study {name!r}"))


def _evaluate_one(problem: str, params: dict[str, Any], values: list[float]) -> tuple[Any, dict[str, Any]]:
    """``pkmbench eval``'s plugin part: the problem (as what the output needs of it) and its diagnostics."""
    p = get_problem(problem, **params)
    d = p.diagnostics(values)  # checks the design's length
    return _EvalFacts(dict(p.params), tuple((v.name, v.unit) for v in p.variables)), d


@dataclass(frozen=True)
class _EvalFacts:
    params: dict[str, Any]
    variables: tuple[tuple[str, str], ...]


def _run_study(problem: str, params: dict[str, Any], name: str, args: dict[str, Any], out: str) -> str:
    """``pkmbench study``'s plugin part: build the problem, run the study, return its summary text."""
    cls = problems.get(problem)
    return str(cls.studies[name].run(cls(**params), Path(out), **args))


def _plugin_commands() -> None:
    try:
        from .plugins import check_cmd, new_plugin_cmd
    except ImportError:  # pragma: no cover - the module ships with pkmbench
        return
    cli.add_command(check_cmd, "check")
    cli.add_command(new_plugin_cmd, "new-plugin")


_plugin_commands()


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``pkmbench`` script; user errors exit 2 with one line on stderr."""
    from ..run.executors.isolation import check_interrupt, clear_interrupt, honour_signals

    try:
        with honour_signals():  # SIGINT and SIGTERM: honoured in every phase, never lost in a fork
            cli.main(args=argv, prog_name="pkmbench", standalone_mode=False)
            check_interrupt()  # one that arrived while something could not be interrupted
    except (click.exceptions.Abort, KeyboardInterrupt):  # click turns KeyboardInterrupt into Abort
        from ..run.benchmark import interrupted_line

        clear_interrupt()
        click.echo(interrupted_line(), err=True)
        sys.exit(130)
    except click.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except PkmbenchError as e:
        click.echo(f"pkmbench: error: {e}", err=True)
        sys.exit(e.exit_status)


def script() -> None:
    """The ``pkmbench`` console script: `main`, then the interpreter's ordinary exit.

    (Until 0.3 it exited with ``os._exit`` after running the ``atexit`` handlers through a
    private function, to skip the interpreter's teardown: about 0.25 s, under 1 % of the
    README's main job; see docs/performance.md.)
    """
    main()
