"""Every command's help and table output in an 80-column terminal, through the real
command: no line over 80 columns, no `<bool>` on a flag, no option, identifier or number
broken across lines, no sentence broken where the source's lines ended (issue 26, item 1).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import re
from pathlib import Path

import pytest
import typer.core
import typer.main
import yaml
from conftest import PAPER, panc_here, panc_process
from rich.cells import cell_len
from rich.console import Console

from panc_cli.claims import CLAIMS
from panc_cli.cli.app import app
from panc_cli.config import parse_experiment
from panc_cli.metrics import METRIC_UNITS
from panc_cli.runner import run_experiment

WIDTH = 80
WIDE = 250  # wide enough that most paragraphs of a help fit on one line
UNIT_WORDS = {word for unit in METRIC_UNITS.values() for word in unit.split()} | {"s"}
PANEL = "│╭╰"

# A study of two cases over two sweep points and three worlds (12 runs of 1 s).
STUDY = """\
name: small
simulation: {duration: 1.0}
grid: {scenario: [disturbed], knc: [neural], torque: [ctc, tnc]}
study:
  sweep:
    controllers.tnc.Ks: [[20.0, 12.0], [30.0, 12.0]]
  samples: 3
  seed: 7
  vary:
    robot.mass: {normal: {mean: 22.9644, std: 2.3, truncated: [20.0, 26.0]}}
"""


def commands() -> list[tuple[str, ...]]:
    """Every command and subcommand of panc (and panc itself), as its words."""
    found: list[tuple[str, ...]] = []

    def walk(command: object, path: tuple[str, ...]) -> None:
        found.append(path)
        for name, sub in sorted(getattr(command, "commands", {}).items()):
            walk(sub, (*path, name))

    walk(typer.main.get_command(app), ())
    return found


def command_of(path: tuple[str, ...]) -> object:
    command = typer.main.get_command(app)
    for name in path:
        command = command.commands[name]  # type: ignore[attr-defined]
    return command


def help_lines(path: tuple[str, ...], width: int, monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """`panc PATH --help` in a process of its own at `width` columns: its lines."""
    monkeypatch.setenv("COLUMNS", str(width))
    done = panc_process(*path, "--help")
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def assert_fits(lines: list[str]) -> None:
    assert lines, "nothing printed"
    too_long = [line for line in lines if cell_len(line) > WIDTH]
    assert not too_long, too_long


def inside(line: str) -> str:
    """A help line's text without the panel's borders."""
    return line.strip().strip(PANEL).strip()


def segments(help_text: str) -> list[str]:
    """What a help says in one piece: each paragraph, its lines joined, but a command
    (`panc ...`) on a line of its own."""
    out = []
    for paragraph in help_text.strip().split("\n\n"):
        lines = [line.strip() for line in paragraph.strip().splitlines()]
        pieces: list[list[str]] = [[]]
        for line in lines:
            if line.startswith("panc ") and pieces[-1]:
                pieces.append([])
            pieces[-1].append(line)
        out += [" ".join(piece) for piece in pieces]
    return out


@pytest.mark.parametrize("path", commands(), ids=lambda p: " ".join(("panc", *p)))
def test_every_help_fits_80_columns_whole(
    path: tuple[str, ...], monkeypatch: pytest.MonkeyPatch
) -> None:
    lines = help_lines(path, WIDTH, monkeypatch)
    assert_fits(lines)
    text = "\n".join(lines)
    assert "<bool>" not in text
    command = command_of(path)
    params = command.get_params(typer.Context(command))  # type: ignore[attr-defined]
    options = [o for p in params if isinstance(p, typer.core.TyperOption) for o in p.opts]
    assert "--help" in options
    for option in options:  # whole on a line: never broken at a hyphen
        assert re.search(rf"(?<![\w-]){re.escape(option)}(?![\w-])", text), option
    for line in lines:
        assert not re.search(r"\w-$", inside(line)), f"broken at a hyphen: {line!r}"
    # the prose outside the panels breaks only where the next word would not fit
    for a, b in itertools.pairwise(lines):
        if not inside(a) or not inside(b) or a.lstrip()[:1] in PANEL or b.lstrip()[:1] in PANEL:
            continue
        if b.strip().startswith("panc ") or a.strip().startswith("Usage:"):
            continue
        room = WIDTH - 2  # a space each side
        assert len(a.rstrip()) + 1 + len(b.split()[0]) > room, f"a stray break: {a!r} / {b!r}"


@pytest.mark.parametrize("path", commands(), ids=lambda p: " ".join(("panc", *p)))
def test_every_help_paragraph_is_one_line_where_there_is_room(
    path: tuple[str, ...], monkeypatch: pytest.MonkeyPatch
) -> None:
    """At 250 columns each paragraph of the command's help, and each command's first
    paragraph in its group's list, is on one line where it fits in one (a docstring's own
    line ends kept would show here as breaks), and a longer one is on lines that follow
    each other, wrapped by rich."""
    lines = [" ".join(inside(line).split()) for line in help_lines(path, WIDE, monkeypatch)]
    command = command_of(path)
    said = segments(command.help or "")  # type: ignore[attr-defined]
    for sub in getattr(command, "commands", {}).values():
        said.append(segments(sub.help or "")[0])
    assert said
    room = WIDE - 4  # a panel's border and a space each side
    for segment in said:
        if len(segment) <= room:
            assert any(segment in line for line in lines), segment
        else:
            assert any(
                segment in " ".join(lines[i : i + 1 + len(segment) // room])
                for i in range(len(lines))
            ), segment


def csv_header(*args: str | Path) -> list[str]:
    done = panc_here(*args, "--format", "csv")
    assert done.returncode == 0, done.stderr
    return next(csv.reader(io.StringIO(done.stdout)))


def shown(*args: str | Path, monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """`panc ARGS` at 80 columns (stdout not a terminal, as when piped): its lines."""
    monkeypatch.setenv("COLUMNS", str(WIDTH))
    done = panc_here(*args)
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def headers(lines: list[str]) -> list[tuple[list[str], list[str]]]:
    """Each table's header, found by the rule under it: the names on their line, and the
    units on the line under them (empty where a column or the table has none), cut at
    the rule's breaks between columns."""
    found = []
    for i, line in enumerate(lines):
        if not line.strip() or set(line) - {"─", " "}:
            continue
        spans = [m.span() for m in re.finditer("─+", line)]
        above = lines[i - 1].split()
        with_units = bool(above) and set(above) <= UNIT_WORDS
        names = lines[i - 2] if with_units else lines[i - 1]
        units = lines[i - 1] if with_units else ""
        found.append(
            ([names[a:b].strip() for a, b in spans], [units[a:b].strip() for a, b in spans])
        )
    return found


def assert_table_whole(lines: list[str], allowed: list[str], must: list[str]) -> None:
    """Fits 80 columns; every header a name of `allowed` (none broken: a piece of one is
    not a name), those of `must` among them; no line starting with the piece of a name."""
    assert_fits(lines)
    found = headers(lines)
    assert found, "no table"
    names = [name for names, _ in found for name in names]
    assert set(names) <= set(allowed), set(names) - set(allowed)
    assert set(must) <= set(names), set(must) - set(names)
    assert not [line for line in lines if re.match(r"\s*_\w", line)]


def assert_ids_whole(lines: list[str], ids: list[str]) -> None:
    for case_id in ids:
        assert any(re.search(rf"(?<![\w.-]){re.escape(case_id)}(?![\w-])", ln) for ln in lines)


@pytest.fixture(scope="module")
def study_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    experiment = parse_experiment(STUDY, "small.yaml")
    folder = tmp_path_factory.mktemp("study80")
    quiet = Console(stderr=True, quiet=True)
    return run_experiment(experiment, experiment.cases, folder, console=quiet).path


def test_validate_prints_a_table_that_fits(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    lines = shown("validate", PAPER, monkeypatch=monkeypatch)
    assert lines[0] == f"{PAPER}: 12 cases"
    assert "\t" not in "\n".join(lines)
    assert_table_whole(lines, ["case_id", "label", "dt", "T", "sha256"], ["case_id", "sha256"])
    assert headers(lines)[0][1] == ["", "", "s", "s", ""]  # dt and T, in s
    experiment = parse_experiment(PAPER.read_text(), str(PAPER))
    assert_ids_whole(lines, [case.case_id for case in experiment.cases])
    for case in experiment.cases:  # its row: id, dt, T and the hash's 12 digits
        row = next(line.split() for line in lines if line.split()[:1] == [case.case_id])
        assert row[-3:] == ["0.001", "125.7", case.config_sha256()[:12]]
    for case in experiment.cases:  # its resolved parameters, as YAML that reads back
        lines = shown("validate", PAPER, "--show", case.case_id, monkeypatch=monkeypatch)
        assert max(len(line) for line in lines) <= WIDTH, case.case_id
        resolved = yaml.safe_load("\n".join(lines[1:]))
        assert resolved == case.parameters.model_dump(mode="json"), case.case_id
    (tmp_path / "study.yaml").write_text(STUDY)
    lines = shown("validate", tmp_path / "study.yaml", monkeypatch=monkeypatch)
    assert_table_whole(lines, ["case_id", "label", "dt", "T"], ["case_id", "label", "dt", "T"])
    assert_ids_whole(lines, ["disturbed-neural-ctc", "disturbed-neural-tnc"])


def test_query_tables_fit_with_every_name_and_unit_whole(
    short_run: Path, ks_run: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with_ids = ["case_id", "status"]
    for args, must in (
        (("query", "runs", "--results-dir", short_run.parent), ["run_id", "path"]),
        (("query", "cases", short_run), ["case_id", "steps_completed"]),
        (("query", "metrics", short_run), [*with_ids, "rms_e_pos_tail", "tv_tau_1"]),
        (("query", "metrics", short_run, "-m", "*"), [*with_ids, *METRIC_UNITS]),
    ):
        lines = shown(*args, monkeypatch=monkeypatch)
        assert_table_whole(lines, csv_header(*args), must)
    assert "rms_e_pos_tail" in lines[1].split()  # not rms_e_pos over _tail
    units = {n: u for names, us in headers(lines) for n, u in zip(names, us) if n in METRIC_UNITS}
    assert units == METRIC_UNITS  # each under its name, as the report has them
    ids = json.loads(panc_here("query", "cases", short_run, "--format", "json").stdout)
    assert_ids_whole(lines, [row["case_id"] for row in ids])

    args = ("query", "diff", short_run, ks_run)
    lines = shown(*args, monkeypatch=monkeypatch)
    every = ["parameter", "a", "b", "cases", "case_id", "metric", "change", "change_percent"]
    assert_table_whole(lines, every, every)
    assert "controllers.tnc.Ks" in "\n".join(lines)


def test_query_study_is_one_table_of_point_case_metric_and_statistics(
    study_run: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    columns = csv_header("query", "study", study_run)
    for metrics in ((), ("-m", "rms_e_pos_tail", "-m", "mean_e_c_tail_*")):
        lines = shown("query", "study", study_run, *metrics, monkeypatch=monkeypatch)
        assert_table_whole(lines, columns, ["case", "worlds", "median", "q05", "q95", "worst"])
        assert len(headers(lines)) == 1, "one table, its columns beside each other"
        names = headers(lines)[0][0]
        assert names == ["case", "worlds", "median", "q05", "q95", "worst", "worst_world"]
        rows = json.loads(
            panc_here("query", "study", study_run, *metrics, "--format", "json").stdout
        )
        for metric in {row["metric"] for row in rows}:
            for point, values in ((0, "[20.0, 12.0]"), (1, "[30.0, 12.0]")):
                heading = f"{metric} ({METRIC_UNITS[metric]}), point {point}: "
                assert f" {heading}controllers.tnc.Ks = {values}" in lines
        # each row under its heading: the case and its numbers, as json has them
        heading = None
        for line in lines:
            if "), point " in line:
                heading = line.strip()
            elif heading and line.split()[:1] and line.split()[0].startswith("disturbed-"):
                cells = line.split()
                metric, point = heading.split(" (")[0], int(heading.split("point ")[1][0])
                (row,) = [
                    r
                    for r in rows
                    if (r["metric"], r["point"], r["case"]) == (metric, point, cells[0])
                ]
                assert int(cells[1]) == row["worlds"] and cells[-1] == row["worst_world"]
                for cell, name in zip(cells[2:6], ("median", "q05", "q95", "worst")):
                    assert float(cell) == pytest.approx(row[name], rel=5e-4)
        assert lines[-1].strip() == "missing: none (every world has a value of each metric)"
    # 1 s runs never settle: every world lacks settling_time_e_pos, and `missing` says so
    lines = shown(
        "query", "study", study_run, "-m", "settling_time_e_pos", "-m", "effort",
        monkeypatch=monkeypatch,
    )  # fmt: skip
    assert_fits(lines)
    [(names, _)] = headers(lines)
    assert names == ["case", "worlds", "missing", "median", "q05", "q95", "worst", "worst_world"]
    assert " settling_time_e_pos (s), point 1: controllers.tnc.Ks = [30.0, 12.0]" in lines
    rows = [line.split() for line in lines if line.startswith(" disturbed-")]
    assert [row[1:3] for row in rows] == [["3", "3"]] * 4 + [["3", "0"]] * 4
    assert not any("missing: none" in line for line in lines)


def test_claims_say_each_claims_statement_and_fit(
    short_run: Path, study_run: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for run in (short_run, study_run):
        lines = shown("claims", run, monkeypatch=monkeypatch)
        assert_fits(lines)
        said = " ".join(" ".join(lines).split())
        for claim in CLAIMS:
            assert claim.paper in said, claim.id
        assert not [line for line in lines if re.search(r"\w-$", line)]
    lines = shown("claims", short_run, monkeypatch=monkeypatch)
    for claim in CLAIMS:  # on the lines under the claim's own
        at = next(i for i, line in enumerate(lines) if line.startswith(f"{claim.id}  "))
        assert lines[at + 1].strip() and claim.paper.startswith(lines[at + 1].strip())
        assert " ".join(" ".join(lines[at + 1 : at + 4]).split()).startswith(claim.paper)
    checks = json.loads(panc_here("claims", short_run, "--format", "json").stdout)
    ids = {
        i
        for claim in checks
        for c in claim["checks"]
        for i in re.findall(r"C\([^)]*\)", c["check"])
    }
    for case in ids:
        assert any(case in line for line in lines), case


def test_the_claims_statements_are_those_of_docs_claims_md() -> None:
    """Each claim's statement (`paper`), declared beside its checks, is docs/claims.md's
    `paper` cell, σ and Ĥ there spelt sigma and H_hat as in the checks."""
    docs = (Path(__file__).parent.parent / "docs" / "claims.md").read_text()
    cells = dict(re.findall(r"^\| ([PR]\d) \| ([^|]+) \|", docs, re.MULTILINE))
    assert list(cells) == [claim.id for claim in CLAIMS]
    for claim in CLAIMS:
        assert cells[claim.id].strip().replace("σ", "sigma").replace("Ĥ", "H_hat") == claim.paper
