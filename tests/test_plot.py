"""panc plot: one signal of one or more cases against time, as PNG or SVG."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from conftest import panc_here, run_main, write_run

from panc_cli.api import Run
from panc_cli.config import parse_experiment
from panc_cli.laws import LAW
from panc_cli.report.plot import default_path, matching_cases

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_one_case_as_png_at_the_default_path(
    short_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    monkeypatch.chdir(tmp_path)
    args = ["plot", str(short_run), "--case", "disturbed-neural-tnc", "--signal", "e_c"]
    code = run_main(args, monkeypatch)
    assert code == 0
    expected = Path("reports") / f"{short_run.stem}-disturbed-neural-tnc-e_c.png"
    assert capsys.readouterr().out.splitlines() == [str(expected)]
    assert (tmp_path / expected).read_bytes().startswith(PNG_MAGIC)


def test_several_cases_overlay_in_the_reports_colours(short_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "tau.svg"
    done = panc_here(
        "plot", str(short_run), "--case", "disturbed-neural-*", "--case", "nominal-plain-tnc",
        "--signal", "tau", "--out", str(out),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [str(out)]
    svg = out.read_text()
    for case_id in ("disturbed-neural-ctc", "disturbed-neural-nnc", "disturbed-neural-tnc"):
        assert f">{case_id}<" in svg
    assert ">nominal-plain-tnc<" in svg
    strokes = set(re.findall(r"stroke: (#[0-9a-f]{6})", svg))
    assert {LAW[t].colour.lower() for t in ("ctc", "nnc", "tnc")} <= strokes
    # the two TNC cases differ by their line style: one of them is dashed
    assert "stroke-dasharray" in svg


def test_globs_match_cases_in_file_order(short_run: Path) -> None:
    run = Run(short_run)
    assert matching_cases(run, ["*-plain-tnc", "nominal-plain-*"]) == [
        i for i in run.case_ids() if i.endswith("-plain-tnc") or i.startswith("nominal-plain-")
    ]
    assert default_path("RUN", ["disturbed-*", "x?"], "e_c") == Path(
        "reports/RUN-disturbed-all+x_-e_c.png"
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--case", "disturbed-neural-tcn", "--signal", "e_c"],
         "no case 'disturbed-neural-tcn' in run .*closest first\\): disturbed-neural-ctc, "
         "disturbed-neural-tnc"),
        (["--case", "robot-*", "--signal", "e_c"], "--case robot-\\*: no case of .* matches"),
        (["--case", "disturbed-neural-tnc", "--signal", "ec"],
         "no signal 'ec'; the signals are \\(closest first\\): e_c"),
        (["--case", "disturbed-neural-*", "--signal", "s"],
         "signal 's' is recorded in TNC cases only, and case disturbed-neural-ctc uses ctc"),
        (["--case", "disturbed-neural-tnc", "--signal", "e_c", "--out", "e_c.pdf"],
         "--out e_c.pdf: name a .png or a .svg file"),
    ],
)  # fmt: skip
def test_mistakes_are_refused_and_nothing_is_written(
    short_run: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys,
    args: list[str],
    message: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    assert run_main(["plot", str(short_run), *args], monkeypatch) == 2
    captured = capsys.readouterr()
    error = " ".join(captured.err.split())
    assert re.search(message, error), error
    assert captured.out == "" and "Traceback" not in captured.err
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_path_is_one_line_without_a_traceback(
    short_run: Path, tmp_path: Path
) -> None:
    folder = tmp_path / "file"
    folder.write_text("")  # a file where the output's folder would be
    done = panc_here(
        "plot", str(short_run), "--case", "disturbed-neural-tnc", "--signal", "e_c",
        "--out", str(folder / "e_c.png"),
    )  # fmt: skip
    assert done.returncode == 2
    read, *said = done.stderr.strip().splitlines()  # the run it read, then the error
    assert read == f"run {short_run.name.removesuffix('.h5')} (the file given)"
    assert len(said) == 1, done.stderr
    assert "cannot be used as a folder" in done.stderr and "Traceback" not in done.stderr
    assert done.stdout == "" and folder.read_text() == ""


STUDY = """\
name: tiny-study
simulation: {duration: 0.3}
grid: {scenario: [disturbed], knc: [neural], torque: [ctc, tnc]}
study:
  samples: 2
  seed: 5
  vary:
    robot.mass: {uniform: {low: 20.0, high: 26.0}}
"""


def test_a_study_world_is_chosen_as_the_report_chooses_it(tmp_path: Path) -> None:
    results = write_run(parse_experiment(STUDY, "tiny.yaml"), tmp_path / "results")
    out = tmp_path / "tau.svg"
    done = panc_here(
        "plot", str(results), "--world", "p0.s1", "--case", "disturbed-*", "--signal", "tau",
        "--out", str(out),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    svg = out.read_text()
    assert ">disturbed-neural-ctc<" in svg and ">disturbed-neural-tnc<" in svg
    assert "world p0.s1" in svg
    values = Run(results).case("disturbed-neural-tnc.p0.s1").signal("tau").values
    assert values.shape[1] == 2 and len(values) > 2
    assert default_path("RUN", ["disturbed-*"], "tau", "p0.s1") == Path(
        "reports/RUN-p0.s1-disturbed-all-tau.png"
    )
    unknown = panc_here("plot", str(results), "--world", "p0.s9", "--case", "x", "--signal", "e")
    assert unknown.returncode == 2 and "no world 'p0.s9'" in unknown.stderr
    assert "p0.s0" in unknown.stderr
    not_kept = panc_here(
        "plot", str(results), "--world", "p0.s0", "--case", "disturbed-neural-tnc", "--signal", "v"
    )
    assert not_kept.returncode == 2
    assert "signal 'v' was not kept for case disturbed-neural-tnc.p0.s0" in not_kept.stderr


def test_world_is_refused_for_a_run_of_no_study(short_run: Path) -> None:
    done = panc_here(
        "plot", str(short_run), "--world", "p0.s0", "--case", "nominal-plain-tnc", "--signal", "e"
    )
    assert done.returncode == 2 and "is not a study" in done.stderr
