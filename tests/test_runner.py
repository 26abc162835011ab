"""A run's outcome: a batch that raises fails its cases only; kept cases count in the exit."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from conftest import short_text
from rich.console import Console
from typer.testing import CliRunner

import panc_cli.runner as runner
from panc_cli.cli import main
from panc_cli.cli.app import app
from panc_cli.config import ConfigError, parse_experiment
from panc_cli.report import render_report
from panc_cli.store import ResultsFile, RunWriter

QUIET = Console(stderr=True, quiet=True)
# Two batches: the CTC cases record every 10 steps, the others every 20.
TEXT = """\
name: two-batches
simulation: {duration: 0.2}
grid: {scenario: [nominal], knc: [plain], torque: [ctc, nnc, tnc]}
overrides:
  nominal-plain-nnc: {simulation: {record_every: 20}}
  nominal-plain-tnc: {simulation: {record_every: 20}}
"""


def test_a_batch_that_raises_fails_its_cases_and_the_others_finish(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run_batch = runner.run_batch

    def sometimes(cases: list, progress: object = None) -> list:
        if any(case.torque == "nnc" for case in cases):
            raise MemoryError("no room for the batch")
        return run_batch(cases, progress)

    monkeypatch.setattr(runner, "run_batch", sometimes)
    experiment = parse_experiment(TEXT, "two.yaml")
    outcome = runner.run_experiment(experiment, experiment.cases, tmp_path, console=QUIET, jobs=1)
    statuses = {r.case.case_id: r.status for r in outcome.results}
    assert statuses == {
        "nominal-plain-ctc": "ok",
        "nominal-plain-nnc": "failed",
        "nominal-plain-tnc": "failed",
    }
    assert [item[:2] for item in outcome.not_ok] == [
        ("nominal-plain-nnc", "failed"),
        ("nominal-plain-tnc", "failed"),
    ]
    with ResultsFile(outcome.path) as results:
        assert results.attrs["status"] == "complete"
        failed = results.case_attrs("nominal-plain-nnc")
        assert failed["status"] == "failed"
        assert "MemoryError: no room for the batch" in failed["message"]
        assert len(results.case_data("nominal-plain-ctc").time) == 21
    # A case with no samples is listed in the report, not drawn.
    (html,) = render_report(outcome.path, tmp_path / "report", ["html"])
    page = html.read_text()
    assert "MemoryError: no room for the batch" in page and "nominal-plain-ctc" in page


def test_resume_exits_1_when_a_kept_case_did_not_end_ok(tmp_path: Path) -> None:
    text = short_text(0.3).replace("divergence_bound: 1000.0", "divergence_bound: 0.05")
    (tmp_path / "e.yaml").write_text(text)
    experiment = parse_experiment(text, "e.yaml")
    # An interrupted run: the first case finished (diverged), the rest to do.
    writer = RunWriter.create(tmp_path, experiment, runner.utc_now())
    writer.expect([case.case_id for case in experiment.cases])
    (first,) = runner.run_batch([experiment.cases[0]])
    assert first.status == "diverged"
    writer.write_batch([runner.record(first)])
    writer.close("incomplete")
    result = CliRunner().invoke(
        app,
        ["run", str(tmp_path / "e.yaml"), "--results-dir", str(tmp_path), "--resume",
         str(writer.path)],
    )  # fmt: skip
    assert result.exit_code == 1, result.output
    assert f"{first.case.case_id}: diverged" in result.output


def test_a_results_dir_that_is_a_file_is_refused_and_nothing_is_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "e.yaml").write_text(TEXT)
    taken = tmp_path / "a-file"
    taken.write_text("")
    argv = ["panc", "run", str(tmp_path / "e.yaml"), "--results-dir", str(taken)]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit) as exit_:
        main()
    assert exit_.value.code == 2
    assert "cannot be used as a folder" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "e.yaml"]


def test_a_custom_case_may_not_take_a_paper_id_of_another_kind() -> None:
    text = "name: x\ncases:\n  nominal-plain-tnc: {scenario: nominal, knc: plain, torque: ctc}\n"
    with pytest.raises(ConfigError, match=r"x\.yaml:3:3: cases\.nominal-plain-tnc: an id of"):
        parse_experiment(text, "x.yaml")


def test_a_batchs_recording_is_let_go_once_it_is_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Batches are bounded so that one recording fits in memory: the one before must be
    gone when the next is simulated (each kernel recording watched through a weakref)."""
    import weakref

    from panc_cli.engine import simulate

    recordings: list[weakref.ref] = []
    alive: list[int] = []  # earlier recordings alive as each batch starts (a raise here
    arrays = simulate._Arrays  # would only fail the batch)

    class Watched(arrays):  # type: ignore[misc, valid-type]
        def __init__(self, packed: object) -> None:
            alive.append(sum(ref() is not None for ref in recordings))
            super().__init__(packed)
            recordings.append(weakref.ref(self.out))

    monkeypatch.setattr(simulate, "_Arrays", Watched)
    monkeypatch.setattr(runner, "MAX_BATCH", 2)
    experiment = parse_experiment(short_text(0.2), "short.yaml")
    quiet = Console(stderr=True, quiet=True)
    runner.run_experiment(experiment, experiment.cases, tmp_path, console=quiet, jobs=1)
    assert len(alive) >= 6  # twelve cases, two a batch (and the engine's probe)
    assert alive == [0] * len(alive), "a batch's recording outlived its write"
