"""A start relative to the reference: `robot.q0: {relative: [dx, dy, dtheta]}` starts the
robot at q_r(0) + [dx, dy, dtheta] of its case's own trajectory (docs/model.md, the start).

The documented circle example of experiments.yaml runs and tracks with it; on the figure
eight the paper's offset is the paper's start; on a line the engine equals the oracle;
bad values are refused with a position, a key path and a fix.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER, panc_here
from oracle import reference, start
from test_engine import assert_equals_oracle, cases_of, paper_with

from panc_cli.config import Case, ConfigError, RelativeStart, parse_experiment
from panc_cli.engine.pack import initial_posture, pack
from panc_cli.engine.simulate import run_batch
from panc_cli.metrics import compute_metrics

TEXT = PAPER.read_text()
SOURCE = "experiments.yaml"
PROBLEM = re.compile(rf"^{re.escape(SOURCE)}:(\d+):(\d+): (\S+): (.+)$")
ABSOLUTE_Q0 = "q0: [0.2, -0.3, 1.0471975511965976]"
# The paper's q(0) = [0.2, -0.3, pi/3] is the figure eight's q_r(0) = [0, 0, 0.4636] plus:
PAPER_OFFSET = [0.2, -0.3, math.pi / 3 - math.atan2(0.05, 0.1)]
FORMS = "write [x, y, theta] (absolute) or {relative: [dx, dy, dtheta]}"


def documented_example() -> str:
    """The extra case that the comment at the bottom of experiments.yaml shows, its text
    uncommented."""
    comment = TEXT[TEXT.index("#   circle-tnc:") : TEXT.index("\ncases: {}")]
    return "\n".join(line.removeprefix("#") for line in comment.splitlines())


def with_example(example: str, duration: float | None = None) -> Case:
    """The paper file with `example` appended as its extra case; that case."""
    text = TEXT.replace("cases: {}", "cases:\n" + example)
    if duration is not None:
        text = text.replace("duration: 125.66370614359172", f"duration: {duration}")
    (case,) = (c for c in parse_experiment(text, SOURCE).cases if c.case_id == "circle-tnc")
    return case


def test_the_documented_circle_example_starts_relative_runs_ok_and_tracks() -> None:
    example = documented_example()
    assert "robot: {q0: {relative: [0.2, -0.3, 0.5836]}}" in example
    case = with_example(example)
    assert case.parameters.robot.q0 == RelativeStart(relative=(0.2, -0.3, 0.5836))
    # The results keep what the file says; the engine starts at q_r(0) + offset.
    assert json.loads(case.config_json())["parameters"]["robot"]["q0"] == {
        "relative": [0.2, -0.3, 0.5836]
    }
    q_0 = initial_posture(case.parameters)
    np.testing.assert_allclose(q_0, (0.2, -1.3, 0.5836), rtol=0, atol=1e-15)

    (result,) = run_batch([case])
    assert result.status == "ok", result.message
    n = round(40 * math.pi / 0.001)  # the full T = 40 pi s: n steps of dt
    assert result.steps_completed == n and result.time[-1] == pytest.approx(n * 0.001)
    np.testing.assert_array_equal(result.signals["q"][0], q_0)
    metrics = compute_metrics(result.time, result.signals)
    # Measured: max 0.3606 m (= |(0.2, -0.3)|, at t = 0), settled into 2 cm at 6.01 s,
    # tail RMS 1.250e-5 m and final 1.250e-5 m; tail RMS of e_theta 5.000e-5 rad.
    assert metrics["max_e_pos"] == pytest.approx(math.hypot(0.2, 0.3), abs=1e-9)
    assert metrics["settling_time_e_pos"] < 10.0
    assert metrics["rms_e_pos_tail"] < 1e-4
    assert metrics["final_e_pos"] < 1e-4
    assert metrics["rms_e_theta_tail"] < 1e-3


def test_the_circle_from_the_absolute_start_goes_singular() -> None:
    """The problem the relative start solves: q0 = [0.2, -0.3, pi/3] is 0.73 m off the circle."""
    case = with_example(
        "  circle-tnc: {scenario: disturbed, knc: neural, torque: tnc,\n"
        "               trajectory: {kind: circle, radius: 1.0, angular_rate: 0.1}}",
        duration=1.0,
    )
    assert initial_posture(case.parameters) == (0.2, -0.3, math.pi / 3)
    (result,) = run_batch([case])
    assert result.status == "singular"
    assert "t = 0.395 s" in result.message


def test_the_papers_offset_on_the_figure_eight_is_the_papers_start() -> None:
    """The twelve cases over the full T = 40 pi s, absolute against relative."""
    absolute = cases_of(paper_with(40 * math.pi))
    relative = cases_of(paper_with(40 * math.pi, robot={"q0": {"relative": PAPER_OFFSET}}))
    for a, r in zip(absolute, relative, strict=True):
        assert isinstance(r.parameters.robot.q0, RelativeStart)
        paper_q0 = a.parameters.robot.q0
        np.testing.assert_allclose(initial_posture(r.parameters), paper_q0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(start(r.parameters), paper_q0, rtol=0, atol=1e-12)
    # One batch may mix the two forms: each row starts where its case says.
    X0 = pack([absolute[0], relative[0]]).X0
    np.testing.assert_allclose(X0[1], X0[0], rtol=0, atol=1e-12)

    for a, r in zip(run_batch(absolute), run_batch(relative), strict=True):
        assert a.status == r.status == "ok", (a.case.case_id, r.message)
        np.testing.assert_array_equal(a.time, r.time)
        assert sorted(a.signals) == sorted(r.signals)
        for name, expected in a.signals.items():
            scale = max(1.0, float(np.max(np.abs(expected))))
            np.testing.assert_allclose(
                r.signals[name], expected, rtol=0, atol=1e-12 * scale, err_msg=name
            )


def test_a_relative_start_on_a_line_equals_the_oracle() -> None:
    data = paper_with(1.0)
    data["trajectory"] = {"kind": "line", "start": [0.5, -0.2], "velocity": [-0.06, 0.08]}
    data["robot"]["q0"] = {"relative": [0.2, -0.3, 0.5836]}
    cases = cases_of(data)
    theta_r = math.atan2(0.08, -0.06)
    assert reference(cases[0].parameters.trajectory, 0.0)[:3] == (0.5, -0.2, theta_r)
    expected = (0.7, -0.5, theta_r + 0.5836)
    for case in cases:
        np.testing.assert_allclose(initial_posture(case.parameters), expected, atol=1e-15)
    results = run_batch(cases)
    assert [r.status for r in results] == ["ok"] * 12
    assert assert_equals_oracle(results) < 1e-12  # measured 1.1e-13


def test_each_case_resolves_its_own_form() -> None:
    """A list replaces a mapping in a case's own sections and overrides, and the reverse;
    a resolved case with a relative start reads back from its config_json."""
    text = TEXT.replace(ABSOLUTE_Q0, "q0: {relative: [0.1, 0.0, 0.0]}").replace(
        "overrides: {}",
        "overrides:\n  nominal-plain-ctc: {robot: {q0: [1.0, 2.0, 3.0]}}\n"
        "  nominal-plain-nnc: {robot: {q0: {relative: [0.0, 0.5, 0.0]}}}",
    )
    cases = {c.case_id: c for c in parse_experiment(text, SOURCE).cases}
    assert cases["nominal-plain-ctc"].parameters.robot.q0 == (1.0, 2.0, 3.0)
    assert cases["nominal-plain-nnc"].parameters.robot.q0.relative == (0.0, 0.5, 0.0)
    assert cases["nominal-plain-tnc"].parameters.robot.q0.relative == (0.1, 0.0, 0.0)
    theta_r = math.atan2(0.05, 0.1)
    assert initial_posture(cases["nominal-plain-nnc"].parameters) == (0.0, 0.5, theta_r)
    for case in cases.values():
        again = Case.model_validate(json.loads(case.config_json()))
        assert again == case and again.config_json() == case.config_json()


# id: (new text for the paper's q0 line, key path reported, words the message must have)
BAD = {
    "relative too short": (
        "q0: {relative: [0.2, -0.3]}",
        "robot.q0.relative",
        f"too few values: got 2 ([0.2, -0.3]), value 3 is missing; {FORMS}",
    ),
    "relative too long": (
        "q0: {relative: [0.2, -0.3, 0.5836, 0.0]}",
        "robot.q0.relative",
        f"at most 3 items after validation, not 4 (got [0.2, -0.3, 0.5836, 0.0]); {FORMS}",
    ),
    "absolute too long": (
        "q0: [0.2, -0.3, 0.5836, 0.0]",
        "robot.q0",
        f"at most 3 items after validation, not 4 (got [0.2, -0.3, 0.5836, 0.0]); {FORMS}",
    ),
    "misspelt key": (
        "q0: {relativ: [0.2, -0.3, 0.5836]}",
        "robot.q0.relativ",
        'unknown key; did you mean "relative"? allowed here: relative',
    ),
    "key of another section": (
        "q0: {relative: [0.2, -0.3, 0.5836], kind: line}",
        "robot.q0.kind",
        "unknown key; allowed here: relative",
    ),
    "not finite": (
        "q0: {relative: [0.2, -0.3, .nan]}",
        "robot.q0.relative.2",
        f"finite number (got nan); {FORMS}",
    ),
    "text for a number": (
        "q0: {relative: [0.2, west, 0.5836]}",
        "robot.q0.relative.1",
        f'valid number (got "west"); {FORMS}',
    ),
    "a number": ("q0: 0.5836", "robot.q0", f"valid tuple (got 0.5836); {FORMS}"),
}


@pytest.mark.parametrize("name", list(BAD))
def test_a_bad_start_names_where_and_what(name: str) -> None:
    new, path, words = BAD[name]
    text = TEXT.replace(ABSOLUTE_Q0, new)
    with pytest.raises(ConfigError) as refused:
        parse_experiment(text, SOURCE)
    problems = refused.value.problems
    matches = [m for m in map(PROBLEM.match, problems) if m and m.group(3) == path]
    assert matches, problems
    line, column, _, message = matches[0].groups()
    assert words in message, message
    assert int(line) == TEXT.count("\n", 0, TEXT.index(ABSOLUTE_Q0)) + 1, problems
    assert int(column) >= 3  # at q0 (column 3) or at the key or value inside it


def test_a_misspelt_key_in_the_documented_example_is_placed_in_its_case() -> None:
    example = documented_example().replace("{relative:", "{relativ:")
    text = TEXT.replace("cases: {}", "cases:\n" + example)
    with pytest.raises(ConfigError) as refused:
        parse_experiment(text, SOURCE)
    problem = next(p for p in refused.value.problems if ".relativ:" in p)
    line = text.count("\n", 0, text.index("relativ:")) + 1
    assert problem.startswith(f"{SOURCE}:{line}:")
    assert ': cases.circle-tnc.robot.q0.relativ: unknown key; did you mean "relative"?' in problem


@pytest.mark.parametrize("name", ["relative too short", "misspelt key"])
def test_panc_run_refuses_a_bad_start_with_exit_2_and_no_traceback(
    name: str, tmp_path: Path
) -> None:
    new, path, words = BAD[name]
    (tmp_path / SOURCE).write_text(TEXT.replace(ABSOLUTE_Q0, new))
    done = panc_here("run", SOURCE, "--results-dir", "results", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stdout == "" and "Traceback" not in done.stderr
    stderr = " ".join(done.stderr.split())
    assert re.search(rf"{SOURCE}:\d+:\d+: {re.escape(path)}: ", stderr), done.stderr
    assert " ".join(words.split()) in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [SOURCE]
