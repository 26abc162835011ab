"""The Python API: the results store as runs and cases (docs/results.md).

    import panc_cli as panc
    store = panc.open_store("results")
    run = store.latest()
    for case in run.cases(torque="tnc", scenario="dist*"):
        e_c = case.signal("e_c")  # e_c.time (N,), e_c.values (N, 2), e_c.components
        print(case.id, case.metrics["rms_e_pos_tail"])

Everything is read through `panc_cli.store.ResultsFile`. A run's attributes, its
cases' attributes and their metrics are read when the run is opened; signals are
read from the file when asked for, so no file stays open between calls.
"""

from __future__ import annotations

import fnmatch
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from panc_cli.claims import ClaimResult, evaluate_claims
from panc_cli.metrics import METRIC_NAMES, CaseData
from panc_cli.signals import BY_NAME, column_name, equation
from panc_cli.store import COMPONENT_AXES, ResultsError, ResultsFile, list_runs, resolve_run
from panc_cli.vocabulary import closest_first, knc_variant

if TYPE_CHECKING:
    import pandas
    import xarray


class QueryError(ResultsError):
    """A query names something the store does not have; the message lists what it has."""


def unknown(what: str, name: str, names: Iterable[str], where: str = "") -> QueryError:
    """The error for a name that is not one of `names`, listing them closest first."""
    place = f" in {where}" if where else ""
    valid = ", ".join(closest_first(name, names)) or "(none)"
    return QueryError(f"no {what} {name!r}{place}; the {what}s are (closest first): {valid}")


def attribute_text(value: Any) -> str:
    """A case attribute as the text a glob matches: booleans as `true`/`false`."""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    return str(value)


class SignalData(NamedTuple):
    """One recorded signal of a case: time (N,) s, values (N, components), with its names
    and units. One signal, where `metrics.CaseData` is a whole case's record and the
    engine's `CaseResult` is a case as simulated, with the config it ran."""

    time: np.ndarray
    values: np.ndarray
    components: list[str]
    name: str
    units: list[str]
    long_name: str

    def between(self, start: float | None = None, stop: float | None = None) -> SignalData:
        """The samples with start <= time <= stop, s (either bound may be left open)."""
        keep = np.ones(len(self.time), dtype=bool)
        if start is not None:
            keep &= self.time >= start
        if stop is not None:
            keep &= self.time <= stop
        return self._replace(time=self.time[keep], values=self.values[keep])

    def column_names(self) -> list[str]:
        """The csv columns of this signal, units in the names: `time_s`, `e_c_v_m/s`, ..."""
        return ["time_s"] + [
            column_name(self.name, c, u) for c, u in zip(self.components, self.units)
        ]


class Case:
    """One case of a run: its attributes and metrics, and its signals on demand."""

    def __init__(
        self, run: Run, case_id: str, attrs: dict[str, Any], metrics: dict[str, float]
    ) -> None:
        self.run = run
        self.id = case_id
        self.attrs = attrs
        self.metrics = metrics
        self._signal_names: list[str] | None = None

    def __repr__(self) -> str:
        return f"<panc case {self.id} of {self.run.id}: {self.attrs.get('status')}>"

    @property
    def config(self) -> dict[str, Any]:
        """The fully resolved case (`config_json`) as a dict."""
        return json.loads(self.attrs["config_json"])

    @property
    def knc(self) -> str:
        """`plain` or `neural`: the experiment file's name for the `knc_neural` attribute."""
        return knc_variant(bool(self.attrs.get("knc_neural")))

    @property
    def filter_attrs(self) -> dict[str, str]:
        """The attributes `--where` and `Run.cases` match, as text.

        Every attribute of the case group, plus `knc` (`plain` or `neural`), the
        experiment file's name for `knc_neural`.
        """
        found = {key: attribute_text(value) for key, value in self.attrs.items()}
        found["knc"] = self.knc
        return found

    def signal_names(self) -> list[str]:
        """The names of the signals recorded for this case, in docs/results.md order."""
        if self._signal_names is None:
            with ResultsFile(self.run.path) as results:
                self._signal_names = results.signal_names(self.id)
        return self._signal_names

    def signal(self, name: str) -> SignalData:
        """One signal; an unknown name raises `QueryError` listing the recorded ones."""
        with ResultsFile(self.run.path) as results:
            try:
                time, values, components = results.signal(self.id, name)
            except KeyError:
                names = results.signal_names(self.id)
                if name in BY_NAME and BY_NAME[name].tnc_only:
                    raise QueryError(
                        f"signal {name!r} is recorded in TNC cases only, and case {self.id} "
                        f"uses {self.attrs.get('torque')}; its signals are: {', '.join(names)}"
                    ) from None
                raise unknown("signal", name, names, f"case {self.id}") from None
        signal = BY_NAME[name]
        return SignalData(time, values, components, name, list(signal.units), signal.long_name)

    def columns(self) -> tuple[list[str], np.ndarray]:
        """Every signal side by side: the column names (`time_s`, then each signal's
        components with their units, e.g. `q_x_m`) and the (N, columns) values."""
        names = ["time_s"]
        with ResultsFile(self.run.path) as results:
            data = results.case_data(self.id)
        for name in data.signals:
            signal = BY_NAME[name]
            names += [column_name(name, c, u) for c, u in zip(signal.components, signal.units)]
        return names, np.column_stack([data.time, *data.signals.values()])

    def to_xarray(self) -> xarray.Dataset:
        """Every signal as an `xarray.Dataset` over `time` and named component axes.

        Needs xarray (`pip install xarray`); the case's attributes are the dataset's.
        """
        xr = _optional("xarray", "Case.to_xarray")
        with ResultsFile(self.run.path) as results:
            data = results.case_data(self.id)
        variables = {
            name: (
                ("time", COMPONENT_AXES[BY_NAME[name].components]),
                values,
                {
                    "long_name": BY_NAME[name].long_name,
                    "units": list(BY_NAME[name].units),
                    "equation": equation(name, self.attrs["torque"]),
                },
            )
            for name, values in data.signals.items()
        }
        coords: dict[str, Any] = {
            axis: (axis, list(components)) for components, axis in COMPONENT_AXES.items()
        }
        coords["time"] = ("time", data.time, {"long_name": "time", "units": "s"})
        # netCDF has no boolean attributes: text keeps the dataset writable by to_netcdf.
        attrs = {
            key: attribute_text(v) if isinstance(v, bool) else v for key, v in self.attrs.items()
        }
        return xr.Dataset(variables, coords=coords, attrs={"run_id": self.run.id, **attrs})


class Run:
    """One results file: its root attributes and its finished cases."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        with ResultsFile(self.path) as results:
            self.attrs: dict[str, Any] = results.attrs
            self._cases = {
                case_id: Case(self, case_id, results.case_attrs(case_id), results.metrics(case_id))
                for case_id in results.case_ids()
            }
        self.id: str = str(self.attrs.get("run_id", self.path.name))

    def __repr__(self) -> str:
        return f"<panc run {self.id}: {self.attrs.get('status')}, {len(self._cases)} cases>"

    def case_ids(self) -> list[str]:
        """Ids of the finished cases, in file order."""
        return list(self._cases)

    def case(self, case_id: str) -> Case:
        """One case by id; an unknown id raises `QueryError` listing the run's cases."""
        if case_id not in self._cases:
            raise unknown("case", case_id, self._cases, f"run {self.id}")
        return self._cases[case_id]

    def filter_keys(self) -> list[str]:
        """The attribute names that `cases(**globs)` and `--where` accept."""
        keys: dict[str, None] = {}
        for case in self._cases.values():
            keys.update(dict.fromkeys(case.filter_attrs))
        return list(keys)

    def cases(self, **globs: Any) -> list[Case]:
        """The cases whose attributes match every shell-style glob, e.g. `torque="tnc"`.

        A value that is not a string is matched as its text (`knc_neural=True` is
        `"true"`). An attribute no case has raises `QueryError` listing the valid ones.
        """
        if not globs:
            return list(self._cases.values())
        keys = self.filter_keys()
        for key in globs:
            if key not in keys:
                raise unknown("case attribute", key, keys, f"run {self.id}")
        patterns = {key: attribute_text(glob) for key, glob in globs.items()}
        chosen = []
        for case in self._cases.values():
            found = case.filter_attrs
            if all(fnmatch.fnmatchcase(found.get(k, ""), g) for k, g in patterns.items()):
                chosen.append(case)
        return chosen

    def metric_names(self) -> list[str]:
        """The metrics of the run's cases: docs/results.md's order, then any others."""
        found: dict[str, None] = {}
        for case in self._cases.values():
            found.update(dict.fromkeys(case.metrics))
        return [m for m in METRIC_NAMES if m in found] + [
            m for m in found if m not in METRIC_NAMES
        ]

    def records(self) -> dict[str, CaseData]:
        """Every finished case with its signals loaded, by id: what metrics, the claims and
        the report read."""
        with ResultsFile(self.path) as results:
            return {case_id: results.case_data(case_id) for case_id in self._cases}

    def claims(self, records: Mapping[str, CaseData] | None = None) -> list[ClaimResult]:
        """The paper's claims (docs/claims.md) on this run's cases: on `records`, this run's
        `records()` already loaded, or else on records read now."""
        return evaluate_claims(self.records() if records is None else records)

    def metrics_frame(self, cases: Sequence[Case] | None = None) -> pandas.DataFrame:
        """One row per case (index `case_id`): its kind, status and every metric.

        Needs pandas (`pip install pandas`).
        """
        pd = _optional("pandas", "Run.metrics_frame")
        chosen = list(self._cases.values()) if cases is None else list(cases)
        names = self.metric_names()
        rows = [
            {
                "case_id": case.id,
                "scenario": case.attrs.get("scenario"),
                "knc": case.knc,
                "torque": case.attrs.get("torque"),
                "label": case.attrs.get("label"),
                "status": case.attrs.get("status"),
                **{name: case.metrics.get(name, float("nan")) for name in names},
            }
            for case in chosen
        ]
        return pd.DataFrame(rows).set_index("case_id")


class Store:
    """A results directory: one HDF5 file per run, oldest first."""

    def __init__(self, results_dir: str | Path) -> None:
        self.results_dir = Path(results_dir)

    def __repr__(self) -> str:
        return f"<panc store {self.results_dir}>"

    def scan(self) -> tuple[list[Run], list[ResultsError]]:
        """The readable runs (unfinished ones included), oldest first, and the refusal of
        every other results file."""
        runs, refused = [], []
        for path in list_runs(self.results_dir, partial=True):
            try:
                runs.append(Run(path))
            except ResultsError as error:
                refused.append(error)
        return runs, refused

    def runs(self) -> list[Run]:
        """The readable runs, oldest first (files that are not panc results are skipped)."""
        return self.scan()[0]

    def latest(self) -> Run:
        """The newest run; `ResultsError` when the directory has none."""
        return self.run("latest")

    def run(self, run: str | Path) -> Run:
        """A run by results file path, run id, or `latest`."""
        return Run(resolve_run(str(run), self.results_dir))


def open_store(results_dir: str | Path = "results") -> Store:
    """The results store in `results_dir` (default `results`)."""
    return Store(results_dir)


def _optional(module: str, needed_by: str) -> Any:
    """Import an optional dependency, or say how to install it."""
    try:
        return __import__(module)
    except ImportError:
        raise ImportError(
            f"{needed_by} needs {module}, which is not installed; pip install {module}"
        ) from None
