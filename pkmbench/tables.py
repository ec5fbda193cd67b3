"""A small table model rendered to the terminal, Markdown, CSV and LaTeX (booktabs)."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Table", "fmt"]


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


@dataclass
class Table:
    """Rows of cells with per-column precision and cells to set in bold."""

    title: str
    columns: Sequence[str]
    rows: list[list[Any]]
    digits: Sequence[int] | None = None
    caption: str = ""
    bold: set[tuple[int, int]] = field(default_factory=set)
    note: str = ""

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

    def to_text(self) -> str:
        cells = self.cells()
        widths = [max([len(c)] + [len(r[j]) for r in cells]) for j, c in enumerate(self.columns)]
        num = [all(_numeric(r[j]) for r in cells) for j in range(len(self.columns))]
        line = lambda vals: "  ".join(  # noqa: E731
            v.rjust(w) if n else v.ljust(w) for v, w, n in zip(vals, widths, num)
        )
        out = [self.title, line(self.columns), line(["-" * w for w in widths])]
        out += [line(r) for r in cells]
        if self.note:
            out.append(self.note)
        return "\n".join(out)

    def to_markdown(self) -> str:
        cells = self.cells()
        for i, j in self.bold:
            cells[i][j] = f"**{cells[i][j]}**"
        num = [all(_numeric(r[j].strip("*")) for r in cells) for j in range(len(self.columns))]
        out = [f"**{self.title}**", ""]
        if self.caption:
            out += [self.caption, ""]
        out.append("| " + " | ".join(self.columns) + " |")
        out.append("|" + "|".join("---:" if n else "---" for n in num) + "|")
        out += ["| " + " | ".join(r) + " |" for r in cells]
        if self.note:
            out += ["", self.note]
        return "\n".join(out) + "\n"

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for row in self.rows:
            w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v) for v in row])
        return buf.getvalue()

    def to_latex(self, label: str = "") -> str:
        cells = [[_tex(c) for c in r] for r in self.cells()]
        for i, j in self.bold:
            cells[i][j] = rf"\textbf{{{cells[i][j]}}}"
        num = [all(_numeric(r[j]) for r in self.cells()) for j in range(len(self.columns))]
        spec = "".join("r" if n else "l" for n in num)
        out = [r"\begin{table}[ht]", r"\centering"]
        cap = self.caption or self.title
        out.append(rf"\caption{{{_tex(cap)}}}")
        if label:
            out.append(rf"\label{{{label}}}")
        out += [rf"\begin{{tabular}}{{{spec}}}", r"\toprule",
                " & ".join(_tex(c) for c in self.columns) + r" \\", r"\midrule"]
        out += [" & ".join(r) + r" \\" for r in cells]
        out += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
        return "\n".join(out) + "\n"


def _numeric(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return s in ("–", "inf", "-inf", "nan")


_TEX = {"&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{", "}": r"\}",
        "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "\\": r"\textbackslash{}",
        "–": "--"}


def _tex(s: str) -> str:
    return "".join(_TEX.get(ch, ch) for ch in s)
