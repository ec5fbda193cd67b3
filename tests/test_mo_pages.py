"""The multi-objective report as a reader gets it: the HTML page in headless Chromium and the LaTeX
document through pdflatex (issue 21's acceptance: "the HTML passes the browser test; the LaTeX compiles
with no overfull box"), on a results directory of real bi-objective runs."""

from __future__ import annotations

import pytest

import pkmbench

from test_browser import WIDTH, measure
from test_latex import compile_tex

pytestmark = [pytest.mark.external, pytest.mark.slow]


@pytest.fixture(scope="module")
def mo_results(tmp_path_factory):
    """Two MO solvers x 2 runs on the cheapest bi-objective instance, a small budget."""
    out = tmp_path_factory.mktemp("mo") / "res"
    pkmbench.benchmark(["pymoo-nsga2", "mo-random"], problems=["delta-cyl-biobj"],
                       out=out, seeds=2, budget=300, report=False)
    from pkmbench.report import write_report

    write_report(out, html=True, latex_doc=True)
    # the MO figures' default formats, PNG and PDF (catches the reviewer's mutant M13: forced to PNG)
    pngs, pdfs = ({f.stem for f in out.rglob(f"*.{e}")} for e in ("png", "pdf"))
    assert len(pngs) >= 4 and pdfs == pngs
    return out


def test_the_mo_html_report_fits_1280px_and_shows_its_figures(mo_results, tmp_path):
    """catches: an MO page wider than the screen (a wide indicator table), a broken or missing
    attainment / convergence / ECDF figure, or an MO directory given the single-objective page."""
    page = mo_results / "report.html"
    text = page.read_text(encoding="utf-8")
    assert "IGD+" in text and "attainment" in text.lower()
    m = measure(page, tmp_path)
    assert m["scrollWidth"] <= WIDTH, m["scrollWidth"]
    assert len(m["images"]) >= 4 and all(i["complete"] and i["width"] > 0 for i in m["images"]), m["images"]


def test_the_mo_latex_document_compiles_without_overfull_boxes(mo_results):
    """catches: a LaTeX table of the MO report that breaks the compile (e.g. a wrapped '[unit]'
    header read as a spacing argument) or runs over the page (compile_tex asserts no overfull box)."""
    doc = mo_results / "report-doc.tex"
    tex = doc.read_text(encoding="utf-8")
    assert r"\begin{document}" in tex and "IGD" in tex
    compile_tex(tex, mo_results, "mo-report-doc")
