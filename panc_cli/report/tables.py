"""The report's tables as plain rows of text, shared by the HTML and the PDF writers.

What a report shows of a results file is loaded once into a `Report` (`load_report`):
its provenance, its cases (those that did not end `ok` first), the metrics of every case
grouped as the paper groups them with the best value of each column marked, and the
claims of docs/claims.md as `panc_cli.claims.evaluate_claims` finds them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path
from typing import Any

from panc_cli.api import Run, open_store, run_name, run_selection, run_sets
from panc_cli.claims import ClaimResult
from panc_cli.config import change_text, parameter_changes
from panc_cli.laws import LAW
from panc_cli.metrics import AT_LIMIT, METRIC_NAMES, METRIC_UNITS, torque_limit, true_inertia
from panc_cli.number import number
from panc_cli.record import CaseData
from panc_cli.report.groups import Group, control_name, group_cases
from panc_cli.report.worlds import Study, load_study, rerun_command
from panc_cli.signals import recorded
from panc_cli.status import Status
from panc_cli.store import ResultsError
from panc_cli.study.world import point_id, world_case_id

PROVENANCE = (
    ("run id", "run_id"),
    ("experiment", "experiment_name"),
    ("created (UTC)", "created_utc"),
    ("run status", "status"),
    ("schema", "schema"),
    ("panc", "panc_version"),
    ("Python", "python_version"),
    ("NumPy", "numpy_version"),
    ("h5py", "h5py_version"),
    ("platform", "platform"),
    ("git commit", "git_commit"),
    ("experiment file sha256", "experiment_sha256"),
)

# The metrics of docs/results.md in tables narrow enough for a page; others go in the last.
METRIC_FAMILIES = (
    (
        "Tracking errors",
        (
            "rms_e_pos",
            "rms_e_pos_tail",
            "max_e_pos",
            "final_e_pos",
            "rms_e_theta",
            "rms_e_theta_tail",
            "settling_time_e_pos",
        ),
    ),
    (
        "Error integrals and velocity errors",
        ("iae_e_pos", "ise_e_pos", "itae_e_pos", "mean_e_c_tail_1", "mean_e_c_tail_2"),
    ),
    (
        "Torques and inertia estimates",
        (
            "max_abs_tau_1",
            "max_abs_tau_2",
            "effort",
            "tv_tau_1",
            "tv_tau_2",
            *AT_LIMIT,
            "H_hat_final_1",
            "H_hat_final_2",
        ),
    ),
)


# How to rank a metric, lower is better: the value itself unless listed here.
RANK: dict[str, Callable[[CaseData, float], float]] = {
    "mean_e_c_tail_1": lambda case, value: abs(value),
    "mean_e_c_tail_2": lambda case, value: abs(value),
    "H_hat_final_1": lambda case, value: abs(value - true_inertia(case)[0]),
    "H_hat_final_2": lambda case, value: abs(value - true_inertia(case)[1]),
}
# The metrics of an inertia estimate: ranked only for the laws that estimate H (CTC's
# "estimate" is its fixed model H̄₀ (85)).
ESTIMATES = {"H_hat_final_1", "H_hat_final_2"}


@dataclass(frozen=True)
class Cell:
    text: str
    best: bool = False


@dataclass(frozen=True)
class MetricRow:
    case_id: str
    control: str
    status: str
    cells: tuple[Cell, ...]


@dataclass(frozen=True)
class MetricTable:
    """One family of metrics; sections: (group title, rows) in the paper's order."""

    title: str
    columns: tuple[str, ...]
    units: tuple[str, ...]
    sections: tuple[tuple[str, tuple[MetricRow, ...]], ...]


@dataclass
class Report:
    """Everything a report shows of one results file."""

    path: Path
    attrs: dict[str, Any]
    cases: list[CaseData]
    metrics: dict[str, dict[str, float]]
    claims: list[ClaimResult]
    groups: list[Group]
    study: Study | None = None  # of a study run: its table over every world
    # Why the figures of a study's world are not drawn (its cases did not keep every
    # signal), with the command that runs it again with them; "" when they are.
    figures_note: str = ""

    @property
    def run_id(self) -> str:
        return str(self.attrs.get("run_id") or self.path.stem)

    def not_ok(self) -> list[CaseData]:
        return [c for c in self.cases if c.status != Status.OK]

    def cases_in_order(self) -> list[CaseData]:
        """Cases that did not end ok first, then the others, each in file order."""
        return self.not_ok() + [c for c in self.cases if c.status == Status.OK]


def load_report(
    results_path: str | Path | Run, cases: Sequence[str] = (), world: str | None = None
) -> Report:
    """Read a results file (as `Store.run` reads it, or its run already opened) into a
    Report; evaluate the claims.

    cases: globs of the case ids to keep (default every case). world: of a study, the
    world to report (`p0.s000`, default its first), its cases under the experiment's ids.
    Raises ResultsError for a file that is not a results file or whose data is damaged,
    or when no case matches.
    """
    if isinstance(results_path, Run):
        run = results_path
    else:  # a path, resolved as every RUN is (a `.partial` finished since: its `.h5`)
        run = open_store(Path(results_path).parent).run(results_path)
    figures_note = ""
    if run.is_study or world is not None:
        world, records = run.world_records(world)
        figures_note = _signals_not_kept(run.attrs, world, records)
        attrs = {**run.attrs, "study_world": world, "worlds": len(run.worlds())}
        metrics = {base: run.case(world_case_id(base, world)).metrics for base in records}
    else:
        records, attrs = run.records(), run.attrs
        metrics = {case.id: case.metrics for case in run.cases()}
    if cases:
        records = {i: r for i, r in records.items() if any(fnmatchcase(i, g) for g in cases)}
        if not records:
            raise ResultsError(
                f"--case {' '.join(cases)}: no case of {run.id} matches; its cases are: "
                f"{', '.join(run.case_ids())}"
            )
    cases = list(records.values())
    metrics = {case_id: values for case_id, values in metrics.items() if case_id in records}
    study = load_study(run) if run.is_study else None
    groups = [] if figures_note else group_cases(cases)
    return Report(
        run.path, attrs, cases, metrics, run.claims(records), groups, study,
        figures_note,
    )  # fmt: skip


def _signals_not_kept(
    attrs: Mapping[str, Any], world: str, records: Mapping[str, CaseData]
) -> str:
    """Why the figures of a study's world cannot be drawn: a case that did not keep every
    signal they draw, and the command that runs the world again with them (`attrs`: the
    run's root attributes); "" if none."""
    for case_id, record in records.items():
        torque = record.attrs.get("torque")
        absent = [s.name for s in recorded(torque) if s.name not in record.signals]
        if absent:
            command = rerun_command(attrs, world, list(records))
            return (
                f"The figures of world {world} are not drawn: its case {case_id} did not "
                f"keep {', '.join(absent)} (the study's store). To see them, run the world "
                f"again with every signal (the same draws): {command}, then panc report on "
                "that run."
            )
    return ""


CLAIM_DETAIL_POINTS = 4  # at most this many sweep points get a row per claim and point


def claims_matrix(study: Study) -> tuple[tuple[str, ...], list[tuple[str, ...]]]:
    """The claims over the worlds as a matrix: a row per sweep point (`p3`), a column per
    claim, each cell `k/N` (the worlds that reproduce it, of those where it could be
    evaluated; `n/a` where none could). For a sweep of readings, the reading × claim
    matrix. Empty when the study has no claims (`Study.claims` None)."""
    if not study.claims:
        return (), []
    ids = tuple(dict.fromkeys(s.id for s in study.claims))
    cells: dict[int, dict[str, str]] = {}
    for s in study.claims:
        cells.setdefault(s.point, {})[s.id] = f"{s.reproduced}/{s.worlds}" if s.worlds else "n/a"
    return ("point", *ids), [(point_id(p), *(row[i] for i in ids)) for p, row in cells.items()]


# The words of the claims over the worlds, the same in the HTML and the PDF.
CLAIMS_HEADING = "The paper's claims over the worlds"
CLAIMS_MATRIX_NOTE = (
    "Per sweep point, k/N: the worlds that reproduce each claim of docs/claims.md, of the N "
    "where it could be evaluated (n/a: none could, a case it needs did not end ok)."
)
NO_CLAIM_QUANTITIES = (
    "This study's table has no claim quantities (an older panc wrote it); panc claims RUN "
    "--world WORLD tests one world."
)


def claims_detail_elsewhere(study: Study) -> str:
    """Where each cell's interval and worst world are when the report does not list them."""
    return f"Each cell's 95 % Wilson interval and worst world: panc claims {study.run_id}."


CLAIM_DETAIL_HEAD = ("point", "claim", "k / N", "95 % interval", "n/a", "worst world: its check")


def claim_detail_rows(study: Study) -> list[tuple[str, ...]]:
    """Per sweep point and claim: k / N, its 95 % Wilson interval, the worlds not
    applicable, and the worst world with its check; [] when the study has more than
    CLAIM_DETAIL_POINTS points (`panc claims` gives them) or no claims."""
    if not study.claims or len(study.points) > CLAIM_DETAIL_POINTS:
        return []
    rows = []
    for s in study.claims:
        check = s.worst_check
        worst = (
            f"{s.worst_world}: {'✓' if check.holds else '✗'} {check.what}: "
            f"{number(check.measured)} {check.op} {number(check.threshold)}"
            if check is not None
            else "–"
        )
        interval = f"[{number(s.low)}, {number(s.high)}]" if s.worlds else "–"
        rows.append(
            (point_id(s.point), s.id, f"{s.reproduced} / {s.worlds}", interval,
             str(s.not_applicable), worst)
        )  # fmt: skip
    return rows


def claims_heading(report: Report) -> str:
    """The heading of the claims section: `Claims`, or of a study's report `Claims of
    world p0.s1`, the world whose cases they were tested on."""
    world = report.attrs.get("study_world")
    return f"Claims of world {world}" if world else "Claims"


def claims_world_note(report: Report) -> str:
    """The first line of a study's claims section: whose claims these are, and where
    those over every world are; "" for a report of no study."""
    world = report.attrs.get("study_world")
    if not world:
        return ""
    return (
        f"The claims of world {world} alone, one of the study's "
        f"{report.attrs.get('worlds', 0)} worlds, tested on its cases; over every world, "
        f'see "{CLAIMS_HEADING}" in the study\'s section (panc report --world chooses the '
        "world)."
    )


def context_summary(claims: Sequence[ClaimResult]) -> str:
    """The sentence over the claims that have a context (docs/claims.md, "Read with its
    context"), the same in the HTML and the PDF; "" when none has."""
    ids = [claim.id for claim in claims if claim.context]
    if not ids:
        return ""
    which = "every claim" if len(ids) == len(claims) else ", ".join(ids)
    return (
        f"Read {which} with its context, beside each outcome: the run is "
        "shorter than the paper's, or a claim's tail starts inside the transient "
        "(docs/claims.md)."
    )


def provenance_rows(report: Report) -> list[tuple[str, str]]:
    """(label, text) of what made the run: its attributes (PROVENANCE), the resolved
    experiment's sha256 where the file records it, its `--only` and each `--set`, then
    the values not at the paper's (`change_rows`)."""
    rows = [(label, str(report.attrs.get(key, "")) or "(unknown)") for label, key in PROVENANCE]
    rows.insert(2, ("run name", run_name(report.attrs) or "(unknown)"))
    if "experiment_resolved_sha256" in report.attrs:
        resolved = str(report.attrs["experiment_resolved_sha256"])
        rows.append(("resolved experiment sha256 (after every --set)", resolved))
    selection = " ".join(run_selection(report.attrs))
    rows.append(("--only", selection or "none: every case of the experiment"))
    rows += [("--set", change) for change in run_sets(report.attrs)] or [("--set", "none")]
    return rows + change_rows(report)


def change_rows(report: Report) -> list[tuple[str, str]]:
    """The values that differ from the paper's, as `panc validate --changes` prints them,
    computed from each case's stored parameters (`config_json`): a row per set of cases
    with the same changes, `(values not at the paper's: <cases>, <changes>)`."""
    by_changes: dict[tuple[str, ...], list[str]] = {}
    for case in report.cases:
        parameters = case.config.get("parameters")
        if not isinstance(parameters, dict):
            continue
        changes = parameter_changes(parameters)
        said = tuple(change_text(path, *pair) for path, pair in changes.items())
        by_changes.setdefault(said, []).append(case.case_id)
    rows = []
    for said, case_ids in by_changes.items():
        which = "every case" if len(case_ids) == len(report.cases) else ", ".join(case_ids)
        rows.append((f"values not at the paper's ({which})", "; ".join(said) or "none"))
    return rows


def case_rows(report: Report) -> list[tuple[str, str, str, str, str]]:
    """(case id, label, status, message, simulated time) per case, not-ok cases first."""
    return [
        (
            c.case_id,
            str(c.attrs.get("label", "")),
            c.status,
            str(c.attrs.get("message", "")),
            f"{number(c.time[-1])} s" if len(c.time) else "–",
        )
        for c in report.cases_in_order()
    ]


def _metric_names(report: Report) -> list[str]:
    """The metrics of the report's cases, panc's first in their order: not those a file of
    an earlier version lacks, nor the time at a torque limit when no case has a limit."""
    found = {name for values in report.metrics.values() for name in values}
    names = [name for name in METRIC_NAMES if name in found or not found]
    if not any(torque_limit(case) for case in report.cases):
        names = [name for name in names if name not in AT_LIMIT]
    return names + sorted(found - set(METRIC_NAMES))


def metric_tables(report: Report) -> list[MetricTable]:
    """The metrics of every case, a table per family, rows grouped as the figures are.

    In each group, the best value of each column among the cases that ended ok is marked
    (lowest, or closest to zero or to the true value, see RANK), unless all are equal.
    """
    names = _metric_names(report)
    # grouped here, not by `report.groups`: a study's world whose figures are not drawn
    # (`figures_note`) has no groups of figures, but its metrics all the same
    groups = group_cases(report.cases)
    families = [(title, [n for n in members if n in names]) for title, members in METRIC_FAMILIES]
    covered = {n for _, members in families for n in members}
    others = [n for n in names if n not in covered]
    if others:
        families.append(("Other metrics", others))
    tables = []
    for title, columns in families:
        sections = tuple(
            (group.title, _metric_rows(report, group.cases, columns)) for group in groups
        )
        units = tuple(METRIC_UNITS.get(name, "") for name in columns)
        tables.append(MetricTable(title, tuple(columns), units, sections))
    return tables


def _metric_rows(
    report: Report, cases: Sequence[CaseData], columns: Sequence[str]
) -> tuple[MetricRow, ...]:
    best: dict[str, set[str]] = {}
    for name in columns:
        ranked = {}
        for case in cases:
            value = report.metrics[case.case_id].get(name, math.nan)
            law = LAW[case.attrs["torque"]]
            if case.status != Status.OK or (name in ESTIMATES and not law.estimates_inertia):
                continue
            if math.isfinite(value):
                ranked[case.case_id] = RANK.get(name, lambda _, v: v)(case, value)
        if len(set(ranked.values())) >= 2:  # a tie of all is no best
            low = min(ranked.values())
            best[name] = {i for i, r in ranked.items() if r == low}
    return tuple(
        MetricRow(
            case.case_id,
            control_name(case),
            case.status,
            tuple(
                Cell(
                    number(report.metrics[case.case_id].get(name, math.nan)),
                    case.case_id in best.get(name, set()),
                )
                for name in columns
            ),
        )
        for case in cases
    )
