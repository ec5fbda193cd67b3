"""The optional whole-report pages: which are kept, and the note when an older one is removed."""

from __future__ import annotations

from pathlib import Path

__all__ = ["remove_unasked_pages"]

#: the optional pages and the flag that writes each
PAGES = {"report.html": "--html", "report-doc.tex": "--latex-doc"}


def remove_unasked_pages(out: Path, html: bool, latex_doc: bool) -> list[str]:
    """Remove ``report.html`` unless ``html`` and ``report-doc.tex`` unless ``latex_doc``: an older
    page would contradict the tables just written. Returns one line per page removed, for the
    terminal (a reader who opened it last time is told why it is gone and how to get it back)."""
    notes = []
    for name, flag in PAGES.items():
        asked = html if name == "report.html" else latex_doc
        path = Path(out) / name
        if not asked and path.exists():
            path.unlink()
            notes.append(f"removed the older {path} (it may show older records); {flag} writes it again")
    return notes
