"""Bad experiment files (issue: reliability 1): refused with exit 2, a position, a key path,
what was expected and what came, and a close valid spelling; nothing written.

Each bad input is the paper's experiments.yaml with one change, so that the reported line
can be checked against the line of the change.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from conftest import panc_process, run_main

from panc_cli.config import ConfigError, load_experiment, parse_experiment

ROOT = Path(__file__).resolve().parent.parent
PAPER = (ROOT / "experiments.yaml").read_text()
SOURCE = "experiments.yaml"
# file:line:column: key.path: message
PROBLEM = re.compile(rf"^{re.escape(SOURCE)}:(\d+):(\d+): (\S+): (.+)$")

KNC_NETWORK = (
    "      neurons: 25\n      width: 1.224744871391589  # sqrt(1.5), the Gaussian's "
    "standard deviation\n      range: [-1.0, 1.0]\n      layout: diagonal"
)
INERTIA_NETWORK = (
    "      neurons: 25\n      width: 4.0\n      range: [-1.0, 1.0]\n      layout: diagonal"
)


def extra(cases: str) -> tuple[str, str]:
    return "cases: {}", "cases:\n" + cases


def override(case: str) -> tuple[str, str]:
    return "overrides: {}", "overrides:\n" + case


# id: (old text, new text, key path reported, words the message must have, the changed
# text whose line is reported). The words hold what was expected and what came.
BAD = {
    # YAML syntax
    "unclosed list": (
        "amplitude: [1.0, 1.0]",
        "amplitude: [1.0, 1.0",
        "",
        "YAML syntax error",
        "frequency",
    ),
    "tab indent": (
        "  dt: 0.001",
        "\tdt: 0.001",
        "",
        "YAML syntax error: found character",
        "\tdt",
    ),
    "bad indent": ("  duration: 125", " duration: 125", "", "YAML syntax error", " duration"),
    "unclosed quote": ("name: paper", 'name: "paper', "", "YAML syntax error", None),
    # unknown or misspelt keys, at every depth
    "top level": (
        "\nsimulation:",
        "\nsimulaton:",
        "simulaton",
        'did you mean "simulation"?',
        "simulaton:",
    ),
    "simulation": (
        "record_every: 10",
        "record_evry: 10",
        "simulation.record_evry",
        'did you mean "record_every"?',
        "record_evry",
    ),
    "network": (
        "      neurons: 25\n      width: 4.0",
        "      neuron: 25\n      width: 4.0",
        "controllers.tnc.inertia_network.neuron",
        'did you mean "neurons"?',
        "neuron: 25\n      width: 4.0",
    ),
    "trajectory": (
        "amplitude: [1.0, 1.0]",
        "amplitud: [1.0, 1.0]",
        "trajectory.amplitud",
        'did you mean "amplitude"? allowed here: theta_r, theta_r0, kind, amplitude, frequency',
        "amplitud",
    ),
    "trajectory kind": (
        "kind: figure_eight",
        "kind: figure8",
        "trajectory.kind",
        'unknown kind "figure8"; expected one of figure_eight, circle, line',
        "figure8",
    ),
    "grid": (
        "  scenario: [nominal, disturbed]",
        "  scenarios: [nominal, disturbed]",
        "grid.scenarios",
        'did you mean "scenario"?',
        "scenarios",
    ),
    "controller": ("  tnc:   ", "  tnk:   ", "controllers.tnk", 'did you mean "tnc"?', "tnk:"),
    "disturbance": (
        "  f_s: [1.5, 1.5]",
        "  f_S: [1.5, 1.5]",
        "disturbance.f_S",
        'did you mean "f_s"?',
        "f_S",
    ),
    "extra case": (
        *extra("  x: {scenario: nominal, knc: plain, torque: ctc, labl: x}"),
        "cases.x.labl",
        'did you mean "label"?',
        "  x: {",
    ),
    # wrong types
    "text for a number": (
        "dt: 0.001 ",
        "dt: fast ",
        "simulation.dt",
        'valid number (got "fast")',
        "dt: fast",
    ),
    "number for a pair": (
        "Kp: [7.5, 15.0]",
        "Kp: 7.5",
        "controllers.knc.Kp",
        "valid tuple (got 7.5)",
        "Kp: 7.5",
    ),
    "short triple": (
        "q0: [0.2, -0.3, 1.0471975511965976]",
        "q0: [0.2, -0.3]",
        "robot.q0",
        "too few values: got 2 ([0.2, -0.3]), value 3 is missing",
        "q0:",
    ),
    "long pair": ("v0: [0.0, 0.0]", "v0: [0.0, 0.0, 0.0]", "robot.v0", "at most 2 items", "v0:"),
    "float for a count": (
        "record_every: 10",
        "record_every: 2.5",
        "simulation.record_every",
        "valid integer (got 2.5)",
        "record_every",
    ),
    "text for a bool": (
        "sensors_see_disturbance: true",
        "sensors_see_disturbance: maybe",
        "disturbance.sensors_see_disturbance",
        'valid boolean (got "maybe")',
        "sensors_see",
    ),
    "text for a list": (
        "torque: [ctc, nnc, tnc]",
        "torque: ctc",
        "grid.torque",
        'valid list (got "ctc")',
        "torque: ctc",
    ),
    "mapping for a number": (
        "mass: 22.9644",
        "mass: {kg: 22.9644}",
        "robot.mass",
        "valid number",
        "mass:",
    ),
    "unknown choice": (
        "torque: [ctc, nnc, tnc]",
        "torque: [ctc, nnx]",
        "grid.torque.1",
        'got "nnx"); did you mean "nnc"?',
        "torque: [ctc, nnx]",
    ),
    "unknown option": (
        "on_singular: stop",
        "on_singular: flor",
        "controllers.knc.on_singular",
        'did you mean "floor"?',
        "on_singular",
    ),
    "not a number": (
        "mass: 22.9644",
        "mass: .nan",
        "robot.mass",
        "finite number (got nan)",
        "mass",
    ),
    "name with a space": ("name: paper", "name: my paper", "name", "pattern", "name:"),
    # out of range
    "dt zero": ("dt: 0.001 ", "dt: 0 ", "simulation.dt", "greater than 0 (got 0)", "dt: 0 "),
    "dt negative": (
        "dt: 0.001 ",
        "dt: -0.001 ",
        "simulation.dt",
        "greater than 0 (got -0.001)",
        "dt: -",
    ),
    "dt over duration": (
        "dt: 0.001 ",
        "dt: 200.0 ",
        "simulation",
        "dt (200.0 s) is longer than duration",
        "\nsimulation:",
    ),
    "duration zero": (
        "duration: 125.66370614359172",
        "duration: 0.0",
        "simulation.duration",
        "greater than 0 (got 0.0)",
        "duration: 0.0",
    ),
    "duration negative": (
        "duration: 125.66370614359172",
        "duration: -1.0",
        "simulation.duration",
        "greater than 0 (got -1.0)",
        "duration: -",
    ),
    "record_every zero": (
        "record_every: 10",
        "record_every: 0",
        "simulation.record_every",
        "greater than or equal to 1 (got 0)",
        "record_every",
    ),
    "mass zero": (
        "mass: 22.9644",
        "mass: 0.0",
        "robot.mass",
        "greater than 0 (got 0.0)",
        "mass: 0.0",
    ),
    "inertia negative": (
        "inertia: 0.4732",
        "inertia: -0.4732",
        "robot.inertia",
        "greater than 0 (got -0.4732)",
        "inertia: -",
    ),
    "gain zero": (
        "Ks: [20.0, 12.0]",
        "Ks: [0.0, 12.0]",
        "controllers.tnc.Ks.0",
        "greater than 0 (got 0.0)",
        "Ks: [0.0",
    ),
    "gain negative": (
        "Kr: [5.0, 5.0]",
        "Kr: [5.0, -5.0]",
        "controllers.ctc.Kr.1",
        "greater than 0 (got -5.0)",
        "Kr: [5.0, -",
    ),
    "learning rate zero": (
        "Gamma: 0.37",
        "Gamma: 0.0",
        "controllers.knc.Gamma",
        "greater than 0 (got 0.0)",
        "Gamma: 0.0",
    ),
    "width zero": (
        "width: 4.0",
        "width: 0.0",
        "controllers.tnc.inertia_network.width",
        "greater than 0 (got 0.0)",
        "width: 0.0",
    ),
    "neurons zero": (
        "      neurons: 25\n      width: 4.0",
        "      neurons: 0\n      width: 4.0",
        "controllers.tnc.inertia_network.neurons",
        "greater than or equal to 1 (got 0)",
        "neurons: 0",
    ),
    "e-modification negative": (
        "k_H: 0.01",
        "k_H: -0.01",
        "controllers.tnc.k_H",
        "greater than or equal to 0 (got -0.01)",
        "k_H",
    ),
    "range reversed": (
        "range: [-1.0, 1.0]\n      layout: diagonal\n    on_singular",
        "range: [1.0, -1.0]\n      layout: diagonal\n    on_singular",
        "controllers.knc.network.range",
        "low < high (got [1.0, -1.0])",
        "range: [1.0",
    ),
    "line standing still": (
        "  kind: figure_eight\n  amplitude: [1.0, 1.0]      # m\n"
        "  frequency: [0.1, 0.05]     # rad/s",
        "  kind: line\n  velocity: [0.0, 0.0]",
        "trajectory.velocity",
        "non-zero velocity",
        "velocity: [0.0",
    ),
    "grid of 2 inputs": (
        KNC_NETWORK,
        KNC_NETWORK.replace("25", "24").replace("diagonal", "grid"),
        "controllers.knc.network",
        "a grid over 2 inputs needs neurons = p^2; 24 is not (try 16 or 25 or 36",
        "    network:",
    ),
    "grid of 3 inputs": (
        INERTIA_NETWORK,
        INERTIA_NETWORK.replace("diagonal", "grid"),
        "controllers.tnc.inertia_network",
        "a grid over 3 inputs needs neurons = p^3; 25 is not (try 8 or 27 or 64",
        "    inertia_network:",
    ),
    # cases and overrides
    "duplicate case id": (
        *extra(
            "  a: {scenario: nominal, knc: plain, torque: ctc}\n"
            "  a: {scenario: nominal, knc: plain, torque: nnc}"
        ),
        "cases.a",
        "duplicate key",
        "  a: {scenario: nominal, knc: plain, torque: nnc}",
    ),
    "case id of the grid": (
        *extra("  nominal-plain-ctc: {scenario: nominal, knc: plain, torque: ctc}"),
        "cases.nominal-plain-ctc",
        "already a grid case",
        "  nominal-plain-ctc: {",
    ),
    "case id not a slug": (
        *extra("  Case_A: {scenario: nominal, knc: plain, torque: ctc}"),
        "cases.Case_A",
        "only a-z, 0-9, _ and -",
        "  Case_A",
    ),
    "case missing its torque": (
        *extra("  a: {scenario: nominal, knc: plain}"),
        "cases.a.torque",
        "required key is missing",
        "  a: {",
    ),
    "duplicate key": (
        "  k1: 1.0",
        "  k1: 1.0\n    k1: 2.0",
        "controllers.knc.k1",
        "duplicate key",
        "    k1: 2.0",
    ),
    "override of an unknown case": (
        *override("  nominal-plain-ctk: {simulation: {dt: 0.002}}"),
        "overrides.nominal-plain-ctk",
        'no such case; did you mean "nominal-plain-ctc"?',
        "  nominal-plain-ctk",
    ),
    "override of an unknown section": (
        *override("  nominal-plain-ctc: {controller: {knc: {k1: 2.0}}}"),
        "overrides.nominal-plain-ctc.controller",
        'did you mean "controllers"?',
        "  nominal-plain-ctc",
    ),
    "override of an unknown parameter": (
        *override("  nominal-plain-ctc: {controllers: {tnc: {Kss: [1.0, 1.0]}}}"),
        "overrides.nominal-plain-ctc.controllers.tnc.Kss",
        'did you mean "Ks"?',
        "  nominal-plain-ctc",
    ),
    "override out of range": (
        *override("  disturbed-neural-tnc: {robot: {mass: -1.0}}"),
        "overrides.disturbed-neural-tnc.robot.mass",
        "greater than 0 (got -1.0)",
        "  disturbed-neural-tnc: {robot",
    ),
    "no cases": ("grid:  ", "#rid:  ", "", "", None),
    "missing name": ("name: paper\n", "\n", "name", "required key is missing", None),
}
# "no cases" removes the grid: the three list lines under it go too.
NO_GRID = "  scenario: [nominal, disturbed]\n  knc: [plain, neural]\n  torque: [ctc, nnc, tnc]\n"


def mutated(old: str, new: str) -> str:
    assert PAPER.count(old) == 1, old
    text = PAPER.replace(old, new)
    return text.replace(NO_GRID, "") if new.startswith("#rid") else text


def line_of(text: str, needle: str) -> int:
    """1-based line where `needle` starts (after a leading newline, if it has one)."""
    at = text.index(needle) + (1 if needle.startswith("\n") else 0)
    return text.count("\n", 0, at) + 1


@pytest.mark.parametrize("name", list(BAD))
def test_a_bad_experiment_file_names_where_and_what(name: str) -> None:
    old, new, path, words, changed = BAD[name]
    text = mutated(old, new)
    with pytest.raises(ConfigError) as refused:
        parse_experiment(text, SOURCE)
    problems = refused.value.problems
    assert problems
    for problem in problems:
        assert problem.startswith(SOURCE), problem
    if name == "no cases":
        (problem,) = problems
        assert re.fullmatch(
            rf"{SOURCE}:\d+:1: \(top level\): no cases: add a `grid` or `cases`", problem
        )
        return
    if "YAML syntax error" in words:
        (problem,) = problems
        assert words in problem and "check the indentation and quotes" in problem
        assert re.match(rf"{SOURCE}:\d+:\d+: ", problem), problem
        if changed is not None:
            line = int(problem.split(":")[1])
            assert line_of(text, changed) <= line <= line_of(text, changed) + 1, problem
        return
    matches = [m for m in map(PROBLEM.match, problems) if m and m.group(3) == path]
    assert matches, problems
    line, _, _, message = matches[0].groups()
    assert words in message, message
    if changed is not None:
        assert int(line) == line_of(text, changed), (problems, line_of(text, changed))


def test_every_problem_of_a_file_with_many_is_reported() -> None:
    text = PAPER.replace("dt: 0.001 ", "dt: 0 ").replace("mass: 22.9644", "mass: -1.0")
    text = text.replace("record_every: 10", "record_evry: 10")
    with pytest.raises(ConfigError) as refused:
        parse_experiment(text, SOURCE)
    message = str(refused.value)
    assert message.startswith(f"{SOURCE}: 3 problems\n")
    for path in ("simulation.dt", "simulation.record_evry", "robot.mass"):
        assert f": {path}: " in message


def test_exponent_without_a_dot_is_a_number() -> None:
    """PyYAML alone reads `1e-3` as the string "1e-3"; panc reads it as YAML 1.2 does."""
    text = PAPER.replace("dt: 0.001 ", "dt: 1e-3 ").replace(
        "divergence_bound: 1000.0", "divergence_bound: 1E3"
    )
    simulation = parse_experiment(text, SOURCE).cases[0].parameters.simulation
    assert (simulation.dt, simulation.divergence_bound) == (0.001, 1000.0)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("", "the file is empty"),
        ("# only a comment\n", "the file is empty"),
        ("- a\n- b\n", "1:1: (top level): expected a mapping of keys, got a list"),
        ("just words\n", "1:1: (top level): expected a mapping of keys, got a str"),
        ("42\n", "1:1: (top level): expected a mapping of keys, got a int"),
        ("--- {name: a, grid: {}}\n--- {name: b}\n", "YAML syntax error"),
    ],
)
def test_a_document_that_is_not_a_mapping_is_refused(text: str, words: str) -> None:
    with pytest.raises(ConfigError) as refused:
        parse_experiment(text, SOURCE)
    assert words in str(refused.value)


def test_files_that_cannot_be_read(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ConfigError, match="no such file; check the path"):
        load_experiment(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="is a directory, not an experiment file"):
        load_experiment(tmp_path)
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"name: \xff\xfe\x00bad\n")
    with pytest.raises(ConfigError, match="cannot be read"):
        load_experiment(binary)
    locked = tmp_path / "locked.yaml"
    locked.write_text(PAPER)

    def refuse(*args: object, **kwargs: object) -> str:
        raise PermissionError(13, "Permission denied", str(locked))

    monkeypatch.setattr(Path, "read_text", refuse)  # tests may run as root, whom chmod spares
    with pytest.raises(ConfigError, match=r"cannot be read \(\[Errno 13\] Permission denied"):
        load_experiment(locked)


@pytest.mark.parametrize("name", list(BAD))
def test_panc_run_refuses_a_bad_file_with_exit_2_and_writes_nothing(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    experiments = tmp_path / SOURCE
    experiments.write_text(mutated(*BAD[name][:2]))
    results = tmp_path / "results"
    assert run_main(["run", str(experiments), "--results-dir", str(results)], monkeypatch) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert str(experiments) in err and "Traceback" not in err
    assert not results.exists()


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["run", "missing.yaml"], "missing.yaml: no such file"),
        (["run", "."], "is a directory"),
        (["validate", "missing.yaml"], "missing.yaml: no such file"),
        (["run", "bad.yaml"], 'did you mean "record_every"?'),
        (["run", "broken.yaml"], "YAML syntax error"),
    ],
)
def test_the_real_command_refuses_without_a_traceback(
    tmp_path: Path, args: list[str], words: str
) -> None:
    (tmp_path / "bad.yaml").write_text(PAPER.replace("record_every: 10", "record_evry: 10"))
    (tmp_path / "broken.yaml").write_text(PAPER.replace("[1.0, 1.0]", "[1.0, 1.0", 1))
    done = panc_process(*args, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert words in " ".join(done.stderr.split()) and "Traceback" not in done.stderr
    assert done.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml", "broken.yaml"]


def test_aliases_that_expand_past_reason_are_refused_quickly() -> None:
    """Nine lists of nine aliases, eight deep: 43 million values if walked."""
    levels = [f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]" for i in range(1, 9)]
    text = "name: a\ngrid: {}\nl0: &l0 [1, 2, 3, 4, 5, 6, 7, 8, 9]\n" + "\n".join(levels)
    started = time.perf_counter()
    with pytest.raises(ConfigError, match="expands to more than 200,000 values"):
        parse_experiment(text, SOURCE)
    assert time.perf_counter() - started < 5.0  # s; unbounded, this took hours


def test_a_document_nested_too_deeply_is_a_syntax_error() -> None:
    with pytest.raises(ConfigError, match="YAML syntax error"):
        parse_experiment("name: a\nx: " + "[" * 5000 + "]" * 5000 + "\n", SOURCE)


# Bounded validation (issue 28, item 7): definitions past a limit of docs/cli.md are
# refused from the definition, before anything is expanded, allocated or written.
# --set -> (the --set named, the key path, words of the message: the limit and the fix)
BEYOND_LIMITS = {
    "study={samples: 1000000000}": (
        "study",
        "1 sweep point x 1,000,000,000 samples x 12 cases is 12,000,000,000 runs, more than "
        "panc's limit of 1,000,000; take fewer samples, sweep values or cases",
    ),
    "controllers.knc.network.neurons=1000000000": (
        "controllers.knc.network.neurons",
        "more than panc's limit of 10,000 neurons a network; use fewer (got 1000000000)",
    ),
    "simulation.duration=1e12": (
        "simulation",
        "duration / dt is 1e+15 steps, more than panc's limit of 1,000,000,000 a case; "
        "make dt larger or duration shorter",
    ),
    "simulation.dt=1e-300": ("simulation", "duration / dt is 1.26e+302 steps, more than"),
    "simulation.duration=1e308": ("simulation", "duration / dt is inf steps, more than"),
    "simulation.record_every=1000000000000000000000": (
        "simulation.record_every",
        "more than panc's limit of 1,000,000,000 steps a case; record every",
    ),
    "simulation.dt=1e-5": (
        "simulation",
        "a case records 12,566,372 rows (4.83 GB held in memory while it runs), more than "
        "panc's limit of 10,000,000; make record_every at least 2",
    ),
}


@pytest.mark.parametrize("command", ["validate", "run"])
@pytest.mark.parametrize("given", list(BEYOND_LIMITS))
def test_a_definition_beyond_a_limit_is_refused_before_anything_is_written(
    given: str,
    command: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture,
) -> None:
    experiments = tmp_path / SOURCE
    experiments.write_text(PAPER.replace("record_every: 10 ", "record_every: 1 "))
    results = tmp_path / "results"
    args = [command, str(experiments), "--set", given, "--results-dir", str(results)]
    if command == "validate":
        args = args[:-2]
    assert run_main(args, monkeypatch) == 2
    out, err = capsys.readouterr()
    path, words = BEYOND_LIMITS[given]
    assert out == "" and "Traceback" not in err
    assert f"--set {given}: {path}: {words}" in " ".join(err.split()), err
    assert not results.exists()


def test_validate_counts_a_huge_study_without_making_it(tmp_path: Path) -> None:
    """`study: {samples: 1000000000}` allocated without bound (675 MB after 20 s); now it
    is refused from its count within a 1 GiB address space."""
    import resource
    import subprocess

    from conftest import PANC

    experiments = tmp_path / SOURCE
    experiments.write_text(PAPER + "study: {samples: 1000000000}\n")

    def small() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2**30, 2**30))

    done = subprocess.run(
        [*PANC, "validate", str(experiments)],
        capture_output=True,
        text=True,
        check=False,
        timeout=60,
        preexec_fn=small,
    )
    assert done.returncode == 2, done.stderr
    line = PAPER.count("\n") + 1
    assert (
        f"{experiments}:{line}:1: study: 1 sweep point x 1,000,000,000 samples x 12 cases is "
        "12,000,000,000 runs, more than panc's limit of 1,000,000"
    ) in done.stderr
    assert done.stdout == "" and "Traceback" not in done.stderr


DESCRIPTION = next(line for line in PAPER.splitlines() if line.startswith("description:"))
# A control character in a text of the file: (old, new, key path, words).
CONTROL = {
    "NUL in a label": (
        "cases: {}",
        'cases:\n  mine:\n    {scenario: nominal, knc: plain, torque: ctc, label: "a\\0b"}',
        "cases.mine.label",
        'has a control character (U+0000) at character 2; remove it (got "a\\u0000b")',
    ),
    "escape in a label": (
        "cases: {}",
        'cases:\n  mine:\n    {scenario: nominal, knc: plain, torque: ctc, label: "\\e[31mred"}',
        "cases.mine.label",
        "has a control character (U+001B) at character 1",
    ),
    "newline in a label": (
        "cases: {}",
        'cases:\n  mine:\n    {scenario: nominal, knc: plain, torque: ctc, label: "a\\nb"}',
        "cases.mine.label",
        "has a control character (U+000A) at character 2",
    ),
    "NUL in the description": (
        DESCRIPTION,
        'description: "\\0PANC section 4"',
        "description",
        "has a control character (U+0000) at character 1",
    ),
    "newline in a case id": (
        "cases: {}",
        'cases:\n  "mine\\n": {scenario: nominal, knc: plain, torque: ctc}',
        'cases."mine\\n"',
        "a case id uses only a-z, 0-9, _ and -",
    ),
    "NUL in the name": (
        "name: paper",
        'name: "pap\\0er"',
        "name",
        "use only letters, digits, _, . and -",
    ),
}


@pytest.mark.parametrize("name", list(CONTROL))
def test_control_characters_in_names_labels_and_ids_are_refused(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    old, new, path, words = CONTROL[name]
    experiments = tmp_path / SOURCE
    experiments.write_text(mutated(old, new))
    results = tmp_path / "results"
    assert run_main(["run", str(experiments), "--results-dir", str(results)], monkeypatch) == 2
    out, err = capsys.readouterr()
    line = line_of(mutated(old, new), new.split("\n")[-1].strip())
    assert f"{experiments}:{line}:" in err and f": {path}: {words}" in err, err
    assert out == "" and "Traceback" not in err and not results.exists()
    # the message itself holds no control character: it is shown in a terminal
    assert not re.search(r"[\x00-\x08\x0b-\x1f\x7f]", err)


def test_a_description_may_have_several_lines() -> None:
    text = PAPER.replace(DESCRIPTION, 'description: "PANC\\n\\tsection 4:"')
    assert parse_experiment(text, SOURCE).description.startswith("PANC\n\tsection 4:")
