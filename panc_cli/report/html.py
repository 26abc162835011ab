"""The HTML report: one self-contained file (CSS, BokehJS and the figures inline).

Nothing in the page refers outside it: the only links are to its own anchors, and
BokehJS is written into it. Each figure is a `<figure id="fig-...">` holding its title,
its legend (buttons that hide and show series), a grid of panels that Bokeh draws from
the JSON items of one `<script type="application/json">` block (`bokeh.panel_items`),
and its caption. Tables, claims and provenance are plain HTML.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from html import escape
from pathlib import Path
from typing import Any, NamedTuple

from panc_cli.claims import NOT_APPLICABLE, NOT_REPRODUCED, REPRODUCED
from panc_cli.number import number
from panc_cli.report.bokeh import DrawnFigure, bokeh_js, legend_tag, readout_id, render
from panc_cli.report.figures import Plan, PlannedFigure
from panc_cli.report.groups import Group
from panc_cli.report.spec import FigureSpec, LegendEntry
from panc_cli.report.tables import (
    CLAIM_DETAIL_HEAD,
    CLAIMS_HEADING,
    CLAIMS_MATRIX_NOTE,
    NO_CLAIM_QUANTITIES,
    MetricTable,
    Report,
    case_rows,
    claim_detail_rows,
    claims_detail_elsewhere,
    claims_heading,
    claims_matrix,
    claims_world_note,
    context_summary,
    metric_tables,
    provenance_rows,
)
from panc_cli.report.worlds import (
    GROUP,
    SHARE_HEAD,
    WITHIN,
    WORST,
    Study,
    definition_rows,
    point_label,
    share_rows,
    worst_worlds,
)
from panc_cli.status import Status
from panc_cli.vocabulary import plural

CSS = """
body{font:15px/1.5 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#1d1d1f;
  max-width:64rem;margin:0 auto;padding:0 1rem 3rem}
h1{font-size:1.6rem;margin:1.5rem 0 .3rem}h2{margin-top:2.5rem;border-bottom:1px solid #ccc}
h3{margin-top:2rem}
figure{margin:1.2rem 0 2rem;break-inside:avoid;page-break-inside:avoid;
  content-visibility:auto;contain-intrinsic-size:auto 40rem}
.readout{font-size:.78rem;color:#555;min-height:2.4em;overflow-wrap:anywhere}
.ftitle{font-weight:600;text-align:center;margin-bottom:.2rem}
.legend{display:flex;flex-wrap:wrap;justify-content:center;gap:.1rem .4rem;margin:0 0 .3rem}
.legend button{font:inherit;font-size:.8rem;background:none;border:1px solid transparent;
  border-radius:3px;padding:0 .3rem;cursor:pointer;color:inherit}
.legend button:hover{border-color:#bbb}.legend button[aria-pressed=false]{opacity:.4}
.swatch{display:inline-block;width:1.6em;vertical-align:middle;margin-right:.3em}
.panels{display:grid;grid-template-columns:repeat(var(--cols),minmax(0,1fr));gap:.2rem .6rem}
.panel{min-width:0}
figcaption{font-size:.9rem;color:#333;margin-top:.3rem}figcaption b{color:#000}
.scroll{overflow-x:auto;max-width:100%}
table{border-collapse:collapse;font-size:.82rem;margin:.5rem 0 1rem}
th,td{padding:.2rem .5rem;border-bottom:1px solid #e2e2e2;vertical-align:top;text-align:left}
td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
th.n{text-align:right}
tr.group th{background:#f3f3f3;text-align:left}
.best{font-weight:700;background:#e3f1e3}
.outcome{font-weight:700;white-space:nowrap}
.reproduced{color:#17692c}.not-reproduced{color:#b42318}.not-applicable{color:#666}
.bad{color:#b42318;font-weight:700}
.problems{border:2px solid #b42318;padding:.2rem 1rem;margin:1rem 0}
table.claims{width:100%}tbody.claim tr.head>*{border-top:2px solid #bbb;border-bottom:none}
tbody.claim td{border-bottom:none}table.checks{margin:.3rem 0 .6rem;font-size:.78rem}
table.checks td{border-bottom:1px solid #eee}
.note{color:#555;font-size:.85rem}
.context{color:#8a5a00}
dl.prov{display:grid;grid-template-columns:fit-content(40%) 1fr;gap:.1rem 1rem;font-size:.85rem}
dl.prov dt{font-weight:600}dl.prov dd{margin:0;overflow-wrap:anywhere}
pre{background:#f6f6f6;padding:.6rem;overflow-x:auto;font-size:.8rem}
nav ul{columns:2 16rem;font-size:.9rem}
@media (max-width:640px){.panels{grid-template-columns:minmax(0,1fr)}
  body{padding:0 .5rem 2rem}}
@media print{
  body{max-width:none;font-size:10pt;padding:0}
  nav,.readout{display:none}a{color:inherit;text-decoration:none}
  .scroll{overflow:visible}table{font-size:8pt}
  h2{break-before:page}h2:first-of-type{break-before:auto}
  pre{white-space:pre-wrap}
}
"""

_OUTCOME_CLASS = {
    REPRODUCED: "reproduced",
    NOT_REPRODUCED: "not-reproduced",
    NOT_APPLICABLE: "not-applicable",
}
# The page's own script. BokehJS draws each figure's document into its panels' places,
# one figure at a time: those near the view first, then the others in turn; `pancReady`
# is a promise that every figure is drawn. The legends' buttons hide and show the series
# tagged with their entry.
# Each BokehJS view keeps its styles in `<style>` elements of its own shadow root, more
# than half of them empty. After one of them changes, Chromium's next style update costs
# in proportion to every `<style>` element of the page, and BokehJS forces several such
# updates for each panel it draws or redraws: each panel drawn made drawing the next,
# and redrawing all for a new width, dearer. So an empty sheet is kept out of its
# shadow root, a comment holding its place (the order of the sheets is the cascade's),
# and put back when it is given a rule.
# That wraps BokehJS's own `InlineStyleSheet`, read in BokehJS 3.9 (the sheet's text is
# written by `_update` alone); another BokehJS draws the page as it would alone, and
# tests/test_browser.py, which finds empty sheets in the drawn page, says so.
PAGE_SCRIPT = """
(function () {
  if (!/^3[.]9[.]/.test(Bokeh.version)) return;
  const sheet = Bokeh.require("core/dom").InlineStyleSheet.prototype;
  const places = new WeakMap();
  const {install, _update: update, uninstall, remove} = sheet;
  function out(style) {
    if (!places.has(style)) places.set(style, document.createComment("empty style"));
    style.el.replaceWith(places.get(style));
  }
  function gone(style) {
    const place = places.get(style);
    if (place !== undefined) place.remove();
  }
  sheet.install = function (target) {
    install.call(this, target);
    if (this.el.textContent === "") out(this);
  };
  sheet._update = function (css) {
    update.call(this, css);
    const place = places.get(this);
    if (css === "" && this.el.parentNode !== null) out(this);
    else if (css !== "" && place !== undefined && place.parentNode !== null) {
      place.replaceWith(this.el);
    }
  };
  sheet.uninstall = function () { uninstall.call(this); gone(this); };
  sheet.remove = function () { remove.call(this); gone(this); };
})();
(function () {
  const figures = JSON.parse(document.getElementById("panc-figures").textContent);
  const plots = {};
  const pending = new Map(figures.items.map(function (item) { return [item.fig, item]; }));
  let drawn = Promise.resolve();
  function draw(fig) {
    const item = pending.get(fig);
    if (item === undefined) return drawn;
    pending.delete(fig);
    const where = [{docid: fig, roots: item.roots, root_ids: Object.keys(item.roots)}];
    drawn = drawn.then(function () {
      return Bokeh.embed.embed_items({[fig]: figures.docs[fig]}, where);
    }).then(function (managers) {
      // the document's roots: its panels, and the notifications BokehJS adds to each
      const roots = managers[0].roots.map(function (view) { return view.model; });
      plots[fig] = roots.filter(function (model) { return model.type === "Plot"; });
    });
    return drawn;
  }
  const near = new IntersectionObserver(function (entries) {
    for (const entry of entries) {
      if (entry.isIntersecting) { near.unobserve(entry.target); draw(entry.target.id); }
    }
  }, {rootMargin: "100% 0px"});
  for (const item of figures.items) near.observe(document.getElementById(item.fig));
  window.pancPlots = plots;
  window.pancReady = (async function () {
    await new Promise(function (done) { setTimeout(done, 0); });
    while (pending.size) await draw(pending.keys().next().value);
    await drawn;
  })();
  document.addEventListener("click", function (event) {
    const button = event.target.closest("button[data-series]");
    if (!button) return;
    const shown = button.getAttribute("aria-pressed") !== "true";
    button.setAttribute("aria-pressed", String(shown));
    for (const plot of plots[button.dataset.figure] || []) {
      for (const r of plot.renderers) {
        if (r.tags.includes(button.dataset.series)) r.visible = shown;
      }
    }
  });
})();
"""


class PageFigure(NamedTuple):
    """A figure as the page draws it: its title, legend, panels a row, and its Bokeh
    document (`bokeh.render`)."""

    title: str
    legend: list[LegendEntry]
    cols: int
    drawn: DrawnFigure


def page_figure(planned: PlannedFigure, spec: FigureSpec) -> PageFigure:
    """`spec` drawn by Bokeh for the page."""
    return PageFigure(spec.title, spec.legend_entries(), spec.cols, render(spec, planned.id))


def _script_json(value: Any) -> str:
    """JSON for a `<script type="application/json">` block: no `<`, `>` or `&` in it, so
    that no string from a results file can end the block or open a tag."""
    text = json.dumps(value, ensure_ascii=False, separators=(",", ":"))
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _figures_script(figures: dict[str, PageFigure]) -> str:
    """BokehJS, every figure's document and where its panels go, and PAGE_SCRIPT."""
    data = {
        "docs": {fig_id: figure.drawn.doc for fig_id, figure in figures.items()},
        "items": [
            {
                "fig": fig_id,
                "roots": {root: f"{fig_id}-p{n}" for n, root in enumerate(figure.drawn.roots)},
            }
            for fig_id, figure in figures.items()
        ],
    }
    return (
        f"<script>{bokeh_js()}</script>"
        f'<script type="application/json" id="panc-figures">{_script_json(data)}</script>'
        f"<script>{PAGE_SCRIPT}</script>"
    )


def _cell(text: str, cls: str = "") -> str:
    """A `<td>` of `text`, escaped, of class `cls` if any."""
    return f'<td class="{cls}">{escape(text)}</td>' if cls else f"<td>{escape(text)}</td>"


def _claims_html(report: Report) -> str:
    """The claims' summary and table: a `<tbody>` per claim, its checks in a table."""
    bodies = []
    for claim in report.claims:
        checks = "".join(
            f"<tr><td>{escape(c.what)}</td><td class=n><b>{number(c.measured)}</b></td>"
            f"<td class=n>{escape(c.op)} {number(c.threshold)}</td>"
            f'<td class="{"reproduced" if c.holds else "not-reproduced"}">'
            f"{'✓ holds' if c.holds else '✗ fails'}</td></tr>"
            for c in claim.checks
        )
        detail = f"<div>Test: {escape(claim.test)}</div>"
        if claim.context:
            detail = f'<div class="context">Read with: {escape(claim.context)}</div>' + detail
        if checks:
            detail += (
                '<table class="checks"><thead><tr><th>check</th><th class=n>measured</th>'
                f"<th class=n>threshold</th><th></th></tr></thead><tbody>{checks}</tbody></table>"
            )
        if claim.note:
            detail += f'<div class="note">{escape(claim.note)}</div>'
        bodies.append(
            f'<tbody class="claim" id="claim-{escape(claim.id)}"><tr class="head">'
            f"<th>{escape(claim.id)}</th><td>{escape(claim.paper)}</td>"
            f"<td>{escape(claim.kind)}</td>"
            f'<td class="outcome {_OUTCOME_CLASS[claim.outcome]}">{escape(claim.outcome)}</td>'
            f'</tr><tr><td></td><td colspan="3">{detail}</td></tr></tbody>'
        )
    counts = {o: sum(c.outcome == o for c in report.claims) for o in _OUTCOME_CLASS}
    summary = ", ".join(f"{n} {o}" for o, n in counts.items())
    said = context_summary(report.claims)
    return (
        f"<p>{summary}. <i>Asserted</i> claims hold under the model's defaults; "
        "<i>reported</i> ones are shown as they come out.</p>"
        + (f'<p class="context">{escape(said)}</p>' if said else "")
        + '<div class="scroll"><table class="claims"><thead><tr><th>id</th><th>paper</th>'
        "<th>kind</th><th>outcome</th></tr></thead>" + "".join(bodies) + "</table></div>"
    )


def _metric_table_html(table: MetricTable) -> str:
    """One metrics table, a header row per group of cases, the best cells marked."""
    head = "".join(
        f'<th class="n">{escape(name)}<br><span class="note">{escape(unit)}</span></th>'
        for name, unit in zip(table.columns, table.units)
    )
    body = []
    width = len(table.columns) + 1
    for title, rows in table.sections:
        body.append(f'<tr class="group"><th colspan="{width}">{escape(title)}</th></tr>')
        for row in rows:
            status = "" if row.status == Status.OK else " bad"
            cells = "".join(_cell(cell.text, "n best" if cell.best else "n") for cell in row.cells)
            body.append(
                f'<tr><td class="{status.strip()}" title="{escape(row.case_id)}">'
                f"{escape(row.control)}<br><span class=note>{escape(row.case_id)}</span></td>"
                f"{cells}</tr>"
            )
    return (
        f"<h3>{escape(table.title)}</h3>"
        f'<div class="scroll"><table><thead><tr><th>case</th>{head}</tr></thead>'
        f"<tbody>{''.join(body)}</tbody></table></div>"
    )


def _cases_table(report: Report) -> str:
    """Every case: its label, status, message and the time it was simulated to."""
    rows = "".join(
        f"<tr><td>{escape(i)}</td><td>{escape(label)}</td>"
        f'<td class="{"" if status == Status.OK else "bad"}">{escape(status)}</td>'
        f"<td>{escape(message)}</td><td class=n>{escape(end)}</td></tr>"
        for i, label, status, message, end in case_rows(report)
    )
    return (
        '<div class="scroll"><table><thead><tr><th>case</th><th>label</th><th>status</th>'
        f"<th>message</th><th>simulated to</th></tr></thead><tbody>{rows}</tbody></table></div>"
    )


def _section(section_id: str, heading: str, body: str) -> str:
    """A `<section>` with its `<h2>` heading, all on one line."""
    return f'<section id="{section_id}"><h2>{heading}</h2>{body}</section>'


def _head(title: str) -> str:
    """The page up to and including `<body>`: the document's title and the CSS."""
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{escape(title)}</title><style>{CSS}</style></head><body>",
        ]
    )


def _intro(report: Report, plan: Plan) -> str:
    """The paragraph under the title: the experiment, its counts, how lines are thinned."""
    world = report.attrs.get("study_world")
    study = (
        f"the cases of world {escape(str(world))} of a study of "
        f"{plural(int(report.attrs.get('worlds', 0)), 'world')} (panc report --world chooses "
        "another), "
        if world
        else ""
    )
    return (
        f"<p>Experiment <b>{escape(str(report.attrs.get('experiment_name', '')))}</b>, "
        f"{study}{len(report.cases)} cases, {len(plan.figures)} figures. Every number and figure "
        "is read from the results file; lines are thinned for drawing only (the minimum "
        "and maximum of each short run of samples are kept), the stored data is not.</p>"
    )


def _warnings(report: Report) -> list[str]:
    """The cases that did not end ok, and a note when there is no case; [] if neither."""
    warnings = []
    problems = report.not_ok()
    if problems:
        items = "".join(
            f"<li><b>{escape(c.case_id)}</b>: <span class=bad>{escape(c.status)}</span>: "
            f"{escape(str(c.attrs.get('message', '')))}</li>"
            for c in problems
        )
        warnings.append(
            f'<section class="problems" id="not-ok"><h2>Cases that did not end ok</h2>'
            f"<ul>{items}</ul></section>"
        )
    if not report.cases:
        warnings.append('<p class="bad">This results file has no finished case.</p>')
    if report.figures_note:
        warnings.append(f'<p class="note">{escape(report.figures_note)}</p>')
    return warnings


def _nav(report: Report) -> str:
    """The table of contents: the sections, and each group of figures."""
    toc = "".join(
        f'<li><a href="#group-{escape(g.id)}">{escape(g.title)}</a></li>' for g in report.groups
    )
    study = '<li><a href="#study">Study</a></li>' if report.study is not None else ""
    return (
        f'<nav><ul>{study}<li><a href="#claims">Claims</a></li>'
        f'<li><a href="#metrics">Metrics</a></li>{toc}<li><a href="#cases">Cases</a></li>'
        '<li><a href="#provenance">Provenance</a></li></ul></nav>'
    )


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], numeric: Sequence[int] = ()) -> str:
    """A plain table of text cells, escaped; columns `numeric` right-aligned."""
    cells = "".join(
        f'<th class="n">{escape(h)}</th>' if k in numeric else f"<th>{escape(h)}</th>"
        for k, h in enumerate(head)
    )
    body = "".join(
        "<tr>"
        + "".join(_cell(c, "n" if k in numeric else "") for k, c in enumerate(row))
        + "</tr>"
        for row in rows
    )
    return (
        f'<div class="scroll"><table><thead><tr>{cells}</tr></thead>'
        f"<tbody>{body}</tbody></table></div>"
    )


def _study_html(study: Study, plan: Plan, figures: dict[str, PageFigure]) -> str:
    """The study over all its worlds: its definition, the shares of worlds ok and within
    WITHIN, the figures of group GROUP, and the worst worlds with their commands."""
    points = "".join(f"<li>{escape(point_label(study, p))}</li>" for p in range(len(study.points)))
    worst = worst_worlds(study)
    worst_rows = "".join(
        f"<tr><td>{escape(w.world)}</td><td>{escape(w.case)}</td>"
        f"<td class=n>{number(w.tail)}</td><td class=n>{w.not_ok}</td>"
        f"<td>{escape(w.values)}</td><td><code>{escape(w.command)}</code></td></tr>"
        for w in worst
    )
    drawn = "".join(_figure_html(f, figures[f.id]) for f in plan.figures if f.group == GROUP)
    return (
        "<p>Every world of the study, read from its table (one row per case: metrics, no "
        "signal). The figures further down are those of one world, when its cases kept "
        "every signal.</p>"
        "<h3>What was swept and drawn</h3>"
        + _table(("", "key path", "values"), definition_rows(study))
        + f"<p>The sweep points:</p><ul>{points}</ul>"
        + _study_claims_html(study)
        + f"<h3>Worlds that end ok, and within {WITHIN:g} m</h3>"
        f'<p class="note">Per sweep point and case: its worlds, the share that ended ok, and '
        f"the share that ended ok with the tail position error rms_e_pos_tail at most "
        f"{WITHIN:g} m.</p>"
        + _table(SHARE_HEAD, share_rows(study), (2, 3, 4))
        + drawn
        + f"<h3>The {WORST} worst worlds</h3>"
        '<p class="note">By the largest rms_e_pos_tail of their cases, those with a case that '
        "did not end ok first. The command runs one world again alone, with every signal "
        "(the same draws), for the figures of that world (panc report --world).</p>"
        '<div class="scroll"><table><thead><tr><th>world</th><th>worst case</th>'
        '<th class="n">rms_e_pos_tail (m)</th><th class="n">not ok</th><th>drawn values</th>'
        f"<th>to run it again</th></tr></thead><tbody>{worst_rows}</tbody></table></div>"
    )


def _study_claims_html(study: Study) -> str:
    """The claims over the worlds: the point × claim matrix of k / N, and for a few points
    each cell's interval and worst world."""
    heading = f"<h3>{escape(CLAIMS_HEADING, quote=False)}</h3>"
    head, rows = claims_matrix(study)
    if not rows:
        return f'{heading}<p class="note">{escape(NO_CLAIM_QUANTITIES, quote=False)}</p>'
    detail = claim_detail_rows(study)
    more = (
        _table(CLAIM_DETAIL_HEAD, detail, (2, 4))
        if detail
        else f'<p class="note">{escape(claims_detail_elsewhere(study), quote=False)}</p>'
    )
    return (
        f'{heading}<p class="note">{escape(CLAIMS_MATRIX_NOTE, quote=False)}</p>'
        + _table(head, rows, range(1, len(head)))
        + more
    )


def _metrics_html(report: Report) -> str:
    """How the best values are marked, then every metrics table."""
    return (
        '<p class="note">Per case, from docs/results.md; '
        "<span class=best>marked</span>: the best of the column within its group, among "
        "the cases that ended ok (lowest; mean e_c: closest to zero; Ĥ: closest to the "
        "true value, Control 1 not ranked).</p>"
        + "".join(_metric_table_html(t) for t in metric_tables(report))
    )


def _legend_html(fig_id: str, legend: Sequence[LegendEntry]) -> str:
    """The legend: a button per entry that hides and shows its series, with a swatch of
    its line's colour and dash."""
    buttons = "".join(
        f'<button type="button" aria-pressed="true" data-figure="{fig_id}" '
        f'data-series="{escape(legend_tag(fig_id, n))}">'
        f'<span class="swatch" style="border-top:{max(entry.width, 1.5):.1f}px '
        f'{entry.dash.value} {escape(entry.colour)}"></span>{escape(entry.label.text)}</button>'
        for n, entry in enumerate(legend)
    )
    return f'<div class="legend" role="group" aria-label="series">{buttons}</div>'


def _figure_html(planned: PlannedFigure, figure: PageFigure) -> str:
    """A `<figure>`: its title, legend, panels (drawn by the page's script) and caption."""
    fig_id = escape(planned.id)  # safe already (`groups.safe_id`), escaped as all text is
    panels = "".join(
        f'<div class="panel" id="{fig_id}-p{n}" style="height:{figure.drawn.height}px"></div>'
        for n in range(len(figure.drawn.roots))
    )
    return (
        f'<figure id="{fig_id}" role="group" aria-labelledby="{fig_id}-caption">'
        f'<div class="ftitle">{escape(figure.title)}</div>'
        + _legend_html(fig_id, figure.legend)
        + f'<div class="readout" id="{escape(readout_id(planned.id))}" aria-live="off">'
        "Point at a panel to read its values.</div>"
        f'<div class="panels" style="--cols:{figure.cols}">{panels}</div>'
        f'<figcaption id="{fig_id}-caption"><b>{escape(planned.title)}</b> '
        f"({fig_id}). {escape(planned.caption)}</figcaption></figure>"
    )


def _group_figures_html(group: Group, plan: Plan, figures: dict[str, PageFigure]) -> list[str]:
    """The lines of a group's `<section>`: its title, what it omits, its figures."""
    lines = [f'<section id="group-{escape(group.id)}"><h3>{escape(group.title)}</h3>']
    omitted = plan.omitted.get(group.id, [])
    if omitted:
        lines.append(f'<p class="note">Omitted: {escape("; ".join(omitted))}.</p>')
    lines += [_figure_html(f, figures[f.id]) for f in plan.figures if f.group == group.id]
    lines.append("</section>")
    return lines


def _figures_section(report: Report, plan: Plan, figures: dict[str, PageFigure]) -> str:
    """The figures, a section per group, a figure per line; without a group, why."""
    lines = ['<section id="figures"><h2>Figures</h2>']
    for group in report.groups:
        lines += _group_figures_html(group, plan, figures)
    if not report.groups:  # say why, where the figures would be
        why = report.figures_note or "No case recorded a sample to draw."
        lines.append(f'<p class="note">{escape(why)}</p>')
    lines.append("</section>")
    return "\n".join(lines)


def _provenance_html(report: Report) -> str:
    """Where the results come from, and the experiment file as it was run."""
    provenance = "".join(
        f"<dt>{escape(k)}</dt><dd>{escape(v)}</dd>" for k, v in provenance_rows(report)
    )
    return (
        f'<dl class="prov">{provenance}'
        f"<dt>results file</dt><dd>{escape(report.path.name)}</dd></dl>"
        "<details><summary>The experiment file</summary><pre>"
        f"{escape(str(report.attrs.get('experiment_yaml', '')))}</pre></details>"
    )


def render_html(report: Report, plan: Plan, figures: dict[str, PageFigure]) -> str:
    """The whole page; figures: figure id -> the figure drawn for it (`page_figure`)."""
    title = f"panc report: {report.run_id}"
    whose = f"<p>{escape(said)}</p>" if (said := claims_world_note(report)) else ""
    parts = [
        _head(title),
        f"<h1>{escape(title)}</h1>",
        _intro(report, plan),
        *_warnings(report),
        _nav(report),
        *(
            [_section("study", "Study: every world", _study_html(report.study, plan, figures))]
            if report.study is not None
            else []
        ),
        _section("claims", escape(claims_heading(report)), whose + _claims_html(report)),
        _section("metrics", "Metrics", _metrics_html(report)),
        _figures_section(report, plan, figures),
        _section("cases", "Cases", _cases_table(report)),
        _section("provenance", "Provenance", _provenance_html(report)),
        _figures_script(figures),
        "</body></html>\n",
    ]
    return "\n".join(parts)


def write_html(report: Report, plan: Plan, figures: dict[str, PageFigure], path: Path) -> None:
    """Write the page (`render_html`) to `path`, UTF-8."""
    path.write_text(render_html(report, plan, figures), encoding="utf-8")
