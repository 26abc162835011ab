"""The experiment file expanded: grid, extra cases and overrides into cases; `--set` and
`--sweep`.

`load_experiment` and `parse_experiment` read a file, apply its `--set PATH=VALUE`
changes and its `--sweep PATH=V1,V2,...` sweeps, validate it, resolve each case (the
shared sections, then its own, then its override) and, for a study, run every case in
every world (panc_cli.study.expand).
"""

from __future__ import annotations

import functools
import itertools
import json
import shlex
import unicodedata
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from pydantic import ValidationError

from panc_cli.config.positions import (
    ConfigError,
    Loader,
    Path_,
    Positions,
    Reporter,
    clean_loc,
    get_at,
    has_at,
    parse_yaml,
    unknown_key,
)
from panc_cli.config.schema import (
    CASE_ID,
    PARAMETER_SECTIONS,
    Case,
    Experiment,
    ExperimentFile,
    Parameters,
    merge,
)
from panc_cli.keypaths import flat
from panc_cli.laws import LAW

# The module, not its names: it imports this package's schema and positions in turn, so
# either package may be imported first.
from panc_cli.study import expand as worlds
from panc_cli.study.spec import Study
from panc_cli.vocabulary import PAPER_ID, did_you_mean, paper_id


def _sections(raw: Any) -> dict[str, Any]:
    return {k: v for k, v in raw.items() if k in PARAMETER_SECTIONS and v is not None}


def load_experiment(
    path: str | Path, sets: Sequence[str] = (), sweeps: Sequence[str] = ()
) -> Experiment:
    """Read, validate and expand an experiment file, with the `--set PATH=VALUE` changes
    `sets` and the `--sweep PATH=V1,V2,...` sweeps `sweeps` applied over it. Raises
    ConfigError, never more."""
    source = str(path)
    file = Path(path)
    if not file.exists():
        raise ConfigError(source, [f"{source}: no such file; check the path"])
    if file.is_dir():
        raise ConfigError(source, [f"{source}: is a directory, not an experiment file"])
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(source, [f"{source}: cannot be read ({error})"]) from None
    return parse_experiment(text, source, sets, sweeps)


class _Kind(NamedTuple):
    """A case before its parameters are resolved: what it is and where its own keys are."""

    scenario: str
    knc: str
    torque: str
    label: str | None
    own: dict[str, Any]  # its own parameter sections (an extra case's), {} for a grid case
    own_path: Path_  # where those stand in the file, () for a grid case


def parse_experiment(
    text: str, source: str = "<string>", sets: Sequence[str] = (), sweeps: Sequence[str] = ()
) -> Experiment:
    """Validate and expand the text of an experiment file into resolved cases, with the
    changes `sets` (`PATH=VALUE`, a YAML value at a dotted key path) applied over it, then
    the sweeps `sweeps` (`PATH=V1,V2,...`: `study.sweep.PATH: [V1, V2, ...]`). The
    experiment's `sets` are `sets` and, after them, each sweep as the `--set` that gives
    the same document: a run records them, and repeats them as they are."""
    data, positions = parse_yaml(text, source)
    data = _apply_sets(data, sets, source, positions)
    data, swept = _apply_sweeps(data, sweeps, source, positions)
    reporter = Reporter(source, positions)
    top = _validated_top(data, reporter)
    _check_swept_sets(top.study, data, positions, reporter)
    base = _sections(data)
    kinds = _case_kinds(top, data, reporter)
    _check_overrides(top, kinds, reporter)
    reporter.raise_if_any()
    resolved = [_resolve(case_id, kind, base, top, reporter) for case_id, kind in kinds.items()]
    reporter.raise_if_any()
    cases: list[Case] = [case for case in resolved if case is not None]
    points: list[dict[str, Any]] = []
    if top.study is not None:
        worlds.check_seeds(top, reporter)
        worlds.check_size(top.study, len(cases), reporter)
        points = worlds.sweep_points(top.study)
        cases = worlds.study_cases(top.study, points, cases, reporter)
    return Experiment(
        name=top.name,
        description=top.description,
        source=source,
        text=text,
        cases=tuple(cases),
        compression=top.results.compression,
        sets=(*sets, *swept),
        resolved_json=json.dumps(data, sort_keys=True),
        study=top.study,
        points=tuple(points),
    )


# The mappings of a study whose keys are key paths of a case (`robot.mass`).
STUDY_KEYED = ("sweep", "vary")


def _apply_sets(data: Any, sets: Sequence[str], source: str, positions: Positions) -> Any:
    """The document with each `PATH=VALUE` of `sets` written in at its key path (mappings
    made where missing); the paths are remembered in `positions` for the messages."""
    problems = []
    for given in sets:
        shown = f"--set {_escaped(given)}"
        path_text, equals, value_text = given.partition("=")
        path = tuple(path_text.strip().split("."))
        if path[:1] == ("study",) and len(path) > 3 and path[1] in STUDY_KEYED:
            path = (*path[:2], ".".join(path[2:]))  # the key there is itself a key path
        if not equals or not all(path):
            problems.append(f"{shown}: write PATH=VALUE, e.g. --set simulation.dt=0.0005")
            continue
        if not value_text.strip():
            problems.append(
                f"{shown}: no value after =; give one (null removes the key, '' is an empty text)"
            )
            continue
        value, problem = _yaml_value(value_text)
        if problem:
            problems.append(f"{shown}: the value {problem}")
            continue
        if data is None:
            data = {}
        problem = _write_at(data, path, value, shown, positions)
        if problem:
            problems.append(f"{shown}: {problem}")
    if problems:
        raise ConfigError(source, problems)
    return data


def _yaml_value(text: str) -> tuple[Any, str]:
    """The YAML value of a command-line text, as `--set` reads it, and "" (or None and
    what is wrong with it, worded to follow the value's name: "is not YAML ...")."""
    try:
        events = list(yaml.parse(text, Loader=Loader))
        value = yaml.load(text, Loader=Loader)  # Loader is the safe loader
    except yaml.YAMLError as error:
        problem = str(getattr(error, "problem", None) or error).splitlines()[0]
        return None, f"is not YAML ({problem}); quote it"
    if any(isinstance(e, yaml.AliasEvent) or getattr(e, "anchor", None) for e in events):
        return None, "has a YAML anchor or alias (&name, *name); write it out"
    return value, ""


def _write_at(data: Any, path: Path_, value: Any, shown: str, positions: Positions) -> str:
    """Write `value` into the document `data` at the key path (the mappings missing on the
    way made), remembering in `positions` that `shown` gave it; "", or the problem where a
    key above is not a mapping (nothing written)."""
    here = data
    for depth, key in enumerate(path[:-1]):
        if not isinstance(here, dict) or not isinstance(here.setdefault(key, {}), dict):
            return f"{'.'.join(map(str, path[: depth + 1]))} is not a mapping of keys"
        here = here[key]
    if isinstance(here, dict):  # else a one-key path in a document that is no mapping,
        # which is refused as a whole later
        here[path[-1]] = value
        positions.given[path] = shown
    return ""


def _apply_sweeps(
    data: Any, sweeps: Sequence[str], source: str, positions: Positions
) -> tuple[Any, list[str]]:
    """The document with each `PATH=V1,V2,...` of `sweeps` written in as `study.sweep.PATH:
    [V1, V2, ...]` (each value a YAML value, as a `--set` reads it), and for each the
    `--set` that writes the same (`study.sweep.PATH=[V1, V2, ...]`, the values as JSON).
    Refused where the document sweeps PATH already: in the file, by a `--set` or by an
    earlier `--sweep`."""
    problems = []
    recorded = []
    example = "e.g. --sweep controllers.tnc.Ks=[20,12],[30,12]"
    for given in sweeps:
        shown = f"--sweep {_escaped(given)}"
        path_text, equals, values_text = given.partition("=")
        key = ".".join(part.strip() for part in path_text.split("."))
        if not equals or not all(key.split(".")):
            problems.append(f"{shown}: write PATH=V1,V2,..., {example}")
            continue
        if not values_text.strip():
            problems.append(
                f"{shown}: no values after =; give them separated by commas, {example}"
            )
            continue
        path = ("study", "sweep", key)
        if has_at(data, path):
            where = positions.where(source, path)
            fix = f"study.sweep.{key}=[{values_text}]"
            fix = (
                "give all its values in one --sweep"
                if where.startswith("--sweep ")
                else f"to replace its values, --set {shlex.quote(fix)}"
            )
            problems.append(f"{shown}: the study sweeps {key} already ({where}); {fix}")
            continue
        values, texts = [], []
        for number, piece in enumerate(_top_level_items(values_text), 1):
            if not piece.strip():
                problems.append(f"{shown}: value {number} is empty; drop the extra comma")
                break
            value, problem = _yaml_value(piece)
            text = "" if problem else _json_text(value)
            if not problem and not text:
                problem = "cannot be recorded as JSON (a date? an infinity?); quote a text"
            if problem:
                problems.append(f"{shown}: value {number} ({piece.strip()}) {problem}")
                break
            values.append(value)
            texts.append(text)
        else:
            if data is None:
                data = {}
            problem = _write_at(data, path, values, shown, positions)
            if problem:
                problems.append(f"{shown}: {problem}")
            else:
                recorded.append(f"study.sweep.{key}=[{','.join(texts)}]")
    if problems:
        raise ConfigError(source, problems)
    return data, recorded


def _top_level_items(text: str) -> list[str]:
    """`text` split at its commas outside brackets, braces and quotes: the values of a
    `--sweep` (`[20,12],[30,12]` is two). A quote opens a value only where YAML's does,
    at its start or after `[`, `{`, `,` or `:`."""
    items, start, depth, quote, opens = [], 0, 0, "", True
    index = 0
    while index < len(text):
        char = text[index]
        if quote:
            if char == "\\" and quote == '"':
                index += 1  # an escaped character, a quote among them
            elif char == quote == "'" and text[index + 1 : index + 2] == "'":
                index += 1  # '' is a quote within single quotes
            elif char == quote:
                quote = ""
        elif char in "'\"" and opens:
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth <= 0:
            items.append(text[start:index])
            start = index + 1
        if not char.isspace():
            opens = not quote and char in "[{,:"
        index += 1
    return [*items, text[start:]]


def _json_text(value: Any) -> str:
    """`value` as JSON, which YAML reads back as the same value; "" where it cannot be
    (a date, NaN, an infinity, a mapping key that is not a text)."""
    try:
        text = json.dumps(value, ensure_ascii=False, allow_nan=False, separators=(",", ":"))
        same = yaml.load(text, Loader=Loader) == value
    except (TypeError, ValueError, yaml.YAMLError):
        return ""
    return text if same else ""


def _escaped(text: str) -> str:
    """`text` with its control characters written as escapes (`\\x00`): fit for a message."""
    return "".join(
        char.encode("unicode_escape").decode() if unicodedata.category(char) == "Cc" else char
        for char in text
    )


def _check_swept_sets(
    study: Study | None, data: dict[str, Any], positions: Positions, reporter: Reporter
) -> None:
    """Refuse a `--set` of a parameter that the study sweeps or draws: each world's value
    would replace it, and the change be lost without a word. A swept or drawn mapping
    replaces only its own keys (it is merged over the section)."""
    if study is None:
        return
    replaced = {
        (section, key): {
            leaf
            for value in (values if section == "sweep" else values.choice or [None])
            for leaf in _leaves(value, tuple(key.split(".")))
        }
        for section, given in (("sweep", study.sweep), ("vary", study.vary))
        for key, values in given.items()
    }
    for path, shown in positions.given.items():
        for leaf in _leaves(get_at(data, path), path):
            # the parameter set: a shared section's, or an override's or extra case's own
            parameter = leaf[2:] if leaf[:1] in (("overrides",), ("cases",)) else leaf
            for (section, key), leaves in replaced.items():
                # the set value lies under a replaced one, or holds one (a value, not a
                # mapping, that the world's replaces or merges into)
                if not any(_nested(parameter, each) for each in leaves):
                    continue
                option = "--set"
                if section == "sweep":
                    direct = leaf == path == tuple(key.split("."))
                    value = shown.partition("=")[2] if direct else "..."
                    fix, how, what = f"study.sweep.{key}=[{value}]", "sweeps", "sweep"
                    if positions.given.get(("study", "sweep", key), "").startswith("--sweep "):
                        option, fix = "--sweep", f"{key}={value}"
                else:
                    fix, how = f"study.vary.{key}={{uniform: {{low: ..., high: ...}}}}", "draws"
                    what = "draw"
                reporter.add(
                    path,
                    f"the study {how} {key} in every world, which replaces this value; "
                    f"change the {what} instead: {option} {shlex.quote(fix)}",
                )


def _nested(one: Path_, other: Path_) -> bool:
    """Whether one key path lies under the other, or they are equal."""
    depth = min(len(one), len(other))
    return one[:depth] == other[:depth]


def _leaves(value: Any, path: Path_) -> list[Path_]:
    """The key paths of the values in `value` (at `path`): a mapping's, key by key."""
    if isinstance(value, dict) and value:
        return [leaf for key, item in value.items() for leaf in _leaves(item, (*path, key))]
    return [path]


def _validated_top(data: Any, reporter: Reporter) -> ExperimentFile:
    """The file's top level, and its shared parameter sections, validated; refused with
    every problem found otherwise."""
    if data is None:
        reporter.add((), "the file is empty; start from the paper's experiments.yaml")
    elif not isinstance(data, dict):
        reporter.add((), f"expected a mapping of keys, got a {type(data).__name__}")
    reporter.raise_if_any()
    try:
        top = ExperimentFile.model_validate(data)
    except ValidationError as error:
        reporter.pydantic(error.errors(), ExperimentFile, data)
        reporter.raise_if_any()
    base = _sections(data)
    try:
        Parameters.model_validate(base)
    except ValidationError as error:
        reporter.pydantic(error.errors(), Parameters, base)
        reporter.raise_if_any()
    return top


def _case_kinds(top: ExperimentFile, data: dict[str, Any], reporter: Reporter) -> dict[str, _Kind]:
    """Every case of the file by id: the grid's, then the extra cases (their ids checked)."""
    kinds: dict[str, _Kind] = {}
    if top.grid is not None:
        grid = top.grid
        for scenario, knc, torque in itertools.product(grid.scenario, grid.knc, grid.torque):
            kinds[paper_id(scenario, knc == "neural", torque)] = _Kind(
                scenario, knc, torque, None, {}, ()
            )
    for case_id, extra in top.cases.items():
        where = ("cases", case_id)
        paper = PAPER_ID.match(case_id)
        if not CASE_ID.fullmatch(case_id):
            reporter.add(where, "a case id uses only a-z, 0-9, _ and -")
        elif case_id in kinds:
            reporter.add(where, "this id is already a grid case; rename it or use overrides")
        elif paper and paper.groups() != (extra.scenario, extra.knc, extra.torque):
            reporter.add(
                where,
                f"an id of the paper's form names that case: scenario {paper[1]}, knc "
                f"{paper[2]}, torque {paper[3]}; give this one another id",
            )
        own = _sections(data["cases"][case_id])
        kinds[case_id] = _Kind(extra.scenario, extra.knc, extra.torque, extra.label, own, where)
    if not kinds:
        reporter.add((), "no cases: add a `grid` or `cases`")
    return kinds


def _check_overrides(top: ExperimentFile, kinds: dict[str, _Kind], reporter: Reporter) -> None:
    """Each override names a case of the file and only parameter sections."""
    for case_id, sections in top.overrides.items():
        if case_id not in kinds:
            hint = did_you_mean(case_id, list(kinds), cutoff=0.5)
            reporter.add(
                ("overrides", case_id),
                f"no such case; {hint + ' ' if hint else ''}cases: {', '.join(kinds)}",
            )
            continue
        for key in sorted(set(sections) - set(PARAMETER_SECTIONS)):
            reporter.add(("overrides", case_id, key), unknown_key(key, PARAMETER_SECTIONS))


def _resolve(
    case_id: str, kind: _Kind, base: dict[str, Any], top: ExperimentFile, reporter: Reporter
) -> Case | None:
    """The case with its parameters: the file's shared sections, then its own, then its
    override. None, with the problems reported where the offending key stands, if they
    do not validate."""
    override = top.overrides.get(case_id, {})
    merged = merge(base, merge(kind.own, override))
    try:
        parameters = Parameters.model_validate(merged)
    except ValidationError as error:
        for item in error.errors():
            path = clean_loc(Parameters, merged, item["loc"])
            # A list too short is reported at an index it does not have: at the list.
            key = path[:-1] if path and isinstance(path[-1], int) else path
            if case_id in top.overrides and has_at(override, key):
                prefix: Path_ = ("overrides", case_id)
            elif kind.own_path and get_at(kind.own, path[:1]) is not None:
                prefix = kind.own_path
            else:
                prefix = ()
            reporter.pydantic([item], Parameters, merged, prefix)
        return None
    neural = kind.knc == "neural"
    label = f"{LAW[kind.torque].label}, KNC {'with' if neural else 'without'} neural term"
    return Case(
        case_id=case_id,
        scenario=kind.scenario,
        knc_neural=neural,
        torque=kind.torque,
        label=kind.label or f"{label}, {kind.scenario}",
        parameters=parameters,
    )


def changes_from_defaults(case: Case) -> dict[str, tuple[Any, Any]]:
    """Every parameter of `case` that differs from the paper's value (docs/model.md), by
    key path: (the paper's value, or None where the paper has no such key; the case's)."""
    return parameter_changes(case.parameters.model_dump(mode="json"))


@functools.cache
def _paper_parameters() -> dict[str, Any]:
    """Every parameter's paper value by key path, as JSON (None where it is null)."""
    return flat(Parameters().model_dump(mode="json"))


def parameter_changes(parameters: Mapping[str, Any]) -> dict[str, tuple[Any, Any]]:
    """`changes_from_defaults` of a case's resolved parameters as JSON (a results file's
    `config_json` keeps them under `parameters`), read as they are, not validated."""
    paper = _paper_parameters()
    own = flat(dict(parameters))
    return {
        path: (paper.get(path), value) for path, value in own.items() if paper.get(path) != value
    }


def change_text(path: str, paper: Any, value: Any) -> str:
    """One change as `panc validate --changes` prints it: `robot.mass: 29.85 (paper:
    22.9644)`."""
    # None is also the value of a key the paper has as null (robot.torque_limit: no limit)
    was = json.dumps(paper) if path in _paper_parameters() else "no such key"
    return f"{path}: {json.dumps(value)} (paper: {was})"
