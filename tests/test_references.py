"""The files a user reads cite documents that exist in the project."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CITED = re.compile(r"\b([\w./-]+\.md)\b")


def test_every_markdown_file_an_experiment_file_cites_exists() -> None:
    files = [ROOT / "experiments.yaml", *sorted((ROOT / "examples").glob("*.yaml"))]
    cited = {(path.name, name) for path in files for name in CITED.findall(path.read_text())}
    assert cited, "the experiment files cite no document"
    missing = sorted((file, name) for file, name in cited if not (ROOT / name).is_file())
    assert not missing, f"cited documents not in the project (path from its root): {missing}"
