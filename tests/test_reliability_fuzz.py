"""Fuzzing the experiment file (issue: reliability 2).

Hypothesis mutates the paper's experiments.yaml (deleted keys, renamed keys, swapped
types, numbers out of range, random bytes); the loader either accepts the result or
raises ConfigError, and every line of the error names a key path or a line and column.
Nothing else may escape.
"""

from __future__ import annotations

import copy as copy_module
import math
import re
import tempfile
import unicodedata
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from panc_cli.config import ConfigError, Experiment, load_experiment, parse_experiment

ROOT = Path(__file__).resolve().parent.parent
PAPER_TEXT = (ROOT / "experiments.yaml").read_text()
PAPER = yaml.safe_load(PAPER_TEXT) | {
    "overrides": {"disturbed-neural-tnc": {"controllers": {"tnc": {"Ks": [25.0, 12.0]}}}},
    "cases": {
        "circle-tnc": {
            "scenario": "disturbed",
            "knc": "neural",
            "torque": "tnc",
            "trajectory": {"kind": "circle", "radius": 1.0, "angular_rate": 0.1},
        }
    },
}
SOURCE = "fuzz.yaml"
# A problem line: the file, a line and column where the YAML has them, then the key path
# (a key that is not a plain word is quoted) or what kept the file from being read.
KEY = r'(?:[A-Za-z0-9_-]+|"(?:[^"\\]|\\.)*")'
LINE = re.compile(
    rf"^{re.escape(SOURCE)}(?::\d+:\d+)?: "
    rf"(?:(?:\(top level\)|{KEY}(?:\.{KEY})*|YAML syntax error): \S|cannot be read \()"
)
EXAMPLES = 800  # per test: five tests, 4000 examples, about 10 s on one core
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key path of a document (list items by index), leaves and branches."""
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for key, value in data.items():
            out += paths(value, (*prefix, key))
    elif isinstance(data, list):
        for index, value in enumerate(data):
            out += paths(value, (*prefix, index))
    return out


ALL_PATHS = paths(PAPER)


def value_at(data: Any, path: tuple[Any, ...]) -> Any:
    for part in path:
        data = data[part]
    return data


NUMBER_PATHS = [
    p
    for p in ALL_PATHS
    if isinstance(value_at(PAPER, p), (int, float)) and not isinstance(value_at(PAPER, p), bool)
]


def copy(data: Any) -> Any:
    return copy_module.deepcopy(data)


def replace(data: Any, path: tuple[Any, ...], value: Any) -> Any:
    out = copy(data)
    value_at(out, path[:-1])[path[-1]] = value
    return out


def dump(data: Any) -> str:
    return yaml.dump(data, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper), sort_keys=False)


def check(text: str) -> Experiment | None:
    """Parse; only ConfigError may come out, and each of its lines names where."""
    try:
        return parse_experiment(text, SOURCE)
    except ConfigError as error:
        assert error.problems
        for problem in error.problems:
            assert LINE.match(problem), problem
        return None


ANY_VALUE = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.floats(allow_nan=False, width=32), max_size=4),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=2),
)


@FUZZ
@given(st.lists(st.sampled_from(ALL_PATHS), min_size=1, max_size=3))
def test_deleted_keys(chosen: list[tuple[Any, ...]]) -> None:
    data = copy(PAPER)
    for path in chosen:
        try:
            parent = value_at(data, path[:-1])
            del parent[path[-1]]
        except (KeyError, IndexError, TypeError):
            continue  # an earlier deletion took it
    check(dump(data))


@FUZZ
@given(
    st.sampled_from([p for p in ALL_PATHS if isinstance(p[-1], str)]),
    st.one_of(
        st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=14),
        st.text(max_size=8),
    ),
)
def test_renamed_keys(path: tuple[Any, ...], name: str) -> None:
    data = copy(PAPER)
    parent = value_at(data, path[:-1])
    parent[name] = parent.pop(path[-1])
    if check(dump(data)) is not None:
        assert name in parent  # accepted: the new name is valid where it went


@FUZZ
@given(st.sampled_from(ALL_PATHS), ANY_VALUE)
def test_swapped_types(path: tuple[Any, ...], value: Any) -> None:
    check(dump(replace(PAPER, path, value)))


@FUZZ
@given(
    st.sampled_from(NUMBER_PATHS),
    st.sampled_from([0, -1, -1e-300, 1e300, 1e308, math.inf, -math.inf, math.nan, 10**30]),
)
def test_numbers_out_of_range(path: tuple[Any, ...], value: float) -> None:
    experiment = check(dump(replace(PAPER, path, value)))
    if experiment is not None:
        assert all(math.isfinite(v) for v in _numbers(experiment))


def _numbers(experiment: Experiment) -> list[float]:
    found: list[float] = []

    def walk(value: Any) -> None:
        if isinstance(value, dict):
            for item in value.values():
                walk(item)
        elif isinstance(value, list):
            for item in value:
                walk(item)
        elif isinstance(value, float):
            found.append(value)

    for case in experiment.cases:
        walk(case.model_dump(mode="json"))
    return found


@FUZZ
@given(st.data())
def test_random_bytes(data: st.DataObject) -> None:
    raw = PAPER_TEXT.encode()
    kind = data.draw(st.sampled_from(["splice", "truncate", "noise"]))
    if kind == "splice":
        at = data.draw(st.integers(0, len(raw)))
        raw = raw[:at] + data.draw(st.binary(min_size=1, max_size=16)) + raw[at:]
    elif kind == "truncate":
        raw = raw[: data.draw(st.integers(0, len(raw)))]
    else:
        raw = data.draw(st.binary(max_size=200))
    with tempfile.TemporaryDirectory() as folder:
        file = Path(folder) / SOURCE
        file.write_bytes(raw)
        try:
            load_experiment(file)
        except ConfigError as error:
            assert error.problems
            for problem in error.problems:
                assert LINE.match(problem.replace(str(file), SOURCE)), problem


# `--set PATH=VALUE` (issue 28, item 7): paths of the file, misspelt or not, and values
# made of YAML's pieces (anchors, aliases, flow collections, tags, escapes) or any text.
SET_PATHS = st.one_of(
    st.sampled_from(
        [
            "simulation", "simulation.dt", "simulation.record_every", "controllers.tnc.Ks",
            "controller.tnc.Ks", "robot", "robot.q0", "name", "description", "grid",
            "grid.torque", "cases.mine", "overrides.nominal-plain-ctc.robot", "study",
            "study.vary.robot.mass", "study.sweep.robot.mass", "study.seed",
        ]
    ),
    st.text(st.characters(codec="utf-8"), max_size=12),
)  # fmt: skip
YAML_PIECES = [
    "&a ", "*a", "[", "]", "{", "}", ", ", ": ", "- ", "1e9", "-1", "0.5", "null", "''",
    '"\\0"', '"\\e"', "!!str ", "!!binary ", "? ", "x", "mass", "kind: line", "\n", "#",
]  # fmt: skip
SET_VALUES = st.one_of(
    st.lists(st.sampled_from(YAML_PIECES), max_size=8).map("".join),
    st.text(st.characters(codec="utf-8"), max_size=16),
)


@FUZZ
@given(SET_PATHS, SET_VALUES)
def test_a_set_is_taken_or_refused_naming_it(path: str, value: str) -> None:
    given = f"{path}={value}"
    try:
        parse_experiment(PAPER_TEXT, SOURCE, [given])
    except ConfigError as error:
        assert error.problems
        shown = "--set " + "".join(
            c.encode("unicode_escape").decode() if unicodedata.category(c) == "Cc" else c
            for c in given
        )
        for problem in error.problems:
            assert problem.startswith(shown), problem  # the --set, never a line of the file
            assert "Input should" not in problem and "\n" not in problem, problem
