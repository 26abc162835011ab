"""The report in a real browser: Debian's Chromium, driven by playwright.

The page is opened as a file (file://): it is self-contained, so nothing needs serving.
At each width the page is checked for console errors, sideways scrolling, figures
without a box or wider than the page, and in-page links that land nowhere; then it is
printed to PDF, with each figure whole on its page. Screenshots and the printed PDF are
kept in the test's temporary folder, and a failure names them. `.ci/run` installs
Chromium with apt-get where /usr/bin/chromium is missing.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, Page, sync_playwright

from panc_cli.report import render_report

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
WIDTHS = (1280, 390)  # px: a laptop, a phone
HEIGHT = 900  # px, of the window
A4_CONTENT = (794 - 2 * 38, 1123 - 2 * 38)  # px at 96 dpi: A4 less Chromium's 1 cm margins
PAGE_MARKER = re.compile(rb"/Type\s*/Page\b(?!s)")

# Every figure's box, with its drawing's (which may overflow it), in the page's
# coordinates: [id, left, right, width, height].
FIGURE_BOXES = """() => [...document.querySelectorAll('figure')].map(f => {
  const boxes = [f, ...f.querySelectorAll('svg')].map(e => e.getBoundingClientRect());
  const left = Math.min(...boxes.map(b => b.left)), right = Math.max(...boxes.map(b => b.right));
  const height = Math.min(...boxes.map(b => b.height));
  return [f.id, left + scrollX, right + scrollX, right - left, height];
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
PRINT_BOXES = """() => [...document.querySelectorAll('figure')].map(f => {
  const boxes = [f, ...f.querySelectorAll('svg')].map(e => e.getBoundingClientRect());
  const width = Math.max(...boxes.map(b => b.width)), height = f.getBoundingClientRect().height;
  return [f.id, width, height, getComputedStyle(f).breakInside];
})"""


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


def layout_problems(page: Page, width: int) -> list[str]:
    """What is wrong with the page's layout at this window width, if anything."""
    problems = []
    page_width = page.evaluate("document.documentElement.clientWidth")
    scroll_width = page.evaluate("document.documentElement.scrollWidth")
    if scroll_width > page_width:
        problems.append(f"the page scrolls sideways: {scroll_width} px wide in {page_width} px")
    figures = page.evaluate(FIGURE_BOXES)
    if not figures:
        problems.append("the page has no figure")
    for fig_id, left, right, box_width, box_height in figures:
        if box_width <= 0 or box_height <= 0:
            problems.append(f"figure {fig_id} has an empty box ({box_width} x {box_height})")
        if left < 0 or right > page_width + 0.5:
            problems.append(f"figure {fig_id} spans {left:.0f}..{right:.0f} px of {page_width}")
    for href, exists, top, at_bottom in page.evaluate(LINK_TARGETS):
        if not exists:
            problems.append(f"link {href} leads to no element")
        elif abs(top) > 2 and not at_bottom:
            problems.append(f"link {href} does not land on its element (it is {top:.0f} px down)")
    return [f"at {width} px: {p}" for p in problems]


def print_problems(page: Page, pdf: Path) -> list[str]:
    """Print to A4 PDF; every figure must fit a page and be kept whole across breaks."""
    page.emulate_media(media="print")
    page.set_viewport_size({"width": A4_CONTENT[0], "height": A4_CONTENT[1]})
    problems = []
    for fig_id, box_width, box_height, keep in page.evaluate(PRINT_BOXES):
        if box_width > A4_CONTENT[0] + 0.5 or box_height > A4_CONTENT[1]:
            problems.append(f"printed, figure {fig_id} is {box_width:.0f} x {box_height:.0f} px")
        if keep != "avoid":
            problems.append(f"printed, figure {fig_id} may break across pages ({keep})")
    pdf.write_bytes(page.pdf(format="A4", margin={k: "1cm" for k in ("top", "bottom")}))
    if len(PAGE_MARKER.findall(pdf.read_bytes())) < 2:
        problems.append(f"printed, {pdf} has fewer than 2 pages")
    return problems


def browser_problems(browser: Browser, html: Path, shots: Path) -> tuple[list[str], list[Path]]:
    """Open `html` at every width of WIDTHS, then print it: (problems, files kept)."""
    problems: list[str] = []
    kept = []
    for width in WIDTHS:
        page = browser.new_page(viewport={"width": width, "height": HEIGHT})
        errors: list[str] = []
        page.on("console", lambda m, e=errors: e.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda error, e=errors: e.append(str(error)))
        page.goto(html.as_uri())
        problems += [f"at {width} px: console error: {e}" for e in errors]
        problems += layout_problems(page, width)
        shot = shots / f"{html.stem}-{width}px.png"
        page.evaluate("window.scrollTo(0, 0)")
        page.screenshot(path=shot, full_page=True)
        kept.append(shot)
        if width == WIDTHS[0]:
            kept.append(shots / f"{html.stem}-printed.pdf")
            problems += print_problems(page, kept[-1])
        page.close()
    return problems, kept


def assert_reads_well(browser: Browser, html: Path, shots: Path) -> None:
    problems, kept = browser_problems(browser, html, shots)
    assert problems == [], "\n".join([*problems, "screenshots: " + ", ".join(map(str, kept))])


@pytest.mark.slow
def test_the_paper_report_in_a_browser(
    browser: Browser, paper_report: tuple[Path, Path], tmp_path: Path
) -> None:
    assert_reads_well(browser, paper_report[0], tmp_path)


def test_the_checks_find_a_figure_wider_than_the_page(
    browser: Browser, short_run: Path, tmp_path: Path
) -> None:
    """The browser checks fail on a figure made 3000 px wide, a link to nowhere and a
    console error, and pass on the same page without them: the report of the nominal
    cases without the neural term, whose figures the checks need no more of."""
    (short_report,) = render_report(short_run, tmp_path / "r", ["html"], ["nominal-plain-*"])
    assert_reads_well(browser, short_report, tmp_path)
    broken = tmp_path / "broken.html"
    mistakes = (
        "<style>#fig-xy-nominal-plain svg{width:3000px}</style>"
        '<a href="#nowhere">nowhere</a><script>console.error("made to fail")</script>'
    )
    broken.write_text(short_report.read_text().replace("</body>", mistakes + "</body>"))
    problems, kept = browser_problems(browser, broken, tmp_path)
    text = "\n".join(problems)
    for width in WIDTHS:
        assert f"at {width} px: the page scrolls sideways" in text
        assert re.search(
            f"at {width} px: figure fig-xy-nominal-plain spans \\d+..3\\d\\d\\d px", text
        )
        assert f"at {width} px: link #nowhere leads to no element" in text
        assert f"at {width} px: console error: made to fail" in text
    assert re.search("printed, figure fig-xy-nominal-plain is 3000 x \\d+ px", text)
    assert all(path.exists() for path in kept)
