"""The terminal layout of the tables and the claims, fitted to the terminal's width.

Numbers to 4 significant digits, and no number or id ever broken across lines or cut
silently: columns that do not fit go on in a further table below (`FittedTable`).
"""

from __future__ import annotations

import json
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

from rich import box
from rich.cells import cell_len
from rich.console import Console, ConsoleOptions, Group, RenderableType, RenderResult
from rich.measure import Measurement
from rich.segment import Segment
from rich.table import Table as RichTable
from rich.text import Text

from panc_cli.claims import CLAIMS, NOT_REPRODUCED, REPRODUCED, ClaimResult, ClaimSummary
from panc_cli.query.formats import Table, human, is_number

_OUTCOME_STYLE = {REPRODUCED: "green", NOT_REPRODUCED: "red"}


def to_rich(table: Table, sections: Sequence[tuple[str, int]] = ()) -> FittedTable:
    """`table` for a terminal, laid out for its width when printed (`FittedTable`);
    `sections`: (heading, rows) in the order of the rows, each heading a line above its
    rows, when the rows come in groups that some values name together."""
    return FittedTable(table, sections)


def claims_rich(results: Sequence[ClaimResult]) -> ClaimsView:
    """The claims for a terminal: one block per claim, its checks one a line."""
    return ClaimsView(list(results))


def study_claims_rich(
    summaries: Sequence[ClaimSummary], points: Sequence[dict[str, Any]] = ()
) -> StudyClaimsView:
    """The claims over a study's worlds for a terminal: per sweep point (named by its
    swept values, `points`), a line a claim, and its worst world's check below it."""
    return StudyClaimsView(list(summaries), list(points))


# A rule under the header, broken between columns; no other lines. Columns are one space
# apart (the box's vertical is a space, cells have no padding).
_HEADER_RULE = box.Box("    \n    \n ─  \n    \n    \n    \n    \n    \n")
_GAP = 1


@dataclass
class _Column:
    """A column as drawn: its header and unit, its cells as text, and what they are.

    `kind`: `number` (right-aligned, never wrapped), `word` (ids, names, paths: never
    wrapped) or `prose` (cells with spaces, wrapped between words).
    """

    header: str
    cells: list[str]
    kind: str
    unit: str = ""
    _lines: dict[int, int] = field(default_factory=dict, repr=False)

    @cached_property
    def widest(self) -> int:
        return max((cell_len(c) for c in self.cells), default=0)

    @cached_property
    def natural(self) -> int:
        """The width that shows the header, its unit and every cell on one line."""
        return max(cell_len(self.header), cell_len(self.unit), self.widest)

    @cached_property
    def least(self) -> int:
        """The narrowest width that shortens no number, word or header's word (a header
        breaks only between words: an identifier stays whole); only a word of prose over
        24 characters may end in an ellipsis."""
        if self.kind == "prose":
            longest_word = max((cell_len(w) for c in self.cells for w in c.split()), default=0)
            cells = min(self.widest, max(10, min(longest_word, 24)))
        else:
            cells = self.widest
        header = max(map(cell_len, [*self.header.split(), self.unit]), default=0)
        return max(1, header, cells)

    def lines(self, width: int) -> int:
        """The most lines a cell takes at `width` (prose wraps between words)."""
        if self.kind != "prose":
            return 1
        if width not in self._lines:
            wrapped = (textwrap.wrap(c, width, break_long_words=False) for c in self.cells)
            self._lines[width] = max((len(lines) for lines in wrapped), default=1)
        return self._lines[width]

    def header_lines(self, width: int) -> list[str]:
        """The header in lines of at most `width`, broken only between words (a word
        wider stays whole)."""
        lines = textwrap.wrap(self.header, width, break_long_words=False, break_on_hyphens=False)
        return lines or [""]


def _shorten(text: str, width: int) -> str:
    """`text` in `width` cells, an ellipsis showing where it was cut: a path keeps its
    end (the file name), anything else its beginning."""
    if cell_len(text) <= width:
        return text
    if width <= 1:
        return "…"[:width]
    if "/" in text:
        while cell_len(text) > width - 1:
            text = text[1:]
        return "…" + text
    while cell_len(text) > width - 1:
        text = text[:-1]
    return text + "…"


def _columns(table: Table) -> list[_Column]:
    columns = []
    for i, header in enumerate(table.columns):
        values = [row[i] for row in table.rows]
        cells = [human(v) for v in values]
        present = [v for v in values if v is not None]
        if present and all(is_number(v) for v in present):
            kind = "number"
        elif any(any(ch.isspace() for ch in c) for c in cells):
            kind = "prose"
        else:
            kind = "word"
        columns.append(_Column(header, cells, kind, table.units.get(header, "")))
    return columns


def _span(widths: Sequence[int]) -> int:
    return sum(widths) + _GAP * (len(widths) - 1)


def _chunks(columns: Sequence[_Column], keys: int, width: int) -> list[list[int]]:
    """The columns (by index) of each table a too-wide table is split into: every one
    starts with the `keys` columns and takes the next columns while their least widths
    fit in `width`."""
    keys = min(keys, len(columns))
    head = list(range(keys))
    rest = list(range(keys, len(columns)))
    if not rest:
        return [head]
    chunks: list[list[int]] = [[]]
    for i in rest:
        trial = [*head, *chunks[-1], i]
        if chunks[-1] and _span([columns[j].least for j in trial]) > width:
            chunks.append([])
        chunks[-1].append(i)
    return [[*head, *chunk] for chunk in chunks]


def _widths(columns: Sequence[_Column], width: int) -> list[int]:
    """Each column's width for a table at most `width` wide.

    From the least widths, the room left widens prose (the tallest cells first, and no
    wider than their fewest lines need), then headers (on one line, the cheapest first).
    Below the least widths (a very narrow terminal) the widest columns give way, their
    cells ending in an ellipsis.
    """
    widths = [c.least for c in columns]
    room = width - _span(widths)
    if room < 0:
        for _ in range(-room):  # the widest column gives way, a cell at a time
            widest = max(range(len(widths)), key=lambda i: widths[i])
            if widths[widest] == 1:
                break
            widths[widest] -= 1
        return widths
    prose = [i for i, c in enumerate(columns) if c.kind == "prose"]
    while room > 0:
        wanting = [i for i in prose if widths[i] < columns[i].natural]
        if not wanting:
            break
        widths[
            max(
                wanting,
                key=lambda i: (columns[i].lines(widths[i]), columns[i].natural - widths[i]),
            )
        ] += 1
        room -= 1
    for i in prose:  # no wider than the fewest lines need
        lines = columns[i].lines(widths[i])
        while widths[i] > columns[i].least and columns[i].lines(widths[i] - 1) == lines:
            widths[i] -= 1
            room += 1
    for i in sorted(range(len(columns)), key=lambda i: columns[i].natural - widths[i]):
        need = columns[i].natural - widths[i]
        if 0 < need <= room and columns[i].kind != "prose":
            widths[i] += need
            room -= need
    return widths


def _draw(
    columns: Sequence[_Column],
    widths: Sequence[int],
    title: str,
    rows: range,
    header: bool = True,
) -> RichTable:
    """The columns at these widths as a rich table of `rows` (by index), under their
    `header` (and `title`) if it is drawn: cells that do not fit end in `…`."""
    rich = RichTable(
        title=title or None,
        title_justify="left",
        box=_HEADER_RULE,
        show_edge=False,
        show_header=header,
        padding=0,
        pad_edge=False,
        header_style="bold",
    )
    headers = [c.header_lines(w) for c, w in zip(columns, widths)]
    height = max(len(lines) for lines in headers)
    units = any(c.unit for c in columns)  # a line of units under the headers' last line
    for column, width, lines in zip(columns, widths, headers):
        lines = [_shorten(line, width) for line in lines]
        unit = [_shorten(column.unit, width)] if units else []
        rich.add_column(
            Text("\n" * (height - len(lines)) + "\n".join([*lines, *unit])),
            justify="right" if column.kind == "number" else "left",
            width=width,
            no_wrap=column.kind != "prose",
            overflow="ellipsis",
        )
    for r in rows:
        rich.add_row(
            *(
                Text(c.cells[r] if c.kind == "prose" else _shorten(c.cells[r], w))
                for c, w in zip(columns, widths)
            )
        )
    return rich


def _lines(
    console: Console, options: ConsoleOptions, renderable: RenderableType, indent: int
) -> RenderResult:
    """`renderable` at the width left after `indent` spaces, its lines without trailing
    spaces."""
    width = options.max_width - indent
    for line in console.render_lines(renderable, options.update_width(width), pad=False):
        while line and not line[-1].text.rstrip():
            line.pop()
        if line:
            last = line.pop()
            line.append(Segment(last.text.rstrip(), last.style, last.control))
        yield from [Segment(" " * indent), *line, Segment.line()] if line else [Segment.line()]


class FittedTable:
    """A `Table` drawn for the width it is printed at: columns one space apart, a rule
    under the header (and the units), numbers to 4 significant digits, prose wrapped
    between words.

    No number or word (an id, a name, a path) is broken across lines, nor a header inside
    a word. Where the columns do not fit, the columns that do not fit go on in further
    tables below, each starting with the row's key columns (the case id). Only where even
    one column does not fit beside the keys are cells shortened, an ellipsis (…) showing
    it. With `sections` ((heading, rows) in the rows' order), each group of rows has its
    heading on a line above it, under the one header. The table's note follows.
    """

    def __init__(self, table: Table, sections: Sequence[tuple[str, int]] = ()) -> None:
        self.table = table
        self.columns = _columns(table)
        self.sections = list(sections)

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        width = options.max_width
        # One space in from the edge, unless that takes one more table.
        plans = {indent: self._plan(width - indent) for indent in (1, 0)}
        indent = 1 if len(plans[1]) <= len(plans[0]) else 0
        parts: list[RenderableType] = []
        for n, (chunk, widths) in enumerate(plans[indent]):
            if n:
                parts.append(Text(""))
            columns = [self.columns[i] for i in chunk]
            title = self.table.title if not n else ""
            if not self.sections:
                parts.append(_draw(columns, widths, title, range(len(self.table.rows))))
                continue
            parts.append(_draw(columns, widths, title, range(0)))
            start = 0
            for heading, count in self.sections:
                parts.append(Text(heading, style="bold", overflow="fold"))
                parts.append(_draw(columns, widths, "", range(start, start + count), False))
                start += count
        if self.table.note:
            parts.append(Text(self.table.note, overflow="ellipsis"))
        yield from _lines(console, options, Group(*parts), indent)

    def _plan(self, width: int) -> list[tuple[list[int], list[int]]]:
        """The tables to draw at `width`: each one's columns (by index) and widths."""
        chunks = _chunks(self.columns, self.table.key_columns, width)
        return [(chunk, _widths([self.columns[i] for i in chunk], width)) for chunk in chunks]

    def __rich_measure__(self, console: Console, options: ConsoleOptions) -> Measurement:
        """From the keys and the widest other column (one table of many) to one table."""
        keys = self.columns[: self.table.key_columns]
        others = self.columns[self.table.key_columns :]
        least = [c.least for c in keys] + ([max(c.least for c in others)] if others else [])
        most = 1 + _span([c.natural for c in self.columns])
        return Measurement(min(_span(least), most), most).clamp(max_width=options.max_width)


class ClaimsView:
    """The claims for a terminal: per claim a line `id  kind  outcome`, its statement
    (`paper`: the section and what the paper says, as docs/claims.md), then each check
    as `✓|✗ what  measured op threshold` (the numbers in aligned columns, the text
    wrapped between words), then its note; a count of the outcomes last."""

    def __init__(self, results: list[ClaimResult]) -> None:
        self.results = results

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        checks = [c for claim in self.results for c in claim.checks]
        widths = {
            "measured": max((cell_len(human(c.measured)) for c in checks), default=1),
            "op": max((cell_len(c.op) for c in checks), default=1),
            "threshold": max((cell_len(human(c.threshold)) for c in checks), default=1),
        }
        # after the indent (2) and the mark: what, measured, op and threshold
        what = options.max_width - 2 - 1 - sum(widths.values()) - 4 * _GAP
        what = min(what, max((cell_len(c.what) for c in checks), default=1))
        # the columns only where they cut no word of a check (a case id): else one a line
        longest_word = max((cell_len(w) for c in checks for w in c.what.split()), default=1)
        columns = what >= min(30, longest_word)
        yield Text("paper claims (docs/claims.md)", style="table.title")
        for claim in self.results:
            style = _OUTCOME_STYLE.get(claim.outcome, "yellow")
            yield Text.assemble((claim.id, "bold"), "  ", claim.kind, "  ", (claim.outcome, style))
            yield from _lines(console, options, Text(claim.paper, "italic"), 2)
            if claim.context:
                yield from _lines(
                    console, options, Text(f"read with: {claim.context}", "yellow"), 2
                )
            if claim.checks:
                checks_view = (
                    self._grid(claim.checks, what, widths)
                    if columns
                    else Group(*(self._line(c) for c in claim.checks))
                )
                yield from _lines(console, options, checks_view, 2)
            if claim.note or not claim.checks:
                note = Text(claim.note or "-", style="italic", overflow="ellipsis")
                yield from _lines(console, options, note, 2)
        outcomes: dict[str, int] = {}
        for claim in self.results:
            outcomes[claim.outcome] = outcomes.get(claim.outcome, 0) + 1
        counts = ", ".join(f"{n} {outcome}" for outcome, n in outcomes.items())
        yield Text(f"{len(self.results)} claims: {counts}")

    @staticmethod
    def _mark(check: Any) -> Text:
        return Text("✓", style="green") if check.holds else Text("✗", style="red")

    def _grid(self, checks: Sequence[Any], what: int, widths: dict[str, int]) -> RichTable:
        grid = RichTable.grid(padding=(0, _GAP, 0, 0))
        grid.add_column(width=1, no_wrap=True)
        grid.add_column(width=what, overflow="ellipsis")
        grid.add_column(width=widths["measured"], justify="right", no_wrap=True)
        grid.add_column(width=widths["op"], no_wrap=True)
        grid.add_column(width=widths["threshold"], no_wrap=True)
        for c in checks:
            grid.add_row(self._mark(c), c.what, human(c.measured), c.op, human(c.threshold))
        return grid

    def _line(self, check: Any) -> Text:
        return Text.assemble(
            self._mark(check),
            f" {check.what}: {human(check.measured)} {check.op} {human(check.threshold)}",
            overflow="ellipsis",
        )


class StudyClaimsView:
    """The claims over a study's worlds: per sweep point a heading, then per claim a line
    `id  kind  k / N  [low, high]  n/a` (k of the N evaluable worlds reproduce it, the
    95 % Wilson interval, the worlds not applicable), its statement (as `ClaimsView`),
    then `worst WORLD ✓|✗ check: measured op threshold`, then its note; a legend last."""

    def __init__(self, summaries: list[ClaimSummary], points: list[dict[str, Any]]) -> None:
        self.summaries = summaries
        self.points = points

    def __rich_console__(self, console: Console, options: ConsoleOptions) -> RenderResult:
        cells = [
            (
                s.id,
                s.kind,
                f"{s.reproduced} / {s.worlds}",
                f"[{human(s.low)}, {human(s.high)}]" if s.worlds else "-",
                str(s.not_applicable),
            )
            for s in self.summaries
        ]
        head = ("id", "kind", "k / N", "95 % interval", "n/a")
        statements = {claim.id: claim.paper for claim in CLAIMS}
        widths = [max(cell_len(row[i]) for row in [head, *cells]) for i in range(len(head))]

        def line(row: Sequence[str], style: str = "") -> Text:
            parts = [
                row[i].rjust(widths[i]) if i in (2, 4) else row[i].ljust(widths[i])
                for i in range(len(row))
            ]
            return Text("  ".join(parts).rstrip(), style=style, overflow="ellipsis")

        yield Text("paper claims over the worlds (docs/claims.md)", style="table.title")
        point = None
        for summary, row in zip(self.summaries, cells):
            if summary.point != point:
                point = summary.point
                values = self.points[point] if point < len(self.points) else {}
                said = ", ".join(f"{path} = {json.dumps(v)}" for path, v in values.items())
                heading = f"point {point}: {said}" if said else f"point {point} (no sweep)"
                yield Text("")
                yield from _lines(console, options, Text(heading), 0)
                yield from _lines(console, options, line(head, "bold"), 1)
            style = "green" if summary.reproduced == summary.worlds else "red"
            style = style if summary.worlds else "yellow"
            yield from _lines(console, options, line(row, style), 1)
            yield from _lines(console, options, Text(statements[summary.id], "italic"), 3)
            if summary.context:
                said = Text(f"read with: {summary.context}", "yellow")
                yield from _lines(console, options, said, 3)
            check = summary.worst_check
            if check is not None:
                worst = Text.assemble(
                    f"worst {summary.worst_world} ",
                    ClaimsView._mark(check),
                    f" {check.what}: {human(check.measured)} {check.op} {human(check.threshold)}",
                )
                yield from _lines(console, options, worst, 3)
            if summary.note:
                note = Text(summary.note, style="italic")
                yield from _lines(console, options, note, 3)
        yield Text("")
        legend = (
            "k / N: the worlds that reproduce the claim, of the N where it could be "
            "evaluated; n/a: the worlds where it could not (a case missing or not ok); "
            "worst: the world whose check is closest to failing, or fails by most "
            "(docs/claims.md)"
        )
        yield from _lines(console, options, Text(legend), 0)
