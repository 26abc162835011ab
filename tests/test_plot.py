"""panc plot: one signal of one or more cases against time, as PNG or SVG."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from conftest import panc_here, run_main, short_text, write_run

from panc_cli.api import Run
from panc_cli.config import parse_experiment
from panc_cli.laws import LAW
from panc_cli.report import plot
from panc_cli.report.plot import default_path, matching_cases
from panc_cli.report.spec import REFERENCE_COLOUR, Dash, FigureSpec, Kind, axis_label, fit_range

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
        (["--case", "disturbed-neural-tnc", "--signal", "e_c", "--component", "w"],
         "--component w: signal e_c has no such component; its components are v, omega, "
         "or by number 1 or 2$"),
        (["--case", "disturbed-neural-tnc", "--signal", "q", "--component", "4"],
         "--component 4: .* are x, y, theta, or by number 1 to 3, or xy for the path"),
        (["--case", "disturbed-neural-tnc", "--signal", "e", "--component", "xy"],
         "--component xy: signal e has no such component"),
        (["--case", "disturbed-neural-tnc", "--signal", "e_c", "--component", "01"],
         "--component 01: signal e_c has no such component; its components are v, omega"),
        (["--case", "disturbed-neural-tnc", "--signal", "e_c", "--component", "\u0661"],
         "--component \u0661: signal e_c has no such component"),
        (["--case", "disturbed-neural-tnc", "--signal", "e_c", "--from", "nan"],
         "--from nan: not a time; give a finite number of seconds \\(--from 0.5\\), or "
         "leave --from out for the run's start"),
        (["--case", "disturbed-neural-tnc", "--signal", "e_c", "--to", "inf"],
         "--to inf: not a time; .* leave --to out for the run's end"),
        (["--case", "disturbed-neural-tnc", "--signal", "e_c", "--from", "-inf"],
         "--from -inf: not a time"),
        (["--case", "disturbed-neural-tnc", "--signal", "e_c", "--from", "2", "--to", "1"],
         "--from 2 --to 1: the window is empty; --to must come after --from"),
        (["--case", "disturbed-neural-tnc", "--signal", "e_c", "--from", "1", "--to", "1"],
         "--from 1 --to 1: the window is empty"),
        (["--case", "disturbed-*", "--signal", "e_c", "--from", "3.5"],
         "--from 3.5: outside the recorded time; the cases drawn record t = 0 to 3 s"),
        (["--case", "disturbed-*", "--signal", "e_c", "--to", "-1"],
         "--to -1: outside the recorded time"),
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


@pytest.fixture(scope="module")
def heavy_run(short_run: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """disturbed-neural-tnc of the short suite with a heavier robot, m = 30 kg, in the
    short run's folder, as a user runs it: `--only`, `--set robot.mass=30`, `--name`."""
    experiment = tmp_path_factory.mktemp("heavy") / "short.yaml"
    experiment.write_text(short_text())
    results = tmp_path_factory.mktemp("runs")
    done = panc_here(
        "run", str(experiment), "--only", "disturbed-neural-tnc", "--set", "robot.mass=30",
        "--name", "heavy30", "--results-dir", str(results),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return Path(done.stdout.splitlines()[-1])


def drawn_spec(
    args: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> tuple[FigureSpec, str]:
    """The figure spec `panc plot ARGS` draws (the command runs whole, writing its file)
    and the path it printed."""
    specs: list[FigureSpec] = []
    drawn = plot.render

    def recording(spec: FigureSpec):
        specs.append(spec)
        return drawn(spec)

    monkeypatch.setattr(plot, "render", recording)
    code = run_main(["plot", *args], monkeypatch)
    captured = capsys.readouterr()
    assert code == 0, captured.err
    (spec,) = specs
    return spec, captured.out.strip()


def test_the_window_keeps_the_samples_within_it(
    short_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    out = tmp_path / "tau.svg"
    args = [str(short_run), "--case", "disturbed-neural-*", "--signal", "tau",
            "--from", "0.5", "--to", "2.25", "--out", str(out)]  # fmt: skip
    spec, printed = drawn_spec(args, monkeypatch, capsys)
    assert printed == str(out) and out.read_text().startswith("<?xml")
    run = Run(short_run)
    for panel_k, panel in enumerate(spec.panels):
        assert len(panel.series) == 3
        for series in panel.series:
            case_id = series.label.text
            recorded = run.case(case_id).signal("tau")
            kept = recorded.between(0.5, 2.25)
            np.testing.assert_array_equal(series.x, kept.time)
            np.testing.assert_array_equal(series.y, kept.values[:, panel_k])
            assert series.x[0] >= 0.5 and series.x[-1] <= 2.25
            # the window is cut from the run, not the run itself: 0 s and 3 s are left out
            assert recorded.time[0] < 0.5 and recorded.time[-1] > 2.25
            assert len(kept.time) < len(recorded.time) and len(kept.time) > 100


def test_a_window_partly_outside_the_run_is_cut_to_it(
    short_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    args = [str(short_run), "--case", "nominal-plain-ctc", "--signal", "e", "--from", "-5",
            "--to", "0.1", "--out", str(tmp_path / "e.png")]  # fmt: skip
    spec, _ = drawn_spec(args, monkeypatch, capsys)
    (series, *_) = spec.panels[0].series
    assert series.x[0] == 0.0 and series.x[-1] <= 0.1 < series.x[-1] + 0.01


@pytest.mark.parametrize("component", ["omega", "2"])
def test_one_component_by_name_or_number(
    short_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys, component: str
) -> None:
    monkeypatch.chdir(tmp_path)
    args = [str(short_run), "--case", "disturbed-neural-tnc", "--signal", "e_c",
            "--component", component]  # fmt: skip
    spec, printed = drawn_spec(args, monkeypatch, capsys)
    # named by the component's name, however --component gave it
    assert printed == f"reports/{short_run.stem}-disturbed-neural-tnc-e_c-omega.png"
    assert Path(printed).read_bytes().startswith(PNG_MAGIC)
    (panel,) = spec.panels
    assert panel.y_label == axis_label("e_c", 1) and panel.y_label.text == "e_c2 (rad/s)"
    (series,) = panel.series
    values = Run(short_run).case("disturbed-neural-tnc").signal("e_c").values
    np.testing.assert_array_equal(series.y, values[:, 1])
    assert "(e_c omega)" in spec.title


def test_two_runs_overlaid_are_named_in_the_legend_with_each_true_inertia(
    short_run: Path, heavy_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """The paper's robot against a heavier one: Ĥ of disturbed-neural-tnc of each, with
    the true m of each run and the one I both share (82)."""
    out = tmp_path / "H_hat.svg"
    args = [str(short_run), "--run", str(heavy_run), "--case", "disturbed-neural-tnc",
            "--signal", "H_hat", "--out", str(out)]  # fmt: skip
    spec, _ = drawn_spec(args, monkeypatch, capsys)
    entries = [entry.label.text for entry in spec.legend_entries()]
    assert entries == [
        "true value, short",
        "true value, heavy30",
        "short",
        "heavy30",
        "true value",
    ]
    mass, inertia = spec.panels[0].series[:2], spec.panels[1].series[:1]
    assert all(series.kind == Kind.HLINE for series in (*mass, *inertia))
    assert [float(s.y) for s in mass] == [22.9644, 30.0]
    # I, the same in both runs: drawn once, in the report's style
    assert [float(s.y) for s in inertia] == [0.4732]
    assert inertia[0].colour == REFERENCE_COLOUR and inertia[0].label.text == "true value"
    paper, heavy = spec.panels[0].series[2:]
    np.testing.assert_array_equal(
        heavy.y, Run(heavy_run).case("disturbed-neural-tnc").signal("H_hat").values[:, 0]
    )
    assert not np.array_equal(paper.y[: len(heavy.y)], heavy.y)  # a heavier robot
    # one case of two runs: told apart by more than the dash, the shade of its colour
    assert paper.colour == LAW["tnc"].colour and heavy.colour != paper.colour
    assert paper.dash != heavy.dash
    # each run's m in the shade of that run's line, dashed
    assert [s.colour for s in mass] == [paper.colour, heavy.colour]
    assert all(s.dash == Dash.DASHED for s in mass)
    svg = out.read_text()
    assert ">short<" in svg and ">heavy30<" in svg and ">true value, heavy30<" in svg
    assert "disturbed-neural-tnc of short and heavy30" in svg
    again = panc_here(
        "plot", str(short_run), "--run", str(short_run), "--case", "disturbed-neural-tnc",
        "--signal", "e", "--out", str(tmp_path / "again.png"),
    )  # fmt: skip
    assert again.returncode == 2 and "is drawn already" in again.stderr
    assert not (tmp_path / "again.png").exists()


def test_the_true_value_of_one_run_and_the_cases_of_one_control_in_shades(
    short_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    out = tmp_path / "H_hat.svg"
    args = [str(short_run), "--case", "*-neural-tnc", "--signal", "H_hat", "--out", str(out)]
    spec, _ = drawn_spec(args, monkeypatch, capsys)
    truth, disturbed, nominal = spec.panels[0].series
    assert truth.kind == Kind.HLINE and float(truth.y) == 22.9644
    assert truth.label.text == "true value"
    svg = out.read_text()
    assert ">true value<" in svg
    strokes = set(re.findall(r"stroke: (#[0-9a-f]{6})", svg))
    assert {disturbed.colour.lower(), nominal.colour.lower()} <= strokes
    assert len({disturbed.colour, nominal.colour}) == 2


def test_references_are_drawn_with_the_signals_that_follow_them(
    short_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    run = Run(short_run).case("disturbed-neural-tnc")
    args = [str(short_run), "--case", "disturbed-neural-tnc", "--signal", "q", "--out",
            str(tmp_path / "q.png")]  # fmt: skip
    spec, _ = drawn_spec(args, monkeypatch, capsys)
    for k, panel in enumerate(spec.panels):
        reference, own = panel.series
        assert reference.label.text == "reference" and reference.on_top
        np.testing.assert_array_equal(reference.y, run.signal("q_r").values[:, k])
        np.testing.assert_array_equal(own.y, run.signal("q").values[:, k])
    args = [str(short_run), "--case", "disturbed-neural-tnc", "--signal", "q", "--component",
            "xy", "--to", "1", "--out", str(tmp_path / "xy.svg")]  # fmt: skip
    spec, _ = drawn_spec(args, monkeypatch, capsys)
    (panel,) = spec.panels
    paths = [s for s in panel.series if s.kind == Kind.PATH]
    assert [s.label.text for s in paths] == ["reference", "disturbed-neural-tnc"]
    q_r = run.signal("q_r").between(None, 1).values
    np.testing.assert_array_equal(np.column_stack([paths[0].x, paths[0].y]), q_r[:, :2])
    assert panel.equal_aspect and panel.x_label == axis_label("q", 0)
    args = [str(short_run), "--case", "disturbed-neural-tnc", "--signal", "P_hat_s", "--out",
            str(tmp_path / "p.png")]  # fmt: skip
    spec, _ = drawn_spec(args, monkeypatch, capsys)
    friction, own = spec.panels[0].series
    assert friction.label.text == "τ_p (81)"
    np.testing.assert_array_equal(friction.y, run.signal("tau_p").values[:, 0])


def test_a_true_value_every_case_of_a_run_shares_is_labelled_by_the_run(
    short_run: Path, heavy_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """Three cases of the paper's robot and one heavier: m twice, once per run, each in
    the shade of the run's first case; I once, black."""
    args = [str(short_run), "--run", str(heavy_run), "--case", "disturbed-neural-*",
            "--signal", "H_hat", "--out", str(tmp_path / "H_hat.png")]  # fmt: skip
    spec, _ = drawn_spec(args, monkeypatch, capsys)
    mass = [s for s in spec.panels[0].series if s.kind == Kind.HLINE]
    lines = {s.label.text: s for s in spec.panels[0].series if s.kind == Kind.LINE}
    assert [(s.label.text, float(s.y)) for s in mass] == [
        ("true value, short", 22.9644),
        ("true value, heavy30", 30.0),
    ]
    assert mass[0].colour == lines["short: disturbed-neural-ctc"].colour == LAW["ctc"].colour
    assert mass[1].colour == lines["heavy30: disturbed-neural-tnc"].colour
    (inertia,) = [s for s in spec.panels[1].series if s.kind == Kind.HLINE]
    assert inertia.label.text == "true value" and inertia.colour == REFERENCE_COLOUR


ENDINGS = """\
name: endings
simulation: {duration: 1.0}
cases:
  stops-singular:
    scenario: nominal
    knc: plain
    torque: ctc
    robot: {q0: [0.6, 0.0, 0.0]}
  diverges:
    scenario: nominal
    knc: plain
    torque: nnc
    simulation: {divergence_bound: 0.5}
  goes-on: {scenario: nominal, knc: plain, torque: tnc}
"""


@pytest.fixture(scope="module")
def endings_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A case that stops singular near t = 0.32 s, one that diverges at once, one ok."""
    return write_run(parse_experiment(ENDINGS, "endings.yaml"), tmp_path_factory.mktemp("end"))


def test_cases_without_a_sample_in_the_window_are_left_out_and_named(
    endings_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    stopped = Run(endings_run).case("stops-singular").signal("e")
    assert stopped.time[-1] < 0.5 and Run(endings_run).case("diverges").signal("e").time[-1] < 0.5
    args = ["plot", str(endings_run), "--case", "*", "--signal", "e", "--from", "0.5",
            "--out", str(tmp_path / "e.svg")]  # fmt: skip
    assert run_main(args, monkeypatch) == 0
    err = capsys.readouterr().err
    said = "--from 0.5: no sample of stops-singular, diverges in the window; left out"
    assert said in " ".join(err.split()) and err.count("left out") == 1
    svg = (tmp_path / "e.svg").read_text()
    assert ">goes-on<" in svg and "stops-singular" not in svg and "diverges" not in svg


def test_the_path_is_sized_to_the_cases_that_ended_ok(
    endings_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    args = [str(endings_run), "--case", "*", "--signal", "q", "--component", "xy",
            "--out", str(tmp_path / "xy.png")]  # fmt: skip
    spec, _ = drawn_spec(args, monkeypatch, capsys)
    (panel,) = spec.panels
    q = Run(endings_run).case("goes-on").signal("q").values
    assert panel.x_range == fit_range(q[:, 0]) and panel.y_range == fit_range(q[:, 1])
    # the case that stopped singular went outside them (from x = 0.6 m)
    run = Run(endings_run)
    every = np.concatenate([run.case(i).signal("q").values for i in run.case_ids()])
    assert fit_range(every[:, 0]) != panel.x_range and panel.equal_aspect


def test_more_than_four_cases_of_one_control_never_look_alike(
    short_run: Path, heavy_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    """The four TNC cases of the paper and a heavier robot's: five looks, none repeated,
    none as dark as the black reference."""
    args = [str(short_run), "--run", str(heavy_run), "--case", "*-tnc", "--signal", "e_c",
            "--component", "1", "--out", str(tmp_path / "e_c.png")]  # fmt: skip
    spec, _ = drawn_spec(args, monkeypatch, capsys)
    own = [s for s in spec.panels[0].series if s.kind == Kind.LINE and not s.on_top]
    assert len(own) == 5
    assert len({(s.colour, s.dash) for s in own}) == 5
    assert len({s.colour for s in own}) == 5
    base = max(int(LAW["tnc"].colour[i : i + 2], 16) for i in (1, 3, 5))
    for series in own:  # at most 45 % black mixed in: the brightest channel shows it
        brightest = max(int(series.colour[i : i + 2], 16) for i in (1, 3, 5))
        assert brightest >= 0.55 * base - 1


def test_each_window_has_its_own_default_file(
    short_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    monkeypatch.chdir(tmp_path)
    written = []
    for window in (["--from", "0.5"], ["--from", "0.5", "--to", "2"], ["--to", "1e-1"]):
        args = ["plot", str(short_run), "--case", "disturbed-neural-tnc", "--signal", "tau",
                "--component", "1", *window]  # fmt: skip
        assert run_main(args, monkeypatch) == 0
        written.append(capsys.readouterr().out.strip())
    stem = f"reports/{short_run.stem}-disturbed-neural-tnc-tau-1"
    assert written == [f"{stem}-from0.5.png", f"{stem}-from0.5-to2.png", f"{stem}-to0.1.png"]
    assert all(Path(path).read_bytes().startswith(PNG_MAGIC) for path in written)
