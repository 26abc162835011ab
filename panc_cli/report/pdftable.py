"""Text pages of the PDF laid out as a document: headings, paragraphs and tables.

Blocks are placed top to bottom on A4 landscape pages (matplotlib figures, positions in
inches from the page's top left), and a new page starts when the next block, or the
next row of a table, does not fit; a table's header is repeated on each page it takes.
Cells wrap between words to their column's width, estimated from the font size (text
is set in matplotlib's sans-serif, DejaVu Sans, whose characters average under
AVERAGE_WIDTH of an em), and may be bold, coloured or shaded.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

PAGE = (11.69, 8.27)  # in, A4 landscape
MARGIN = 0.55  # in, on every side of a text page
TEXT_WIDTH = PAGE[0] - 2 * MARGIN
BODY = 8.0  # pt, the size of table text
LEADING = 1.3  # a line's height, in font sizes
AVERAGE_WIDTH = 0.58  # em: wide enough for DejaVu Sans's lower case, digits and signs
PAD_X, PAD_Y = 0.05, 0.035  # in, inside a cell
ASCENT = 0.95  # font sizes from the top of a line to its baseline (the last line's is
# where matplotlib puts a text of several lines aligned at its baseline)
UNDER_HEADING = 1.3  # in: a heading starts a new page unless this much fits under it
FIRST_ROWS = 3  # a table starts on a new page unless its header and these rows fit
INK, GREY, RULE = "#1d1d1f", "#555555", "#bbbbbb"


@dataclass(frozen=True)
class Cell:
    """The text of one cell; `\\n` starts a new line."""

    text: str
    bold: bool = False
    colour: str = INK
    fill: str | None = None
    italic: bool = False
    size: float = BODY  # pt


@dataclass(frozen=True)
class Column:
    head: str  # may hold `\n`: a name over its unit
    width: float  # in
    right: bool = False  # right-aligned (numbers)


@dataclass(frozen=True)
class Row:
    """A row of cells, one per column from the first; the last spans the columns left.

    rule: a rule above the row (between claims, say); fill: a shade behind all of it.
    """

    cells: tuple[Cell, ...]
    rule: bool = False
    fill: str | None = None


def wrap(text: str, width: float, size: float = BODY) -> list[str]:
    """`text` in lines that fit `width` in at `size` pt, broken between words."""
    characters = max(1, math.floor(width * 72 / (size * AVERAGE_WIDTH)))
    lines = []
    for paragraph in text.split("\n"):
        lines += textwrap.wrap(paragraph, characters, break_on_hyphens=False) or [""]
    return lines


def _height(lines: int, size: float) -> float:
    """Inches that `lines` lines of text at `size` pt take, with a cell's padding."""
    return lines * size * LEADING / 72 + 2 * PAD_Y


Layout = tuple[float, list[list[str]]]  # a row's height, in, and each cell's lines


def _spans(columns: Sequence[Column], row: Row) -> list[tuple[float, float, bool]]:
    """(left edge, width, right-aligned) in inches of each cell of `row`."""
    x, spans = MARGIN, []
    for k in range(len(row.cells)):
        last = k == len(row.cells) - 1
        width = sum(c.width for c in columns[k:]) if last else columns[k].width
        spans.append((x, width, columns[k].right and not (last and k < len(columns) - 1)))
        x += width
    return spans


def _lay_out(columns: Sequence[Column], row: Row) -> Layout:
    """The row's height in inches and each cell's lines."""
    spans = _spans(columns, row)
    lines = [wrap(c.text, w - 2 * PAD_X, c.size) for c, (_, w, _) in zip(row.cells, spans)]
    size = max(c.size for c in row.cells)
    return _height(max(len(cell) for cell in lines), size), lines


class TextPages:
    """Pages being filled: `heading`, `paragraph` and `table` add blocks, in order;
    `pages` has every page, the last one too once the blocks are done."""

    def __init__(self) -> None:
        self.pages: list[Figure] = []
        self._y = 0.0  # in, from the top of the current page
        self._new_page()

    def _new_page(self) -> None:
        page = Figure(figsize=PAGE)
        FigureCanvasAgg(page)
        self.pages.append(page)
        self._y = MARGIN

    def _room(self, height: float) -> None:
        """Start a new page unless `height` in fit under what the page has."""
        if self._y + height > PAGE[1] - MARGIN and self._y > MARGIN:
            self._new_page()

    def _text(self, x: float, y: float, cell: Cell, lines: Sequence[str], right: bool) -> None:
        self.pages[-1].text(
            x,
            PAGE[1] - y - (ASCENT + LEADING * (len(lines) - 1)) * cell.size / 72,
            "\n".join(lines),
            transform=self.pages[-1].dpi_scale_trans,
            size=cell.size,
            weight="bold" if cell.bold else "normal",
            style="italic" if cell.italic else "normal",
            color=cell.colour,
            ha="right" if right else "left",
            va="baseline",
            linespacing=LEADING,
            parse_math=False,
        )

    def _rule(self, y: float, width: float = TEXT_WIDTH, colour: str = RULE) -> None:
        x = (MARGIN, MARGIN + width)
        self.pages[-1].add_artist(
            Line2D(x, (PAGE[1] - y,) * 2, transform=self.pages[-1].dpi_scale_trans,
                   color=colour, linewidth=0.6)
        )  # fmt: skip

    def _shade(self, x: float, y: float, width: float, height: float, colour: str) -> None:
        self.pages[-1].add_artist(
            Rectangle((x, PAGE[1] - y - height), width, height,
                      transform=self.pages[-1].dpi_scale_trans, facecolor=colour,
                      edgecolor="none", zorder=-1)
        )  # fmt: skip

    def heading(self, text: str, size: float = 13.0) -> None:
        """A heading, with room below it for at least a few lines of what it heads."""
        self._room(size * 1.6 / 72 + UNDER_HEADING)
        self._y += 0.08 if self._y > MARGIN else 0.0
        self._text(MARGIN, self._y, Cell(text, bold=True, size=size), [text], right=False)
        self._y += size * 1.6 / 72

    def paragraph(self, text: str, size: float = 9.0, colour: str = INK) -> None:
        """Running text across the page, wrapped."""
        lines = wrap(text, TEXT_WIDTH, size)
        height = len(lines) * size * LEADING / 72
        self._room(height)
        self._text(MARGIN, self._y, Cell(text, size=size, colour=colour), lines, right=False)
        self._y += height + 0.08

    def table(self, columns: Sequence[Column], rows: Sequence[Row]) -> None:
        """A table, its header bold over a rule, repeated on every page it runs onto."""
        width = sum(c.width for c in columns)
        head = Row(tuple(Cell(c.head, bold=True, colour=GREY) for c in columns))
        laid = [_lay_out(columns, row) for row in (head, *rows)]
        self._room(sum(height for height, _ in laid[: 1 + FIRST_ROWS]))
        self._row(columns, head, laid[0])
        self._rule(self._y, width, GREY)
        for row, layout in zip(rows, laid[1:]):
            if self._y + layout[0] > PAGE[1] - MARGIN:
                self._new_page()
                self._row(columns, head, laid[0])
                self._rule(self._y, width, GREY)
            if row.rule:
                self._rule(self._y, width)
            self._row(columns, row, layout)
        self._rule(self._y, width, GREY)
        self._y += 0.15

    def _row(self, columns: Sequence[Column], row: Row, layout: Layout) -> None:
        """Draw `row` at the current height, as `_lay_out` laid it out, and move under it."""
        height, lines = layout
        spans = _spans(columns, row)
        if row.fill:
            self._shade(MARGIN, self._y, sum(c.width for c in columns), height, row.fill)
        for cell, cell_lines, (x, width, right) in zip(row.cells, lines, spans):
            if cell.fill:
                self._shade(x, self._y, width, height, cell.fill)
            if not cell.text:
                continue
            at = x + width - PAD_X if right else x + PAD_X
            self._text(at, self._y + PAD_Y, cell, cell_lines, right)
        self._y += height
