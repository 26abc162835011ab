"""A results file's strings are plain text in every figure: a `$` in a case name, label,
message or run name is drawn as a `$` by `panc plot` and `panc report`, never parsed as
matplotlib mathtext (an error, exit 3, or a string silently set as math), while panc's
own labels stay mathtext. Through the real command, on a crafted copy of a short run.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
from pathlib import Path

import h5py
import pytest
from conftest import drawn_texts, panc_process, write_run
from test_report_untrusted import texts, write_text
from test_study import SMALL

from panc_cli.config import parse_experiment

CASE = r"a$\bogus{$b"  # an unmatched `$`: a mathtext parse error, if parsed
LABEL = "cost $5 and $6"  # paired: set as math "5 and ", if parsed
MESSAGE = r"at $\frac{1}{0}$ s"
NAME = r"exp$\alpha${x}"
RUN_ID = "20260101T120000Z-mathtext"
# Of a study's table: a scenario, a drawn parameter's column and its values, as text.
SCENARIO = r"dis$\t{ur$bed"
DRAWN = r"robot.mass$\x{$"


def craft(source: Path, path: Path) -> Path:
    """A copy of `source` whose case nominal-plain-ctc is renamed CASE (in the case table
    and its grid's `case` scale), with LABEL and MESSAGE, and whose experiment and run
    names are NAME."""
    shutil.copy(source, path)
    with h5py.File(path, "a") as file:
        file.attrs["run_id"] = RUN_ID
        file.attrs["experiment_name"] = NAME
        file.attrs["run_name"] = NAME
        table = file["cases"]
        row = texts(table["case_id"]).index("nominal-plain-ctc")
        for name, text in (("case_id", CASE), ("label", LABEL), ("message", MESSAGE)):
            _replace(table, name, row, text)
        _replace(file["grids"][str(table["grid"][row])], "case", int(table["grid_row"][row]), CASE)
    return path


def _replace(group: h5py.Group, name: str, row: int, text: str) -> None:
    """Make row `row` of the text dataset `name` of `group` hold `text`."""
    values = texts(group[name])
    values[row] = text
    write_text(group, name, values)


@pytest.fixture(scope="module")
def crafted(short_run: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The crafted results file, in a folder of its own."""
    folder = tmp_path_factory.mktemp("mathtext")
    return craft(short_run, folder / "crafted.h5")


def _svg_texts(svg: str) -> str:
    """The text of an SVG's plain <text> elements (matplotlib's, with svg.fonttype none:
    mathtext is a <text> of <tspan>s, glyph by glyph)."""
    return "\n".join(re.findall(r"<text\b[^>]*>([^<]*)</text>", svg))


def _uncommented(svg: str) -> str:
    """An SVG without its comments, where matplotlib writes each text's source."""
    return re.sub(r"<!--.*?-->", "", svg, flags=re.DOTALL)


def test_plot_draws_a_case_name_with_dollars_as_it_is(crafted: Path) -> None:
    out = crafted.parent / "plot.svg"
    done = panc_process("plot", str(crafted), "--case", CASE, "--signal", "e_c", "--out", str(out))
    assert done.returncode == 0, done.stderr
    svg = out.read_text()
    assert CASE in _svg_texts(svg)  # the legend names the case, `$` and all
    assert "$e_{c" not in _uncommented(svg)  # the axis labels are still mathtext


def test_report_draws_every_string_of_the_file_as_it_is(crafted: Path) -> None:
    """The report of the crafted case's group (nominal-plain: CTC beside the two laws
    that estimate Ĥ), where each crafted string is drawn; the other groups hold none."""
    out = crafted.parent / "report"
    group = ("--case", CASE, "--case", "nominal-plain-*")
    done = panc_process("report", str(crafted), *group, "--out", str(out), "--format", "html,pdf")
    assert done.returncode == 0, done.stderr
    html = (out / "report.html").read_text()
    drawn = drawn_texts(html)
    assert f"Trajectory tracking: {CASE}: {LABEL}" in drawn  # the title of its figure
    assert "Control 1 (CTC)" in drawn
    # panc's own labels are drawn as symbols, never as their mathtext source
    assert "Ĥ₁₁ (kg)" in drawn and "e_x (m)" in drawn
    assert r"$\hat H" not in drawn and "$e_x$" not in drawn
    pdf = subprocess.run(
        ["pdftotext", "-layout", str(out / "report.pdf"), "-"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    for text in (CASE, LABEL, MESSAGE, NAME, f"Trajectory tracking: {CASE}: {LABEL}"):
        assert text in pdf, text
    assert r"$\hat H" not in pdf and "$e_x$" not in pdf


def craft_study(source: Path, path: Path) -> list[str]:
    """A copy of the study run `source` whose table's scenario is SCENARIO and whose drawn
    robot.mass is the column DRAWN of text values `$<mass>$`; those values. The table's
    attributes are given their SHA-256 again, so that they are read, not refused."""
    shutil.copy(source, path)
    with h5py.File(path, "a") as file:
        table = file["study"]
        rows = len(table["scenario"])
        write_text(table, "scenario", [SCENARIO] * rows)
        values = [f"${mass:.3g}$" for mass in table["robot.mass"][:]]
        del table["robot.mass"]
        write_text(table, DRAWN, values)
        table.attrs["columns"] = json.dumps(
            [DRAWN if c == "robot.mass" else c for c in json.loads(table.attrs["columns"])]
        )
        definition = json.loads(table.attrs["definition"])
        definition["vary"] = {
            DRAWN if path == "robot.mass" else path: law
            for path, law in definition["vary"].items()
        }
        table.attrs["definition"] = json.dumps(definition)
        checked = {
            key: value if isinstance(value, str) else value.tolist()
            for key, value in table.attrs.items()
            if key not in ("columns", "attrs_sha256")
        }
        table.attrs["attrs_sha256"] = hashlib.sha256(
            json.dumps(checked, sort_keys=True).encode()
        ).hexdigest()
    return values


def test_a_studys_figures_draw_its_table_as_it_is(tmp_path: Path) -> None:
    source = write_run(parse_experiment(SMALL, "small.yaml"), tmp_path / "small")
    values = craft_study(source, tmp_path / "crafted.h5")
    out = tmp_path / "report"
    done = panc_process("report", str(tmp_path / "crafted.h5"), "--out", str(out))
    assert done.returncode == 0, done.stderr
    html = (out / "report.html").read_text()
    drawn = drawn_texts(html)
    pdf = subprocess.run(
        ["pdftotext", str(out / "report.pdf"), "-"], capture_output=True, text=True, check=True
    ).stdout
    for text in (f"{SCENARIO}, KNC neural", DRAWN, *values):  # axes titles, label, ticks
        assert text in drawn and text in pdf, text
