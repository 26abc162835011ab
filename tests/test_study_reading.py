"""Reading a study back: a drawn text parameter, sweep values that read alike, claim
quantities no case has or that an older file lacks, and the API's frames from the table."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import page_documents, run_main, write_run

import panc_cli as panc
from panc_cli.config import parse_experiment
from panc_cli.report.mpl import render
from panc_cli.report.worlds import load_study, plan_study_figures

# Two CTC cases (no P_hat_s: its claim quantities are in no row), two sweep values that
# read 22.96 to 4 digits, and a drawn text parameter.
STUDY = """\
name: text-draw
simulation: {duration: 0.5}
grid: {scenario: [nominal, disturbed], knc: [plain], torque: [ctc]}
study:
  sweep:
    robot.mass: [22.96, 22.9644]
    disturbance.f_s: [[1.5, 1.5], [3.0, 3.0]]
  samples: 2
  seed: 3
  vary:
    controllers.knc.network.layout: {choice: [diagonal, grid]}
  store: [e, sigma]
"""


@pytest.fixture(scope="module")
def study_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    experiment = parse_experiment(STUDY, "text-draw.yaml")
    return write_run(experiment, tmp_path_factory.mktemp("text-draw"))


def test_a_study_that_draws_a_text_parameter_is_reported(
    study_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "report"
    args = ["report", str(study_run), "--out", str(out), "--format", "html", "--jobs", "1"]
    assert run_main(args, monkeypatch) == 0
    html = (out / "report.html").read_text()
    # the scatter draws the text parameter as its categories
    scatter = json.dumps(page_documents(html)["fig-study-scatter"])
    ticks = re.findall(r'\[\d+, "(diagonal|grid)"\]', scatter)
    assert sorted(set(ticks)) == ["diagonal", "grid"]
    # the worst worlds name the value drawn
    assert re.search(r"controllers\.knc\.network\.layout = (diagonal|grid)", html)
    # sweep values that read alike to 4 digits are told apart
    assert "robot.mass = 22.96; " in html and "robot.mass = 22.9644; " in html
    assert "[22.96, 22.9644]" in html


def test_the_heat_map_has_a_cell_per_sweep_point(study_run: Path) -> None:
    study = load_study(panc.open_store(study_run.parent).run(str(study_run)))
    assert study is not None
    [heat_map] = [f for f in plan_study_figures(study) if f.id == "fig-study-heat-map"]
    figure = render(heat_map.spec())
    table = study.table
    for ax, case in zip(figure.axes, study.cases):
        grid = np.asarray(ax.images[0].get_array())
        assert grid.shape == (2, 2)
        for point in range(4):  # the first swept path gives the rows
            rows = (table["case"] == case) & (table["point"] == point)
            expected = np.median(table["rms_e_pos_tail"][rows])
            assert grid[divmod(point, 2)] == pytest.approx(expected, rel=1e-12), (case, point)
        assert [t.get_text() for t in ax.get_yticklabels()] == ["22.96", "22.9644"]


def test_a_claim_quantity_no_case_has_is_stored_as_nan(study_run: Path) -> None:
    with h5py.File(study_run, "r") as file:
        stored = file["study/claim_mean_P_hat_s_1"]
        assert stored.dtype == np.float64
        assert np.isnan(stored[()]).all() and len(stored) == 16
    table = panc.open_store(study_run.parent).run(str(study_run)).study_table()
    assert table["claim_mean_P_hat_s_2"].dtype == np.float64
    assert np.isnan(table["claim_mean_P_hat_s_2"]).all()
    assert np.isfinite(table["claim_mean_e_pos"]).all()  # the others are numbers


def _as_older(path: Path, quantity: str) -> None:
    """Make `path` a study file written before claim quantity `quantity` existed: no
    `/study` column of it, and no value of it in any case's `claim_quantities` (a text
    column of the case table, rewritten in place)."""
    with h5py.File(path, "r+") as file:
        group = file["study"]
        del group[f"claim_{quantity}"]
        columns = [c for c in json.loads(group.attrs["columns"]) if c != f"claim_{quantity}"]
        group.attrs["columns"] = json.dumps(columns)
        stored = file["cases/claim_quantities"]
        texts = []
        for text in stored.asstr()[()]:
            quantities = json.loads(text)
            del quantities[quantity]
            texts.append(json.dumps(quantities).encode())
        stored[...] = np.array(texts, dtype=stored.dtype)


def test_claims_of_an_older_study_file_read_an_added_quantity_as_absent(
    study_run: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    def claims(*args: str) -> dict[tuple[int, str], dict]:
        assert run_main(["claims", *args, "--format", "json"], monkeypatch) == 0
        rows = json.loads(capsys.readouterr().out)
        return {(row.get("point", 0), row["id"]): row for row in rows}

    before = claims(str(study_run))
    older = tmp_path / study_run.name
    shutil.copy(study_run, older)
    _as_older(older, "mean_abs_sigma_2")  # P3 reads it, of C(disturbed-plain-ctc)
    after = claims(str(older))
    assert before.keys() == after.keys() and len(after) == 4 * 13
    for (point, claim), row in after.items():
        if claim != "P3":  # every other claim reads as before
            assert row == before[point, claim], (point, claim)
            continue
        assert before[point, claim]["worlds"] == 2 and row["worlds"] == 0
        assert row["not_applicable"] == 2 and row["reproduced"] == 0
        assert (
            "needs the claim quantity mean_abs_sigma_2, which the results file does not have "
            "(an older panc wrote it)" in row["note"]
        )
    # one world's claims compute it again from the signals the study kept (sigma)
    world = ("--world", "p0.s0")
    assert claims(str(older), *world)[0, "P3"] == claims(str(study_run), *world)[0, "P3"]


def test_metrics_frame_of_a_study_is_made_from_its_table(
    study_run: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = panc.open_store(study_run.parent).run(str(study_run))
    opened = []
    real = h5py.File

    def counted(*args: object, **kwargs: object) -> h5py.File:
        opened.append(args[0])
        return real(*args, **kwargs)

    monkeypatch.setattr(h5py, "File", counted)
    frame = run.metrics_frame()
    assert opened == []  # the table was read when the run was opened
    monkeypatch.undo()
    assert len(frame) == 16
    for case in run.cases():
        row = frame.loc[case.id]
        for key in ("scenario", "torque", "label", "status"):
            assert row[key] == case.attrs[key], (case.id, key)
        for name, value in case.metrics.items():
            assert row[name] == value or (math.isnan(row[name]) and math.isnan(value))
