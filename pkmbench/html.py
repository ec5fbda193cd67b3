"""One self-contained HTML page of a report: tables, inline images, the manifest."""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .tables import Table

__all__ = ["write_html"]


def _table(t: Table) -> str:
    cells = t.cells()
    head = "".join(f"<th>{html.escape(c)}</th>" for c in t.columns)
    body = []
    for i, row in enumerate(cells):
        tds = []
        for j, c in enumerate(row):
            c = html.escape(c)
            tds.append(f"<td><b>{c}</b></td>" if (i, j) in t.bold else f"<td>{c}</td>")
        body.append("<tr>" + "".join(tds) + "</tr>")
    cap = html.escape(t.caption or "")
    note = f"<p class='note'>{html.escape(t.note)}</p>" if t.note else ""
    return (f"<h2>{html.escape(t.title)}</h2><table><caption>{cap}</caption><thead><tr>{head}</tr>"
            f"</thead><tbody>{''.join(body)}</tbody></table>{note}")


def write_html(path: Path, tables: Mapping[str, Table], images: Sequence[Path],
               manifest: Mapping[str, Any]) -> Path:
    parts = ["<!doctype html><html><head><meta charset='utf-8'><title>pkmbench report</title>",
             "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto}"
             "table{border-collapse:collapse;margin:1em 0}td,th{padding:2px 8px;border-bottom:1px solid #ddd}"
             "td{text-align:right}caption{caption-side:bottom;font-size:90%;color:#555;text-align:left}"
             ".note{font-size:90%;color:#555}pre{background:#f5f5f5;padding:1em;overflow:auto}</style>",
             "</head><body><h1>pkmbench report</h1>"]
    parts += [_table(t) for t in tables.values()]
    for img in images:
        data = base64.b64encode(Path(img).read_bytes()).decode()
        parts.append(f"<h2>{html.escape(img.stem)}</h2><img alt='{html.escape(img.stem)}' "
                     f"src='data:image/png;base64,{data}' style='max-width:100%'>")
    parts.append("<h2>Manifest</h2><pre>" + html.escape(json.dumps(manifest, indent=2)) + "</pre>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
