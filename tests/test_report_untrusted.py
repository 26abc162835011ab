"""A results file is not trusted: a crafted one (written here with h5py from a real short
run) can neither put live markup into report.html nor make `panc report` or `panc plot`
write outside the folder they write into. Through the real command.
"""

from __future__ import annotations

import json
import re
import shutil
from collections import Counter
from html.parser import HTMLParser
from pathlib import Path

import h5py
import pytest
from conftest import panc_here, panc_process
from playwright.sync_api import Browser
from test_browser import browser  # noqa: F401 - the fixture: Debian's Chromium

PAYLOAD = "<img src=x onerror=alert(1)>"
# Case groups renamed: HDF5 names take anything but `/`.
NAMES = {
    "nominal-plain-ctc": f'{PAYLOAD}"><script>alert(2)<',
    "nominal-plain-tnc": "'><svg onload=alert(3)>",
}
LIVE = {"img", "script", "iframe", "object", "embed", "link", "base", "form", "input"}
RUN_ID = "20260101T120000Z-crafted"


def craft(source: Path, path: Path) -> Path:
    """A copy of the results file `source` with two cases, renamed to NAMES, and a payload
    in every string attribute (root, case, signal), in the label and case id of each
    case's configuration, and as a metric name; its run id stays a run id."""
    shutil.copy(source, path)
    with h5py.File(path, "a") as file:
        for key, value in list(file.attrs.items()):
            if isinstance(value, str) and key not in ("schema", "status"):
                file.attrs[key] = json.dumps([PAYLOAD]) if key == "set" else PAYLOAD + value
        file.attrs["run_id"] = RUN_ID
        cases = file["cases"]
        for name in [name for name in cases if name not in NAMES]:
            del cases[name]
        for old, new in NAMES.items():
            cases.move(old, new)
            group = cases[new]
            for key, value in list(group.attrs.items()):
                if key == "config_json":
                    config = json.loads(value)
                    group.attrs[key] = json.dumps({**config, "label": PAYLOAD, "case_id": new})
                elif isinstance(value, str) and key != "torque":  # the torque picks the law
                    group.attrs[key] = PAYLOAD
            group.attrs["case_id"] = new
            for signal in group.values():
                for key in ("long_name", "units", "equation"):
                    if key in signal.attrs:
                        text = isinstance(signal.attrs[key], str)
                        signal.attrs[key] = PAYLOAD if text else [PAYLOAD] * len(signal.attrs[key])
            group["metrics"].attrs[PAYLOAD] = 1.0
    return path


class _Page(HTMLParser):
    """The elements, the attributes and the text of a page, as a browser parses them."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.tags: Counter[str] = Counter()
        self.attributes: list[tuple[str, str, str | None]] = []
        self.text: list[str] = []
        self.feed(text)
        self.close()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags[tag] += 1
        self.attributes += [(tag, name, value) for name, value in attrs]

    def handle_data(self, data: str) -> None:
        self.text.append(data)


@pytest.fixture(scope="module")
def crafted_report(short_run: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder in which `panc report` of a crafted file ran with its default --out."""
    folder = tmp_path_factory.mktemp("crafted")
    results = craft(short_run, folder / "crafted.h5")
    done = panc_process("report", str(results), cwd=folder)
    assert done.returncode == 0, done.stderr
    return folder


def test_the_report_of_a_crafted_file_is_written_where_it_belongs(crafted_report: Path) -> None:
    written = sorted(str(p.relative_to(crafted_report)) for p in crafted_report.rglob("*"))
    assert written == [
        "crafted.h5",
        "reports",
        f"reports/{RUN_ID}",
        f"reports/{RUN_ID}/report.html",
        f"reports/{RUN_ID}/report.pdf",
    ]


def test_no_string_of_a_crafted_file_is_live_in_the_page(crafted_report: Path) -> None:
    page = _Page((crafted_report / "reports" / RUN_ID / "report.html").read_text())
    assert not LIVE & set(page.tags), page.tags
    assert page.tags["svg"] == page.tags["figure"] > 0  # no `<svg onload>` of a case name
    handlers = [(tag, name) for tag, name, _ in page.attributes if name.startswith("on")]
    assert handlers == []
    ids = [value or "" for _, name, value in page.attributes if name == "id"]
    assert all(re.fullmatch(r"[A-Za-z0-9_.-]+", i) for i in ids), [
        i for i in ids if not re.fullmatch(r"[A-Za-z0-9_.-]+", i)
    ]
    text = "".join(page.text)
    for payload in (PAYLOAD, *NAMES.values()):  # shown as text: the test sees them
        assert payload in text


def test_a_crafted_report_fires_nothing_in_a_browser(
    browser: Browser,  # noqa: F811 - the fixture imported above
    crafted_report: Path,
) -> None:
    page = browser.new_page()
    dialogs: list[str] = []
    page.on("dialog", lambda dialog: (dialogs.append(dialog.message), dialog.dismiss()))
    page.goto((crafted_report / "reports" / RUN_ID / "report.html").as_uri())
    page.wait_for_load_state("load")
    live = page.evaluate("document.querySelectorAll('img, script, iframe, object').length")
    figures = page.evaluate("[document.querySelectorAll('figure').length, "
                            "document.querySelectorAll('figure > svg').length, "
                            "document.querySelectorAll('svg').length]")  # fmt: skip
    page.close()
    assert dialogs == [] and live == 0
    assert figures[0] == figures[1] == figures[2] > 0


def test_a_plot_of_a_crafted_file_is_written_where_it_belongs(
    short_run: Path, tmp_path: Path
) -> None:
    results = craft(short_run, tmp_path / "crafted.h5")
    name = NAMES["nominal-plain-ctc"]
    done = panc_process("plot", str(results), "--case", name, "--signal", "e_c", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (written,) = (tmp_path / "reports").iterdir()
    assert done.stdout.strip() == f"reports/{written.name}"
    assert re.fullmatch(rf"{RUN_ID}-[A-Za-z0-9_.+-]+-e_c\.png", written.name)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["crafted.h5", "reports"]


def _refused_everywhere(
    short_run: Path,
    tmp_path: Path,
    run_id: str,
    commands: list[tuple[str, ...]],
) -> None:
    """Each command on a copy of the short run whose run id is `run_id`: refused (exit 2,
    saying so), and nothing written anywhere under tmp_path, where `../../elsewhere` of the
    cwd's reports/ would land. Through the console entry point in this process, in that
    cwd: a refusal needs no process of its own."""
    cwd = tmp_path / "a" / "b"
    cwd.mkdir(parents=True)
    results = cwd / "crafted.h5"
    shutil.copy(short_run, results)
    with h5py.File(results, "a") as file:
        file.attrs["run_id"] = run_id
    before = sorted(tmp_path.rglob("*"))
    for command in commands:
        done = panc_here(*command, str(results), cwd=cwd)
        assert done.returncode == 2, (command, done.stderr)
        assert "refused: its run id" in done.stderr and "Traceback" not in done.stderr
        assert sorted(tmp_path.rglob("*")) == before, command


CASE = ("--case", "nominal-plain-ctc")


@pytest.mark.parametrize(
    "run_id",
    [
        "../../elsewhere",
        "/absolute/elsewhere",
        "20260101T120000Z-../../elsewhere",
        "20260101T120000Z-a/b",
        "20260101T120000Z-a\nb",
        "20260101T120000Z-" + "a" * 240,
        "",
    ],
)
def test_a_run_id_that_is_not_one_is_refused_by_report_and_plot(
    short_run: Path,
    tmp_path: Path,
    run_id: str,
) -> None:
    """The commands whose default output is named by the run id."""
    commands = [("report",), ("plot", *CASE, "--signal", "e_c")]
    _refused_everywhere(short_run, tmp_path, run_id, commands)


def test_a_run_id_that_is_not_one_is_refused_by_every_reader(
    short_run: Path,
    tmp_path: Path,
) -> None:
    commands = [
        ("export", *CASE, "--out", "case.csv"),
        ("claims",),
        ("query", "metrics"),
        ("query", "signal", *CASE, "--signal", "e_c"),
    ]
    _refused_everywhere(short_run, tmp_path, "../../elsewhere", commands)
