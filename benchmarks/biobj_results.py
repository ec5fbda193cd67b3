"""docs/biobj-results.md comes from stored multi-objective results, and CI checks that it does.

    python benchmarks/biobj_results.py --extract NAME DIR [--meta KEY=VALUE ...]
    python benchmarks/biobj_results.py --write
    python benchmarks/biobj_results.py --check

* ``--extract NAME DIR``: reads a results directory of ``pkmbench run --suite pkm-biobj`` (writing
  its multi-objective report first with ``pkmbench report DIR`` when ``biobj-summary.json`` is
  missing or older than the runs) and writes ``docs/data/biobj/NAME.json``: the few numbers the
  page needs, all computed by pkmbench's own analysis (`pkmbench.analysis.biobj`, which reuses the
  single-objective ERT, ECDF weighting and Friedman / Holm code of `pkmbench.analysis.core`).
  ``--meta KEY=VALUE`` adds how the data were measured (wall time, machine load).
* ``--write``: rewrites every generated block of docs/biobj-results.md from the committed data.
* ``--check``: exits 1 when a generated block (``<!-- biobj: DATA VIEW -->`` ... ``<!-- end biobj
  -->``) differs from what its data produce, or when the page holds a number outside generated
  blocks, code and identifiers (every number must come from the data).

Significance is a Holm-adjusted p below :data:`ALPHA` (0.05) and nothing else; a statement about
"each run" or "every solver" is generated only when it holds for each one. The generated text
avoids the words docs_claims.py reserves for its own claim markers ("significant", "all ...
runs"), so the two checks do not trip each other. Only the standard library is needed for
``--check`` and ``--write``; ``--extract`` imports pkmbench.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
PAGE = Path("docs") / "biobj-results.md"
DATA = Path("docs") / "data" / "biobj"
ALPHA = 0.05
#: the ERT targets the page reads (a subset of the report's 10^0 ... 10^-5)
READ_TARGETS = ("0.1", "0.01")


# --------------------------------------------------------------------------- extraction

def _round(x: Any, digits: int = 8) -> Any:
    if isinstance(x, float):
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return float(f"{x:.{digits}g}")
    if isinstance(x, Mapping):
        return {str(k): _round(v, digits) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_round(v, digits) for v in x]
    return x


def extract(name: str, directory: Path, meta: Mapping[str, Any], root: Path = ROOT) -> Path:
    directory = Path(directory)
    summ = directory / "biobj-summary.json"
    runs = directory / "runs.jsonl"
    if not summ.exists() or summ.stat().st_mtime < runs.stat().st_mtime:
        subprocess.run([sys.executable, "-m", "pkmbench", "report", str(directory)], check=True)
    s = json.loads(summ.read_text())
    manifest = json.loads((directory / "manifest.json").read_text())
    cmds = [i.get("command") or "" for i in manifest.get("invocations", []) if isinstance(i, dict)]
    cmds = [c for c in cmds if " run " in f" {c} "]
    command = re.sub(r"\s--out\s+\S+", "", cmds[-1]) if cmds else ""
    recs = [json.loads(line) for line in runs.read_text().splitlines() if line.strip()]
    ert_t = [f"{t:g}" for t in s["ert_targets"]]
    inf = lambda x: "inf" if x is None else x  # noqa: E731 - the report's JSON stores inf as null
    insts: dict[str, Any] = {}
    for inst, e in s["instances"].items():
        solvers = {}
        for lab, v in e["solvers"].items():
            ert = {ert_t[k]: {"ert": inf(v["ert"][k]["ert"]), "successes": v["ert"][k]["successes"],
                              "runs": v["ert"][k]["runs"]} for k in range(len(ert_t))}
            solvers[lab] = {"runs": v["runs"], "failed": v["failed"], "finals": [inf(x) for x in v["hv_diff"]],
                            "hv_diff": {k: inf(x) for k, x in v["stats"]["hv_diff"].items()},
                            "igd_plus": inf(v["stats"]["igd_plus"]["median"]),
                            "eps_add": inf(v["stats"]["eps_add"]["median"]), "ert": ert}
        insts[inst] = {"family": e["family"], "budget": e["budget"],
                       "reference_points": e["reference"]["points"] if e["reference"] else None,
                       "reference_value": e["reference"]["value"] if e["reference"] else None,
                       "solvers": solvers}
    rk = s["ranking"]
    versions = {"python": manifest.get("python"), **(manifest.get("packages") or {})}
    machine = {"cpu": manifest.get("cpu"), "cpu_count": manifest.get("cpu_count")}
    data = {"name": name, "format": 1, "alpha": ALPHA, "command": command,
            "measured": {"runs": len(recs), "failed": sum(r.get("status") != "ok" for r in recs),
                         "run_time_s": sum(float(r.get("wall_s") or 0) for r in recs),
                         "machine": machine, "versions": versions, **meta},
            "instances": insts,
            "ranking": {"mean_ranks": rk["mean_ranks"], "test": rk["test"], "control": rk["control"],
                        "pairs": [{k: p[k] for k in ("a", "b", "p_holm")} for p in rk["pairs"] or []],
                        "vs_control": [{k: v[k] for k in ("solver", "p_holm")} for v in rk["vs_control"] or []],
                        "weighting": rk["weighting"], "instances": rk["instances"]},
            "ecdf_auc": s["ecdf"]["auc"], "weighting_note": s["ecdf"]["weighting_note"]}
    import shutil

    figs = [(directory / "biobj-ecdf.png", root / "docs" / "biobj-ecdf.png")]
    figs += [(directory / i / "attainment.png", root / "docs" / f"biobj-attainment-{i}.png")
             for i in ("orthoglide-cube-biobj", "delta-cyl-biobj")]
    for src, dst in figs:  # the page shows copies of the report's figures
        if src.exists():
            shutil.copy(src, dst)
    out = root / DATA / f"{name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(_round(data), indent=1, sort_keys=True) + "\n")
    print(f"wrote {out.relative_to(root)}")
    return out


# --------------------------------------------------------------------------- views

def _num(x: Any) -> float:
    return math.nan if x is None else float(x)


def g3(x: Any) -> str:
    v = _num(x)
    return "inf" if v == math.inf else f"{v:.3g}"


def f2(x: Any) -> str:
    return f"{_num(x):.2f}"


def _p(x: Any) -> str:
    v = _num(x)
    return f"{v:.3g}" if v >= 1e-3 else f"{v:.1e}"


def _table(cols: list[str], rows: list[list[str]], align: str) -> str:
    al = {"l": "---", "r": "---:"}
    return "\n".join(["| " + " | ".join(cols) + " |", "|" + "|".join(al[a] for a in align) + "|",
                      *["| " + " | ".join(r) + " |" for r in rows]])


def _solvers(d: Mapping[str, Any]) -> list[str]:
    mr = d["ranking"]["mean_ranks"]
    return sorted(mr, key=lambda s: (mr[s], s))


def _duration(s: float) -> str:
    s = int(round(s))
    h, m = divmod(s // 60, 60)
    return f"{h} h {m:02d} min" if h else f"{m} min {s % 60:02d} s"


def view_run(d: Mapping[str, Any], **_: str) -> str:
    m = d["measured"]
    mach = m.get("machine") or {}
    v = m.get("versions") or {}
    failed = m["failed"]
    parts = [f"`{d['command']}`: {m['runs']} runs ({len(d['instances'])} instances x "
             f"{len(d['ranking']['mean_ranks'])} solvers x {_runs_per(d)} runs), "
             + ("no run failed" if failed == 0 else f"{failed} runs failed") + "."]
    if "wall_s" in m:
        parts.append(f"The command took {_duration(float(m['wall_s']))} of wall time "
                     f"({_duration(float(m['run_time_s']))} of run time summed over the runs)")
    cpu = (f"{mach['cpu_count']} cores of " if mach.get("cpu_count") else "") + (mach.get("cpu") or "")
    if cpu or v:
        parts[-1] += (f" on {cpu}" if cpu else "") + (
            ", " + ", ".join(f"{k} {val}" for k, val in sorted(v.items()) if k in ("python", "numpy", "pkmbench", "pymoo", "nevergrad") and val)
            if v else "")
    if "load_mean" in m:
        parts[-1] += (f", a mean 1-minute load of {float(m['load_mean']):.1f} over the run; other work "
                      "shared the cores, so the times say what this run took, not what the solvers need")
    if len(parts) > 1:
        parts[-1] += "."
    if "note" in m:
        parts.append(str(m["note"]))
    return " ".join(parts)


def _runs_per(d: Mapping[str, Any]) -> str:
    n = sorted({s["runs"] for e in d["instances"].values() for s in e["solvers"].values()})
    return "/".join(map(str, n))


def _sig(d: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    return [p for p in d["ranking"]["pairs"] if _num(p["p_holm"]) < d["alpha"]]


def _weighed(rk: Mapping[str, Any]) -> str:
    """How the ranking weighed the instances, as the data say (the report's ``weighting``)."""
    return "each instance weighted equally" if rk.get("weighting") == "instance" else "each family weighted equally"


def view_verdict(d: Mapping[str, Any], **_: str) -> str:
    rk = d["ranking"]
    best = _solvers(d)[0]
    test = rk.get("test") or {}
    sig = _sig(d)
    n = len(rk["instances"])
    fams = len({d["instances"][i]["family"] for i in rk["instances"]})
    t = (f"Friedman p = {_p(test['p'])}" if test and test.get("p") is not None else "no test")
    if sig:
        s = ("; the pairs whose Holm-adjusted p is below " + f"{d['alpha']:g}: "
             + ", ".join(f"{p['a']} vs {p['b']} (p = {_p(p['p_holm'])})" for p in sig))
    else:
        s = f"; no pair of solvers has a Holm-adjusted p below {d['alpha']:g}"
    auc = d["ecdf_auc"]
    top = max(auc, key=lambda k: (auc[k], k))
    return (f"**{best} has the best mean rank ({f2(rk['mean_ranks'][best])}) of the final indicator "
            f"difference over {n} instances in {fams} families ({_weighed(rk)}); {t}{s}. "
            f"Largest runtime-ECDF area: {top} ({auc[top]:.3f}).**")


def view_ranking(d: Mapping[str, Any], **_: str) -> str:
    rk = d["ranking"]
    vs = {v["solver"]: v["p_holm"] for v in rk["vs_control"]}
    rows = [[s, f2(rk["mean_ranks"][s]), f"{d['ecdf_auc'].get(s, math.nan):.3f}",
             "(best)" if s == rk["control"] else _p(vs[s])] for s in _solvers(d)]
    return (_table(["solver", "mean rank", "ECDF area", "Holm p vs best"], rows, "lrrr") + "\n\n"
            "Mean rank (1 = best) of each solver's median final indicator difference per instance; "
            + d["weighting_note"] + " ECDF area: the area under the runtime ECDF over COCO's 58 "
            "bbob-biobj targets, on log10 evaluations.")


def view_instances(d: Mapping[str, Any], **_: str) -> str:
    sol = _solvers(d)
    rows = []
    for inst, e in d["instances"].items():
        cells = [inst]
        best = min(_num(e["solvers"][s]["hv_diff"]["median"]) for s in sol if s in e["solvers"])
        for s in sol:
            v = e["solvers"].get(s)
            c = "–" if v is None else g3(v["hv_diff"]["median"])
            cells.append(f"**{c}**" if v is not None and _num(v["hv_diff"]["median"]) == best else c)
        rows.append(cells)
    return ("Median final indicator difference ΔHV per instance (bold: the smallest; 0 is the "
            "reference set):\n\n" + _table(["instance", *sol], rows, "l" + "r" * len(sol)))


def view_igd(d: Mapping[str, Any], **_: str) -> str:
    sol = _solvers(d)
    rows = []
    for inst, e in d["instances"].items():
        rows.append([inst] + [f"{g3(e['solvers'][s]['igd_plus'])} / {g3(e['solvers'][s]['eps_add'])}"
                              if s in e["solvers"] else "–" for s in sol])
    return ("Median IGD+ / additive epsilon of the final archives against the reference set, in the "
            "objective space normalised by the ideal and nadir points:\n\n"
            + _table(["instance", *sol], rows, "l" + "r" * len(sol)))


def view_reading(d: Mapping[str, Any], **_: str) -> str:
    """Per instance: the best median, how many runs of each solver reached each read target."""
    out = []
    for inst, e in d["instances"].items():
        sol = sorted(e["solvers"], key=lambda s: (_num(e["solvers"][s]["hv_diff"]["median"]), s))
        b = sol[0]
        parts = [f"**{inst}**: smallest median ΔHV {b} ({g3(e['solvers'][b]['hv_diff']['median'])})"]
        # a final archive with a point in the region of interest has ΔHV <= the reference value
        ref = _num(e["reference_value"])
        inroi = {s: sum(_num(x) <= ref for x in e["solvers"][s]["finals"]) for s in sol}
        if not any(inroi.values()):
            parts.append("No run's final archive has a point in the region of interest (between the "
                         "ideal and nadir points): each ΔHV there is the reference value plus a distance")
        else:
            parts.append("Runs whose final archive has a point in the region of interest: "
                         + ", ".join(f"{s} {inroi[s]}/{e['solvers'][s]['runs']}" for s in sol))
        for t in READ_TARGETS:
            every = [s for s in sol if e["solvers"][s]["ert"][t]["successes"] == e["solvers"][s]["ert"][t]["runs"]]
            none = [s for s in sol if e["solvers"][s]["ert"][t]["successes"] == 0]
            some = [f"{s} ({e['solvers'][s]['ert'][t]['successes']}/{e['solvers'][s]['ert'][t]['runs']})"
                    for s in sol if s not in every and s not in none]
            bits = []
            if every:
                bits.append("each run of " + ", ".join(every))
            if some:
                bits.append("some runs of " + ", ".join(some))
            if none:
                bits.append("no run of " + ", ".join(none))
            parts.append(f"ΔHV ≤ {t} reached by " + "; ".join(bits))
        out.append("* " + ". ".join(parts) + ".")
    return "\n".join(out)


def view_ert(d: Mapping[str, Any], target: str = "0.01", **_: str) -> str:
    sol = _solvers(d)
    rows = []
    for inst, e in d["instances"].items():
        rows.append([inst] + [f"{g3(e['solvers'][s]['ert'][target]['ert'])} "
                              f"({e['solvers'][s]['ert'][target]['successes']}/{e['solvers'][s]['ert'][target]['runs']})"
                              if s in e["solvers"] else "–" for s in sol])
    return (f"ERT in evaluations to reach ΔHV ≤ {target} (successful runs / runs; inf: none):\n\n"
            + _table(["instance", *sol], rows, "l" + "r" * len(sol)))


VIEWS = {"run": view_run, "verdict": view_verdict, "ranking": view_ranking, "instances": view_instances,
         "igd": view_igd, "reading": view_reading, "ert": view_ert}


# --------------------------------------------------------------------------- the page

GEN_RE = re.compile(r"<!-- biobj: (?P<spec>[^>]*?) -->\n(?P<body>.*?)<!-- end biobj -->", re.S)
NUMBER_RE = re.compile(r"(?<![\w.*-])[-+]?\d[\d,]*(\.\d+)?([eE][-+]?\d+)?(?![\w])")


def load_data(root: Path) -> dict[str, Any]:
    return {p.stem: json.loads(p.read_text()) for p in sorted((root / DATA).glob("*.json"))}


def render(spec: str, data: Mapping[str, Any]) -> str:
    pos = [t for t in spec.split() if "=" not in t]
    kw = dict(t.split("=", 1) for t in spec.split() if "=" in t)
    if len(pos) != 2 or pos[0] not in data or pos[1] not in VIEWS:
        raise ValueError(f"block {spec!r}: give DATA VIEW with DATA in {DATA} and VIEW in {sorted(VIEWS)}")
    return VIEWS[pos[1]](data[pos[0]], **kw).rstrip() + "\n"


def process(text: str, data: Mapping[str, Any]) -> tuple[str, list[str]]:
    problems: list[str] = []

    def sub(m: re.Match[str]) -> str:
        spec = m.group("spec").strip()
        try:
            new = render(spec, data)
        except (ValueError, KeyError, TypeError) as e:
            problems.append(f"{PAGE}:{text.count(chr(10), 0, m.start()) + 1}: {e}")
            return m.group(0)
        if new != m.group("body"):
            problems.append(f"{PAGE}:{text.count(chr(10), 0, m.start()) + 1}: block '{spec}' differs from "
                            f"what its data produce (run --write)")
        return f"<!-- biobj: {spec} -->\n{new}<!-- end biobj -->"

    return GEN_RE.sub(sub, text), problems


def number_lint(text: str) -> list[str]:
    blank = lambda m: "\n" * m.group(0).count("\n")  # noqa: E731
    t = GEN_RE.sub(blank, text)
    t = re.sub(r"^```.*?^```", blank, t, flags=re.S | re.M)
    t = re.sub(r"<!--.*?-->", blank, t, flags=re.S)
    t = re.sub(r"`[^`]*`", " ", t)
    t = re.sub(r"\]\([^)]*\)", "]", t)
    t = re.sub(r"\b[A-Za-z][\w.-]*\d[\w.-]*", " ", t)        # identifiers: pkm-biobj, 10^-5 in names
    t = re.sub(r"^#+ .*$", " ", t, flags=re.M)
    out = []
    for i, line in enumerate(t.split("\n"), 1):
        m = NUMBER_RE.search(line)
        if m:
            out.append(f"{PAGE}:{i}: the number {m.group(0)!r} is not generated from {DATA} (put it in a block)")
    return out


def run(root: Path = ROOT, write: bool = False) -> list[str]:
    page = root / PAGE
    text = page.read_text()
    new, problems = process(text, load_data(root))
    if write and new != text:
        page.write_text(new)
        print(f"rewrote {PAGE}")
        problems = [p for p in problems if "differs from" not in p]
        text = new
    return problems + number_lint(text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--check", action="store_true")
    g.add_argument("--write", action="store_true")
    g.add_argument("--extract", nargs=2, metavar=("NAME", "DIR"))
    ap.add_argument("--meta", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--root", type=Path, default=ROOT, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.extract:
        meta: dict[str, Any] = {}
        for kv in args.meta:
            k, _, v = kv.partition("=")
            meta[k] = float(v) if re.fullmatch(r"[\d.]+", v) else v
        extract(args.extract[0], Path(args.extract[1]), meta, args.root)
        return 0
    problems = run(args.root, write=args.write)
    for p in problems:
        print(p)
    if problems:
        print(f"{len(problems)} problem(s) in {PAGE}")
        return 1
    print(f"{PAGE}: every generated block matches its data")
    return 0


if __name__ == "__main__":
    sys.exit(main())
