"""One compilable LaTeX document holding every table and figure of a report.

The document needs only what Debian's ``texlive-latex-base`` and
``texlive-latex-recommended`` install: the ``article`` class, ``booktabs``, ``longtable`` (long
tables break across pages) and ``graphicx``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Union

from ..errors import ConfigError
from ..data.schema import anchor
from ..data.files import atomic_write
from .tables import Table, tex_escape, tex_label

__all__ = ["Item", "write_document"]

#: One entry of a section: a Table (labelled ``tab:<section>-<k>``), ``(Table, label)``,
#: a figure file (its PDF sibling is used when there is one; caption from its name),
#: ``(Path, caption)``, or LaTeX text inserted verbatim (e.g. a ``to_latex(label=...)`` result).
Item = Union[Table, Path, str, tuple]

_FLOATS_PER_PAGE = 8  # \clearpage before LaTeX's queue of 18 unplaced floats can fill up


def write_document(path: str | Path, title: str, sections: Sequence[tuple[str, Sequence[Item]]], *,
                   twocolumn: bool = False, wide: bool = False, date: str = "",
                   intro: str = "") -> Path:
    """Write a standalone ``article`` with every table and figure of ``sections``.

    Parameters
    ----------
    path : str or Path
        The ``.tex`` file to write. Figure paths are written relative to its folder, so
        compile it there (``pdflatex report-doc.tex``).
    title : str
        The document title (plain text; escaped).
    sections : sequence of (heading, items)
        One ``\\section`` per entry; each item is an :data:`Item`.
    twocolumn : bool
        A two-column article; tables are then laid out for ``\\columnwidth`` (or, with
        ``wide``, as ``table*`` over both columns) and figures span both columns.
    wide : bool
        With ``twocolumn``: tables as ``table*`` for ``\\textwidth``.
    date : str
        The date line under the title (plain text); empty: none.
    intro : str
        A paragraph (plain text) before the first section.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    base = path.parent
    opts = "[twocolumn]" if twocolumn else ""
    out = [rf"\documentclass{opts}{{article}}", r"\usepackage{booktabs}", r"\usepackage{longtable}",
           r"\usepackage{graphicx}",
           rf"\title{{{tex_escape(title)}}}", rf"\date{{{tex_escape(date)}}}", r"\author{}",
           r"\begin{document}", r"\maketitle"]
    if intro:
        out.append(tex_escape(intro) + "\n")
    floats = 0
    for s, (heading, items) in enumerate(sections):
        if s:
            out.append(r"\clearpage")
            floats = 0
        out.append(rf"\section{{{tex_escape(heading)}}}")
        slug = anchor(heading) if re.search("[A-Za-z0-9]", heading) else f"section-{s + 1}"
        for k, item in enumerate(items, start=1):
            if floats and floats % _FLOATS_PER_PAGE == 0:
                out.append(r"\clearpage")
            out.append(_item(item, f"{slug}-{k}", base, twocolumn, wide))
            floats += 1
    out.append(r"\end{document}")
    atomic_write(path, "\n".join(out) + "\n", encoding="utf-8")
    return path


def _item(item: Item, key: str, base: Path, twocolumn: bool, wide: bool) -> str:
    if isinstance(item, str):
        return item
    if isinstance(item, Table):
        return item.to_latex(label=f"tab:{key}", wide=twocolumn and wide, twocolumn=twocolumn)
    if isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], Table):
        return item[0].to_latex(label=str(item[1]), wide=twocolumn and wide, twocolumn=twocolumn)
    if isinstance(item, tuple) and len(item) == 2:
        return _figure(Path(item[0]), str(item[1]), key, base, twocolumn)
    if isinstance(item, os.PathLike):
        stem = Path(item).stem
        return _figure(Path(item), stem.replace("-", " ").replace("_", " ").capitalize(), key, base,
                       twocolumn)
    raise TypeError(f"a document item is a Table, a path, LaTeX text or a pair, not {type(item).__name__}")


def _figure(file: Path, caption: str, key: str, base: Path, twocolumn: bool) -> str:
    for ext in (".pdf", ".png"):  # vector first; pdflatex cannot read SVG
        if file.suffix.lower() != ".pdf" and file.with_suffix(ext).exists():
            file = file.with_suffix(ext)
            break
    rel = os.path.relpath(Path(file).resolve(), Path(base).resolve()).replace(os.sep, "/")
    env = "figure*" if twocolumn else "figure"
    return "\n".join([rf"\begin{{{env}}}[tbp]", r"\centering",
                      rf"\includegraphics[width=\linewidth,height=0.8\textheight,keepaspectratio]"
                      rf"{{{_graphics_path(rel)}}}",
                      rf"\caption{{{tex_escape(caption)}}}", rf"\label{{{tex_label('fig:' + key)}}}",
                      rf"\end{{{env}}}"])


def _graphics_path(rel: str) -> str:
    if re.search(r"[%#{}\\~^$&]", rel):
        raise ConfigError(f"figure file name {rel!r} has a character LaTeX cannot include "
                         f"(letters, digits and -_.=[]/ are fine)")
    return rel

