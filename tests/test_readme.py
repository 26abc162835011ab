"""Every shell and Python snippet of README.md runs, in order, as a reader would run them.

The reader has run the Quick start's first command (the paper suite into results/) in a
checkout; the snippets then run in that folder, the shell ones with `set -euo pipefail`
and panc on the PATH, the Python ones in this interpreter.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import pytest
from conftest import PAPER, ROOT, run_main

FENCE = re.compile(r"^```(sh|python)\n(.*?)^```", re.MULTILINE | re.DOTALL)


def snippets() -> list[tuple[str, str]]:
    """(language, code) of each `sh` and `python` block of README.md, in order."""
    return FENCE.findall((ROOT / "README.md").read_text())


def test_the_readme_has_snippets_of_both_kinds() -> None:
    assert {language for language, _ in snippets()} == {"sh", "python"}


class Ran(NamedTuple):
    """One README snippet as it ran in the reader's folder."""

    index: int  # from 0, in the README's order
    language: str  # "sh" or "python"
    code: str
    done: subprocess.CompletedProcess[str]


@pytest.fixture(scope="module")
def reader(tmp_path_factory: pytest.TempPathFactory, paper_run: Path) -> tuple[Path, list[Ran]]:
    """The reader's folder after the README's snippets ran there in order, up to the first
    that failed, and each snippet's outcome: made once for this file's tests (the short
    study of the README is one of them)."""
    folder = tmp_path_factory.mktemp("reader")
    shutil.copy(PAPER, folder / "experiments.yaml")
    shutil.copytree(ROOT / "examples", folder / "examples")
    (folder / "results").mkdir()
    shutil.copy(paper_run, folder / "results" / paper_run.name)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    ran = []
    for index, (language, code) in enumerate(snippets()):
        if language == "sh":
            command = ["bash", "-c", "set -euo pipefail\n" + code]
        else:
            command = [sys.executable, "-c", code]
        done = subprocess.run(
            command, cwd=folder, env=env, capture_output=True, text=True, timeout=600
        )
        ran.append(Ran(index, language, code, done))
        if done.returncode != 0:
            break
    return folder, ran


def test_every_readme_snippet_runs_in_order(reader: tuple[Path, list[Ran]]) -> None:
    _, ran = reader
    for index, language, code, done in ran:
        assert done.returncode == 0, (
            f"README snippet {index + 1} ({language}) failed:\n{code}\n"
            f"stdout:\n{done.stdout[-2000:]}\nstderr:\n{done.stderr[-2000:]}"
        )
        assert "Traceback" not in done.stderr, (index, done.stderr)
    assert len(ran) == len(snippets())


def test_the_short_study_and_the_claims_context_rule_agree(
    reader: tuple[Path, list[Ran]],
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """The README's short study runs for less than the paper's T, so its claims are read
    with their context (docs/claims.md): the note the README quotes is the one `panc
    claims` prints, and P1, P2 and P5-P8 come out 0 / 4 as it says. The study is the one
    the README's own command wrote into the reader's folder."""
    from panc_cli.claims import PAPER_T

    readme = " ".join((ROOT / "README.md").read_text().split())
    command = next(
        line
        for _, code in snippets()
        for line in code.splitlines()
        if line.startswith("panc run examples/robustness.yaml")
    )
    duration = float(re.search(r"--set simulation\.duration=(\S+)", command)[1])
    samples = int(re.search(r"--set study\.samples=(\S+)", command)[1])
    assert duration < PAPER_T
    quoted = re.search(r"`(read with: in \d+ of \d+ worlds, first p0\.s0: .*?) \.\.\.`", readme)
    assert quoted is not None
    assert f"a run of {duration:g} s, shorter than the paper's T = 40π s" in quoted[1]
    assert f"P1, P2 and P5–P8 come out 0 / {samples}" in readme
    folder, ran = reader
    (study,) = [snippet for snippet in ran if command in snippet.code.splitlines()]
    assert study.done.returncode == 0, study.done.stderr
    monkeypatch.chdir(folder)
    monkeypatch.setenv("COLUMNS", "200")
    assert run_main(["claims", "--results-dir", "studies"], monkeypatch) == 0
    assert quoted[1] in " ".join(capsys.readouterr().out.split())
    assert run_main(["claims", "--results-dir", "studies", "--format", "json"], monkeypatch) == 0
    claims = {row["id"]: row for row in json.loads(capsys.readouterr().out)}
    for claim in ("P1", "P2", "P5", "P6", "P7", "P8"):
        assert (claims[claim]["reproduced"], claims[claim]["worlds"]) == (0, samples)
    assert all(row["context"] for row in claims.values())
