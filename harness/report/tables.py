"""The one table shape every page renders (``_macros.html``: ``table``).

A table is data, not markup: tests read what a report says from these objects (column names,
cell texts, verdict classes) without parsing HTML, and every page draws them with the same macro
and CSS.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from harness.report.formatting import fmt


@dataclass(frozen=True)
class Cell:
    text: str
    css: str = ""      # class of the <td>: num, note, verdict v-pass, ...
    span: int = 1      # colspan (a failed sweep point spans the value columns)


@dataclass
class Row:
    cells: list[Cell]
    css: str = ""      # class of the <tr> (a sweep row that met its tolerance or not)


@dataclass
class Table:
    columns: list[str]
    rows: list[Row] = field(default_factory=list)
    id: Optional[str] = None
    empty: str = ""    # said instead of an empty table

    def column(self, name: str) -> list[str]:
        """The texts of one column, top to bottom (for tests and callers that check content)."""
        j = self.columns.index(name)
        return [r.cells[j].text for r in self.rows]

    def cell(self, row: int, name: str) -> Cell:
        return self.rows[row].cells[self.columns.index(name)]


def cell(value: Any, css: str = "", span: int = 1) -> Cell:
    """A cell showing ``value`` as it is when text, else through :func:`fmt`."""
    return Cell(value if isinstance(value, str) else fmt(value), css, span)


def row(*cells: Cell, css: str = "") -> Row:
    return Row(list(cells), css)
