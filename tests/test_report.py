"""panc report: the figures, metrics and claims of a results file as HTML and PDF."""

from __future__ import annotations

import hashlib
import io
import re
from collections.abc import Sequence
from html.parser import HTMLParser
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from conftest import panc_here, short_text, write_run
from matplotlib.figure import Figure
from typer.testing import CliRunner

from panc_cli.claims import NOT_APPLICABLE, evaluate_claims
from panc_cli.cli.app import app
from panc_cli.config import parse_experiment
from panc_cli.report import bokeh, render_report
from panc_cli.report.figures import PlannedFigure, plan_figures
from panc_cli.report.mpl import DRAW_BUCKETS, FIG_SIZE, STYLE, drawing, render
from panc_cli.report.pdf import text_pages
from panc_cli.report.pdftable import PAGE
from panc_cli.report.spec import Kind, envelope
from panc_cli.report.tables import load_report, number
from panc_cli.report.worlds import plan_study_figures
from panc_cli.signals import SIGNALS
from panc_cli.store import ResultsError, ResultsFile

KINDS = ("xy", "errors", "torques", "sigma", "sigma-star", "disturbances", "velocities")
GROUPS = ("nominal-plain", "nominal-neural", "disturbed-plain", "disturbed-neural")
# The attributes that could make a page load something from outside it.
REFERENCE_ATTRIBUTES = {"href", "src", "srcset", "action", "data", "poster", "xlink:href"}
PAGE_MARKER = re.compile(rb"/Type\s*/Page\b(?!s)")


def one_second(grid: str | None) -> str:
    """The paper's experiment file over 1 s, its grid section replaced by `grid` (or
    dropped)."""
    section = f"\n{grid}\n\n" if grid else "\n\n"
    return re.sub(r"\ngrid:.*?\n\n", section, short_text(1.0), flags=re.S)


def paper_figure_ids() -> set[str]:
    """The figure ids of a report of the twelve paper cases: 12 per group."""
    ids = set()
    for group in GROUPS:
        ids |= {f"fig-{kind}-{group}" for kind in (*KINDS, "s", "inertia")}
        ids |= {f"fig-ec-{group}-{torque}" for torque in ("ctc", "nnc", "tnc")}
    return ids


class Page(HTMLParser):
    """What the tests read of a report page: ids, references, figures, claim rows."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.ids: list[str] = []
        self.figures: list[str] = []
        self.references: list[tuple[str, str, str]] = []
        self.tags: set[str] = set()
        self.claims: dict[str, str] = {}  # claim id -> its text
        self.outcomes: dict[str, str] = {}
        self.order: list[str] = []  # section ids in page order
        self._claim = ""
        self._outcome = False
        self._style = False
        self.styles: list[str] = []
        self.scripts: list[str] = []  # the type of each <script>, in order

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.add(tag)
        found = dict(attrs)
        if "id" in found:
            self.ids.append(str(found["id"]))
        for name, value in attrs:
            if name in REFERENCE_ATTRIBUTES:
                self.references.append((tag, name, value or ""))
            if name == "style" and value:
                self.styles.append(value)
        if tag == "figure":
            self.figures.append(str(found["id"]))
        if tag == "script":
            assert "src" not in found
            self.scripts.append(str(found.get("type", "")))
        if tag == "section" and "id" in found:
            self.order.append(str(found["id"]))
        if tag == "tbody" and str(found.get("id", "")).startswith("claim-"):
            self._claim = str(found["id"])[len("claim-") :]
            self.claims[self._claim] = ""
        if tag == "td" and "outcome" in str(found.get("class", "")):
            self._outcome = True
        self._style = tag == "style"

    def handle_endtag(self, tag: str) -> None:
        if tag == "tbody":
            self._claim = ""
        if tag == "td":
            self._outcome = False
        if tag == "style":
            self._style = False

    def handle_data(self, data: str) -> None:
        if self._claim:
            self.claims[self._claim] += data
            if self._outcome:
                self.outcomes[self._claim] = data.strip()
        if self._style:
            self.styles.append(data)


def read_page(path: Path) -> Page:
    page = Page()
    page.feed(path.read_text(encoding="utf-8"))
    page.close()
    return page


def assert_self_contained(page: Page) -> None:
    """No attribute, style or tag that refers outside the page (anchors and data: only);
    scripts inline only (BokehJS, the figures' JSON, the page's own: none has `src`)."""
    outside = [r for r in page.references if not r[2].startswith(("#", "data:"))]
    assert outside == []
    assert not page.tags & {"link", "iframe", "img", "object", "embed", "base"}
    assert page.scripts == ["", "application/json", ""]
    for style in page.styles:
        assert "@import" not in style
        assert all(
            u.startswith(("#", "data:")) for u in re.findall(r"url\(\s*['\"]?([^)'\"]*)", style)
        )


def pdf_pages(path: Path) -> int:
    return len(PAGE_MARKER.findall(path.read_bytes()))


def assert_claims_match(page: Page, results: Path) -> None:
    """The page's claims table says what panc_cli.claims finds, with its numbers."""
    with ResultsFile(results) as file:
        claims = evaluate_claims({case.case_id: case for case in file.cases()})
    assert list(page.claims) == [c.id for c in claims]
    for claim in claims:
        assert page.outcomes[claim.id] == claim.outcome
        text = page.claims[claim.id]
        for check in claim.checks:
            assert f"{check.what}{number(check.measured)}" in text.replace("\n", "")
            assert f"{check.op} {number(check.threshold)}" in text


def check_report(results: Path, out: Path, figure_ids: set[str]) -> Page:
    """Render both formats, on one core (each figure drawn once for both: the same bytes
    as by workers, test_drawn_on_one_core_or_several_the_files_are_the_same); check ids,
    self-containment, claims and the PDF's pages."""
    before = hashlib.sha256(results.read_bytes()).hexdigest()
    written = render_report(results, out, ["html", "pdf"], jobs=1)
    assert written == [out / "report.html", out / "report.pdf"]
    assert hashlib.sha256(results.read_bytes()).hexdigest() == before  # only read
    return check_rendered(results, written, figure_ids)


def check_rendered(results: Path, written: Sequence[Path], figure_ids: set[str]) -> Page:
    """Of a report.html and report.pdf of `results`: ids, self-containment, claims and
    the PDF's pages."""
    html, pdf = written
    page = read_page(html)
    assert set(page.figures) == figure_ids
    assert len(page.ids) == len(set(page.ids)), "ids repeat within the page"
    assert_self_contained(page)
    assert_claims_match(page, results)
    assert pdf_pages(pdf) == len(text_pages(load_report(results))) + len(figure_ids)
    return page


@pytest.mark.slow
def test_report_of_the_paper_run(paper_run: Path, paper_report: tuple[Path, Path]) -> None:
    page = check_rendered(paper_run, paper_report, paper_figure_ids())
    assert len(page.figures) >= 15
    assert "not-ok" not in page.order
    assert page.order[:2] == ["claims", "metrics"]
    # Control 1 fails under disturbance without the neural term (P3) and the neural term
    # rescues it (P5): the page must say so, as panc_cli.claims does.
    assert page.outcomes["P3"] == page.outcomes["P5"] == "reproduced"


def test_report_of_a_short_run(short_run: Path, short_report: tuple[Path, Path]) -> None:
    page = check_rendered(short_run, short_report, paper_figure_ids())
    text = short_report[0].read_text()
    for figure_id in ("fig-xy-disturbed-plain", "fig-inertia-nominal-plain"):
        assert f'<figure id="{figure_id}" role="group"' in text
        assert f'<div class="panel" id="{figure_id}-p0"' in text
    assert "Corresponds to the paper&#x27;s Fig. 13 (section 4.2)." in text
    assert "Figs. 9 (NNC) and 10 (TNC)" in text
    assert page.order.index("metrics") < page.order.index("figures")


def test_cases_that_did_not_end_ok_are_listed_first(tmp_path: Path) -> None:
    """Two cases diverge at once; the third (given a far bound) runs to the end."""
    text = one_second("grid: {scenario: [nominal], knc: [plain], torque: [ctc, nnc, tnc]}")
    text = text.replace("divergence_bound: 1000.0", "divergence_bound: 0.05").replace(
        "overrides: {}", "overrides: {nominal-plain-nnc: {simulation: {divergence_bound: 1000.0}}}"
    )
    results = write_run(parse_experiment(text, "x.yaml"), tmp_path / "results")
    ids = {f"fig-{kind}-nominal-plain" for kind in (*KINDS, "s", "inertia")}
    ids |= {f"fig-ec-nominal-plain-{torque}" for torque in ("ctc", "nnc", "tnc")}
    page = check_report(results, tmp_path / "report", ids)
    assert page.order[0] == "not-ok"
    html = (tmp_path / "report" / "report.html").read_text()
    problems = html[html.index('id="not-ok"') : html.index('id="claims"')]
    with ResultsFile(results) as file:
        statuses = {i: file.case_attrs(i) for i in file.case_ids()}
    diverged = [i for i, a in statuses.items() if a["status"] != "ok"]
    assert sorted(diverged) == ["nominal-plain-ctc", "nominal-plain-tnc"]
    for case_id in diverged:
        assert f"<b>{case_id}</b>: <span class=bad>diverged</span>" in problems
        assert statuses[case_id]["message"] in problems
        assert f"C({case_id}) ended diverged at t = " in html
    cases_table = html[html.index('id="cases"') :]
    assert cases_table.index("nominal-plain-nnc") > max(cases_table.index(i) for i in diverged)
    # P1 needs the diverged cases, R1 only the one that ran to the end
    assert page.outcomes["P1"] == NOT_APPLICABLE
    assert "C(nominal-plain-ctc) (diverged)" in page.claims["P1"]
    assert page.outcomes["R1"] != NOT_APPLICABLE
    assert "y ranges follow the cases that ended ok" in html


@pytest.fixture(scope="module")
def custom_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One case outside the paper's grid, over 1 s."""
    text = one_second(None).replace(
        "cases: {}", "cases: {my-case: {scenario: disturbed, knc: neural, torque: tnc}}"
    )
    return write_run(parse_experiment(text, "x.yaml"), tmp_path_factory.mktemp("custom"))


@pytest.fixture(scope="module")
def custom_report(
    custom_run: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[list[Path], list[tuple[int, int]]]:
    """The report of `custom_run`, both formats, its SVGs drawn by a worker process
    (jobs=2), and the progress it reported; the tests only read it."""
    out = tmp_path_factory.mktemp("custom-report")
    seen: list[tuple[int, int]] = []
    before = hashlib.sha256(custom_run.read_bytes()).hexdigest()
    written = render_report(custom_run, out, jobs=2, progress=lambda *d: seen.append(d))
    assert written == [out / "report.html", out / "report.pdf"]
    assert hashlib.sha256(custom_run.read_bytes()).hexdigest() == before  # only read
    return written, seen


def test_a_single_custom_case(
    custom_run: Path, custom_report: tuple[list[Path], list[tuple[int, int]]], tmp_path: Path
) -> None:
    results, (written, _) = custom_run, custom_report
    kinds = (*KINDS, "s", "inertia")
    ids = {f"fig-{kind}-my-case" for kind in kinds} | {"fig-ec-my-case-tnc"}
    page = check_rendered(results, written, ids)
    html = written[0].read_text()
    assert html.count("not one of the paper&#x27;s twelve") == len(ids)
    assert all(outcome == NOT_APPLICABLE for outcome in page.outcomes.values())
    # the same file gives the same report, byte for byte
    again = render_report(results, tmp_path / "b", ["html", "pdf"])
    for first, second in zip(written, again, strict=True):
        assert first.read_bytes() == second.read_bytes(), first.name


def test_a_group_without_tnc_says_what_it_omits(tmp_path: Path) -> None:
    text = one_second("grid: {scenario: [disturbed], knc: [plain], torque: [ctc, nnc]}")
    results = write_run(parse_experiment(text, "x.yaml"), tmp_path / "results")
    ids = {f"fig-{kind}-disturbed-plain" for kind in (*KINDS, "inertia")}
    ids |= {"fig-ec-disturbed-plain-ctc", "fig-ec-disturbed-plain-nnc"}
    check_report(results, tmp_path / "report", ids)
    html = (tmp_path / "report" / "report.html").read_text()
    assert "Omitted: filtered tracking errors s (61) and P̂_s (65): no TNC case." in html
    assert "P̂_s (65) is omitted: no TNC case in this group" in html
    assert (
        "Control 1 (CTC) estimates nothing and is not drawn: its model H̄₀ = diag(22.96, "
        "0.4732) (85) is the plant&#x27;s m and I." in html
    )


def test_envelope_keeps_every_extreme_and_both_ends() -> None:
    rng = np.random.default_rng(7)
    time = np.linspace(0.0, 100.0, 12_567)
    values = np.cumsum(rng.normal(size=time.size)) + 5 * (rng.random(time.size) > 0.999)
    shown_time, shown = envelope(time, values, DRAW_BUCKETS)
    n = time.size
    assert len(shown) <= 2 * DRAW_BUCKETS + 2
    assert np.all(np.diff(shown_time) > 0)
    assert shown_time[0] == time[0] and shown_time[-1] == time[-1]
    assert shown.max() == values.max() and shown.min() == values.min()
    size = -(-n // DRAW_BUCKETS)
    for bucket in rng.integers(0, DRAW_BUCKETS - 1, 20):
        block = values[bucket * size : (bucket + 1) * size]
        assert block.max() in shown and block.min() in shown
    short = np.arange(10.0)
    assert envelope(short, short, DRAW_BUCKETS)[1] is short  # nothing to thin


def test_cli_writes_both_files_path_last(custom_run: Path, tmp_path: Path) -> None:
    """On one core (--jobs 1: each figure drawn once for both files)."""
    result = CliRunner().invoke(
        app,
        [
            "report",
            custom_run.stem,
            "--results-dir",
            str(custom_run.parent),
            "--out",
            str(tmp_path),
            "--jobs",
            "1",
        ],
    )
    assert result.exit_code == 0, (result.stdout, result.exception)
    assert result.stdout.splitlines() == [
        str(tmp_path / "report.html"),
        str(tmp_path / "report.pdf"),
    ]


def test_a_damaged_file_is_refused(custom_run: Path, tmp_path: Path) -> None:
    data = bytearray(custom_run.read_bytes())
    for at in range(len(data) // 3, 2 * len(data) // 3, 997):
        data[at] ^= 0xFF
    path = tmp_path / "flipped.h5"
    path.write_bytes(bytes(data))
    with pytest.raises(ResultsError, match="damaged and cannot be read"):
        render_report(path, tmp_path / "report")
    assert not (tmp_path / "report").exists()


def test_cli_refuses_an_unknown_format(
    custom_run: Path,
    tmp_path: Path,
) -> None:
    command = ["report", str(custom_run), "--format", "html,pfd", "--out", str(tmp_path)]
    done = panc_here(*command)
    assert done.returncode == 2
    message = " ".join(done.stderr.split())
    assert "unknown format 'pfd'; the formats are pdf, html" in message
    assert "Traceback" not in done.stderr and done.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_drawn_on_one_core_or_several_the_files_are_the_same(
    custom_run: Path, custom_report: tuple[list[Path], list[tuple[int, int]]], tmp_path: Path
) -> None:
    """A worker writes the page while this process writes the PDF (`custom_report`,
    jobs=2); on one core (jobs=1) each figure's data is made once for both: the same bytes
    either way, and the progress counts every figure in each format up to the total,
    never back."""
    two, seen = custom_report
    one = render_report(custom_run, tmp_path / "one", jobs=1)
    for drawn_once, drawn_twice in zip(one, two, strict=True):
        assert drawn_once.read_bytes() == drawn_twice.read_bytes(), drawn_once.name
    total = 2 * len(plan_figures(load_report(custom_run).groups).figures)
    done = [d for d, _ in seen]
    assert done == sorted(done) and seen[-1] == (total, total)
    assert {t for _, t in seen} == {total}


def test_figures_drawn_on_a_reused_figure_with_shared_text_caches_are_drawn_fresh(
    custom_run: Path,
) -> None:
    """Within `drawing()`, figures of one shape are drawn on one emptied figure, and
    texts are measured and parsed once for every renderer: each SVG is the one that a
    new figure gives without those caches, byte for byte, even drawn after its PDF page
    (whose renderer measures the same texts in its own way)."""
    plan = plan_figures(load_report(custom_run).groups)
    chosen = [f for f in plan.figures if f.id.startswith(("fig-ec-", "fig-sigma-"))][:3]
    shapes = {len(render(f.spec()).axes) for f in chosen}  # drawn before, in another style
    assert len(chosen) == 3 and shapes == {4}  # one shape: each drawn on the one before
    shared = []
    with drawing():
        for planned in chosen:
            figure = render(planned.spec())
            figure.set_size_inches(*PAGE)
            figure.savefig(io.BytesIO(), format="pdf")
            figure.set_size_inches(*FIG_SIZE)
            shared.append(svg_of(figure))
    for planned, svg in zip(chosen, shared):
        with matplotlib.rc_context(STYLE):
            assert svg_of(render(planned.spec())) == svg, planned.id


def svg_of(figure: Figure) -> str:
    buffer = io.StringIO()
    figure.savefig(buffer, format="svg", metadata={"Date": None})
    return buffer.getvalue()


def assert_renderers_agree(planned: PlannedFigure) -> None:
    """matplotlib (the PDF's) and Bokeh (the page's) draw `planned`'s spec with its panels,
    each panel's series and labels, and the figure's legend."""
    spec = planned.spec()
    entries = spec.legend_entries()
    with drawing():
        figure = render(spec)
        axes = [a for a in figure.axes if a.get_subplotspec() is not None and a.get_visible()]
        assert len(axes) == len(spec.panels), planned.id
        for n, (ax, panel) in enumerate(zip(axes, spec.panels)):
            left = spec.panels[n - 1] if n % spec.cols else None
            once = not spec.shared_time and left is not None and left.y_label == panel.y_label
            assert ax.get_ylabel() == ("" if once else panel.y_label.math), planned.id
            drawn = [*ax.lines, *ax.collections, *ax.images]
            assert len(drawn) == len(panel.series), (planned.id, n)
            if panel.x_label is not None:
                assert ax.get_xlabel() == panel.x_label.math
        texts = [t.get_text() for t in figure.legends[0].get_texts()] if figure.legends else []
        assert texts == [entry.label.math for entry in entries], planned.id
    roots = bokeh.render(spec, planned.id).doc["roots"]
    assert len(roots) == len(spec.panels), planned.id
    tagged = set()
    for root, panel in zip(roots, spec.panels):
        attributes = root["attributes"]
        assert attributes["left"][0]["attributes"]["axis_label"] == panel.y_label.text
        assert attributes["title"]["attributes"]["text"] == (panel.title or panel.note)
        renderers = [r["attributes"] for r in attributes["renderers"]]
        assert len(renderers) == len(panel.series), planned.id
        assert sorted(r["name"] for r in renderers) == sorted(
            s.label.text if s.label is not None else "" for s in panel.series
        )
        images = sum(s.kind == Kind.IMAGE for s in panel.series)
        assert sum(r["glyph"]["name"] == "Image" for r in renderers) == images
        tagged |= {tag for r in renderers for tag in r["tags"]}
    # every legend entry hides and shows something, and nothing else is tagged
    assert tagged == {bokeh.legend_tag(planned.id, k) for k in range(len(entries))}


def test_both_renderers_draw_every_planned_figure_alike(
    short_run: Path, custom_run: Path, tmp_path: Path
) -> None:
    """Every kind of figure, of a paper group (disturbed, plain: each kind there), of a
    case of its own and of a study with two swept paths (spreads, scatter, heat map)."""
    plan = plan_figures(load_report(short_run, ["disturbed-plain-*"]).groups).figures
    plan += plan_figures(load_report(custom_run).groups).figures
    experiment = parse_experiment(STUDY.replace("EVERY", "e"), "two-sweeps.yaml")
    study = load_report(write_run(experiment, tmp_path / "results")).study
    assert study is not None
    plan += plan_study_figures(study)
    ids = {f.id for f in plan}
    kinds = (*KINDS, "s", "inertia")
    assert {f"fig-{kind}-disturbed-plain" for kind in kinds} | {"fig-ec-my-case-tnc"} <= ids
    assert {"fig-study-scatter", "fig-study-heat-map"} <= ids
    for planned in plan:
        assert_renderers_agree(planned)


STUDY = """\
name: two-sweeps
simulation: {duration: 0.5}
grid: {scenario: [disturbed], knc: [neural], torque: [ctc, tnc]}
study:
  sweep:
    controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0]]
    disturbance.f_s: [[1.5, 1.5], [3.0, 3.0]]
  samples: 2
  seed: 3
  vary:
    robot.mass: {uniform: {low: 20.0, high: 26.0}}
  store: [EVERY]
"""


def test_the_report_of_a_study_shows_every_world_then_one(tmp_path: Path) -> None:
    every = ", ".join(s.name for s in SIGNALS)
    experiment = parse_experiment(STUDY.replace("EVERY", every), "two-sweeps.yaml")
    results = write_run(experiment, tmp_path / "results")
    render_report(results, tmp_path / "r", ["html"], jobs=1, world="p3.s1")
    html = (tmp_path / "r" / "report.html").read_text()
    page = read_page(tmp_path / "r" / "report.html")
    assert_self_contained(page)
    assert page.order.index("study") < page.order.index("claims")
    spreads = {f"fig-study-{m}" for m in ("rms-e-pos-tail", "effort", "tv-tau-1", "tv-tau-2")}
    assert spreads | {"fig-study-scatter", "fig-study-heat-map"} <= set(page.figures)
    assert "fig-xy-disturbed-neural" in page.figures  # then the paper figures of one world
    assert "the cases of world p3.s1 of a study of 8 worlds" in html
    # the definition, the shares (4 points x 2 cases), the worst worlds and their commands
    assert "controllers.tnc.Ks" in html and "4 sweep points × 2 samples = 8" in html
    assert html.count('<td>p3</td><td>disturbed-neural-tnc</td><td class="n">2</td>') == 1
    commands = re.findall(r"<code>panc run two-sweeps.yaml --only &#x27;\*\.(p\d\.s\d)", html)
    assert len(commands) == 8 and len(set(commands)) == 8  # fewer worlds than WORST: all
    # the claims over the worlds: a point x claim matrix of k/N, then each cell's detail
    study = load_report(results, world="p0.s0").study
    assert study is not None and len(study.claims) == 4 * 13
    assert "<h3>The paper's claims over the worlds</h3>" in html
    assert '<tr><td>p3</td><td class="n">n/a</td>' in html  # P1 needs nominal cases: none
    assert html.count("<td>P8</td>") == 4  # the detail: a row per point
    titles = [t.get_text() for page in text_pages(load_report(results)) for t in page.texts]
    assert "Study: every world" in titles and "The 10 worst worlds" in titles
