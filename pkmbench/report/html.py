"""One self-contained HTML page of a report: the page a reader starts at.

Order: title (problem or suite, instances, date), a table of contents, the summary
table, the figures, the other tables, then the per-run tables and the manifest folded
in ``<details>``. Images are inline data URIs (PNG or SVG); wide tables scroll inside
their own box, so the page itself never scrolls sideways.
"""

from __future__ import annotations

import base64
import html
import json
import re
from collections.abc import Callable, Mapping, Sequence
from datetime import date as _date
from pathlib import Path
from typing import Any

from ..data.schema import anchor
from ..data.files import atomic_write
from .tables import Table

__all__ = ["write_html"]

_MIME = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}

_CSS = """
*{box-sizing:border-box}
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;line-height:1.4;color:#222;
 max-width:1200px;margin:0 auto;padding:1.5em 1em}
h1{font-size:1.6em;margin:0 0 .2em}
.meta{color:#555;margin:0 0 1em}
.verdict{font-size:1.1em;margin:.3em 0 .6em}
.warning{color:#8a1c00;background:#fff0e8;border-left:4px solid #D55E00;padding:.3em .6em;margin:.3em 0}
nav.toc{background:#f6f6f6;padding:.6em 1em;margin:1em 0}
nav.toc ol{margin:.3em 0;padding-left:1.4em}
.scroll{overflow-x:auto;max-width:100%;margin:.6em 0}
table{border-collapse:collapse;font-variant-numeric:tabular-nums}
td,th{padding:2px 8px;border-bottom:1px solid #ddd;vertical-align:bottom}
th{border-bottom:2px solid #999;text-align:left}
td.num,th.num{text-align:right}
td.key,th.key{white-space:nowrap;text-align:left}
td.num{white-space:nowrap}
caption{caption-side:bottom;font-size:90%;color:#555;text-align:left;padding-top:.3em}
.note,figcaption{font-size:90%;color:#555;overflow-wrap:anywhere}
figure{margin:1em 0}
figure img{max-width:100%;height:auto;display:block}
details{margin:.6em 0}
summary{cursor:pointer;font-weight:600}
pre{background:#f5f5f5;padding:1em;overflow:auto;max-width:100%}
"""




def _table(t: Table) -> str:
    cells = t.cells()
    num = t._numeric_columns(cells)
    keys = max(1, t.index_columns)
    cls = ["key" if j < keys else ("num" if num[j] else "") for j in range(len(t.columns))]
    attr = lambda j: f" class='{cls[j]}'" if cls[j] else ""  # noqa: E731
    head = "".join(f"<th{attr(j)}>{html.escape(str(c))}</th>" for j, c in enumerate(t.columns))
    body = []
    for i, row in enumerate(cells):
        tds = []
        for j, c in enumerate(row):
            c = html.escape(c)
            tds.append(f"<td{attr(j)}><b>{c}</b></td>" if (i, j) in t.bold else f"<td{attr(j)}>{c}</td>")
        body.append("<tr>" + "".join(tds) + "</tr>")
    cap = f"<caption>{html.escape(t.caption)}</caption>" if t.caption else ""
    note = f"<p class='note'>{html.escape(t.note)}</p>" if t.note else ""
    return (f"<div class='scroll'><table>{cap}<thead><tr>{head}</tr></thead>"
            f"<tbody>{''.join(body)}</tbody></table></div>{note}")


def _image_file(img: Any) -> tuple[Path, str]:
    path, caption = (Path(img[0]), str(img[1])) if isinstance(img, tuple) else (Path(img), "")
    if path.suffix.lower() not in _MIME:  # e.g. a PDF: show its PNG or SVG sibling
        for ext in (".svg", ".png"):
            if path.with_suffix(ext).exists():
                return path.with_suffix(ext), caption
    return path, caption


def _item(item: Any, anchor: str, level: int) -> tuple[str, str]:
    """(name, HTML) of one section item: a Table, an image path or (path, caption)."""
    h = f"h{level}"
    if isinstance(item, Table):
        return item.title, (f"<section id='{anchor}'><{h}>{html.escape(item.title)}</{h}>"
                            f"{_table(item)}</section>")
    path, caption = _image_file(item)
    mime = _MIME.get(path.suffix.lower(), "application/octet-stream")
    data = base64.b64encode(path.read_bytes()).decode()
    name = caption or path.stem.replace("-", " ").replace("_", " ").capitalize()
    cap = f"<figcaption>{html.escape(caption)}</figcaption>" if caption else ""
    return name, (f"<section id='{anchor}'><{h}>{html.escape(name)}</{h}><figure>"
                  f"<img alt='{html.escape(name, quote=True)}' src='data:{mime};base64,{data}'>"
                  f"{cap}</figure></section>")


def _is_run_table(name: str) -> bool:
    return name.startswith("runs")


def _legacy_sections(tables: Mapping[str, Table], images: Sequence[Any],
                     collapsed: Callable[[str], bool] | Sequence[str] | None) -> tuple[list, list]:
    """(sections, details) from the old arguments: summary, figures, tables; per-run folded."""
    if collapsed is None:
        fold: Callable[[str], bool] = _is_run_table
    elif callable(collapsed):
        fold = collapsed
    else:
        fold = set(collapsed).__contains__
    main = [t for k, t in tables.items() if not fold(k)]
    folded = [t for k, t in tables.items() if fold(k)]
    sections = [("Results", [*main[:1], *images, *main[1:]])] if main or images else []
    return sections, ([("Per-run tables", folded)] if folded else [])


def write_html(path: Path, tables: Mapping[str, Table] | None = None, images: Sequence[Any] = (),
               manifest: Mapping[str, Any] | None = None, *,
               sections: Sequence[tuple[str, Sequence[Any]]] | None = None,
               details: Sequence[tuple[str, Sequence[Any]]] = (),
               title: str | None = None, subtitle: str = "", instances: Sequence[str] = (),
               date: str | None = None,
               collapsed: Callable[[str], bool] | Sequence[str] | None = None,
               verdict: str = "", warnings: Sequence[str] = ()) -> Path:
    """Write the report page.

    Either ``sections`` (with ``details``) or the older ``tables`` and ``images`` give
    the content.

    Parameters
    ----------
    path : Path
        The ``.html`` file.
    tables : mapping of str to Table, optional
        Older form: tables in reading order; the first one not ``collapsed`` is shown
        before the ``images``, the collapsed ones are folded at the end.
    images : sequence of Path or (Path, caption)
        Older form: PNG or SVG files (a PDF is replaced by its SVG or PNG sibling).
    manifest : mapping, optional
        The results directory's manifest, shown folded at the end.
    sections : sequence of (heading, items)
        The main content in reading order; items are Tables and image paths (or
        ``(path, caption)``), as for :func:`pkmbench.latexdoc.write_document`.
    details : sequence of (heading, items)
        Content shown last, each section folded in a ``<details>`` (the per-run tables).
    title : str, optional
        The problem or suite of the report (``<title>`` and ``<h1>``); default
        ``"pkmbench report"``.
    subtitle : str
        A paragraph under the title (e.g. the problem and machine context).
    instances : sequence of str
        The instances covered, named under the title and in ``<title>``.
    date : str, optional
        The date shown under the title; default today (ISO 8601).
    collapsed : callable or sequence of str, optional
        Older form: which table keys are folded; default those starting with ``"runs"``.
    verdict : str
        The report's one-line answer, shown first under the title.
    warnings : sequence of str
        Lines shown right under the verdict, marked as warnings.

    Returns
    -------
    Path
        ``path``.
    """
    if sections is None:
        sections, legacy_details = _legacy_sections(tables or {}, images, collapsed)
        details = [*legacy_details, *details]
    heading = title or "pkmbench report"
    when = date or _date.today().isoformat()
    used: set[str] = set()
    toc: list[str] = []
    folded: list[str] = []
    body: list[str] = []
    nested = len(sections) <= 2  # with many sections the contents list names the sections only
    for part, (head, items) in [("main", s) for s in sections] + [("details", d) for d in details]:
        a = anchor(head, used)
        anchors = [anchor(f"{head} {k}", used) for k in range(1, len(items) + 1)]
        rendered = [_item(it, x, 3) for it, x in zip(items, anchors)]
        if part == "main":
            sub = "".join(f"<li><a href='#{x}'>{html.escape(n)}</a></li>"
                          for (n, _), x in zip(rendered, anchors)) if nested else ""
            toc.append(f"<li><a href='#{a}'>{html.escape(head)}</a>" + (f"<ol>{sub}</ol>" if sub else "")
                       + "</li>")
            body.append(f"<section id='{a}'><h2>{html.escape(head)}</h2>"
                        + "".join(h for _, h in rendered) + "</section>")
        else:
            folded.append(f"<a href='#{a}'>{html.escape(head)}</a> ({len(items)})")
            body.append(f"<section id='{a}'><h2>{html.escape(head)}</h2><details><summary>Show "
                        f"{len(items)} {'table' if len(items) == 1 else 'tables'}</summary>"
                        + "".join(h for _, h in rendered) + "</details></section>")
    if folded:
        toc.append("<li>Folded: " + ", ".join(folded) + "</li>")
    a = anchor("manifest", used)
    toc.append(f"<li><a href='#{a}'>Manifest</a></li>")
    body.append(f"<section id='{a}'><h2>Manifest</h2><details><summary>How the results were made "
                f"(commands, versions, machine)</summary><pre>"
                f"{html.escape(json.dumps(manifest or {}, indent=2, default=str))}</pre></details>"
                f"</section>")
    meta = [html.escape(", ".join(instances))] if instances else []
    meta.append(html.escape(when))
    doc_title = f"{heading} ({', '.join(instances)}), {when}" if instances else f"{heading}, {when}"
    sub = f"<p class='meta'>{html.escape(subtitle)}</p>" if subtitle else ""
    top = (f"<p class='verdict'><strong>{html.escape(verdict)}</strong></p>" if verdict else "") + "".join(
        f"<p class='warning' role='alert'><strong>{html.escape(w)}</strong></p>" for w in warnings)
    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>",
             "<meta name='viewport' content='width=device-width, initial-scale=1'>",
             f"<title>{html.escape(doc_title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{html.escape(heading)}</h1>{top}<p class='meta'>{' &middot; '.join(meta)}</p>{sub}",
             f"<nav class='toc'><strong>Contents</strong><ol>{''.join(toc)}</ol></nav>",
             *body, "</body></html>"]
    atomic_write(path, "\n".join(parts), encoding="utf-8")
    return Path(path)
