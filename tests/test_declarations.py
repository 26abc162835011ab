"""Every torque law's declaration and every status, walked through every layer: a law or
a status that lacks a facet somewhere fails here, not in a user's run."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import h5py
import pytest
from conftest import ROOT, panc_here, short_text, write_run
from matplotlib.colors import to_hex
from pydantic import BaseModel

from panc_cli import claims
from panc_cli.api import Run
from panc_cli.config import Controllers, parse_experiment
from panc_cli.engine import kernel, simulate
from panc_cli.engine.pack import pack
from panc_cli.laws import LAW, LAWS, PAPER_LAWS, TNC, TorqueLaw
from panc_cli.report.groups import control_name
from panc_cli.report.mpl import render
from panc_cli.report.plot import signal_spec
from panc_cli.report.tables import ESTIMATES, load_report, metric_tables
from panc_cli.signals import SIGNALS, equation, recorded, records
from panc_cli.status import RunStatus, Status
from panc_cli.vocabulary import PAPER_ID, TORQUES

TORQUE_LIST = ", ".join(law.name for law in LAWS)
# Every law in one scenario, and beside them a case that stops singular (from q0 =
# [0.6, 0, 0], k2 x~ + k3 crosses zero near t = 0.32 s) and one that diverges at once.
CASES = f"""grid: {{scenario: [disturbed], knc: [neural], torque: [{TORQUE_LIST}]}}

cases:
  stops-singular:
    scenario: nominal
    knc: plain
    torque: ctc
    robot: {{q0: [0.6, 0.0, 0.0]}}
  diverges:
    scenario: nominal
    knc: plain
    torque: nnc
    simulation: {{divergence_bound: 0.5}}
"""
ENDS = {"stops-singular": Status.SINGULAR, "diverges": Status.DIVERGED}


def law_case(law: TorqueLaw) -> str:
    return f"disturbed-neural-{law.name}"


def stored(file: h5py.File, column: str) -> dict[str, str]:
    """A text column of the file's case table, by case id, in the order written."""
    table = file["cases"]
    return dict(zip(table["case_id"].asstr()[()], table[column].asstr()[()]))


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Each declared law over 0.5 s, and a case ending each way a run can end."""
    text = re.sub(r"\ngrid:.*?\n\n", "\n\n", short_text(0.5), flags=re.S)
    text = text.replace("cases: {}\n", CASES)
    return write_run(parse_experiment(text, "laws.yaml"), tmp_path_factory.mktemp("laws"))


def test_every_law_has_its_parameters_model_and_its_kernel_branch() -> None:
    assert [law.name for law in LAWS] == list(TORQUES)
    assert set(PAPER_LAWS) <= set(LAWS)
    assert {law for law, _ in kernel.BRANCHES} == set(LAWS)
    cases = parse_experiment(f"name: x\ngrid: {{torque: [{TORQUE_LIST}]}}\n").cases
    for law in LAWS:
        model = Controllers.model_fields[law.name].annotation
        assert isinstance(model, type) and issubclass(model, BaseModel)
        assert isinstance(getattr(Controllers(), law.name), model)
        assert (law, law.code) in kernel.BRANCHES
        case = next(c for c in cases if c.torque == law.name)
        assert pack([case]).options[0, kernel.O_TORQUE] == law.code
        assert case.label.startswith(f"{law.label}, KNC ")


def test_every_law_records_its_own_signals_with_its_equations(run: Path, tmp_path: Path) -> None:
    owned = {name for law in LAWS for name in law.own_signals}
    assert owned <= {s.name for s in SIGNALS}
    results = Run(run)
    with h5py.File(run, "r") as file:
        for law in LAWS:
            case = results.case(law_case(law))
            names = set(case.signal_names())
            assert names == {s.name for s in recorded(law.name)}
            assert set(law.own_signals) <= names
            assert not (owned - set(law.own_signals)) & names
            ids = file["cases/case_id"].asstr()[()].tolist()
            at = ids.index(law_case(law))
            grid = file["grids"][str(file["cases/grid"][at])]
            assert grid.attrs["torque"] == law.name
            assert grid["tau"].attrs["equation"] == law.tau_equation == equation("tau", law.name)
            assert grid["H_hat"].attrs["equation"] == law.H_hat_equation
            assert stored(file, "label")[law_case(law)].startswith(law.label)
    for law in LAWS:  # an owned signal asked of another law's case names its owner
        for name in law.own_signals:
            other = next(o for o in LAWS if name not in o.own_signals)
            args = ("plot", str(run), "--case", law_case(other), "--signal", name)
            done = panc_here(*args, cwd=tmp_path)
            assert f"recorded in {law.name.upper()} cases only" in done.stderr


def test_every_law_is_named_and_drawn_in_its_colour(run: Path) -> None:
    report = load_report(run)
    cases = {case.case_id: case for case in report.cases}
    chosen = [cases[law_case(law)] for law in LAWS]
    figure = render(signal_spec("tau", chosen, "tau"))
    colours = {to_hex(line.get_color()).upper() for ax in figure.axes for line in ax.lines}
    for law, case in zip(LAWS, chosen):
        assert control_name(case) == law.title == f"{law.label} ({law.name.upper()})"
        assert law.colour in colours
    assert len({law.colour for law in LAWS}) == len(LAWS)


def test_the_inertia_estimate_is_ranked_for_the_laws_that_estimate_it(run: Path) -> None:
    """CTC's "estimate" is its model H_bar, the plant's own by default: ranked, it would
    always be best."""
    report = load_report(run, cases=[law_case(law) for law in LAWS])
    best: dict[str, set[str]] = {}
    for table in metric_tables(report):
        for column, name in enumerate(table.columns):
            if name in ESTIMATES:
                for _, rows in table.sections:
                    for row in rows:
                        if row.cells[column].best:
                            best.setdefault(name, set()).add(row.case_id)
    assert set(best) == ESTIMATES
    for marked in best.values():
        assert marked and all(LAW[i.rsplit("-", 1)[1]].estimates_inertia for i in marked)


def test_claims_read_every_law(run: Path) -> None:
    stored = Run(run).records()
    for law in LAWS:
        record = stored[law_case(law)]
        parameters = record.config["parameters"]
        quantities = claims.claim_quantities(
            record.time, record.signals, parameters, record.metrics
        )
        assert ("mean_P_hat_s_1" in quantities) == records(law.name, "P_hat_s")
    paper = {law.name for law in PAPER_LAWS}
    for case_id in claims.NOMINAL:
        match = PAPER_ID.match(case_id)
        assert match and match[3] in paper


def test_queries_select_every_law(run: Path) -> None:
    with h5py.File(run, "r") as file:
        torques = stored(file, "torque")
    for law in LAWS:
        done = panc_here(
            "query", "metrics", str(run), "--where", f"torque={law.name}", "--format", "json"
        )
        assert done.returncode == 0, done.stderr
        ids = [row["case_id"] for row in json.loads(done.stdout)]
        assert law_case(law) in ids
        assert ids == [i for i, torque in torques.items() if torque == law.name]


def test_every_status_is_a_stored_word_with_its_message_form() -> None:
    contract = (ROOT / "docs" / "results.md").read_text()
    for status in Status:
        assert Status(status.value) is status
        assert status == status.value == str(status) == f"{status}"
        assert f"| `{status.value}` |" in contract
    assert set(simulate.STATUS) == {kernel.OK, kernel.DIVERGED, kernel.SINGULAR}
    assert set(simulate.STATUS.values()) | {Status.FAILED} == set(Status)
    assert Status.OK.message() == ""
    for run_status in RunStatus:
        assert RunStatus(run_status.value) is run_status == str(run_status)
        assert f"| `{run_status.value}` |" in contract
    case = parse_experiment("name: x\ngrid: {torque: [ctc]}\n").cases[0]
    (failed,) = simulate.failed([case], ValueError("no"))
    assert failed.status is Status.FAILED
    assert failed.message == "the batch of 1 cases failed: ValueError: no"


def test_every_status_reaches_the_file_the_report_and_the_queries(run: Path) -> None:
    ends = {**{law_case(law): Status.OK for law in LAWS}, **ENDS}
    with h5py.File(run, "r") as file:
        statuses = stored(file, "status")
        assert file.attrs["status"] == RunStatus.COMPLETE
    assert {i: statuses[i] for i in ends} == ends
    report = load_report(run)
    assert {c.case_id for c in report.not_ok()} == set(ENDS)
    for case in report.cases:
        suffix = "" if ends[case.case_id] is Status.OK else f", {ends[case.case_id]}"
        assert control_name(case).endswith(f"){suffix}")
    done = panc_here("query", "cases", str(run), "--format", "json")
    rows = {row["case_id"]: row for row in json.loads(done.stdout)}
    assert {i: rows[i]["status"] for i in ends} == ends
    assert rows["stops-singular"]["message"].startswith("B0sigma singular at t = 0.3")
    assert rows["diverges"]["message"].startswith("diverged at t = ")


FACETS = {field.name: getattr(TNC, field.name) for field in dataclasses.fields(TorqueLaw)}


@pytest.mark.parametrize("facet", sorted(FACETS))
def test_a_law_missing_a_facet_is_refused(facet: str) -> None:
    with pytest.raises(TypeError, match=facet):
        TorqueLaw(**{k: v for k, v in FACETS.items() if k != facet})


@pytest.mark.parametrize(
    ("facet", "value"),
    [("colour", "green"), ("tau_equation", "62"), ("label", ""), ("code", -1), ("name", "P D")],
)
def test_a_law_with_a_malformed_facet_is_refused(facet: str, value: object) -> None:
    with pytest.raises(ValueError, match=facet):
        TorqueLaw(**{**FACETS, facet: value})


TOY = """
import panc_cli.laws as laws
pd = laws.TorqueLaw(name="pd", label="Control 4", colour="#CC79A7", tau_equation="(1)",
                    H_hat_equation="(1)", estimates_inertia=False, own_signals={own}, code=3)
laws.LAWS += (pd,)
laws.LAW["pd"] = pd
import importlib, panc_cli.signals
importlib.reload(panc_cli.signals)
import {module}
"""


@pytest.mark.parametrize(
    ("module", "own", "says"),
    [
        ("panc_cli.config", "()", "config.Controllers needs knc, then one field per torque law"),
        (
            "panc_cli.engine.kernel",
            "()",
            "kernel: every torque law of panc_cli.laws needs a branch",
        ),
        ("panc_cli.signals", "('u',)", "panc_cli.laws names unknown signals: ['u']"),
    ],
)
def test_a_declared_law_without_its_model_branch_or_signals_fails_at_import(
    module: str, own: str, says: str
) -> None:
    done = subprocess.run(
        [sys.executable, "-c", TOY.format(module=module, own=own)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 1 and f"RuntimeError: {says}" in done.stderr, done.stderr
