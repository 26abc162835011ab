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
import functools
import json
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from panc_cli import __version__
from panc_cli.claims import (
    QUANTITIES,
    ClaimResult,
    ClaimSummary,
    WorldClaim,
    evaluate_claims,
    evaluate_worlds,
    summarize,
)
from panc_cli.metrics import METRIC_NAMES, METRICS
from panc_cli.record import CaseData
from panc_cli.signals import (
    BY_NAME,
    TIME_COLUMN,
    TIME_UNITS,
    column_name,
    component_name,
    equation,
    owner,
    records,
)
from panc_cli.store import (
    COMPONENT_AXES,
    FORMAT_1,
    ResultsError,
    ResultsFile,
    list_runs,
    resolve_run,
)
from panc_cli.study import table as study
from panc_cli.study.world import parse_world, split_world_case_id
from panc_cli.vocabulary import closest_first, knc_variant

if TYPE_CHECKING:
    import pandas
    import xarray

# The optional libraries of the API's frames and arrays and of NetCDF export: the
# `analysis` extra (pyproject.toml), which every message that needs one names.
ANALYSIS = ("pandas", "xarray", "h5netcdf")
ANALYSIS_INSTALL = "pip install 'panc[analysis]'"
# The conventions of `Case.to_xarray` and `panc export --out FILE.nc` (tests/test_export.py
# checks a file with a CF checker).
CF_CONVENTIONS = "CF-1.10"
# The time axis of every dataset the API makes: seconds from the start of the run.
TIME_ATTRS = {"long_name": "time", "units": TIME_UNITS}
# The time dimension of a CF dataset (`Case.to_xarray`), the paper's t: a dimension named
# `time` is read as calendar time by CF tools (`s since <date>`, which xarray would turn
# into dates), and a simulation's time has no date.
CF_TIME = "t"
CF_TIME_ATTRS = {"long_name": "time from the start of the simulation", "units": TIME_UNITS}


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
    and units. One signal, where `record.CaseData` is a whole case's record and the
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
        """The csv columns of this signal, units in the names: `time_s`, `e_c_v_m_per_s`, ..."""
        return [TIME_COLUMN] + [
            column_name(self.name, c, u) for c, u in zip(self.components, self.units)
        ]


class _Row(Mapping[str, Any]):
    """One row of a table read as columns (lists), by column name: made for every case
    of a study when it is opened, it copies nothing."""

    def __init__(self, lists: Mapping[str, list[Any]], names: dict[str, None], index: int) -> None:
        self._lists, self._names, self._index = lists, names, index

    def __getitem__(self, name: str) -> Any:
        if name not in self._names:
            raise KeyError(name)
        return self._lists[name][self._index]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


class CaseAttrs(Mapping[str, Any]):
    """A case's attributes (docs/results.md), the one way to read them: each value comes
    from the cheapest source that holds it.

    `known` is what the run read when it was opened: a study case's row of the `/study`
    table (its columns but the metrics: `case_id`, `case`, `world` its id, `point`,
    `sample`, `torque`, `status`, `robot.mass`, ...), or else every attribute of the case's
    group, with, for a case of a study, the same world columns. A key `known` lacks (a
    study case's `config_json`) is read from the case's group, which is read once, when
    first needed, and kept (`group()`); iterating reads it too. `--where`, `Run.cases`
    and `Run.filter_keys` match `known` only, so that they never open a case group.
    """

    def __init__(
        self,
        path: Path,
        case_id: str,
        known: Mapping[str, Any] | Callable[[], Mapping[str, Any]],
        group: dict[str, Any] | None,
    ) -> None:
        self._known = known
        self._path, self._case_id, self._group = path, case_id, group

    @property
    def known(self) -> Mapping[str, Any]:
        """What the run read of the case when it was opened (its table row, made when
        first asked for: a study opens thousands)."""
        if callable(self._known):
            self._known = self._known()
        return self._known

    def group(self) -> dict[str, Any]:
        """Every attribute of the case's group as the file has it (no world columns), read
        from the file the first time."""
        if self._group is None:
            with ResultsFile(self._path) as results:
                self._group = results.case_attrs(self._case_id)
        return self._group

    def __getitem__(self, key: str) -> Any:
        if key in self.known:
            return self.known[key]
        return self.group()[key]

    def __iter__(self) -> Iterator[str]:
        return iter(dict.fromkeys([*self.group(), *self.known]))

    def __len__(self) -> int:
        return len(dict.fromkeys([*self.group(), *self.known]))

    def __repr__(self) -> str:
        return repr(dict(self))


class Case:
    """One case of a run: its attributes (`attrs`, `CaseAttrs`) and metrics, and its
    signals on demand.

    A case of a study run is made from its row of the `/study` table: its metrics and the
    attributes the row holds come from the row; any other attribute is read from its group
    when asked for.
    """

    def __init__(
        self,
        run: Run,
        case_id: str,
        attrs: CaseAttrs,
        metrics: dict[str, float] | Callable[[], dict[str, float]],
    ) -> None:
        self.run = run
        self.id = case_id
        self.attrs = attrs
        self._metrics = metrics
        self._signal_names: list[str] | None = None

    @property
    def metrics(self) -> dict[str, float]:
        """Its metrics by name (docs/results.md), as the run read them."""
        if callable(self._metrics):
            self._metrics = self._metrics()
        return self._metrics

    def __repr__(self) -> str:
        return f"<panc case {self.id} of {self.run.id}: {self.attrs.get('status')}>"

    def value(self, key: str) -> Any:
        """An attribute the run read when it was opened (`CaseAttrs.known`: a column of its
        study row, `robot.mass`, `sample`) or a metric; None if the case has none of that
        name."""
        return self.attrs.known.get(key, self.metrics.get(key))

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

        Every attribute of the case group (of a study's table row: its columns but the
        metrics), plus `knc` (`plain` or `neural`), the experiment file's name for
        `knc_neural`.
        """
        found = {key: attribute_text(value) for key, value in self.attrs.known.items()}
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
                torque = self.attrs.get("torque")
                if name in BY_NAME and "case" in self.attrs and records(torque, name):
                    raise QueryError(
                        f"signal {name!r} was not kept for case {self.id}: a study keeps the "
                        f"signals of its `store`, here: {', '.join(names) or 'none'}"
                    ) from None
                only = owner(name)
                if only is not None:
                    raise QueryError(
                        f"signal {name!r} is recorded in {only.upper()} cases only, and "
                        f"case {self.id} uses {torque}; its signals are: {', '.join(names)}"
                    ) from None
                raise unknown("signal", name, names, f"case {self.id}") from None
        signal = BY_NAME[name]
        return SignalData(time, values, components, name, list(signal.units), signal.long_name)

    def columns(self) -> tuple[list[str], np.ndarray]:
        """Every signal side by side: the column names (`time_s`, then each signal's
        components with their units, e.g. `q_x_m`, `e_c_v_m_per_s`: `signals.column_name`)
        and the (N, columns) values."""
        names = [TIME_COLUMN]
        with ResultsFile(self.run.path) as results:
            data = results.case_data(self.id)
        for name in data.signals:
            signal = BY_NAME[name]
            names += [column_name(name, c, u) for c, u in zip(signal.components, signal.units)]
        return names, np.column_stack([data.time, *data.signals.values()])

    def to_xarray(self) -> xarray.Dataset:
        """The case as one CF dataset (CF_CONVENTIONS), as `panc export --out FILE.nc`
        writes it (docs/results.md, "One case as a dataset").

        A variable (N,) over `t` (CF_TIME), s, per component of every signal, named
        `<signal>_<component>` (`e_c_v`, `H_hat_22`), with one UDUNITS `units` string
        (`m/s`), `long_name`, `signal`, `component` and `equation`; a scalar variable
        per metric of docs/results.md the case has, named as the metric, with its
        `units` and `long_name`. The global attributes are `Conventions`, `title`,
        `source`, `history`, `run_id`, and the case group's attributes
        (`CaseAttrs.group`, booleans as text: netCDF has none).

        Needs xarray (the `analysis` extra).
        """
        xr = _optional("xarray", "Case.to_xarray")
        with ResultsFile(self.run.path) as results:
            data = results.case_data(self.id)
        variables: dict[str, Any] = {}
        for name, values in data.signals.items():
            signal = BY_NAME[name]
            for k, (component, units) in enumerate(zip(signal.components, signal.units)):
                variables[component_name(name, component)] = (
                    CF_TIME,
                    values[:, k],
                    {
                        "long_name": f"{signal.long_name}, {component}",
                        "units": units,
                        "signal": name,
                        "component": component,
                        "equation": equation(name, self.attrs["torque"]),
                    },
                )
        for metric in METRICS:
            if metric.name in self.metrics:
                variables[metric.name] = (
                    (),
                    self.metrics[metric.name],
                    {"long_name": metric.long_name, "units": metric.units},
                )
        made = self.run.attrs.get("panc_version", "")
        cf = {
            "Conventions": CF_CONVENTIONS,
            "title": f"panc case {self.id} of run {self.run.id}",
            "source": f"panc {made}",
            "history": f"{self.run.attrs.get('created_utc', '')} simulated by panc {made}; "
            f"exported by panc {__version__}",
        }
        attrs = {
            **cf,
            "run_id": self.run.id,
            **{  # a case's attribute of a CF name (a crafted file's) never replaces it
                key: attribute_text(v) if isinstance(v, bool) else v
                for key, v in self.attrs.group().items()
                if key not in cf
            },
        }
        time = (CF_TIME, data.time, CF_TIME_ATTRS)
        dataset = xr.Dataset(variables, coords={CF_TIME: time}, attrs=attrs)
        dataset[CF_TIME].encoding["_FillValue"] = None  # CF 2.5.1: none on a coordinate
        return dataset


def _world_columns(attrs: Mapping[str, Any], path: Path) -> dict[str, Any]:
    """A study case's world as its `/study` row names it, as read (`world` its id,
    `point`, `robot.mass`, ...); nothing for a case of no study. `ResultsError` for a
    case of the file at `path` whose id has no world."""
    if "study_case" not in attrs:
        return {}
    found = {k: v for k, v in study.row(attrs, {}).items() if k not in attrs}
    try:
        return {**found, "world": split_world_case_id(str(attrs.get("case_id")))[1]}
    except ValueError as error:
        raise ResultsError(
            f"{path}: the results file is damaged ({error}); run the experiment again"
        ) from None


def run_name(attrs: Mapping[str, Any]) -> str:
    """A run's name from its root attributes: `run_name`, or else `experiment_name`."""
    return str(attrs.get("run_name") or attrs.get("experiment_name", ""))


def run_selection(attrs: Mapping[str, Any]) -> list[str]:
    """A run's `--only` globs from its root attribute `selection` ([]: every case)."""
    return str(attrs.get("selection", "")).split()


def run_sets(attrs: Mapping[str, Any]) -> list[str]:
    """A run's `--set PATH=VALUE` changes from its root attribute `set` (a JSON list); []
    for none, or an attribute that is not such a list."""
    try:
        found = json.loads(str(attrs.get("set", "[]")))
    except json.JSONDecodeError:
        return []
    return [str(item) for item in found] if isinstance(found, list) else []


class Run:
    """One results file: its root attributes and its finished cases.

    A study run that completed has its `/study` table: its cases are read from the table
    (thousands in well under a second), not from their groups.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        with ResultsFile(self.path) as results:
            self.attrs: dict[str, Any] = results.attrs
            table = results.table("study")
            self._table = None if table is None else self._as_read(*table)
            if self._table is not None:
                self._cases = self._from_table(*self._table)
                # the case table, which the study table was made from, read (and so
                # checked) too: it must hold the same cases
                if set(results.case_ids()) != set(self._cases):
                    raise ResultsError(
                        f"{self.path}: the results file is damaged and cannot be read: its "
                        "study table and its case table hold different cases; run the "
                        "experiment again"
                    )
            else:
                self._cases = {}
                whole = results.schema == FORMAT_1  # its cases' attributes read are all
                for case_id, (found, metrics) in results.all_cases().items():
                    known = {**found, **_world_columns(found, self.path)}
                    attrs = CaseAttrs(self.path, case_id, known, found if whole else None)
                    self._cases[case_id] = Case(self, case_id, attrs, metrics)
        self.id: str = str(self.attrs.get("run_id", self.path.name))

    @property
    def name(self) -> str:
        """The run's name (`panc run --name`; by default the experiment's), as `latest:NAME`
        matches it."""
        return run_name(self.attrs)

    @property
    def selection(self) -> list[str]:
        """The `--only` globs the run was made with; [] for every case of its experiment."""
        return run_selection(self.attrs)

    @property
    def sets(self) -> list[str]:
        """The `--set PATH=VALUE` changes the run was made with, in order."""
        return run_sets(self.attrs)

    def _as_read(
        self, columns: dict[str, np.ndarray], attrs: dict[str, Any]
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The `/study` table with its `world` column as world ids (`study.as_read`)."""
        try:
            return study.as_read(columns), attrs
        except (KeyError, ValueError) as error:
            raise ResultsError(
                f"{self.path}: the study table is damaged ({error}); run the experiment again"
            ) from None

    def _from_table(
        self, columns: dict[str, np.ndarray], attrs: dict[str, Any]
    ) -> dict[str, Case]:
        """The cases of the `/study` table, one per row."""
        metrics = list(attrs["metrics"])
        described = dict.fromkeys(name for name in columns if name not in metrics)
        lists: dict[str, list[Any]] = {}  # every column as a list once a row is asked for

        def row(index: int) -> Mapping[str, Any]:
            if not lists:
                lists.update((name, values.tolist()) for name, values in columns.items())
            return _Row(lists, described, index)

        def values(index: int) -> dict[str, float]:
            row(index)
            return {name: float(lists[name][index]) for name in metrics}

        cases = {}
        for index, case_id in enumerate(columns["case_id"].tolist()):
            known = CaseAttrs(self.path, case_id, functools.partial(row, index), None)
            cases[case_id] = Case(self, case_id, known, functools.partial(values, index))
        return cases

    @property
    def is_study(self) -> bool:
        """Whether the run is a study: its cases run in worlds (docs/studies.md)."""
        return self._table is not None or any(
            "case" in case.attrs and "world" in case.attrs for case in self._cases.values()
        )

    def study_table(self) -> dict[str, np.ndarray]:
        """The study's table as columns of one value per case: `case_id`, `case`, `world`
        (its id, `p0.s017`), `point`, `sample`, `status`, ..., a column per swept or drawn
        scalar (`robot.q0[2]`) and one per metric. A run still being written has no
        `/study` group yet: its rows are made from its finished case groups. `QueryError`
        for a run of no study."""
        if self._table is not None:
            return self._table[0]
        if not self.is_study:
            raise QueryError(f"run {self.id} is not a study (its experiment has no `study`)")
        rows = [study.row(case.attrs, case.metrics) for case in self._cases.values()]
        return self._as_read(study.columns(rows)[0], {})[0]

    def study_definition(self) -> dict[str, Any]:
        """The study section the run was made from (as validated, JSON), and its `points`:
        each sweep point's values by key path. Read from the experiment file for a run
        still being written."""
        if self._table is not None:
            attrs = self._table[1]
            return {**json.loads(attrs["definition"]), "points": json.loads(attrs["points"])}
        raise QueryError(f"run {self.id}: the study's definition is written when the run ends")

    def study_frame(self) -> pandas.DataFrame:
        """The study table as a pandas DataFrame, one row per case (index `case_id`).

        Needs pandas (the `analysis` extra).
        """
        pd = _optional("pandas", "Run.study_frame")
        return pd.DataFrame(self.study_table()).set_index("case_id")

    def study_dataset(self) -> xarray.Dataset:
        """The study table as an xarray Dataset over the dimensions `point`, `sample` and
        `case` (the experiment's case ids), with the coordinate `world` over (point,
        sample), each world's id (`p0.s017`, "" for a world the run does not have): one
        variable per other column, NaN (or "") where the run has no such case.

        Needs xarray (the `analysis` extra).
        """
        xr = _optional("xarray", "Run.study_dataset")
        table = self.study_table()
        points, samples = np.unique(table["point"]), np.unique(table["sample"])
        names = list(dict.fromkeys(table["case"].tolist()))
        at = (
            np.searchsorted(points, table["point"]),
            np.searchsorted(samples, table["sample"]),
            np.array([names.index(name) for name in table["case"].tolist()]),
        )
        shape = (len(points), len(samples), len(names))
        world = np.full(shape[:2], "", dtype=object)
        world[at[:2]] = table["world"]
        variables = {}
        for column, values in table.items():
            if column in ("point", "sample", "case", "world"):
                continue
            if values.dtype == object:
                grid = np.full(shape, "", dtype=object)
            elif values.dtype == bool:
                grid = np.zeros(shape, dtype=bool)
            else:
                grid = np.full(shape, np.nan)
            grid[at] = values
            variables[column] = (("point", "sample", "case"), grid)
        coords = {
            "point": points,
            "sample": samples,
            "case": names,
            "world": (("point", "sample"), world),
        }
        return xr.Dataset(variables, coords=coords, attrs={"run_id": self.id})

    def study_signal(self, name: str, point: int | None = None) -> xarray.DataArray:
        """Signal `name` of every world of a study as one array over (point, sample,
        case, time, component), NaN where a world has no such case, or after the last
        row of a case that stopped (whose last row, the step it stopped at, sits at the
        grid's next time); the coordinate `world` over (point, sample) holds each
        world's id. `point`: that sweep point only (a study whose points record on
        different time grids, a swept `simulation.dt`, is read a point at a time).

        Needs xarray (the `analysis` extra). QueryError for a run of no study, a signal
        its `store` did not keep, or points of different time grids.
        """
        xr = _optional("xarray", "Run.study_signal")
        if name not in BY_NAME:
            raise unknown("signal", name, BY_NAME, f"run {self.id}")
        table = self.study_table()
        chosen = np.ones(len(table["case_id"]), dtype=bool)
        if point is not None:
            chosen = table["point"] == point
            if not chosen.any():
                raise unknown("point", str(point), map(str, np.unique(table["point"])))
        table = {key: values[chosen] for key, values in table.items()}
        where = {case_id: i for i, case_id in enumerate(table["case_id"].tolist())}
        with ResultsFile(self.path) as results:
            parts = [part for part in results.across(name) if any(i in where for i in part[0])]
        if not parts:
            raise QueryError(f"run {self.id}: no case of the study kept signal {name!r}")
        time = max((time for _, time, _ in parts), key=len)
        for _, other, _ in parts:  # all but a stopped case's last row on the longest's
            if not np.array_equal(other[:-1], time[: len(other) - 1]):
                raise QueryError(
                    f"run {self.id}: the study's cases were recorded at different times "
                    "(swept dt, duration or record_every); read one point: "
                    "study_signal(name, point=P)"
                )
        points, samples = np.unique(table["point"]), np.unique(table["sample"])
        names = list(dict.fromkeys(table["case"].tolist()))
        components = BY_NAME[name].components
        shape = (len(points), len(samples), len(names))
        at = np.ravel_multi_index(  # each chosen case's place in (point, sample, case)
            (
                np.searchsorted(points, table["point"]),
                np.searchsorted(samples, table["sample"]),
                np.array([names.index(case) for case in table["case"].tolist()]),
            ),
            shape,
        )
        grid = np.full((int(np.prod(shape)), len(time), len(components)), np.nan)
        for ids, other, values in parts:
            rows = [row for row, case_id in enumerate(ids) if case_id in where]
            places = at[[where[ids[row]] for row in rows]]
            grid[places, : len(other)] = values[rows]
        world = np.full(shape[:2], "", dtype=object)
        world.flat[at // shape[2]] = table["world"]
        axis = COMPONENT_AXES[components]
        signal = BY_NAME[name]
        return xr.DataArray(
            grid.reshape(*shape, len(time), len(components)),
            dims=("point", "sample", "case", "time", axis),
            coords={
                "point": points,
                "sample": samples,
                "case": names,
                "time": ("time", time, TIME_ATTRS),
                axis: list(components),
                "world": (("point", "sample"), world),
            },
            name=name,
            attrs={"long_name": signal.long_name, "units": list(signal.units), "run_id": self.id},
        )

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
            keys.update(dict.fromkeys(case.attrs.known))  # the keys of filter_attrs, but knc
        return [*keys, "knc"] if keys else []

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
        if self._table is not None:  # a study's table names them: no case is read
            found.update(dict.fromkeys(self._table[1]["metrics"]))
        for case in self._cases.values() if self._table is None else ():
            found.update(dict.fromkeys(case.metrics))
        return [m for m in METRIC_NAMES if m in found] + [
            m for m in found if m not in METRIC_NAMES
        ]

    def records(self) -> dict[str, CaseData]:
        """Every finished case with its signals loaded, by id: what metrics, the claims and
        the report read."""
        with ResultsFile(self.path) as results:
            return {case_id: results.case_data(case_id) for case_id in self._cases}

    def worlds(self) -> list[str]:
        """The worlds of a study run, as its case ids end (`p0.s000`), in table order; []
        for a run of no study."""
        found = (case.attrs.get("world") for case in self._cases.values())
        return list(dict.fromkeys(world for world in found if isinstance(world, str)))

    def world_records(self, world: str | None = None) -> tuple[str, dict[str, CaseData]]:
        """One world of a study (`p0.s000`, or padded otherwise: `p0.s0`; None: its
        first) and its cases with their signals loaded, by the experiment's case ids
        (`disturbed-neural-tnc`): a world's cases are what the claims and the paper's
        figures read. `QueryError` for a run of no study, text that is not a world id and
        a world the run does not have."""
        worlds = self.worlds()
        if not worlds:
            raise QueryError(f"run {self.id} is not a study: it has no worlds")
        world = worlds[0] if world is None else world
        if world not in worlds:
            try:
                numbers = parse_world(world)
            except ValueError as error:
                raise QueryError(
                    f"{error}; run {self.id} has the worlds {worlds[0]} ... {worlds[-1]}"
                ) from None
            # the same point and sample padded otherwise (`p1.s2` for `p1.s002`)
            same = [known for known in worlds if parse_world(known) == numbers]
            if not same:
                raise unknown("world", world, worlds, f"run {self.id}")
            world = same[0]
        records = {}
        with ResultsFile(self.path) as results:
            for case in self._cases.values():
                if case.attrs.get("world") == world:
                    record = results.case_data(case.id)
                    record.case_id = case.attrs["case"]
                    records[record.case_id] = record
        return world, records

    def claims(
        self, records: Mapping[str, CaseData] | None = None
    ) -> list[ClaimResult] | list[ClaimSummary]:
        """The paper's claims (docs/claims.md) on this run's cases: on `records` (this
        run's `records()` already loaded, or one world's `world_records`), or else on
        records read now.

        A study without `records`: per sweep point, how many of its worlds reproduce each
        claim, with a 95 % Wilson interval and the worst world (`ClaimSummary`, from the
        study's table alone; `world_claims` gives each world's outcome).
        """
        if records is None and self.is_study:
            return summarize(self.world_claims())
        return evaluate_claims(self.records() if records is None else records)

    def world_claims(self) -> list[WorldClaim]:
        """Every claim in every world of a study, world by world (the long table world ×
        claim), read from the study's table: the claim quantities the runner kept
        (docs/results.md), no signal. `QueryError` for a run of no study, or one whose
        table has no claim quantities (written by an older panc)."""
        table = self.study_table()
        if f"{study.CLAIM_PREFIX}{next(iter(QUANTITIES))}" not in table:
            raise QueryError(
                f"run {self.id}: its study table has no claim quantities (it was written by "
                "an older panc); `panc claims RUN --world WORLD` tests one world from the "
                "signals it kept, or run the study again"
            )
        return evaluate_worlds(study.claim_worlds(table))

    def world_claims_frame(self) -> pandas.DataFrame:
        """`world_claims` as a pandas DataFrame, one row per world and claim: `world`,
        `point`, `sample`, `claim`, `kind`, `outcome`, its check of least margin (`check`,
        `measured`, `op`, `threshold`, `margin`, docs/claims.md), `note` and `context`.

        Needs pandas (the `analysis` extra).
        """
        pd = _optional("pandas", "Run.world_claims_frame")
        rows = []
        for item in self.world_claims():
            result, check = item.result, item.result.worst_check()
            rows.append(
                {
                    "world": item.world,
                    "point": item.point,
                    "sample": item.sample,
                    "claim": result.id,
                    "kind": result.kind,
                    "outcome": result.outcome,
                    "check": check.what if check else None,
                    "measured": check.measured if check else np.nan,
                    "op": check.op if check else None,
                    "threshold": check.threshold if check else np.nan,
                    "margin": check.margin if check else np.nan,
                    "note": result.note,
                    "context": result.context,
                }
            )
        return pd.DataFrame(rows)

    def metrics_frame(self, cases: Sequence[Case] | None = None) -> pandas.DataFrame:
        """One row per case (index `case_id`): its kind, status and every metric.

        Made from what the run read when it was opened (a study's `/study` table, or the
        case groups' attributes): the file is not opened again.

        Needs pandas (the `analysis` extra).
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

    def latest_forms(self, runs: Sequence[Run]) -> dict[Path, list[str]]:
        """The RUN forms `latest` and `latest:NAME` (NAME each name of `runs`) by the path
        each resolves to (`store.resolve_run`, the one rule); a form naming no run is
        left out."""
        forms = ["latest", *dict.fromkeys(f"latest:{run.name}" for run in runs if run.name)]
        found: dict[Path, list[str]] = {}
        for form in forms:
            try:
                path = resolve_run(form, self.results_dir)
            except ResultsError:
                continue
            found.setdefault(path, []).append(form)
        return found


def open_store(results_dir: str | Path = "results") -> Store:
    """The results store in `results_dir` (default `results`). Nothing is read here: a
    folder that does not exist is refused (`ResultsError`) when runs are looked up in it,
    not when a run is named by its path."""
    return Store(results_dir)


def _optional(module: str, needed_by: str) -> Any:
    """Import an optional dependency of ANALYSIS, or say how to install it."""
    try:
        return __import__(module)
    except ImportError:
        raise ImportError(
            f"{needed_by} needs {module}, which is not installed; {ANALYSIS_INSTALL} "
            f"({', '.join(ANALYSIS)})"
        ) from None
