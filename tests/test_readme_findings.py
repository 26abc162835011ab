"""The README's findings that come from a few points of a study, recomputed from a run of
those cases alone (`panc run EXAMPLE --only ...`), so that a finding cannot drift from
what panc computes: each number is looked for, as the README words it, in its section."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pytest
from conftest import ROOT, panc_process

import panc_cli as panc
from panc_cli.claims import REPRODUCED
from panc_cli.config import load_experiment
from panc_cli.metrics import tail_mask
from panc_cli.study.expand import WorldCase

EXAMPLES = ROOT / "examples"
TRUE_H = [22.9644, 0.4732]  # kg, kg m^2: the plant's mass and inertia, the "true" Ĥ(0)


def findings() -> str:
    """The README's section "What the studies find", its lines joined by spaces."""
    text = (ROOT / "README.md").read_text()
    start = text.index("## What the studies find")
    return " ".join(text[start : text.index("\n## ", start + 1)].split())


def run_worlds(
    example: str, wanted: Callable[[WorldCase], bool], out: Path, *sets: str, exit_code: int = 0
) -> panc.Run:
    """The run of the cases of study `example` that `wanted` picks, each by its id; it
    must end with `exit_code` (1: some of its cases do not end ok)."""
    experiment = load_experiment(EXAMPLES / example, sets)
    ids = [case.case_id for case in experiment.cases if wanted(case)]  # type: ignore[arg-type]
    only = [arg for case_id in ids for arg in ("--only", case_id)]
    sets_given = [arg for given in sets for arg in ("--set", given)]
    done = panc_process("run", str(EXAMPLES / example), *only, *sets_given, "--results-dir", out)
    assert done.returncode == exit_code, done.stderr
    run = panc.open_store(out).run(done.stdout.splitlines()[-1])
    assert sorted(run.case_ids()) == sorted(ids)
    return run


def _first(values: dict[str, Any], paths: Iterable[str], sweep: dict[str, list[Any]]) -> bool:
    """Whether each key path of `paths` is at the first value of its `sweep`."""
    return all(values[path] == sweep[path][0] for path in paths)


class Estimate(NamedTuple):
    """A TNC case's final inertia estimate in one world, as panc's claims measure it."""

    point: dict[str, Any]  # the world's swept values by key path
    h11: float  # %, |final Ĥ11 - m| / m
    h22: float  # %, |final Ĥ22 - I| / I
    r4: str  # R4's outcome in the world


DEFAULT_GAMMA_H = [3.75, 10.0]  # the inertia study's first Gamma_H, the paper's


@pytest.fixture(scope="module")
def inertia(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], Estimate]:
    """The inertia study's TNC cases at its first NNC setting (NNC's keys do not act on
    them), at the TNC settings the README quotes, by (case, world)."""
    experiment = load_experiment(EXAMPLES / "inertia-study.yaml")
    sweep = experiment.study.sweep
    nnc_only = [path for path in sweep if path.startswith("controllers.nnc.")]
    assert len(nnc_only) == 2 and len(sweep) - len(nnc_only) == 5  # 2 x 2 NNC, 2^5 TNC

    def wanted(case: WorldCase) -> bool:
        values = case.world.values
        if not _first(values, nnc_only, sweep) or not case.world.case.endswith("-tnc"):
            return False
        default_gain = values["controllers.tnc.Gamma_H"] == DEFAULT_GAMMA_H
        if case.world.case.startswith("nominal-"):
            true_start = values["controllers.tnc.H_hat0"] == TRUE_H
            return (default_gain and true_start) or (
                not default_gain and values["controllers.tnc.k_H"] == 0.0
            )
        four_cycles = values["simulation.duration"] == sweep["simulation.duration"][1]
        return (
            case.world.case == "disturbed-plain-tnc"
            and values["controllers.tnc.k_H"] == 0.01
            and values["controllers.tnc.H_hat0"] == [0.0, 0.0]
            and default_gain == four_cycles
        )

    run = run_worlds("inertia-study.yaml", wanted, tmp_path_factory.mktemp("inertia"))
    points = run.study_definition()["points"]
    measured: dict[tuple[str, str], list[float]] = {}
    r4, point = {}, {}
    for item in run.world_claims():
        point[item.world] = points[item.point]
        if item.result.id in ("R2", "R4"):  # each checks Ĥ11 then Ĥ22 of its cases
            for check in item.result.checks:
                case = check.what.rsplit("C(", 1)[1].rstrip(")")
                measured.setdefault((case, item.world), []).append(100 * check.measured)
        if item.result.id == "R4":
            r4[item.world] = item.result.outcome
    return {
        (case, world): Estimate(point[world], h11, h22, r4[world])
        for (case, world), (h11, h22) in measured.items()
    }


def _range(
    found: dict[tuple[str, str], Estimate], case: str, pick: Callable[[dict[str, Any]], bool]
) -> str:
    """`lo to hi`: the least and largest final Ĥ11 error, %, of `case` over the worlds
    whose point `pick` takes."""
    errors = [e.h11 for (c, _), e in found.items() if c == case and pick(e.point)]
    assert len(errors) in (4, 8), case
    return f"{min(errors):.1f} to {max(errors):.1f}"


def test_tnc_inertia_from_the_true_inertia_as_the_readme_says(
    inertia: dict[tuple[str, str], Estimate],
) -> None:
    said = findings()

    def default_gain(point: dict[str, Any]) -> bool:  # from the truth, by `wanted`
        return point["controllers.tnc.Gamma_H"] == DEFAULT_GAMMA_H

    def tenfold(start: list[float]) -> Callable[[dict[str, Any]], bool]:
        return lambda point: not default_gain(point) and point["controllers.tnc.H_hat0"] == start

    plain = _range(inertia, "nominal-plain-tnc", default_gain)
    neural = _range(inertia, "nominal-neural-tnc", default_gain)
    expected = f"nominal Ĥ11 ends {plain} % off in C(nominal-plain-tnc) and {neural} % off in "
    assert expected in said
    truth = [_range(inertia, f"nominal-{v}-tnc", tenfold(TRUE_H)) for v in ("plain", "neural")]
    zero = [_range(inertia, f"nominal-{v}-tnc", tenfold([0.0, 0.0])) for v in ("plain", "neural")]
    assert (
        f"leaves Ĥ11 {truth[0]} % off from the true inertia ({truth[1]} % in the neural "
        f"case), and {zero[0]} % off from zero ({zero[1]} % in the neural case)"
    ) in said


def test_r4s_two_tnc_settings_as_the_readme_says(
    inertia: dict[tuple[str, str], Estimate],
) -> None:
    said = findings()
    # (Gamma_H x 10, v(0) from the reference) -> the estimate
    found = {
        (
            e.point["controllers.tnc.Gamma_H"] != DEFAULT_GAMMA_H,
            e.point["robot.v0"] == "reference",
        ): e
        for (case, _), e in inertia.items()
        if case == "disturbed-plain-tnc"
    }
    assert len(found) == 4
    fast, slow = found[True, True], found[False, True]
    assert fast.r4 == slow.r4 == REPRODUCED  # R4 holds at these two TNC settings
    assert found[True, False].r4 != REPRODUCED and found[False, False].r4 != REPRODUCED
    assert f"(Ĥ11 {fast.h11:.1f} % off, Ĥ22 {fast.h22:.0f} % off)" in said
    assert f"(Ĥ11 {slow.h11:.1f} % off, R4 wanting ≤ 25 %; Ĥ22 {slow.h22:.0f} % off)" in said
    from_rest = f"{found[True, False].h11:.1f} % and {found[False, False].h11:.1f} %"
    assert f"from v(0) = 0 the same settings leave Ĥ11 {from_rest} off" in said


def test_theta_r_integrated_leads_the_paths_heading_as_the_readme_says(tmp_path: Path) -> None:
    """Points 0 and 2 of the readings study (θ_r from the formula, and integrated), with
    the reference posture kept."""
    experiment = load_experiment(EXAMPLES / "readings.yaml")
    others = [path for path in experiment.study.sweep if path != "trajectory.theta_r"]

    def wanted(case: WorldCase) -> bool:
        return case.world.case == "nominal-plain-ctc" and _first(
            case.world.values, others, experiment.study.sweep
        )

    run = run_worlds("readings.yaml", wanted, tmp_path, "study.store=[q_r, e]")
    by_reading = {case.config["parameters"]["trajectory"]["theta_r"]: case for case in run.cases()}
    formula, integrated = by_reading["formula"], by_reading["integrated"]
    lead = integrated.signal("q_r").values[:, 2] - formula.signal("q_r").values[:, 2]
    lead = (lead + np.pi) % (2 * np.pi) - np.pi
    assert np.all(np.round(lead, 3) == 0.060)  # the whole run
    e = integrated.signal("e")
    lag = float(np.mean(e.values[tail_mask(e.time), 2]))  # e_theta = theta_r - theta
    said = findings()
    assert "integrated minus formula is +0.060 rad" in said
    assert f"(e_θ = θ_r − θ averages +{lag:.3f} rad in C(nominal-plain-ctc))" in said
    low, high = 0.059, 0.061  # the README's range over the nominal cases
    assert f"mean |e_θ| = {low} to {high} rad in the nominal cases" in said
    assert low <= abs(lag) <= high


# The realism study's points the README's bullets on stopped runs read: a torque limit of
# [50, 5] (3) and [30, 3] (6), control at 100 Hz (9) and at 20 Hz (18), each alone.
STOPPED_POINTS = {3: "[50, 5]", 6: "[30, 3]", 9: "100 Hz", 18: "20 Hz"}
STOPPED_WITHIN = 3.0  # s: every run of those points that stops does so before this


def test_the_runs_a_less_ideal_loop_stops_early_as_the_readme_says(tmp_path: Path) -> None:
    """NNC's and TNC's runs of those points (CTC's end ok there), over the first
    STOPPED_WITHIN s: the same worlds as the study's (its draws and noise seeds do not
    depend on the duration), so the same runs stop at the same step."""

    def wanted(case: WorldCase) -> bool:
        return case.world.point in STOPPED_POINTS and case.torque != "ctc"

    duration = f"simulation.duration={STOPPED_WITHIN}"
    run = run_worlds("realism.yaml", wanted, tmp_path, duration, exit_code=1)
    frame = run.study_frame()
    stopped = frame[frame["status"] != "ok"]
    ends = (stopped["steps_completed"] * stopped["dt"]).round(9)  # s
    said = findings()
    for point, (singular, latest, worlds) in {3: (44, 1.4, 6), 6: (91, 2.8, 12)}.items():
        here = stopped[stopped["point"] == point]
        assert set(here["status"]) == {"singular"}, point
        assert (len(here), here["world"].nunique()) == (singular, worlds), point
        assert ends[here.index].max() < latest, point
    assert (
        "at [50, 5], 44 of the point's 160 NNC and TNC runs end `singular` (k₂x̃ + k₃ "
        "crosses zero), all before t = 1.4 s, in 6 of the 20 worlds; at [30, 3], 91 "
        "before t = 2.8 s, in 12 worlds"
    ) in said
    at_100 = stopped[stopped["point"] == 9]
    assert set(at_100["status"]) == {"diverged"} and ends[at_100.index].max() < 0.5
    assert (len(at_100), int((at_100["torque"] == "tnc").sum())) == (10, 9)
    assert "At 100 Hz, 10 runs of 240 diverge, all before t = 0.5 s and 9 of them TNC's" in said
    nnc_20 = frame[(frame["point"] == 18) & (frame["torque"] == "nnc")]
    counts = nnc_20["status"].value_counts().to_dict()
    assert counts == {"diverged": 60, "singular": 20} and ends[nnc_20.index].max() <= 0.7
    assert (
        "every NNC run of the 20 worlds stops within 0.7 s (60 `diverged`, 20 `singular`)" in said
    )


def test_rk4_leaves_control_1s_nominal_error_as_the_readme_says(tmp_path: Path) -> None:
    """The paper's C(nominal-plain-ctc) under Euler and under RK4: its tail RMS position
    error, as `panc query metrics` shows it (4 significant digits, rounded to 3 here)."""
    errors = {}
    for integrator in ("euler", "rk4"):
        out = tmp_path / integrator
        args = ("run", str(ROOT / "experiments.yaml"), "--only", "nominal-plain-ctc")
        integrator_set = f"simulation.integrator={integrator}"
        done = panc_process(*args, "--set", integrator_set, "--results-dir", out)
        assert done.returncode == 0, done.stderr
        (case,) = panc.open_store(out).run("latest").cases()
        errors[integrator] = case.metrics["rms_e_pos_tail"]
    euler, rk4 = (f"{errors[k]:.2e}" for k in ("euler", "rk4"))
    assert (euler, rk4) == ("1.57e-05", "1.98e-07")
    assert "tail RMS position error falls from 1.57e-5 m to 1.98e-7 m" in findings()
