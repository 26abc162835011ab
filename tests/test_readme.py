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

from conftest import PAPER, ROOT

FENCE = re.compile(r"^```(sh|python)\n(.*?)^```", re.MULTILINE | re.DOTALL)


def snippets() -> list[tuple[str, str]]:
    """(language, code) of each `sh` and `python` block of README.md, in order."""
    return FENCE.findall((ROOT / "README.md").read_text())


def test_the_readme_has_snippets_of_both_kinds() -> None:
    assert {language for language, _ in snippets()} == {"sh", "python"}


def test_every_readme_snippet_runs_in_order(tmp_path: Path, paper_run: Path) -> None:
    shutil.copy(PAPER, tmp_path / "experiments.yaml")
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    (tmp_path / "results").mkdir()
    shutil.copy(paper_run, tmp_path / "results" / paper_run.name)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    for index, (language, code) in enumerate(snippets()):
        if language == "sh":
            command = ["bash", "-c", "set -euo pipefail\n" + code]
        else:
            command = [sys.executable, "-c", code]
        done = subprocess.run(
            command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
        )
        assert done.returncode == 0, (
            f"README snippet {index + 1} ({language}) failed:\n{code}\n"
            f"stdout:\n{done.stdout[-2000:]}\nstderr:\n{done.stderr[-2000:]}"
        )
        assert "Traceback" not in done.stderr, (index, done.stderr)


def test_the_short_study_and_the_claims_context_rule_agree(tmp_path: Path) -> None:
    """The README's short study runs for less than the paper's T, so its claims are read
    with their context (docs/claims.md): the note the README quotes is the one `panc
    claims` prints, and P1, P2 and P5-P8 come out 0 / 4 as it says."""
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
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    args = command.split()[1:]
    env = {**os.environ, "COLUMNS": "200"}
    panc = [str(Path(sys.executable).parent / "panc")]
    done = subprocess.run(
        [*panc, *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    table = subprocess.run(
        [*panc, "claims", "--results-dir", "studies"], cwd=tmp_path, env=env,
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert quoted[1] in " ".join(table.stdout.split())
    rows = subprocess.run(
        [*panc, "claims", "--results-dir", "studies", "--format", "json"], cwd=tmp_path,
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    claims = {row["id"]: row for row in json.loads(rows.stdout)}
    for claim in ("P1", "P2", "P5", "P6", "P7", "P8"):
        assert (claims[claim]["reproduced"], claims[claim]["worlds"]) == (0, samples)
    assert all(row["context"] for row in claims.values())
