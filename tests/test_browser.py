"""The report in a real browser: Debian's Chromium, driven by playwright (issue 25, item 6).

The page is opened as a file (file://), every other request refused by the test, so
that it must be self-contained. Once BokehJS has drawn every figure (`pancReady`), it is
checked as a user meets it in a 1280 px window: no console error, uncaught exception or
request; `pancPlots` holding one Plot a panel; every panel's canvas drawn, read from
a screenshot's pixels; the pointer over a panel in time writing "t = ..." into its
figure's readout; a legend button hiding its series in every panel, a second click
showing them; Ctrl + wheel over a panel zooming it (in a figure in time, every panel of
it), a wheel without Ctrl scrolling the page and zooming nothing; in-page links landing
on their element. Printed to A4 PDF from that window, each figure is whole on one page
(its title and its caption on the same page, read from the PDF's text) and kept from
breaking (break-inside: avoid); a figure too wide is found at 1280 px and at 390 px,
between which the printed width lies. Made 390 px wide, the window shows no sideways
scroll, each figure's panels stacked one a row and every canvas redrawn for its panel's
width. A page is opened once for all of it (the paper run's is slow to draw). The
printed PDF, the first figure at 390 px and any blank panel's pixels are kept in the
test's temporary folder, and a failure names them. `.ci/run` installs Chromium with
apt-get where /usr/bin/chromium is missing.
"""

from __future__ import annotations

import io
import os
import re
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pytest
from conftest import short_text, write_run
from PIL import Image
from playwright.sync_api import Browser, Page, Route, sync_playwright
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from panc_cli.config import parse_experiment
from panc_cli.report import render_report
from panc_cli.report.spec import TIME_LABEL
from panc_cli.signals import SIGNALS

CHROMIUM = os.environ.get("PANC_CHROMIUM", "/usr/bin/chromium")
# Headless, and none of Chromium's own connections (they would be refused offline).
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
LAPTOP, PHONE = 1280, 390  # px, the window's widths
HEIGHT = 900  # px, of the window
SHOT_HEIGHT = 3000  # px, of the window while its panels are photographed: fewer shots
# A drawn panel has more distinct colours than MIN_COLOURS and at least MIN_INKED of its
# pixels not white (the paper run's have 170 colours or more and 3.7 % or more inked;
# a blank one has 1 and 0 %).
MIN_COLOURS, MIN_INKED = 16, 0.01
WAIT_MS = 1_500  # how long an interaction's effect is waited for
# On a page broken on purpose, where the effect the checks wait for never comes: shorter.
BROKEN_WAIT_MS = 400
WAIT = {"ms": WAIT_MS}  # the wait of the page being checked (`browser_problems`)
PDF_MARGIN = {side: "1cm" for side in ("top", "bottom")}
READY_MS = 180_000  # how long every figure may take to be drawn

# "" once every figure is drawn, else what went wrong.
READY = """ms => window.pancReady === undefined ? "the page has no window.pancReady" :
  Promise.race([window.pancReady.then(() => ""), new Promise(done =>
    setTimeout(() => done(`its figures were not drawn within ${ms} ms (pancReady)`), ms))])
  .catch(error => `drawing its figures failed (pancReady): ${error}`)"""

# Every figure: [id, its title, its panels' ids, the types of its models in pancPlots,
# whether each of its Plots has a time axis, its legend's series tags].
FIGURES = """time => [...document.querySelectorAll('figure')].map(f => {
  const models = window.pancPlots && window.pancPlots[f.id] || [];
  return [f.id, f.querySelector('.ftitle').textContent,
    [...f.querySelectorAll('.panel')].map(p => p.id), models.map(m => m.type),
    models.filter(m => m.type === 'Plot').map(p => p.below.some(a => a.axis_label === time)),
    [...f.querySelectorAll('.legend button[data-series]')].map(b => b.dataset.series)];
})"""
# The figure `fig` scrolled to the top of the window, then the boxes of every panel
# wholly in the window: [id, left, top, width, height] in the window's pixels.
PANELS_IN_VIEW = """fig => new Promise(done => {
  document.getElementById(fig).scrollIntoView();
  requestAnimationFrame(() => requestAnimationFrame(() => done(
    [...document.querySelectorAll('.panel')].map(p => [p.id, p.getBoundingClientRect()])
      .filter(([, b]) => b.top >= 0 && b.bottom <= innerHeight)
      .map(([id, b]) => [id, b.left, b.top, b.width, b.height]))));
})"""
# Whether the page finds panel `id` at (x, y) of the window.
PANEL_AT = """([id, x, y]) => {
  const found = document.elementFromPoint(x, y);
  return found !== null && found.closest('.panel') !== null && found.closest('.panel').id === id;
}"""
PLOTS = "window.pancPlots[fig].filter(m => m.type === 'Plot')"
# The `<style>` elements of the page and of every shadow root in it that hold no rule:
# the page keeps BokehJS's empty sheets out (panc_cli/report/html.py), since each one
# makes every style update dearer.
EMPTY_SHEETS = """() => {
  let empty = 0;
  const roots = [document];
  while (roots.length) {
    const root = roots.pop();
    for (const style of root.querySelectorAll('style')) if (style.textContent === '') empty++;
    for (const element of root.querySelectorAll('*')) {
      if (element.shadowRoot) roots.push(element.shadowRoot);
    }
  }
  return empty;
}"""
# [start, end] of the x range of each Plot of figure `fig`.
X_RANGES = f"fig => {PLOTS}.map(p => [p.x_range.start, p.x_range.end])"
# Whether each renderer tagged `tag` in the Plots of figure `fig` is visible.
TAGGED = f"([fig, tag]) => {PLOTS}.flatMap(p => p.renderers.filter(r => r.tags.includes(tag)))"
TAGGED_VISIBLE = f"a => ({TAGGED})(a).map(r => r.visible)"
# The tags of every series drawn in figure `fig`'s Plots.
TAGS = f"fig => {PLOTS}.flatMap(p => p.renderers.flatMap(r => r.tags))"
# Each panel whose canvas is not drawn for its width: [id, its width, the canvas's
# drawn width or null] (the canvas is in BokehJS's shadow roots).
UNFITTED = """() => {
  const canvas = node => {
    for (const e of node.querySelectorAll('*')) {
      if (e.tagName === 'CANVAS') return e;
      const inner = e.shadowRoot && canvas(e.shadowRoot);
      if (inner) return inner;
    }
    return null;
  };
  return [...document.querySelectorAll('.panel')].map(p => {
    const c = canvas(p);
    return [p.id, p.getBoundingClientRect().width, c && c.width / devicePixelRatio];
  }).filter(([, width, drawn]) => drawn === null || Math.abs(width - drawn) > 1);
}"""
# Two frames drawn, and a tenth of a second: what a new window size has BokehJS redraw
# (in its resize observers, before the frames) is done.
FRAMES = """() => new Promise(done => requestAnimationFrame(() =>
  requestAnimationFrame(() => setTimeout(done, 100))))"""
# Every figure's box, with its panels' (which may overflow it), in the page's
# coordinates: [id, left, right, width, height, each panel's left].
FIGURE_BOXES = """() => [...document.querySelectorAll('figure')].map(f => {
  const panels = [...f.querySelectorAll('.panel')].map(e => e.getBoundingClientRect());
  const boxes = [f.getBoundingClientRect(), ...panels];
  const left = Math.min(...boxes.map(b => b.left)), right = Math.max(...boxes.map(b => b.right));
  const height = Math.min(...boxes.map(b => b.height));
  return [f.id, left + scrollX, right + scrollX, right - left, height, panels.map(b => b.left)];
})"""
# Each in-page link: [href, whether its target exists, the target's top after following].
LINK_TARGETS = """async () => {
  const found = [];
  for (const a of document.querySelectorAll('a[href^="#"]')) {
    const id = decodeURIComponent(a.getAttribute('href').slice(1));
    const target = document.getElementById(id);
    if (!target) { found.push([a.getAttribute('href'), false, null, 0]); continue; }
    a.click();
    await new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)));
    const bottom = scrollY + innerHeight >= document.documentElement.scrollHeight - 1;
    found.push([a.getAttribute('href'), true, target.getBoundingClientRect().top, bottom]);
  }
  return found;
}"""
BREAK_INSIDE = """() => [...document.querySelectorAll('figure')]
  .map(f => [f.id, getComputedStyle(f).breakInside])"""


class Figure(NamedTuple):
    """A figure as the page shows it (FIGURES)."""

    id: str
    title: str
    panels: list[str]
    models: list[str]  # the types of its models in pancPlots, in order
    in_time: list[bool]  # of each of its Plots: whether its x axis is time
    tags: list[str]  # of its legend's entries

    @property
    def time(self) -> bool:
        """Whether every panel of it shares the time axis."""
        return bool(self.in_time) and all(self.in_time)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    assert Path(CHROMIUM).exists(), (
        f"{CHROMIUM} is missing: apt-get install -y chromium (.ci/run does), or set "
        "PANC_CHROMIUM to a Chromium binary"
    )
    with sync_playwright() as driver:
        launched = driver.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield launched
        launched.close()


def open_page(browser: Browser, html: Path) -> tuple[Page, list[str], str]:
    """`html` opened at LAPTOP px, every request but the file's own refused, once every
    figure is drawn (`pancReady`): the page, the list its console errors, uncaught
    exceptions and refused requests are written to from its opening on, and why its
    figures were not drawn ("" if they were)."""
    page = browser.new_page(viewport={"width": LAPTOP, "height": HEIGHT})
    errors: list[str] = []

    def only_the_file(route: Route) -> None:
        if route.request.url == html.as_uri():
            route.continue_()
        else:
            errors.append(f"the page asked for {route.request.url} (refused)")
            route.abort()

    page.route("**/*", only_the_file)
    page.on(
        "console",
        lambda m: errors.append(f"console error: {m.text}") if m.type == "error" else None,
    )
    page.on("pageerror", lambda error: errors.append(f"uncaught: {error}"))
    page.goto(html.as_uri())
    return page, errors, page.evaluate(READY, READY_MS)


def waited(page: Page, script: str, arg: Any = None) -> bool:
    """Whether `script(arg)` became true within the page's wait (WAIT)."""
    try:
        page.wait_for_function(script, arg=arg, timeout=WAIT["ms"])
    except PlaywrightTimeout:
        return False
    return True


def model_problems(page: Page, figures: list[Figure]) -> list[str]:
    """pancPlots holds each figure's Plots, one a panel in order, and each legend
    entry's series are among their renderers."""
    problems = [] if figures else ["the page has no figure"]
    for figure in figures:
        if figure.models != ["Plot"] * len(figure.panels):
            problems.append(
                f"pancPlots[{figure.id}] holds [{', '.join(figure.models)}] for its "
                f"{len(figure.panels)} panels"
            )
        drawn = set(page.evaluate(TAGS, figure.id)) if "Plot" in figure.models else set()
        problems += [
            f"legend entry {tag} of {figure.id} names no series of its plots"
            for tag in figure.tags
            if tag not in drawn
        ]
    return problems


def sheet_problems(page: Page) -> list[str]:
    """No empty `<style>` in the drawn page, its shadow roots included."""
    empty = page.evaluate(EMPTY_SHEETS)
    return [f"the drawn page holds {empty} empty <style> elements"] if empty else []


def inked(pixels: np.ndarray) -> tuple[int, float]:
    """(distinct colours, share of pixels not white) of RGB pixels, shape (..., 3)."""
    rgb = pixels.reshape(-1, 3).astype(np.uint32)
    packed = rgb[:, 0] << 16 | rgb[:, 1] << 8 | rgb[:, 2]
    return len(np.unique(packed)), float(np.mean(packed != 0xFFFFFF))


def blank_problems(page: Page, figures: list[Figure], shots: Path) -> list[str]:
    """Every panel's canvas drawn, read from screenshots of the window made SHOT_HEIGHT
    tall, a figure at its top at a time, until every panel was seen whole; a blank
    panel's pixels are kept in `shots`."""
    page.set_viewport_size({"width": LAPTOP, "height": SHOT_HEIGHT})
    problems = []
    unseen = {panel for figure in figures for panel in figure.panels}
    for figure in figures:
        if not unseen.intersection(figure.panels):
            continue
        boxes = page.evaluate(PANELS_IN_VIEW, figure.id)
        shot = np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))
        for panel, left, top, width, height in boxes:
            if panel not in unseen:
                continue
            unseen.discard(panel)
            pixels = shot[round(top) : round(top + height), round(left) : round(left + width)]
            colours, share = inked(pixels)
            if colours <= MIN_COLOURS or share < MIN_INKED:
                kept = shots / f"{panel}.png"
                Image.fromarray(pixels).save(kept)
                problems.append(
                    f"panel {panel} is blank: {colours} colours, {share:.1%} of it not "
                    f"white ({kept})"
                )
    problems += [f"panel {panel} was never seen whole" for panel in sorted(unseen)]
    page.set_viewport_size({"width": LAPTOP, "height": HEIGHT})
    return problems


def point_at(page: Page, panel: str) -> None:
    """The pointer moved to the middle of `panel`, scrolled into view, once the page
    finds the panel there (a figure just scrolled into view is drawn a frame later:
    content-visibility)."""
    page.locator(f"#{panel}").scroll_into_view_if_needed()
    box = page.locator(f"#{panel}").bounding_box()
    assert box is not None, panel
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    waited(page, PANEL_AT, [panel, x, y])
    page.mouse.move(x - 5, y)  # straight there, over no other panel
    page.mouse.move(x, y)


def zoom_problems(page: Page, figure: Figure) -> list[str]:
    """A wheel without Ctrl over the figure's first panel scrolls the page and zooms
    nothing; Ctrl + wheel zooms it in x, and every other panel with it if the figure
    is in time."""
    panel = figure.panels[0]
    before = page.evaluate(X_RANGES, figure.id)
    point_at(page, panel)
    top = page.evaluate("scrollY")
    page.mouse.wheel(0, 120)
    problems = []
    if not waited(page, "top => scrollY !== top", top):
        problems.append(f"a wheel over {panel} did not scroll the page")
    if page.evaluate(X_RANGES, figure.id) != before:
        problems.append(f"a wheel without Ctrl over {panel} zoomed it")
    point_at(page, panel)
    page.keyboard.down("Control")
    page.mouse.wheel(0, -240)
    page.keyboard.up("Control")
    moved = f"([fig, was]) => String(({X_RANGES})(fig)[0]) !== String(was)"
    if not waited(page, moved, [figure.id, before[0]]):
        problems.append(f"Ctrl + wheel over {panel} left its x range at {before[0]}")
    after = page.evaluate(X_RANGES, figure.id)
    if figure.time:
        problems += [
            f"Ctrl + wheel over {panel} moved its x range to {after[0]}, {other}'s to {ranged}"
            for other, ranged in zip(figure.panels[1:], after[1:])
            if ranged != after[0]
        ]
    return problems


def legend_problems(page: Page, figure: Figure) -> list[str]:
    """A click on the figure's first legend entry hides its series in every panel, and
    a second click shows them again."""
    if not figure.tags:
        return [f"figure {figure.id} has no legend entry to click"]
    tag = figure.tags[0]
    if page.evaluate(TAGGED_VISIBLE, [figure.id, tag]) == []:
        return [f"no series of {figure.id} is tagged {tag}"]
    button = page.locator(f'button[data-series="{tag}"]')
    problems = []
    for click, shown in (("a click", False), ("a second click", True)):
        button.click()
        every = f"a => ({TAGGED_VISIBLE})(a).every(v => v === {str(shown).lower()})"
        if not waited(page, every, [figure.id, tag]):
            visible = page.evaluate(TAGGED_VISIBLE, [figure.id, tag])
            problems.append(f"after {click} on legend entry {tag}, its series' visible: {visible}")
        if button.get_attribute("aria-pressed") != str(shown).lower():
            problems.append(
                f"after {click} on legend entry {tag}, its aria-pressed is not {shown}"
            )
    return problems


def readout_problems(page: Page, figure: Figure) -> list[str]:
    """The pointer over the figure's last panel writes the time there into its readout."""
    readout = f"{figure.id}-readout"
    point_at(page, figure.panels[-1])
    if waited(page, "id => document.getElementById(id).textContent.includes('t =')", readout):
        return []
    said = page.locator(f"#{readout}").text_content()
    return [f"the pointer over {figure.panels[-1]} left {readout} saying {said!r}"]


def layout_problems(page: Page, width: int) -> list[str]:
    """What is wrong with the page's layout at this window width, if anything: sideways
    scrolling, a figure or panel out of the page, a canvas not drawn for its panel's
    width, and (on a phone) panels side by side."""
    problems = []
    page_width = page.evaluate("document.documentElement.clientWidth")
    scroll_width = page.evaluate("document.documentElement.scrollWidth")
    if scroll_width > page_width:
        problems.append(f"the page scrolls sideways: {scroll_width} px wide in {page_width} px")
    for fig_id, left, right, box_width, box_height, lefts in page.evaluate(FIGURE_BOXES):
        if box_width <= 0 or box_height <= 0:
            problems.append(f"figure {fig_id} has an empty box ({box_width} x {box_height})")
        if left < 0 or right > page_width + 0.5:
            problems.append(f"figure {fig_id} spans {left:.0f}..{right:.0f} px of {page_width}")
        if width == PHONE and lefts and max(lefts) - min(lefts) > 0.5:
            problems.append(
                f"figure {fig_id}'s panels are not stacked: their lefts are "
                + ", ".join(f"{x:.0f}" for x in lefts)
            )
    problems += [
        f"panel {panel} is {box:.0f} px wide, its canvas "
        + ("missing" if drawn is None else f"drawn for {drawn:.0f} px")
        for panel, box, drawn in page.evaluate(UNFITTED)
    ]
    return [f"at {width} px: {p}" for p in problems]


def link_problems(page: Page) -> list[str]:
    problems = []
    for href, exists, top, at_bottom in page.evaluate(LINK_TARGETS):
        if not exists:
            problems.append(f"link {href} leads to no element")
        elif abs(top) > 2 and not at_bottom:
            problems.append(f"link {href} does not land on its element (it is {top:.0f} px down)")
    return problems


def letters(text: str) -> str:
    """Only the ASCII letters and digits of `text`, which a PDF's text gives back."""
    return re.sub(r"[^A-Za-z0-9]", "", text)


def print_problems(page: Page, figures: list[Figure], pdf: Path) -> list[str]:
    """Print to A4 PDF as the window stands: each figure whole on one page, from its
    title to its caption, which ends "(<figure id>).", read from the PDF's text."""
    pdf.write_bytes(page.pdf(format="A4", margin=PDF_MARGIN))
    text = subprocess.run(
        ["pdftotext", str(pdf), "-"], capture_output=True, text=True, check=True
    ).stdout
    pages = text.split("\f")[:-1]  # the text ends with a page's end
    problems = [] if len(pages) > 1 else [f"printed, {pdf} has {len(pages)} pages"]
    for figure in figures:
        tops = [
            n + 1
            for n, page_text in enumerate(pages)
            if letters(figure.title) in letters(page_text)
        ]
        ends = [
            n + 1
            for n, page_text in enumerate(pages)
            if f"({figure.id})." in re.sub(r"\s", "", page_text)
        ]
        if len(tops) != 1 or tops != ends:
            problems.append(
                f"printed, figure {figure.id} has its title on pages {tops}, its caption on {ends}"
            )
    return problems


def break_problems(page: Page) -> list[str]:
    """Each figure kept from breaking across printed pages. Last: the page is left in
    the print medium."""
    page.emulate_media(media="print")
    return [
        f"printed, figure {fig_id} may break across pages ({keep})"
        for fig_id, keep in page.evaluate(BREAK_INSIDE)
        if keep != "avoid"
    ]


def browser_problems(
    browser: Browser, html: Path, shots: Path, wait_ms: float = WAIT_MS
) -> tuple[list[str], list[Path]]:
    """Every check of the module's docstring on `html`, each effect waited for `wait_ms`
    at most: (problems, files kept)."""
    WAIT["ms"] = wait_ms
    try:
        return _problems(browser, html, shots)
    finally:
        WAIT["ms"] = WAIT_MS


def _problems(browser: Browser, html: Path, shots: Path) -> tuple[list[str], list[Path]]:
    page, errors, not_ready = open_page(browser, html)
    if not_ready:  # nothing more to check
        page.close()
        return [not_ready, *errors], []
    figures = [Figure(*row) for row in page.evaluate(FIGURES, TIME_LABEL)]
    problems = model_problems(page, figures) + sheet_problems(page)
    problems += blank_problems(page, figures, shots)
    problems += link_problems(page) + layout_problems(page, LAPTOP)
    drawn = [f for f in figures if "Plot" in f.models]
    in_time = [f for f in drawn if f.time and len(f.panels) > 1]
    if in_time:  # the pointer first, on its readout: nothing of the figure read before
        problems += readout_problems(page, in_time[0]) + legend_problems(page, in_time[0])
        problems += zoom_problems(page, in_time[0])
    else:
        problems.append("the page has no figure of 2 panels in time to point at and zoom")
    problems += [p for f in [f for f in drawn if not f.time][:1] for p in zoom_problems(page, f)]
    kept = [shots / f"{html.stem}-printed.pdf", shots / f"{html.stem}-first-figure-{PHONE}px.png"]
    problems += print_problems(page, figures, kept[0])
    page.set_viewport_size({"width": PHONE, "height": HEIGHT})
    page.evaluate(FRAMES)  # BokehJS redraws every panel for its new width meanwhile
    waited(page, f"() => ({UNFITTED})().length === 0")
    problems += layout_problems(page, PHONE)
    page.locator(f"#{figures[0].id}").screenshot(path=kept[1])
    problems += break_problems(page)
    page.close()
    return errors + problems, kept


def assert_reads_well(browser: Browser, html: Path, shots: Path) -> None:
    problems, kept = browser_problems(browser, html, shots)
    assert problems == [], "\n".join([*problems, "kept: " + ", ".join(map(str, kept))])


def one_second(grid: str) -> str:
    """The paper's experiment file over 1 s, its grid section `grid`."""
    text = re.sub(r"\ngrid:.*?\n\n", f"\n{grid}\n\n", short_text(1.0), flags=re.S)
    assert grid in text
    return text


def report_of(text: str, folder: Path) -> Path:
    """The page of the report of a run of experiment file `text`, made in `folder`."""
    results = write_run(parse_experiment(text, "browser.yaml"), folder / "results")
    (page,) = render_report(results, folder / "report", ["html"])
    return page


ONE_CASE = one_second("grid: {scenario: [disturbed], knc: [neural], torque: [tnc]}")
ONE_GROUP = "disturbed-neural"  # the figures' group of ONE_CASE
# Two cases diverge within their first steps, the third (given a far bound) runs on.
DIVERGING = (
    one_second("grid: {scenario: [nominal], knc: [plain], torque: [ctc, nnc, tnc]}")
    .replace("divergence_bound: 1000.0", "divergence_bound: 0.05")
    .replace(
        "overrides: {}",
        "overrides: {nominal-plain-nnc: {simulation: {divergence_bound: 1000.0}}}",
    )
)
# 2 sweep points x 2 worlds of 2 cases over 0.5 s, every signal kept: the study's
# figures over its worlds are drawn, and those of its reported world.
STUDY = one_second("grid: {scenario: [nominal], knc: [neural], torque: [ctc, tnc]}").replace(
    "duration: 1.0", "duration: 0.5"
) + (
    "study:\n  sweep:\n    controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0]]\n  samples: 2\n"
    "  seed: 5\n  vary:\n    robot.mass: {uniform: {low: 21.0, high: 25.0}}\n"
    f"  store: [{', '.join(s.name for s in SIGNALS)}]\n"
)


@pytest.fixture(scope="module")
def one_case_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return report_of(ONE_CASE, tmp_path_factory.mktemp("one-case"))


@pytest.mark.slow
def test_the_paper_report_in_a_browser(
    browser: Browser, paper_report: tuple[Path, Path], tmp_path: Path
) -> None:
    assert_reads_well(browser, paper_report[0], tmp_path)


def test_the_report_of_one_case_in_a_browser(
    browser: Browser, one_case_report: Path, tmp_path: Path
) -> None:
    assert_reads_well(browser, one_case_report, tmp_path)


@pytest.mark.parametrize(
    ("text", "shown"),
    [(DIVERGING, '<section class="problems" id="not-ok">'), (STUDY, '<figure id="fig-study-')],
    ids=["diverged cases", "a study"],
)
def test_a_small_report_in_a_browser(
    browser: Browser, text: str, shown: str, tmp_path: Path
) -> None:
    """The report of a run whose cases diverged (its list of them shown), and of a study
    (its figures over the worlds shown, and its world's)."""
    page = report_of(text, tmp_path)
    assert shown in page.read_text() and '<figure id="fig-xy-' in page.read_text()
    assert_reads_well(browser, page, tmp_path)


def test_the_checks_find_a_figure_wider_than_the_page(
    browser: Browser, one_case_report: Path, tmp_path: Path
) -> None:
    """Each check fails on the one-case report broken on purpose for it (and passes on
    it unbroken: test_the_report_of_one_case_in_a_browser)."""
    g = ONE_GROUP
    errors, xy, disturbances = f"fig-errors-{g}", f"fig-xy-{g}", f"fig-disturbances-{g}"
    styles = (
        f"#fig-inertia-{g}-p1{{opacity:0}}"  # a blank panel
        f"#{xy} .panels{{width:3000px}}"  # a figure too wide
        f"@media (max-width:640px){{#fig-torques-{g} .panels"  # side by side on a phone
        "{grid-template-columns:1fr 1fr!important}}"
        f"#fig-s-{g}-p0>.bk-Plot{{width:900px!important}}"  # a canvas wider than its panel
        f"@media print{{#fig-velocities-{g} .panel{{height:800px!important}}"  # too tall
        f"#fig-sigma-{g}{{break-inside:auto!important}}}}"  # free to break
    )
    script = f"""
      console.error("made to fail");
      document.addEventListener("click", e => {{  // the legend buttons of {errors} do nothing
        if (e.target.closest('[data-figure="{errors}"]')) e.stopImmediatePropagation();
      }}, true);
      const last = document.getElementById("{errors}-p2");  // the pointer there unread
      for (const kind of ["pointermove", "mousemove"])
        last.addEventListener(kind, e => e.stopPropagation(), true);
      window.pancReady.then(() => {{
        const [first, second] = window.pancPlots["{errors}"];  // their x ranges not shared
        second.x_range = new first.x_range.constructor({{start: 0, end: 1}});
        for (const tool of first.toolbar.tools) tool.modifiers = {{}};  // no Ctrl needed
        window.pancPlots["{xy}"][0].toolbar.active_scroll = null;  // the wheel zooms nothing
        const plots = window.pancPlots["{disturbances}"];
        plots.push(plots[0].x_range);  // a model not a Plot among the figure's
        document.querySelector(".bk-Plot").shadowRoot.append(document.createElement("style"));
        document.querySelector("#{disturbances} .legend").insertAdjacentHTML("beforeend",
          '<button data-figure="{disturbances}" data-series="{disturbances}/9">none</button>');
      }});"""
    mistakes = (
        f'<style>{styles}</style><img src="https://cdn.example.org/bokeh.js" alt="">'
        f'<a href="#nowhere">nowhere</a><p style="width:2000px">wide</p><script>{script}</script>'
    )
    broken = tmp_path / "broken.html"
    broken.write_text(one_case_report.read_text().replace("</body>", mistakes + "</body>"))
    problems, kept = browser_problems(browser, broken, tmp_path, BROKEN_WAIT_MS)
    text = "\n".join(problems)
    expected = [
        "the page asked for https://cdn.example.org/bokeh.js (refused)",
        "console error: made to fail",
        f"panel fig-inertia-{g}-p1 is blank: 1 colours, 0.0% of it not white",
        "link #nowhere leads to no element",
        f"pancPlots[{disturbances}] holds [Plot, Plot, Plot, Plot, Plot, Plot, Range1d] for its 6",
        f"legend entry {disturbances}/9 of {disturbances} names no series of its plots",
        "the drawn page holds 1 empty <style> elements",
        f"a wheel over {errors}-p0 did not scroll the page",
        f"a wheel without Ctrl over {errors}-p0 zoomed it",
        f"Ctrl + wheel over {errors}-p0 moved its x range to [",
        f"Ctrl + wheel over {xy}-p0 left its x range at [",
        f"after a click on legend entry {errors}/0, its series' visible: [True",
        f"after a click on legend entry {errors}/0, its aria-pressed is not False",
        f"the pointer over {errors}-p2 left {errors}-readout saying 'Point at a panel",
        f"printed, figure fig-velocities-{g} has its title on pages [",
        f"printed, figure fig-sigma-{g} may break across pages (auto)",
        f"at {PHONE} px: figure fig-torques-{g}'s panels are not stacked",
        f"at {PHONE} px: panel fig-s-{g}-p0 is 374 px wide, its canvas drawn for 900 px",
    ]
    for width in (LAPTOP, PHONE):
        expected += [
            f"at {width} px: the page scrolls sideways",
            f"at {width} px: figure {xy} spans",
        ]
    missing = [e for e in expected if e not in text]
    assert missing == [], "\n".join(["not found:", *missing, "among:", text])
    assert all(path.exists() for path in kept)
    # A model BokehJS does not know: the first figure, and so the page, is never drawn.
    unknown = one_case_report.read_text().replace('"name":"Plot"', '"name":"NoPlot"', 1)
    assert unknown != one_case_report.read_text()
    broken.write_text(unknown)
    problems, _ = browser_problems(browser, broken, tmp_path, BROKEN_WAIT_MS)
    assert problems[0].startswith("drawing its figures failed (pancReady): "), problems
