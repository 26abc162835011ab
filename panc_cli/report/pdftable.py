"""Text pages of the PDF laid out as a document: headings, paragraphs and tables.

Blocks are placed top to bottom on A4 landscape pages (matplotlib figures, positions in
inches from the page's top left), and a new page starts when the next block, or the
next row of a table, does not fit; a heading is kept on the page of the table after it,
a page is made only for a block to go on (none is left blank), and each heading is
recorded as a bookmark (`Mark`, the PDF's outline). Cells, bold, coloured or shaded,
wrap to their column's width, measured in the font they are set in (matplotlib's
sans-serif, DejaVu Sans).

Text breaks between words, at spaces: an identifier such as `rms_e_theta_tail` is one
word, underscores and all. A column is widened to the widest word of its header, so
that a header never breaks inside one (unless the word is wider than a page's text). A
table too wide for the page then is split into column groups, each under its own
header with the table's key columns (a case's name) first: the fewest groups that fit,
as even as can be (13 columns of one width go 7 + 6, not 12 + 1). In a cell, a word
wider than its column is broken where it reaches the column's edge: text from a
results file may hold any word, and the page must still hold it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import lru_cache

from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

PAGE = (11.69, 8.27)  # in, A4 landscape
MARGIN = 0.55  # in, on every side of a text page
TEXT_WIDTH = PAGE[0] - 2 * MARGIN
BODY = 8.0  # pt, the size of table text
LEADING = 1.3  # a line's height, in font sizes
PAD_X, PAD_Y = 0.05, 0.035  # in, inside a cell
ASCENT = 0.95  # font sizes from the top of a line to its baseline (the last line's is
# where matplotlib puts a text of several lines aligned at its baseline)
HEADING_SPACE = 1.6  # a heading's height, in its font sizes
HEADING_GAP, PARAGRAPH_GAP = 0.08, 0.08  # in, above a heading (but a page's first), under
# a paragraph
FIRST_ROWS = 3  # a table starts on a new page unless its header and these rows fit
INK, GREY, RULE = "#1d1d1f", "#555555", "#bbbbbb"
_MEASURE_DPI = 72  # so that the measuring renderer's pixels are points
NARROWEST = 0.2  # em, narrower than any character of DejaVu Sans that takes room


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
    """A table's column. over: a label over it and the columns next to it with the same
    label (the metrics table a column comes from, where a page holds several)."""

    head: str  # may hold `\n`: a name over its unit
    width: float  # in
    right: bool = False  # right-aligned (numbers)
    over: str = ""


@dataclass(frozen=True)
class Row:
    """A row of cells, one per column from the first; the last spans the columns left.

    rule: a rule above the row (between claims, say); fill: a shade behind all of it.
    """

    cells: tuple[Cell, ...]
    rule: bool = False
    fill: str | None = None


@dataclass(frozen=True)
class Mark:
    """A bookmark: `title` at `level` (0: a section), at `y` in from the top of `page`
    (counted from 0)."""

    title: str
    level: int
    page: int
    y: float


@lru_cache(maxsize=1)
def _renderer() -> RendererAgg:
    return FigureCanvasAgg(Figure(dpi=_MEASURE_DPI)).get_renderer()


@lru_cache(maxsize=8192)
def _measure(text: str, font: FontProperties) -> float:
    width, _, _ = _renderer().get_text_width_height_descent(text, font, ismath=False)
    return width / _MEASURE_DPI


def _font(cell: Cell) -> FontProperties:
    """The font `cell` is set in (the family: rcParams', as when it is drawn)."""
    return FontProperties(
        size=cell.size,
        weight="bold" if cell.bold else "normal",
        style="italic" if cell.italic else "normal",
    )


def text_width(cell: Cell) -> float:
    """Inches that the widest line of `cell`'s text takes, set in its font."""
    font = _font(cell)
    return max(_measure(line, font) for line in cell.text.split("\n"))


def _widest_word(cell: Cell) -> float:
    """Inches that the widest word of `cell`'s text takes, set in its font."""
    font = _font(cell)
    return max((_measure(word, font) for word in cell.text.split()), default=0.0)


def _broken(word: str, width: float, font: FontProperties) -> list[str]:
    """`word`, wider than `width` in, in pieces that fit (each at least a character)."""
    # No piece is longer than if every character were NARROWEST wide: the halving below
    # measures pieces of that length at most (a word from a file may be any length).
    most = max(1, int(width * 72 / (font.get_size_in_points() * NARROWEST)))
    pieces: list[str] = []
    at = 0
    while at < len(word):
        short, long = 1, min(len(word) - at, most)  # the longest piece that fits, by halving
        while short < long:
            middle = (short + long + 1) // 2
            if _measure(word[at : at + middle], font) <= width:
                short = middle
            else:
                long = middle - 1
        pieces.append(word[at : at + short])
        at += short
    return pieces


def wrap(cell: Cell, width: float) -> list[str]:
    """`cell`'s text in lines that fit `width` in, broken between words only (a word
    wider than `width` alone is broken, where it reaches the edge)."""
    font = _font(cell)
    space = _measure(" ", font)
    lines = []
    for paragraph in cell.text.split("\n"):
        line: list[str] = []
        used = 0.0
        for word in paragraph.split():
            wide = _measure(word, font)
            if line and used + space + wide <= width:
                line.append(word)
                used += space + wide
                continue
            if line:
                lines.append(" ".join(line))
            pieces = _broken(word, width, font) if wide > width else [word]
            lines += pieces[:-1]
            line, used = [pieces[-1]], _measure(pieces[-1], font)
        lines.append(" ".join(line))
    return lines


def _height(lines: int, size: float, pad: float = PAD_Y) -> float:
    """Inches that `lines` lines of text at `size` pt take, with `pad` in above and below."""
    return lines * size * LEADING / 72 + 2 * pad


# A row's height, in, each cell's lines, and the padding above and below them, in.
Layout = tuple[float, list[list[str]], float]


def _spans(columns: Sequence[Column], row: Row) -> list[tuple[float, float, bool]]:
    """(left edge, width, right-aligned) in inches of each cell of `row`."""
    x, spans = MARGIN, []
    for k in range(len(row.cells)):
        last = k == len(row.cells) - 1
        width = sum(c.width for c in columns[k:]) if last else columns[k].width
        spans.append((x, width, columns[k].right and not (last and k < len(columns) - 1)))
        x += width
    return spans


def _lay_out(columns: Sequence[Column], row: Row, pad: float = PAD_Y) -> Layout:
    """The row's height in inches and each cell's lines, `pad` in above and below."""
    spans = _spans(columns, row)
    lines = [wrap(c, w - 2 * PAD_X) for c, (_, w, _) in zip(row.cells, spans)]
    size = max(c.size for c in row.cells)
    return _height(max(len(cell) for cell in lines), size, pad), lines, pad


def _head(column: Column) -> Cell:
    return Cell(column.head, bold=True, colour=GREY)


def _widened(column: Column) -> Column:
    """`column`, widened to the widest word of its header (so that no word of it breaks),
    but no wider than the text of a page."""
    width = min(TEXT_WIDTH, max(column.width, _widest_word(_head(column)) + 2 * PAD_X))
    return replace(column, width=width)


def column_groups(widths: Sequence[float], room: float) -> list[range]:
    """`widths` (in) cut into the fewest runs of columns whose widths add up to at most
    `room` in, and of those cuts, the most even: the least sum of the runs' squared
    widths (the runs before fuller than those after, where they could go either way).

    A column wider than `room` is a run of its own.
    """
    ends = [0.0]
    for width in widths:
        ends.append(ends[-1] + width)

    def run(i: int, j: int) -> float:
        return ends[j] - ends[i]

    def fits(i: int, j: int) -> bool:  # a single column always "fits": it has to go
        return j - i == 1 or run(i, j) <= room + 1e-9

    fewest, start = 0, 0
    while start < len(widths):  # the greedy cut has the fewest runs
        end = start + 1
        while end < len(widths) and fits(start, end + 1):
            end += 1
        fewest, start = fewest + 1, end
    # cost[k][j]: the least sum of squared widths of the first j columns in k runs; cut:
    # where the last of those runs starts.
    n, inf = len(widths), float("inf")
    cost = [[inf] * (n + 1) for _ in range(fewest + 1)]
    cut = [[0] * (n + 1) for _ in range(fewest + 1)]
    cost[0][0] = 0.0
    for k in range(1, fewest + 1):
        for j in range(1, n + 1):
            for i in range(k - 1, j):
                # <=, to rounding: of equal cuts, the last run starts latest (the first
                # are fuller)
                total = cost[k - 1][i] + run(i, j) ** 2
                if fits(i, j) and total <= cost[k][j] + 1e-9:
                    cost[k][j], cut[k][j] = total, i
    runs, j = [], n
    for k in range(fewest, 0, -1):
        runs.append(range(cut[k][j], j))
        j = cut[k][j]
    return runs[::-1]


def _cells_in(row: Row, kept: Sequence[int]) -> Row:
    """`row` as it reads in the columns `kept` (ascending) of its table: the cell of each,
    the last of them the cell that spans the rest."""
    cells = []
    for k in kept:
        cells.append(row.cells[min(k, len(row.cells) - 1)])
        if k >= len(row.cells) - 1:
            break
    return Row(tuple(cells), row.rule, row.fill)


def _spread(columns: Sequence[Column], widest: float) -> list[Column]:
    """`columns` widened evenly to fill the text width, none beyond `widest` in (nor
    narrowed)."""
    extra = (TEXT_WIDTH - sum(c.width for c in columns)) / len(columns)
    return [replace(c, width=max(c.width, min(c.width + extra, widest))) for c in columns]


class TextPages:
    """Pages being filled: `heading`, `paragraph` and `table` add blocks, in order, and
    `new_page` starts the next block on a page of its own; `pages` has every page and
    `marks` every heading's bookmark, in order."""

    def __init__(self) -> None:
        self.pages: list[Figure] = []
        self.marks: list[Mark] = []
        self._y = MARGIN  # in, from the top of the current page
        self._fresh = True  # the next block starts a new page
        # The headings, and the paragraphs after them, that wait for the next table: the
        # height each takes, in, and what places it.
        self._waiting: list[tuple[float, Callable[[], None]]] = []

    def new_page(self) -> None:
        """Start the next block on a new page (a section's first), once what waits is
        placed."""
        self.finish()
        self._fresh = True

    def _new_page(self) -> None:
        page = Figure(figsize=PAGE)
        FigureCanvasAgg(page)
        self.pages.append(page)
        self._y = MARGIN
        self._fresh = False

    def _room(self, height: float) -> None:
        """Place the blocks waiting for this one, on a new page unless they and the
        `height` in of this block's first part fit under what the page has."""
        height += sum(taken for taken, _ in self._waiting)
        if self._fresh or (self._y + height > PAGE[1] - MARGIN and self._y > MARGIN):
            self._new_page()
        for _, place in self._waiting:
            place()
        self._waiting = []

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

    def _rule(
        self, y: float, width: float = TEXT_WIDTH, colour: str = RULE, x: float = MARGIN
    ) -> None:
        self.pages[-1].add_artist(
            Line2D((x, x + width), (PAGE[1] - y,) * 2, transform=self.pages[-1].dpi_scale_trans,
                   color=colour, linewidth=0.6)
        )  # fmt: skip

    def _shade(self, x: float, y: float, width: float, height: float, colour: str) -> None:
        self.pages[-1].add_artist(
            Rectangle((x, PAGE[1] - y - height), width, height,
                      transform=self.pages[-1].dpi_scale_trans, facecolor=colour,
                      edgecolor="none", zorder=-1)
        )  # fmt: skip

    def heading(
        self, text: str, size: float = 13.0, level: int = 0, marks: Sequence[str] | None = None
    ) -> None:
        """A heading, placed with the next table (and the paragraphs before it); bookmarked
        at `level` as `marks` (default: its text)."""
        cell = Cell(text, bold=True, size=size)
        titles = (text,) if marks is None else tuple(marks)

        def place() -> None:
            self._y += HEADING_GAP if self._y > MARGIN else 0.0
            self.marks += [Mark(t, level, len(self.pages) - 1, self._y) for t in titles]
            self._text(MARGIN, self._y, cell, [text], right=False)
            self._y += size * HEADING_SPACE / 72

        self._waiting.append((HEADING_GAP + size * HEADING_SPACE / 72, place))

    def paragraph(self, text: str, size: float = 9.0, colour: str = INK) -> None:
        """Running text across the page, wrapped; after a heading, it waits with it for
        the next table."""
        cell = Cell(text, size=size, colour=colour)
        lines = wrap(cell, TEXT_WIDTH)
        height = len(lines) * size * LEADING / 72

        def place() -> None:
            self._text(MARGIN, self._y, cell, lines, right=False)
            self._y += height + PARAGRAPH_GAP

        if self._waiting:
            self._waiting.append((height + PARAGRAPH_GAP, place))
        else:
            self._room(height)
            place()

    def table(
        self,
        columns: Sequence[Column],
        rows: Sequence[Row],
        key: int = 1,
        widest: float = 0.0,
        pad: float = PAD_Y,
    ) -> None:
        """A table, its header bold over a rule, repeated on every page it runs onto (no
        header where every column's head is empty).

        Too wide for the page, it is set as column groups one under the other, each
        with the first `key` columns. widest: in, each group's columns are widened
        evenly to fill the page, up to this width (0: as they are). pad: in, above and
        below the text of each row.
        """
        columns = [_widened(c) for c in columns]
        keys = list(range(min(key, len(columns))))
        room = TEXT_WIDTH - sum(columns[k].width for k in keys)
        # a column wider than the room beside the keys (a name from a file) is narrowed to it
        columns[len(keys) :] = [replace(c, width=min(c.width, room)) for c in columns[len(keys) :]]
        rest = [c.width for c in columns[len(keys) :]]
        runs = column_groups(rest, room) if sum(rest) > room + 1e-9 else [range(len(rest))]
        for run in runs:
            kept = keys + [len(keys) + k for k in run]
            chosen = [columns[k] for k in kept]
            self._table(_spread(chosen, widest) if widest else chosen, kept, rows, pad)

    def _table(
        self, columns: Sequence[Column], kept: Sequence[int], rows: Sequence[Row], pad: float
    ) -> None:
        """The rows of a table in its columns `kept` (`columns`: those columns)."""
        width = sum(c.width for c in columns)
        head = Row(tuple(_head(c) for c in columns))
        rows = [_cells_in(row, kept) for row in rows]
        laid = [_lay_out(columns, head)] + [_lay_out(columns, row, pad) for row in rows]
        if not any(c.head for c in columns):
            laid[0] = (0.0, [], PAD_Y)  # no header
        over = self._over_height(columns)
        self._room(over + sum(height for height, _, _ in laid[: 1 + FIRST_ROWS]))
        self._header(columns, head, laid[0])
        for row, layout in zip(rows, laid[1:]):
            if self._y + layout[0] > PAGE[1] - MARGIN:
                self._new_page()
                self._header(columns, head, laid[0])
            if row.rule:
                self._rule(self._y, width)
            self._row(columns, row, layout)
        self._rule(self._y, width, GREY)
        self._y += 0.15

    @staticmethod
    def _over_height(columns: Sequence[Column]) -> float:
        return _height(1, BODY) if any(c.over for c in columns) else 0.0

    def _header(self, columns: Sequence[Column], head: Row, layout: Layout) -> None:
        """The columns' labels `over` (each over its run of columns, ruled), then their
        heads over a rule."""
        if any(c.over for c in columns):
            x = MARGIN
            for k, column in enumerate(columns):
                first = k == 0 or columns[k - 1].over != column.over
                if column.over and first:
                    run = 0.0
                    for after in columns[k:]:
                        if after.over != column.over:
                            break
                        run += after.width
                    label = Cell(column.over, bold=True)
                    lines = wrap(label, run - 2 * PAD_X)[:1]
                    self._text(x + PAD_X, self._y + PAD_Y, label, lines, right=False)
                    self._rule(self._y + _height(1, BODY), run - 2 * PAD_X, GREY, x + PAD_X)
                x += column.width
            self._y += self._over_height(columns)
        if layout[1]:
            self._row(columns, head, layout)
        self._rule(self._y, sum(c.width for c in columns), GREY)

    def _row(self, columns: Sequence[Column], row: Row, layout: Layout) -> None:
        """Draw `row` at the current height, as `_lay_out` laid it out, and move under it."""
        height, lines, pad = layout
        spans = _spans(columns, row)
        if row.fill:
            self._shade(MARGIN, self._y, sum(c.width for c in columns), height, row.fill)
        for cell, cell_lines, (x, width, right) in zip(row.cells, lines, spans):
            if cell.fill:
                self._shade(x, self._y, width, height, cell.fill)
            if not cell.text:
                continue
            at = x + width - PAD_X if right else x + PAD_X
            self._text(at, self._y + pad, cell, cell_lines, right)
        self._y += height

    def finish(self) -> None:
        """Place the blocks still waiting (whose table never came)."""
        if self._waiting:
            self._room(0.0)
