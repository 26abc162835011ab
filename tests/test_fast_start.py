"""What the real command imports: `panc --version` and `--help` none of the heavy
libraries, reading a run neither numba nor matplotlib, a refused run not numba."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

import panc_cli

HEAVY = {"numba", "numpy", "h5py", "scipy", "matplotlib", "pydantic"}
SCHEMA = "panc_cli.config"  # the experiment file's pydantic models
IMPORTED = re.compile(r"^import time:\s+\d+ \|\s+\d+ \|\s*(\S+)$", re.MULTILINE)


def imported(*args: str) -> tuple[subprocess.CompletedProcess[str], set[str]]:
    """`panc ARGS` in a process of its own under `-X importtime`: the process, and every
    module it imported."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "panc_cli", *args],
        capture_output=True,
        text=True,
        check=False,
        cwd=ROOT,
        env={**os.environ, "COLUMNS": "80"},
    )
    return done, set(IMPORTED.findall(done.stderr))


def packages(modules: set[str]) -> set[str]:
    return {name.split(".")[0] for name in modules}


@pytest.mark.parametrize("args", [("--version",), ("--help",)])
def test_version_and_help_load_no_heavy_library(args: tuple[str, ...]) -> None:
    done, modules = imported(*args)
    assert done.returncode == 0, done.stderr
    assert "panc" in done.stdout
    assert not packages(modules) & HEAVY
    assert not any(name.startswith(SCHEMA) for name in modules)


def test_a_commands_help_loads_neither_numpy_nor_the_schema() -> None:
    # typer parses a command's own --help through pydantic (its TypeAdapters), so
    # pydantic itself loads here; panc's models, numpy and the rest do not.
    done, modules = imported("query", "--help")
    assert done.returncode == 0, done.stderr
    assert "query [OPTIONS] COMMAND" in done.stdout
    assert not packages(modules) & (HEAVY - {"pydantic"})
    assert not any(name.startswith(SCHEMA) for name in modules)


def test_reading_a_run_loads_neither_numba_nor_matplotlib(short_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "case.csv"
    for args in (
        ("query", "metrics", str(short_run), "--format", "csv"),
        ("claims", str(short_run), "--format", "json"),
        ("export", str(short_run), "--case", "disturbed-neural-tnc", "--out", str(out)),
    ):
        done, modules = imported(*args)
        assert done.returncode == 0, (args, done.stderr)
        assert done.stdout.strip(), args
        assert not packages(modules) & {"numba", "llvmlite", "matplotlib"}, args
    assert out.exists()


def test_a_refused_run_loads_no_engine(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nsimulaton: {duration: 1.0}\n")
    done, modules = imported("run", str(bad), "--results-dir", str(tmp_path / "results"))
    assert done.returncode == 2, done.stderr
    assert "simulaton" in done.stderr
    assert not packages(modules) & {"numba", "llvmlite", "h5py"}
    assert not (tmp_path / "results").exists()


def test_the_package_gives_its_api_names() -> None:
    # Each is imported from its module when first asked for (PEP 562): the package
    # itself imports none of them (test_version_and_help_load_no_heavy_library).
    from panc_cli import QueryError, ResultsError, Run, Store, open_store
    from panc_cli.api import Run as RunOfTheApi
    from panc_cli.store import ResultsError as ResultsErrorOfTheStore

    assert Run is RunOfTheApi and ResultsError is ResultsErrorOfTheStore
    assert issubclass(QueryError, ResultsError)
    assert isinstance(open_store("results"), Store)
    assert set(panc_cli.__all__) <= set(dir(panc_cli))
    assert all(getattr(panc_cli, name) is not None for name in panc_cli.__all__)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        panc_cli.nothing  # noqa: B018 - the attribute access is what is tested
