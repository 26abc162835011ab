"""Reading a results file back (`ResultsFile`): its attributes, tables, cases and signals."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from panc_cli.errors import ResultsError
from panc_cli.record import CaseData
from panc_cli.status import RunStatus
from panc_cli.store.cases import Across, Damaged, Groups, Table, column
from panc_cli.store.format import (
    CHECKED_ATTRIBUTES,
    FORMAT_1,
    RUN_ID,
    RUN_ID_LENGTH,
    SCHEMA,
    TABLE_SHA,
    _attributes,
    _current,
    _open_for_reading,
    _text,
    sha256_hex,
)
from panc_cli.store.layout import CASES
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
        if schema is None or CASES not in self.file:
            self.close()
            raise ResultsError(
                f"{self.path}: not a panc results file (no `schema` attribute or `cases` group)"
            )
        if schema not in (SCHEMA, FORMAT_1):
            self.close()
            raise ResultsError(
                f"{self.path}: results schema {schema!r} is not one this panc reads "
                f"({SCHEMA!r}, {FORMAT_1!r}); use the panc version that wrote it"
            )
        self.schema = schema
        self._cases: Table | Groups | None = None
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
        """Turn what a damaged file raises into one ResultsError that says so, naming the
        dataset where the file's checksums found it."""
        try:
            yield
        except Damaged as error:
            raise ResultsError(
                f"{self.path}: the results file is damaged and cannot be read: {error.what}; "
                "run the experiment again"
            ) from None
        except (OSError, KeyError, RuntimeError, ValueError) as error:
            raise ResultsError(
                f"{self.path}: the results file is damaged and cannot be read ({error}); "
                "run the experiment again"
            ) from None

    @property
    def attrs(self) -> dict[str, Any]:
        """The root attributes; in format 2 the experiment's texts checked against their
        SHA-256."""
        with self._intact():
            found = _attributes(self.file)
            if self.schema == SCHEMA:
                for text, sha in CHECKED_ATTRIBUTES:
                    if sha256_hex(str(found.get(text, ""))) != found.get(sha):
                        raise Damaged(f"the root attribute {text} fails its SHA-256 ({sha})")
            return found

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
                names = attrs["columns"]
                if self.schema == SCHEMA:
                    names = json.loads(names)
                    kept = {k: v for k, v in attrs.items() if k not in ("columns", TABLE_SHA)}
                    if sha256_hex(json.dumps(kept, sort_keys=True)) != attrs.get(TABLE_SHA):
                        shown = ", ".join(sorted(kept))
                        raise Damaged(f"the attributes of /{name} ({shown}) fail their SHA-256")
                columns = {}
                for key in names:
                    data = group[key]
                    if data.dtype.kind == "O":  # format 1's variable-length text
                        columns[key] = data.asstr()[()]
                    else:
                        columns[key] = column(group, key)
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

    def _read(self) -> Table | Groups:
        """The file's cases, read the first time they are asked for."""
        if self._cases is None:
            with self._intact():
                self._cases = Table(self.file) if self.schema == SCHEMA else Groups(self.file)
        return self._cases

    def case_ids(self) -> list[str]:
        """Ids of the finished cases, in file order."""
        return self._read().case_ids()

    def all_cases(self) -> dict[str, tuple[dict[str, Any], dict[str, float]]]:
        """Every finished case's attributes (but, in format 2, its configuration) and
        metrics, by id, in file order: what a run reads when it is opened."""
        cases = self._read()
        with self._intact():
            attrs, metrics = cases.all_attrs(), cases.all_metrics()
        return {case_id: (attrs[case_id], metrics[case_id]) for case_id in attrs}

    def case_attrs(self, case_id: str) -> dict[str, Any]:
        """Every attribute of one case (docs/results.md); KeyError for a case the file
        does not have."""
        cases = self._known(case_id)
        with self._intact():
            return cases.attrs(case_id)

    def signal_names(self, case_id: str) -> list[str]:
        cases = self._known(case_id)
        with self._intact():
            return cases.signal_names(case_id)

    def signal(self, case_id: str, name: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """time (N,), values (N, components) and the component names of one signal.

        KeyError for a case or signal the file does not have.
        """
        if name not in self.signal_names(case_id):
            raise KeyError(name)
        with self._intact():
            return self._read().signal(case_id, name)

    def across(self, name: str, at_most: int | None = None) -> list[Across]:
        """Signal `name` of every finished case that kept it: per group of cases recorded
        alike (format 2's grids; format 1's cases one by one), their ids, time (rows,) s
        and values (cases, rows, components), NaN after each case's last row (whose time,
        for a case that stopped between two recorded steps, is its stop's, not the
        grid's). at_most: every k-th recorded row only, at most that many (the last may
        be left out)."""
        cases = self._read()
        with self._intact():
            return cases.across(name, at_most)

    def metrics(self, case_id: str) -> dict[str, float]:
        cases = self._known(case_id)
        with self._intact():
            return cases.metrics(case_id)

    def case_data(self, case_id: str) -> CaseData:
        """Everything of one case, signals loaded, for metrics and claims."""
        attrs = self.case_attrs(case_id)
        cases = self._read()
        with self._intact():
            names = cases.signal_names(case_id)
            found = cases.signals(case_id, names) if names else {}
            config = json.loads(attrs["config_json"])
        time = next(iter(found.values()))[0] if found else np.zeros(0)
        return CaseData(
            case_id=case_id,
            status=attrs["status"],
            time=time,
            signals={name: values for name, (_, values, _) in found.items()},
            config=config,
            attrs=attrs,
            metrics=self.metrics(case_id),
        )

    def cases(self) -> Iterator[CaseData]:
        for case_id in self.case_ids():
            yield self.case_data(case_id)

    def _known(self, case_id: str) -> Table | Groups:
        """The file's cases, which have `case_id`; KeyError if they do not."""
        cases = self._read()
        if case_id not in cases.index:
            raise KeyError(case_id)
        return cases
