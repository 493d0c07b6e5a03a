"""One home for the Markdown tables every card and report writes.

A table is a header of column titles and rows of cells already formatted as text (the numbers'
formats belong to the caller: :mod:`benchmarks.report.format` holds the reports' own). The
lines are GitHub's pipe table: ``| a | b |``, then ``|---|---|``, then one line per row.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def row(cells: Sequence[object]) -> str:
    """One table line: ``| c₁ | c₂ | … |``."""
    return "| " + " | ".join(str(c) for c in cells) + " |"


def table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> list[str]:
    """The lines of a pipe table; every row must have one cell per column of ``header``."""
    lines = [row(header), "|" + "---|" * len(header)]
    for i, cells in enumerate(rows):
        if len(cells) != len(header):
            raise ValueError(f"table row {i} has {len(cells)} cells, expected {len(header)} "
                             f"(one per column of {list(header)})")
        lines.append(row(cells))
    return lines


__all__ = ["row", "table"]
