"""The HTML report in a real browser (headless Chromium): no horizontal overflow at 1280 px,
every image loaded, a screenshot taken."""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import struct
import subprocess
from pathlib import Path

import pytest

from pkmbench.report import plots
from pkmbench.report.html import write_html
from pkmbench.report.tables import Table

from test_latex import LONG, runs, summary
from test_plots import three_solvers

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [pytest.mark.external,  # needs Chromium; with CI set a missing one fails instead of skipping
              pytest.mark.skipif(CHROMIUM is None and not os.environ.get("CI"),
                                 reason="chromium not installed (CI installs it: .ci/run)")]
WIDTH = 1280

MEASURE = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.map.call(document.images, function (i) {
    return {alt: i.alt, width: i.naturalWidth, complete: i.complete}; });
  var out = {scrollWidth: document.documentElement.scrollWidth, innerWidth: window.innerWidth,
             title: document.title, h1: (document.querySelector('h1') || {}).textContent || '', images: imgs};
  var pre = document.createElement('pre');
  pre.id = 'pkm-measure'; pre.hidden = true; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def chromium(tmp: Path, *args: str) -> str:
    if CHROMIUM is None:
        pytest.fail("chromium is not installed but CI is set: .ci/run installs Debian's chromium")
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-extensions", "--hide-scrollbars", f"--user-data-dir={tmp / 'profile'}",
           f"--window-size={WIDTH},1000", "--virtual-time-budget=10000", *args]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def measure(page: Path, tmp: Path) -> dict:
    """Load a copy of ``page`` with a script that writes its measurements into the DOM."""
    probe = page.with_name(page.stem + "-probe.html")
    probe.write_text(page.read_text(encoding="utf-8").replace("</body>", MEASURE + "</body>"),
                     encoding="utf-8")
    dom = chromium(tmp, "--dump-dom", probe.as_uri())
    m = re.search(r'<pre id="pkm-measure" hidden="">(.*?)</pre>', dom, re.S)
    assert m, dom[-2000:]
    return json.loads(html.unescape(m.group(1)))


def screenshot(page: Path, tmp: Path) -> tuple[int, int]:
    shot = tmp / "shot.png"
    chromium(tmp, f"--screenshot={shot}", page.as_uri())
    head = shot.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_report_page_fits_1280px_and_every_image_loads(tmp_path):
    records = three_solvers()
    labels = ["alpha", "beta", "gamma"]
    styles = plots.solver_styles(labels)
    pngs = plots.make_all(records, tmp_path, target=4.0, styles=styles, formats=("png", "svg"))
    svg = tmp_path / "convergence.svg"
    wide = Table("A very wide table", ["solver"] + [f"statistic number {k}" for k in range(40)],
                 [[name] + [1234.567891 * k for k in range(40)] for name in LONG], digits=[0] + [6] * 40)
    page = write_html(tmp_path / "report.html", manifest={"command": "pkmbench run " + "x" * 3000},
                      sections=[("Summary", [summary(12), *pngs, svg, wide])],
                      details=[("Per-run tables", [runs(30), runs(30)])],
                      title="toy-sphere", instances=["toy-sphere[scale=1]"], date="2026-01-01")
    text = page.read_text()
    assert text.index("<h2>Per-run tables</h2>") > text.index("data:image/svg+xml;base64,")
    assert "<details>" in text.split("<h2>Per-run tables</h2>")[1]
    m = measure(page, tmp_path)
    assert m["innerWidth"] == WIDTH
    assert m["scrollWidth"] <= WIDTH, m["scrollWidth"]
    assert len(m["images"]) == 4 and all(i["complete"] and i["width"] > 0 for i in m["images"]), m["images"]
    assert m["title"] == "toy-sphere (toy-sphere[scale=1]), 2026-01-01" and m["h1"] == "toy-sphere"
    assert screenshot(page, tmp_path)[0] == WIDTH


def test_the_measurement_sees_overflow_and_a_broken_image(tmp_path):
    page = tmp_path / "bad.html"
    page.write_text("<!doctype html><html><body><div style='width:3000px'>wide</div>"
                    "<img alt='broken' src='data:image/png;base64,AAAA'></body></html>")
    m = measure(page, tmp_path)
    assert m["scrollWidth"] > WIDTH
    assert [i["width"] for i in m["images"]] == [0]


def test_written_report_in_the_browser(tmp_path, toy):
    from pkmbench.report import write_report
    from pkmbench.data.store import ResultsStore

    store = ResultsStore(tmp_path / "res")
    store.prepare({"command": "pkmbench run (test)"})
    for r in three_solvers() + three_solvers(5.0, solvers=("beta", "gamma")):
        store.append(r)
    write_report(tmp_path / "res", html=True, png_only=True)  # SVG pages: the test above
    page = tmp_path / "res" / "report.html"
    assert "data:image/svg" not in page.read_text()
    m = measure(page, tmp_path)
    assert m["scrollWidth"] <= WIDTH, m["scrollWidth"]
    assert m["images"] and all(i["width"] > 0 for i in m["images"]), m["images"]
    # the page a reader starts at names the problem (issue 13, point 3)
    assert "toy-sphere" in m["title"] and "toy-sphere" in m["h1"], (m["title"], m["h1"])
