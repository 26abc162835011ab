"""Every shell and Python snippet of README.md runs, in order, as a reader would run them.

The reader has run the Quick start's first command (the paper suite into results/) in a
checkout; the snippets then run in that folder, the shell ones with `set -euo pipefail`
and panc on the PATH, the Python ones in this interpreter.
"""

from __future__ import annotations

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
