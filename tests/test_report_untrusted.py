"""A results file is not trusted: a crafted one (written here with h5py from a real short
run) can neither put live markup into report.html nor make `panc report` or `panc plot`
write outside the folder they write into. Through the real command.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from collections import Counter
from html.parser import HTMLParser
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import panc_here, panc_process
from playwright.sync_api import Browser
from test_browser import browser  # noqa: F401 - the fixture: Debian's Chromium

PAYLOAD = "<img src=x onerror=alert(1)>"
# The two cases kept, renamed: a case id read from a file is any text.
NAMES = {
    "nominal-plain-ctc": f'{PAYLOAD}"><script>alert(2)<',
    "nominal-plain-tnc": "'><svg onload=alert(3)>",
}
LIVE = {"img", "script", "iframe", "object", "embed", "link", "base", "form", "input"}
RUN_ID = "20260101T120000Z-crafted"

# Root attributes checked against their SHA-256 on reading (docs/results.md): a crafted
# text gets its SHA-256 too, so that it is read, not refused as damaged.
CHECKED = (
    ("experiment_yaml", "experiment_sha256"),
    ("experiment_resolved", "experiment_resolved_sha256"),
)
# What h5py keeps of a dimension scale and its uses, remade by make_scale and attach_scale.
SCALE_ATTRIBUTES = ("CLASS", "NAME", "REFERENCE_LIST", "DIMENSION_LIST")
STORED = {"maxshape": (None,), "fletcher32": True}  # chunked, checksummed, as panc stores


def texts(dataset: h5py.Dataset) -> list[str]:
    """A text dataset of a format-2 file (fixed-width UTF-8) as str."""
    return [value.decode() for value in dataset[()].tolist()]


def write_text(group: h5py.Group, name: str, values: list[str]) -> None:
    """Make the dataset `name` of `group` hold `values` as a format-2 file holds text:
    fixed-width UTF-8 as wide as the longest, chunked, Fletcher-32, `_Encoding`. A dataset
    of that name is replaced, its attributes kept and, a dimension scale, attached again
    to the datasets of `group` that used it."""
    users: list[tuple[h5py.Dataset, int]] = []
    attrs: dict[str, object] = {"_Encoding": "utf-8"}
    if name in group:
        old = group[name]
        attrs.update((k, v) for k, v in old.attrs.items() if k not in SCALE_ATTRIBUTES)
        for data in group.values():
            if isinstance(data, h5py.Dataset) and data != old:
                for axis, dim in enumerate(data.dims):
                    if any(scale == old for scale in dim.values()):
                        dim.detach_scale(old)
                        users.append((data, axis))
        scale = old.is_scale
        del group[name]
    else:
        scale = False
    raw = [value.encode() for value in values]
    new = group.create_dataset(
        name,
        data=np.array(raw, dtype=f"S{max([1, *map(len, raw)])}"),
        maxshape=(None,),
        chunks=(max(1, len(raw)),),
        fletcher32=True,
    )
    new.attrs.update(attrs)
    if scale:
        new.make_scale(name)
    for data, axis in users:
        data.dims[axis].attach_scale(new)


def keep_rows(dataset: h5py.Dataset, rows: list[int]) -> None:
    """Keep only `rows` of the first axis of a numeric dataset, in that order."""
    kept = dataset[rows]
    dataset.resize((len(rows), *dataset.shape[1:]))
    dataset[...] = kept


def craft(source: Path, path: Path) -> Path:
    """A copy of the results file `source` with two cases, renamed to NAMES (in the case
    table, each case's configuration and its grid's `case` scale), and a payload in every
    text of the file a report may show: the root attributes (the experiment's texts with
    their SHA-256 made again), each text column of the case table, the label and case id
    of each configuration, the attributes of each dataset of a grid, and as a metric
    column's name; its run id stays a run id."""
    shutil.copy(source, path)
    with h5py.File(path, "a") as file:
        sums = {sha for _, sha in CHECKED}
        for key, value in list(file.attrs.items()):
            if isinstance(value, str) and key not in ("schema", "status", *sums):
                file.attrs[key] = json.dumps([PAYLOAD]) if key == "set" else PAYLOAD + value
        for text, sha in CHECKED:
            file.attrs[sha] = hashlib.sha256(file.attrs[text].encode()).hexdigest()
        file.attrs["run_id"] = RUN_ID
        table = file["cases"]
        rows = [texts(table["case_id"]).index(old) for old in NAMES]
        configs = [
            _config(file, int(table["config"][row]), new) for row, new in zip(rows, NAMES.values())
        ]
        grids = [int(table["grid"][row]) for row in rows]
        places = [int(table["grid_row"][row]) for row in rows]
        assert len(set(grids)) == len(grids)  # a grid each: its rows become the case's one
        columns = json.loads(table.attrs["columns"])
        for name in columns:
            if table[name].dtype.kind != "S":
                keep_rows(table[name], rows)
            elif name == "case_id":
                write_text(table, name, list(NAMES.values()))
            elif name == "torque":  # the torque picks the law
                write_text(table, name, [texts(table[name])[row] for row in rows])
            else:
                write_text(table, name, [PAYLOAD] * len(rows))
        table["config"][:] = range(len(rows))
        table["grid_row"][:] = 0
        for number in [int(n) for n in file["grids"] if int(n) not in grids]:
            del file["grids"][str(number)]
        for number, place, new in zip(grids, places, NAMES.values()):
            grid = file["grids"][str(number)]
            for data in grid.values():
                if data.ndim == 3:
                    keep_rows(data, [place])
            write_text(grid, "case", [new])
            for data in grid.values():
                for key in ("long_name", "units", "equation"):
                    if key in data.attrs:
                        text = isinstance(data.attrs[key], str)
                        data.attrs[key] = PAYLOAD if text else [PAYLOAD] * len(data.attrs[key])
        raw = [json.dumps(config, sort_keys=True).encode() for config in configs]
        group = file["configs"]
        for name in list(group):
            del group[name]
        group.create_dataset("json", data=np.frombuffer(b"".join(raw), np.uint8), **STORED)
        group.create_dataset("end", data=np.cumsum([len(r) for r in raw]), **STORED)
        write_text(group, "sha256", [hashlib.sha256(r).hexdigest() for r in raw])
        table.create_dataset(PAYLOAD, data=np.ones(len(rows)), **STORED)
        table.attrs["columns"] = json.dumps([*columns, PAYLOAD])
        table.attrs["metrics"] = json.dumps([*json.loads(table.attrs["metrics"]), PAYLOAD])
    return path


def _config(file: h5py.File, index: int, case_id: str) -> dict[str, object]:
    """Configuration `index` of /configs with the label PAYLOAD and the id `case_id`."""
    end = file["configs/end"][()]
    start = int(end[index - 1]) if index else 0
    config = json.loads(file["configs/json"][start : int(end[index])].tobytes())
    return {**config, "label": PAYLOAD, "case_id": case_id}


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
    # The page's own three scripts (BokehJS, the figures' JSON, the page's), and no other
    # live tag: no `<svg onload>` of a case name
    assert page.tags["script"] == 3 and page.tags["figure"] > 0
    assert not (LIVE - {"script"}) & set(page.tags) and "svg" not in page.tags, page.tags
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
    page.evaluate("() => window.pancReady")  # every figure drawn, each crafted name with it
    live = page.evaluate("document.querySelectorAll('img, script, iframe, object').length")
    figures = page.evaluate("[document.querySelectorAll('figure').length, "
                            "Object.keys(window.pancPlots).length, "
                            "document.querySelectorAll('svg').length]")  # fmt: skip
    page.close()
    assert dialogs == [] and live == 3  # the page's own scripts
    assert figures[0] == figures[1] > 0 and figures[2] == 0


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
