"""A small table model rendered to the terminal, Markdown, CSV and LaTeX (booktabs).

The LaTeX rendering is meant for papers: it compiles with ``pdflatex`` in a plain
``article`` that loads ``booktabs`` (nothing else), writes every non-ASCII symbol as
LaTeX, and lays the table out to fit ``\\columnwidth`` of a two-column 10 pt article
(229.5 pt, the narrowest common column) or, with ``wide=True``, the ``\\textwidth`` of a
``table*``: it tries a smaller font and tighter columns, then abbreviates long names in the
first column (with a legend in the note), then stacks the columns in several blocks.
Widths are estimated from the Computer Modern metrics (most paper fonts are narrower).
"""

from __future__ import annotations

import csv
import io
import re
import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Table", "fmt", "md_escape", "tex_escape", "tex_label", "COLUMN_PT", "TEXT_PT", "LONG_ROWS"]

#: Widths (pt) the LaTeX layout fits: ``\columnwidth`` and ``\textwidth`` of
#: ``\documentclass[twocolumn]{article}`` at 10 pt (IEEE and ACM columns are wider).
COLUMN_PT = 229.5
TEXT_PT = 469.0
#: the most rows a table float holds; a longer table becomes a ``longtable`` (or several floats)
LONG_ROWS = 40


def fmt(value: Any, digits: int = 6) -> str:
    """Format a cell: floats to ``digits`` decimals, None as an en dash."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if value != value or value in (float("inf"), float("-inf")):
            return "inf" if value > 0 else ("-inf" if value < 0 else "nan")
        return f"{value:.{digits}f}"
    return str(value)


def md_escape(s: str) -> str:
    """``s`` as literal text in a Markdown table cell (``|``, ``*``, ``_``, backticks, and ``<``
    and ``&``, which would start raw HTML or an entity, escaped)."""
    s = str(s).replace("\n", " ")
    return re.sub(r"([\\|*_`<&])", r"\\\1", s)


@dataclass
class Table:
    """Rows of cells with per-column precision and cells to set in bold.

    ``title`` is the short caption; ``caption`` and ``note`` are the details, printed
    under the table (in LaTeX as a table note). ``tex_columns`` optionally gives each
    column's LaTeX header (e.g. ``r"$\\alpha$"``; an empty string or None keeps the
    escaped plain header). ``index_columns`` leading columns identify a row; they are
    repeated when a wide table is stacked in blocks.
    """

    title: str
    columns: Sequence[str]
    rows: list[list[Any]]
    digits: Sequence[int] | None = None
    caption: str = ""
    bold: set[tuple[int, int]] = field(default_factory=set)
    note: str = ""
    tex_columns: Sequence[str | None] | None = None
    index_columns: int = 1

    def cells(self) -> list[list[str]]:
        digits = self.digits or [6] * len(self.columns)
        return [[fmt(v, digits[j]) for j, v in enumerate(row)] for row in self.rows]

    def bold_min(self, cols: Sequence[int]) -> Table:
        """Mark the smallest value of each column in ``cols``; values equal at the
        printed precision are ties, and all of them are bold."""
        digits = self.digits or [6] * len(self.columns)
        for j in cols:
            shown = {i: round(r[j], digits[j]) for i, r in enumerate(self.rows)
                     if isinstance(r[j], (int, float)) and not isinstance(r[j], bool)}
            if not shown:
                continue
            m = min(shown.values())
            self.bold |= {(i, j) for i, v in shown.items() if v == m}
        return self

    def _numeric_columns(self, cells: list[list[str]]) -> list[bool]:
        return [bool(cells) and all(_numeric(r[j]) for r in cells) for j in range(len(self.columns))]

    def to_text(self) -> str:
        cells = self.cells()
        widths = [max([len(c)] + [len(r[j]) for r in cells]) for j, c in enumerate(self.columns)]
        num = self._numeric_columns(cells)
        line = lambda vals: "  ".join(  # noqa: E731
            v.rjust(w) if n else v.ljust(w) for v, w, n in zip(vals, widths, num)
        )
        out = [self.title, line(self.columns), line(["-" * w for w in widths])]
        out += [line(r) for r in cells]
        if self.note:
            out.append(self.note)
        return "\n".join(out)

    def to_markdown(self) -> str:
        raw = self.cells()
        num = self._numeric_columns(raw)
        cells = [[md_escape(c) for c in r] for r in raw]
        for i, j in self.bold:
            cells[i][j] = f"**{cells[i][j]}**"
        out = [f"**{md_escape(self.title)}**", ""]
        if self.caption:
            out += [md_escape(self.caption), ""]
        out.append("| " + " | ".join(md_escape(c) for c in self.columns) + " |")
        out.append("|" + "|".join("---:" if n else "---" for n in num) + "|")
        out += ["| " + " | ".join(r) + " |" for r in cells]
        if self.note:
            out += ["", md_escape(self.note)]
        return "\n".join(out) + "\n"

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for row in self.rows:
            w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v) for v in row])
        return buf.getvalue()

    def to_latex(self, label: str = "", wide: bool = False, placement: str = "tbp",
                 twocolumn: bool = False) -> str:
        """The table as a LaTeX float that needs only ``\\usepackage{booktabs}``.

        A table of more than `LONG_ROWS` rows does not fit a float (LaTeX would lose the rows
        below the page): in a one-column document it becomes a ``longtable`` that breaks
        across pages, repeating its header (needs ``\\usepackage{longtable}`` too); with
        ``twocolumn`` (where longtable cannot work) it is split into floats of at most
        `LONG_ROWS` rows, the later ones captioned "(continued)".

        Parameters
        ----------
        label : str
            ``\\label`` of the table, e.g. ``"tab:my-problem-summary"``; sanitized by
            :func:`tex_label`. Empty: no label.
        wide : bool
            A ``table*`` laid out for ``\\textwidth`` (both columns of a two-column paper)
            instead of a ``table`` for ``\\columnwidth``.
        placement : str
            The float's placement specifier.

        Returns
        -------
        str
            The float: short caption (``title``), tabular(s), and a note with the details
            (``caption``, ``note``, and the legend of any abbreviated names).
        """
        lay = _layout(self, TEXT_PT if wide else COLUMN_PT)
        if len(self.rows) > LONG_ROWS and not twocolumn:
            return self._longtable(lay, label)
        if len(self.rows) > LONG_ROWS:
            parts = []
            for c, start in enumerate(range(0, len(self.rows), LONG_ROWS)):
                piece = Table(self.title + (" (continued)" if c else ""), self.columns,
                              self.rows[start:start + LONG_ROWS], self.digits,
                              self.caption if start + LONG_ROWS >= len(self.rows) else "",
                              {(i - start, j) for i, j in self.bold if start <= i < start + LONG_ROWS},
                              self.note if start + LONG_ROWS >= len(self.rows) else "",
                              self.tex_columns, self.index_columns)
                tex = piece.to_latex(label=label if not c else "", wide=wide, placement=placement)
                if c:  # the continuation keeps the table's number
                    tex = tex.replace(r"\caption{", r"\addtocounter{table}{-1}\caption{", 1)
                parts.append(tex)
            return "".join(parts)
        env = "table*" if wide else "table"
        out = [r"% pkmbench table; needs \usepackage{booktabs}",
               rf"\begin{{{env}}}[{placement}]", r"\centering",
               rf"\caption{{{tex_escape(self.title)}}}"]
        if label:
            out.append(rf"\label{{{tex_label(label)}}}")
        out.append(rf"{lay.size}\setlength{{\tabcolsep}}{{{lay.colsep}pt}}%")
        for b, cols in enumerate(lay.blocks):
            if b:
                out.append(r"\par\medskip")
            out += self._tabular(cols, lay)
        note = [s for s in (self.caption, self.note) if s]
        note_tex = " ".join(tex_escape(s) for s in note)
        if lay.legend:
            legend = "; ".join(f"{tex_escape(short)} = {tex_escape(name)}" for name, short in lay.legend)
            note_tex = (note_tex + " " if note_tex else "") + f"Abbreviations: {legend}."
        if note_tex:
            out += [r"\par\smallskip", r"\begingroup\footnotesize\raggedright\emergencystretch=1em",
                    note_tex + r"\par", r"\endgroup"]
        out.append(rf"\end{{{env}}}")
        return "\n".join(out) + "\n"

    def _note_tex(self, lay: _Layout) -> str:
        note_tex = " ".join(tex_escape(x) for x in (self.caption, self.note) if x)
        if lay.legend:
            legend = "; ".join(f"{tex_escape(short)} = {tex_escape(name)}" for name, short in lay.legend)
            note_tex = (note_tex + " " if note_tex else "") + f"Abbreviations: {legend}."
        return note_tex

    def _longtable(self, lay: _Layout, label: str) -> str:
        """The table as ``longtable`` (one per block of columns), header repeated on every page."""
        out = [r"% pkmbench table; needs \usepackage{booktabs} and \usepackage{longtable}",
               r"\begingroup", rf"{lay.size}\setlength{{\tabcolsep}}{{{lay.colsep}pt}}%"]
        for b, cols in enumerate(lay.blocks):
            body = self._tabular(cols, lay)
            spec = body[0][len(r"\begin{tabular}"):]
            head = body[2]
            cap = tex_escape(self.title) + (" (continued)" if b else "")
            if b:
                out.append(r"\addtocounter{table}{-1}")
            first = rf"\caption{{{cap}}}" + (rf"\label{{{tex_label(label)}}}" if label and not b else "")
            out += [rf"\begin{{longtable}}{spec}", first + r"\\", r"\toprule", head, r"\midrule",
                    r"\endfirsthead", rf"\caption[]{{{cap} (continued)}}\\", r"\toprule", head,
                    r"\midrule", r"\endhead", r"\bottomrule", r"\endlastfoot",
                    *body[4:-2], r"\end{longtable}"]
        note_tex = self._note_tex(lay)
        if note_tex:
            out += [r"\begingroup\footnotesize\raggedright\emergencystretch=1em", note_tex + r"\par",
                    r"\endgroup"]
        out.append(r"\endgroup")
        return "\n".join(out) + "\n"

    def _tabular(self, cols: Sequence[int], lay: _Layout) -> list[str]:
        cells = lay.cells
        spec = "".join("r" if lay.numeric[j] else "l" for j in cols)
        head = " & ".join(lay.headers[j] for j in cols) + r" \\"
        out = [rf"\begin{{tabular}}{{@{{}}{spec}@{{}}}}", r"\toprule", head, r"\midrule"]
        for i, row in enumerate(cells):
            vals = []
            for j in cols:
                c = _tex_cell(row[j], lay.numeric[j])
                vals.append(rf"\textbf{{{c}}}" if (i, j) in self.bold else c)
            out.append(" & ".join(vals) + r" \\")
        out += [r"\bottomrule", r"\end{tabular}"]
        return out


# ---------------------------------------------------------------------------- LaTeX layout

@dataclass
class _Layout:
    size: str
    colsep: float
    blocks: list[list[int]]
    headers: list[str]
    cells: list[list[str]]
    numeric: list[bool]
    legend: list[tuple[str, str]]


# \small and \footnotesize of a 10 pt class (9 and 8 pt; their optical sizes set glyphs 3 and
# 6 % wider than a scaled 10 pt font), with the \tabcolsep tried at each size
_SIZES = ((r"\small", 0.93, 4.0), (r"\footnotesize", 0.85, 3.0))


def _layout(t: Table, target: float) -> _Layout:
    """The first layout that fits ``target`` pt.

    In order: one tabular in ``\\small``, then ``\\footnotesize`` with tighter columns, then
    with long first-column names abbreviated (cut to 14, then 10 characters); then the
    fewest blocks of columns stacked one under another (index columns repeated in each),
    preferring full names at the same number of blocks.
    """
    cells = t.cells()
    numeric = t._numeric_columns(cells)
    n = len(t.columns)
    idx = list(range(min(t.index_columns, n)))
    rest = [j for j in range(n) if j not in idx]
    limits: list[int | None] = [None, 14, 10] if idx and cells and not numeric[0] else [None]
    one = [(size, lim) for size in _SIZES for lim in limits[:1]] + [(_SIZES[-1], lim) for lim in limits[1:]]
    for (size, scale, sep), limit in one:
        lay = _candidate(t, cells, numeric, size, sep, limit, [idx + rest])
        if _block_width(t, lay, idx + rest, scale) <= target:
            return lay
    size, scale, sep = _SIZES[-1]
    best = None
    for limit in limits:
        lay = _candidate(t, cells, numeric, size, sep, limit, [])
        lay.blocks = _pack(t, lay, idx, rest, scale, target)
        if best is None or len(lay.blocks) < len(best.blocks):
            best = lay
    return best


def _pack(t: Table, lay: _Layout, idx: list[int], rest: list[int], scale: float,
          target: float) -> list[list[int]]:
    """Columns ``rest`` packed greedily, in order, into blocks that each start with ``idx``."""
    blocks: list[list[int]] = []
    for j in rest:
        if blocks and _block_width(t, lay, blocks[-1] + [j], scale) <= target:
            blocks[-1].append(j)
        else:
            blocks.append(idx + [j])
    return blocks or [idx]


def _candidate(t: Table, cells: list[list[str]], numeric: list[bool], size: str, sep: float,
               limit: int | None, blocks: list[list[int]]) -> _Layout:
    legend: list[tuple[str, str]] = []
    if limit is not None:
        short = abbreviate([r[0] for r in cells], limit)
        legend = [(name, s) for name, s in short.items() if s != name]
        cells = [[short[r[0]], *r[1:]] for r in cells]
    headers = [_header(t, j, cells, numeric) for j in range(len(t.columns))]
    return _Layout(size, sep, blocks, headers, cells, numeric, legend)


def _header(t: Table, j: int, cells: list[list[str]], numeric: list[bool]) -> str:
    tex = (t.tex_columns[j] if t.tex_columns and j < len(t.tex_columns) else None) or ""
    if tex:
        return tex
    name = str(t.columns[j])
    body = max([_width(_tex_cell(r[j], numeric[j])) for r in cells] + [0.0])
    words = name.split(" ")
    if len(words) > 1 and _width(tex_escape(name)) > body:
        # two lines, broken where the longer line is shortest
        best = min(range(1, len(words)), key=lambda k: max(_width(" ".join(words[:k])),
                                                            _width(" ".join(words[k:]))))
        a, b = " ".join(words[:best]), " ".join(words[best:])
        al = "r" if numeric[j] else "l"
        return rf"\begin{{tabular}}[b]{{@{{}}{al}@{{}}}}{tex_escape(a)}\\{tex_escape(b)}\end{{tabular}}"
    return tex_escape(name)


def _block_width(t: Table, lay: _Layout, cols: Sequence[int], scale: float) -> float:
    """Estimated width (pt) of a tabular of ``cols``, with a margin for the estimate."""
    total = 0.0
    for j in cols:
        w = _width(lay.headers[j])
        for i, r in enumerate(lay.cells):
            w = max(w, _width(_tex_cell(r[j], lay.numeric[j]), bold=(i, j) in t.bold))
        total += w * scale + 2 * lay.colsep
    return (total - 2 * lay.colsep) / 0.97  # @{} at both ends


def abbreviate(names: Sequence[str], limit: int) -> dict[str, str]:
    """Names longer than ``limit`` characters cut to ``limit - 1`` plus a dot, made unique.

    Names that would collide get a running number (``my-solver.1``, ``my-solver.2``).
    Returns name -> shown name (short names map to themselves).
    """
    uniq = list(dict.fromkeys(names))
    short = {n: (n if len(n) <= limit else n[:limit - 1].rstrip(" -_[(,=") + ".") for n in uniq}
    counts: dict[str, int] = {}
    for s in short.values():
        counts[s] = counts.get(s, 0) + 1
    seen: dict[str, int] = {}
    for n in uniq:
        s = short[n]
        if counts[s] > 1 and s != n:
            seen[s] = seen.get(s, 0) + 1
            short[n] = f"{s}{seen[s]}"
    return short


# cmr10 advance widths (pt) of printable ASCII 33..126, and of the bold cmbx10
_CHARS = "".join(chr(c) for c in range(33, 127))
_W = [2.78, 5.0, 8.33, 5.0, 8.33, 7.78, 2.78, 3.89, 3.89, 5.0, 7.78, 2.78, 3.33, 2.78, 5.0, 5.0, 5.0,
      5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 2.78, 2.78, 2.78, 7.78, 4.72, 4.72, 7.78, 7.5, 7.08,
      7.22, 7.64, 6.81, 6.53, 7.85, 7.5, 3.61, 5.14, 7.78, 6.25, 9.17, 7.5, 7.78, 6.81, 7.78, 7.36,
      5.56, 7.22, 7.5, 7.5, 10.28, 7.5, 7.5, 6.11, 2.78, 5.0, 2.78, 5.0, 2.78, 2.78, 5.0, 5.56, 4.44,
      5.56, 4.44, 3.06, 5.0, 5.56, 2.78, 3.06, 5.28, 2.78, 8.33, 5.56, 5.0, 5.56, 5.28, 3.92, 3.94,
      3.89, 5.56, 5.28, 7.22, 5.28, 5.28, 4.44, 5.0, 10.0, 5.0, 5.0]
_WIDTH = dict(zip(_CHARS, _W))
_WIDTH[" "] = 3.33


def _width(tex: str, bold: bool = False) -> float:
    """Estimated width (pt, 10 pt font) of a LaTeX cell: commands count as one wide glyph."""
    if tex.startswith(r"\begin{tabular}"):  # a two-line header
        lines = re.sub(r"^\\begin\{tabular\}\[b\]\{[^}]*\}\}?|\\end\{tabular\}$", "", tex)
        return max(_width(s) for s in lines.split(r"\\"))
    s = re.sub(r"\\textbf\{(.*)\}", r"\1", tex).replace("$-$", "+")  # a minus is as wide as +
    s = re.sub(r"\\[a-zA-Z]+\s*(\{\})?", "M", s)  # \alpha, \textasciitilde{}, ... as one glyph
    s = re.sub(r"\\(.)", r"\1", s)
    s = s.replace("--", "-").replace("$", "").replace("{", "").replace("}", "")
    w = sum(_WIDTH.get(ch, 6.0) for ch in s)
    return w * (1.15 if bold else 1.0)


# ---------------------------------------------------------------------------- LaTeX text

_TEX = {"&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{", "}": r"\}",
        "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "\\": r"\textbackslash{}",
        "<": r"$<$", ">": r"$>$", "|": r"$|$", '"': "''",
        "–": "--", "—": "---", "‘": "`", "’": "'", "“": "``", "”": "''", "…": r"\dots{}",
        "≈": r"$\approx$", "≤": r"$\le$", "≥": r"$\ge$", "≠": r"$\ne$", "±": r"$\pm$",
        "×": r"$\times$", "−": r"$-$", "·": r"$\cdot$", "°": r"$^\circ$", "²": r"$^2$",
        "³": r"$^3$", "∞": r"$\infty$", "→": r"$\to$", "√": r"$\surd$", "µ": r"$\mu$",
        "ς": r"$\varsigma$", "\u00a0": "~"}
_GREEK = {"alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
          "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
          "omega"}
_LATIN_LOOKALIKE = {"alpha": "A", "beta": "B", "epsilon": "E", "zeta": "Z", "eta": "H", "iota": "I",
                    "kappa": "K", "mu": "M", "nu": "N", "omicron": "O", "rho": "P", "tau": "T",
                    "chi": "X"}
_UPPER_GREEK = {"gamma", "delta", "theta", "lambda", "xi", "pi", "sigma", "upsilon", "phi", "psi",
                "omega"}


def _tex_char(ch: str) -> str:
    if ch in _TEX:
        return _TEX[ch]
    if ord(ch) < 128:
        return ch
    name = unicodedata.name(ch, "")
    m = re.fullmatch(r"GREEK (SMALL|CAPITAL) LETTER (\w+)", name)
    if m:
        g = {"lamda": "lambda"}.get(m.group(2).lower(), m.group(2).lower())
        if m.group(1) == "SMALL" and g in _GREEK:
            return rf"$\{g}$"
        if m.group(1) == "CAPITAL" and g in _UPPER_GREEK:
            return rf"$\{g.capitalize()}$"
        if g in _LATIN_LOOKALIKE:  # capitals drawn as Latin letters, omicron
            return _LATIN_LOOKALIKE[g] if m.group(1) == "CAPITAL" else _LATIN_LOOKALIKE[g].lower()
    if unicodedata.category(ch).startswith("L") and ord(ch) < 0x180:
        return ch  # Latin letters with accents: LaTeX's utf8 input handles them
    plain = unicodedata.normalize("NFKD", ch).encode("ascii", "ignore").decode()
    return tex_escape(plain) if plain else "?"


def tex_escape(s: str) -> str:
    """``s`` as LaTeX text: special characters escaped, non-ASCII symbols as LaTeX or ASCII."""
    return "".join(_tex_char(ch) for ch in str(s))


def _tex_cell(s: str, numeric: bool) -> str:
    if numeric and s.startswith("-"):
        return "$-$" + tex_escape(s[1:])  # a minus sign, not a hyphen
    return tex_escape(s)


def tex_label(s: str) -> str:
    """``s`` as a safe ``\\label`` key: letters, digits and ``:-.`` kept, others as ``-``."""
    out = re.sub(r"[^A-Za-z0-9:.\-]+", "-", str(s))
    return re.sub(r"-{2,}", "-", out).strip("-") or "tab"


def _numeric(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return s in ("–", "inf", "-inf", "nan")
