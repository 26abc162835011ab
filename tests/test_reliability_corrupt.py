"""Corrupt results files (issue: reliability 7): refused with exit 2 and the reason.

Each damaged file goes through the reader (ResultsFile) and through the commands that
read results: `panc query cases`, `panc query metrics`, `panc claims`, `panc report`.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import panc_process, run_main

from panc_cli.store import ResultsError, ResultsFile


def truncated(good: bytes, path: Path) -> None:
    path.write_bytes(good[: len(good) // 2])


def truncated_to_the_superblock(good: bytes, path: Path) -> None:
    path.write_bytes(good[:96])


def empty(good: bytes, path: Path) -> None:
    path.write_bytes(b"")


def text(good: bytes, path: Path) -> None:
    path.write_text("time,x\n0,1\n")


def foreign(good: bytes, path: Path) -> None:
    with h5py.File(path, "w") as file:
        file["temperature"] = np.arange(5.0)
        file.attrs["title"] = "someone else's data"


def foreign_with_cases(good: bytes, path: Path) -> None:
    with h5py.File(path, "w") as file:
        file.create_group("cases")


def newer_schema(good: bytes, path: Path) -> None:
    path.write_bytes(good)
    with h5py.File(path, "a") as file:
        file.attrs["schema"] = "panc-results/3"


DAMAGE: dict[str, tuple[Callable[[bytes, Path], None], str]] = {
    "truncated": (truncated, "not a panc results file (not readable as HDF5: "),
    "truncated to the superblock": (
        truncated_to_the_superblock,
        "not a panc results file (not readable as HDF5: ",
    ),
    "empty": (empty, "not a panc results file (not readable as HDF5: "),
    "text": (text, "not a panc results file (not readable as HDF5: "),
    "foreign": (foreign, "not a panc results file (no `schema` attribute or `cases` group)"),
    "foreign with cases": (
        foreign_with_cases,
        "not a panc results file (no `schema` attribute or `cases` group)",
    ),
    "newer schema": (
        newer_schema,
        "results schema 'panc-results/3' is not one this panc reads "
        "('panc-results/2', 'panc-results/1')",
    ),
}
READERS = [
    ["query", "cases"],
    ["query", "metrics"],
    ["claims"],
    ["report", "--format", "html", "--out", "report"],
]


@pytest.fixture(scope="module")
def damaged(short_run: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("damaged")
    good = short_run.read_bytes()
    out = {}
    for name, (damage, _) in DAMAGE.items():
        out[name] = folder / f"{name.replace(' ', '-')}.h5"
        damage(good, out[name])
    return out


@pytest.mark.parametrize("name", list(DAMAGE))
def test_the_reader_refuses_a_damaged_file(name: str, damaged: dict[str, Path]) -> None:
    with pytest.raises(ResultsError) as refused:
        ResultsFile(damaged[name])
    message = str(refused.value)
    assert message.startswith(f"{damaged[name]}: ")
    assert DAMAGE[name][1] in message


@pytest.mark.parametrize("name", list(DAMAGE))
@pytest.mark.parametrize("command", READERS, ids=" ".join)
def test_commands_refuse_a_damaged_file_with_exit_2(
    name: str,
    command: list[str],
    damaged: dict[str, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    assert run_main([*command, str(damaged[name])], monkeypatch) == 2
    out, err = capsys.readouterr()
    assert DAMAGE[name][1] in " ".join(err.split()) and "Traceback" not in err
    assert out == ""
    assert list(tmp_path.iterdir()) == []  # the report wrote nothing


@pytest.mark.parametrize("name", ["truncated", "foreign", "newer schema"])
def test_the_real_command_refuses_a_damaged_file(name: str, damaged: dict[str, Path]) -> None:
    done = panc_process("query", "cases", str(damaged[name]))
    assert done.returncode == 2, done.stderr
    assert DAMAGE[name][1] in " ".join(done.stderr.split()) and "Traceback" not in done.stderr


def test_a_half_written_case_is_not_a_finished_one(
    short_run: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Rows of the case table past its last case id, which is written last (a batch
    killed while it wrote them), are left out, not misread: here the last two cases',
    whose columns from `rows` on were not written either, nor one of their signals."""
    path = tmp_path / "half.h5"
    path.write_bytes(short_run.read_bytes())
    with h5py.File(path, "a") as file:
        table = file["cases"]
        cut = [case_id.decode() for case_id in table["case_id"][-2:]]
        grid, row = int(table["grid"][-2]), int(table["grid_row"][-2])
        file["grids"][str(grid)]["tau"][row] = np.nan
        columns = json.loads(table.attrs["columns"])
        for name in [*columns[columns.index("rows") :], "case_id"]:
            table[name].resize((10,))
    with ResultsFile(path) as results:
        ids = results.case_ids()
    assert len(ids) == 10 and not set(cut) & set(ids)
    assert run_main(["query", "metrics", str(path), "--format", "csv"], monkeypatch) == 0
    out, err = capsys.readouterr()
    assert len(out.strip().splitlines()) == 11, err  # header and the ten finished cases


def test_damaged_signal_data_is_refused_not_an_internal_error(
    short_run: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Flipped bytes inside compressed chunks: a file that opens but cannot be read. Every
    97th byte of the middle third, densely enough to hit what `query metrics` reads there
    (the case table's attributes) wherever HDF5 lays the file out: every 997th missed it
    once a signal more moved it."""
    path = tmp_path / "flipped.h5"
    data = bytearray(short_run.read_bytes())
    for at in range(len(data) // 3, 2 * len(data) // 3, 97):
        data[at] ^= 0xFF
    path.write_bytes(bytes(data))
    for command in (
        ["query", "metrics"],
        ["query", "signal", "--case", "nominal-plain-ctc", "--signal", "q"],
    ):
        assert run_main([*command, str(path)], monkeypatch) == 2
        err = capsys.readouterr().err
        assert str(path) in err and "internal error" not in err, err
