"""`--where` given more than once on one key: every one must hold (docs/cli.md)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import run_main

import panc_cli as panc
from panc_cli.query.select import select_cases


def _case_ids(
    args: list[str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> tuple[list[str], str]:
    assert run_main(["query", "cases", *args, "--format", "json"], monkeypatch) == 0
    said = capsys.readouterr()
    run_line, *rest = said.err.splitlines()  # the run read, then what the selection says
    assert run_line.startswith("run ")
    return [row["case_id"] for row in json.loads(said.out)], " ".join(" ".join(rest).split())


def test_two_globs_on_one_key_must_both_hold(
    short_run: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    ids, said = _case_ids(
        [str(short_run), "--where", "torque=tnc", "--where", "torque=ctc"], monkeypatch, capsys
    )
    assert ids == []
    assert said == "no case matches --where torque=tnc --where torque=ctc (every one must hold)"
    ids, said = _case_ids(
        [str(short_run), "--where", "scenario=*al", "--where", "scenario=*"], monkeypatch, capsys
    )
    assert len(ids) == 6 and all(i.startswith("nominal-") for i in ids) and said == ""


def test_select_cases_ands_a_key_given_twice_with_the_other_conditions(short_run: Path) -> None:
    run = panc.open_store(short_run.parent).run(str(short_run))
    chosen = select_cases(run, ["knc=*l", "torque=?nc", "knc=*", "rms_e_pos>=0"])
    expected = [i for i in run.case_ids() if "-neural-" in i and not i.endswith("-ctc")]
    assert [case.id for case in chosen] == expected and len(expected) == 4
