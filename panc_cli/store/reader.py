"""Reading a results file back (`ResultsFile`): its attributes, tables, cases and signals."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from panc_cli.errors import ResultsError
from panc_cli.record import CaseData
from panc_cli.signals import SIGNALS
from panc_cli.status import RunStatus
from panc_cli.store.format import (
    RUN_ID,
    RUN_ID_LENGTH,
    SCHEMA,
    _attributes,
    _current,
    _open_for_reading,
    _text,
)
from panc_cli.store.locks import _read_lock
from panc_cli.store.runs import recorded_resume_command


class ResultsFile:
    """Read access to one results file. Use as a context manager or call `close`.

    A `.partial` is read as its last flush left it: its writer waits while it is open."""

    def __init__(self, path: str | Path) -> None:
        self.path = _current(Path(path))
        if not self.path.exists():
            raise ResultsError(f"{self.path}: no such results file")
        self._lock = _read_lock(self.path)
        try:
            self.file = _open_for_reading(self.path)
        except OSError as error:
            self._unlock()
            if _current(self.path) != self.path:  # its run ended and renamed it meanwhile
                self.__init__(self.path)
                return
            raise ResultsError(
                f"{self.path}: not a panc results file (not readable as HDF5: {error})"
            ) from None
        schema = _text(self.file.attrs.get("schema"))
        if schema is None or "cases" not in self.file:
            self.close()
            raise ResultsError(
                f"{self.path}: not a panc results file (no `schema` attribute or `cases` group)"
            )
        if schema != SCHEMA:
            self.close()
            raise ResultsError(
                f"{self.path}: results schema {schema!r} is not one this panc reads "
                f"({SCHEMA!r}); use the panc version that wrote it"
            )
        run_id = str(_text(self.file.attrs.get("run_id", "")))
        if not RUN_ID.fullmatch(run_id):
            self.file.close()
            shown = repr(run_id[:60]) + ("..." if len(run_id) > 60 else "")
            raise ResultsError(
                f"{self.path}: refused: its run id {shown} is not <YYYYmmddTHHMMSSZ>-<name> "
                f"(name: letters, digits, _ . -; {RUN_ID_LENGTH} characters in all), and "
                "reports and plots are named by it"
            )

    def __enter__(self) -> ResultsFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self.file.close()
        self._unlock()

    def _unlock(self) -> None:
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    @contextmanager
    def _intact(self) -> Iterator[None]:
        """Turn h5py's errors on damaged data into one ResultsError that says so."""
        try:
            yield
        except (OSError, KeyError, RuntimeError, ValueError) as error:
            raise ResultsError(
                f"{self.path}: the results file is damaged and cannot be read ({error}); "
                "run the experiment again"
            ) from None

    @property
    def attrs(self) -> dict[str, Any]:
        with self._intact():
            return _attributes(self.file)

    def table(self, name: str) -> tuple[dict[str, np.ndarray], dict[str, Any]] | None:
        """The columns (text as str) and attributes of the table group `/<name>`
        (`RunWriter.write_table`), or None if the file has none.

        A table without its `columns` attribute (written last) is unfinished: in a run
        that did not complete, ResultsError says so with the command that finishes it."""
        with self._intact():
            if name not in self.file:
                return None
        try:
            with self._intact():
                group = self.file[name]
                attrs = _attributes(group)
                columns = {}
                for column in attrs["columns"]:
                    data = group[column]
                    text = h5py.check_string_dtype(data.dtype) is not None
                    columns[column] = data.asstr()[()] if text else data[()]
                if len({len(values) for values in columns.values()}) > 1:
                    raise ValueError(f"the columns of /{name} differ in length")
                return columns, attrs
        except ResultsError:
            root = self.attrs
            if root.get("status") == RunStatus.COMPLETE:
                raise
            raise ResultsError(
                f"{self.path}: this run is incomplete: it was stopped while it wrote its "
                f"/{name} table (status {root.get('status')}); its finished cases are kept. "
                f"Finish it with: {recorded_resume_command(root, self.path)}"
            ) from None

    def case_ids(self) -> list[str]:
        """Ids of the finished cases (those whose status is set), in file order."""
        with self._intact():
            cases = self.file["cases"]
            return [name for name in cases if "status" in cases[name].attrs]

    def case_attrs(self, case_id: str) -> dict[str, Any]:
        group = self._group(case_id)
        with self._intact():
            return _attributes(group)

    def signal_names(self, case_id: str) -> list[str]:
        group = self._group(case_id)
        with self._intact():
            return [s.name for s in SIGNALS if s.name in group]

    def signal(self, case_id: str, name: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """time (N,), values (N, components) and the component names of one signal.

        KeyError for a case or signal the file does not have.
        """
        if name not in self.signal_names(case_id):
            raise KeyError(name)
        group = self._group(case_id)
        with self._intact():
            data = group[name]
            return group["time"][()], data[()], _text(data.attrs["components"])

    def metrics(self, case_id: str) -> dict[str, float]:
        group = self._group(case_id)
        with self._intact():
            if "metrics" not in group:
                return {}
            return {k: float(v) for k, v in group["metrics"].attrs.items()}

    def case_data(self, case_id: str) -> CaseData:
        """Everything of one case, signals loaded, for metrics and claims."""
        attrs = self.case_attrs(case_id)
        names = self.signal_names(case_id)
        group = self._group(case_id)
        with self._intact():
            return CaseData(
                case_id=case_id,
                status=attrs["status"],
                time=group["time"][()],
                signals={name: group[name][()] for name in names},
                config=json.loads(attrs["config_json"]),
                attrs=attrs,
                metrics=self.metrics(case_id),
            )

    def cases(self) -> Iterator[CaseData]:
        for case_id in self.case_ids():
            yield self.case_data(case_id)

    def _group(self, case_id: str) -> h5py.Group:
        """The group of one case; KeyError for a case the file does not have."""
        with self._intact():
            cases = self.file["cases"]
            group = cases.get(case_id)
        if group is None:
            raise KeyError(case_id)
        return group
