"""Where a problem stands and how it is worded: YAML with positions, key paths, the reporter.

Every refusal of an experiment file is a `ConfigError` whose lines name the file, line and
column (or the `--set`) and the key path of the problem, in panc's words, with a fix.
"""

from __future__ import annotations

import json
import re
import types
from collections.abc import Sequence
from typing import Annotated, Any, Union, get_args, get_origin

import yaml
from pydantic import BaseModel, Tag

from panc_cli.errors import ConfigError
from panc_cli.vocabulary import did_you_mean

Path_ = tuple[str | int, ...]
# `Union[A, B]` and `A | B` have different origins.
UNIONS = (Union, types.UnionType)


# Values a document may expand to: YAML aliases nest, and nine of nine of ... would
# otherwise take hours to validate (a paper file has a few hundred values).
MAX_VALUES = 200_000


class _TooLarge(Exception):
    """The document expands past MAX_VALUES; `args` is the line and column reached."""


class Positions:
    """Where each key path of a YAML document stands (1-based line and column)."""

    def __init__(self) -> None:
        self.at: dict[Path_, tuple[int, int]] = {}
        self.given: dict[Path_, str] = {}  # key paths set on the command line: `--set ...`
        self.duplicates: list[tuple[Path_, tuple[int, int]]] = []
        self.count = 0

    def walk(self, node: yaml.Node, path: Path_) -> None:
        self.count += 1
        if self.count > MAX_VALUES:
            raise _TooLarge(node.start_mark.line + 1, node.start_mark.column + 1)
        self.at.setdefault(path, (node.start_mark.line + 1, node.start_mark.column + 1))
        if isinstance(node, yaml.MappingNode):
            seen: set[Any] = set()
            for key, value in node.value:
                name = key.value
                place = (key.start_mark.line + 1, key.start_mark.column + 1)
                if name in seen:
                    self.duplicates.append(((*path, name), place))
                seen.add(name)
                self.at[(*path, name)] = place
                self.walk(value, (*path, name))
        elif isinstance(node, yaml.SequenceNode):
            for index, item in enumerate(node.value):
                self.walk(item, (*path, index))

    def where(self, source: str, path: Path_) -> str:
        """The `--set` that gave `path` (at it, above it, or, for a problem of a whole
        mapping, the last one inside it), else `file:line:column` of `path` in the
        document: a `--set` replaces what the file has there."""
        for end in range(len(path), -1, -1):
            if path[:end] in self.given:
                return self.given[path[:end]]
        inside = [given for at, given in self.given.items() if at[: len(path)] == path]
        if inside:
            return inside[-1]
        for end in range(len(path), -1, -1):
            if path[:end] in self.at:
                line, column = self.at[path[:end]]
                return f"{source}:{line}:{column}"
        return source


def _dotted(path: Path_) -> str:
    """`controllers.tnc.Ks`; a key that is not a plain word is quoted (`cases."a b"`)."""
    parts = [p if re.fullmatch(r"[A-Za-z0-9_-]+", str(p)) else json.dumps(str(p)) for p in path]
    return ".".join(map(str, parts)) or "(top level)"


def _model_at(model: Any, path: Path_) -> Any:
    """The pydantic model class that validates the mapping at `path` under `model`."""
    for part in path:
        model = _unwrap(model)
        if isinstance(model, type) and issubclass(model, BaseModel):
            field = model.model_fields.get(str(part))
            if field is None:
                return None
            model = field.annotation
        elif get_origin(model) is dict:
            model = get_args(model)[1]
        elif get_origin(model) in (list, tuple):
            model = get_args(model)[0]
        else:
            return None
    return _unwrap(model)


def _unwrap(annotation: Any) -> Any:
    """Strip Optional and Annotated; a discriminated union stays a union."""
    while True:
        origin = get_origin(annotation)
        if origin is Annotated:
            annotation = get_args(annotation)[0]
        elif origin in UNIONS and type(None) in get_args(annotation):
            rest = [a for a in get_args(annotation) if a is not type(None)]
            annotation = rest[0] if len(rest) == 1 else Union[tuple(rest)]  # noqa: UP007
        else:
            return annotation


def _keys_of(model: Any, data: Any) -> list[str]:
    """The keys a mapping validated by `model` may have (a union: the chosen member)."""
    if get_origin(model) in UNIONS:
        kind = data.get("kind") if isinstance(data, dict) else None
        for member in map(_unwrap, get_args(model)):
            if not (isinstance(member, type) and issubclass(member, BaseModel)):
                continue  # a form that is not a mapping (robot.q0's [x, y, theta])
            tag = member.model_fields.get("kind")
            if tag is None or kind is None or tag.default == kind:
                return list(member.model_fields)
        return []
    if isinstance(model, type) and issubclass(model, BaseModel):
        return list(model.model_fields)
    return []


def get_at(data: Any, path: Path_) -> Any:
    for part in path:
        if isinstance(data, dict) and part in data:
            data = data[part]
        elif isinstance(data, list) and isinstance(part, int) and part < len(data):
            data = data[part]
        else:
            return None
    return data


def has_at(data: Any, path: Path_) -> bool:
    """Whether `data` has a value, null included, at `path`."""
    parent = get_at(data, path[:-1])
    return bool(path) and isinstance(parent, dict) and path[-1] in parent


def _tags(model: Any) -> set[str]:
    """The tags of a union told apart by a callable discriminator (`Start`), else none."""
    if get_origin(model) not in UNIONS:
        return set()
    return {
        meta.tag
        for member in get_args(model)
        if get_origin(member) is Annotated
        for meta in get_args(member)[1:]
        if isinstance(meta, Tag)
    }


def clean_loc(model: Any, data: Any, loc: tuple[Any, ...]) -> Path_:
    """Drop what pydantic adds to a location that is not a key of the document."""
    path: list[Any] = []
    tagged: Path_ | None = None  # where a union's tag was dropped: only one per place
    for part in loc:
        here = get_at(data, tuple(path))
        if tagged != tuple(path) and part in _tags(_model_at(model, tuple(path))):
            tagged = tuple(path)
            continue  # the tag of robot.q0's form, which may also be a key ("relative")
        if isinstance(here, dict) and part in here:
            path.append(part)
        elif isinstance(here, list) and isinstance(part, int):
            path.append(part)
        elif isinstance(here, dict) and here.get("kind") == part:
            continue  # the tag of a discriminated union
        elif isinstance(part, str) and part.startswith(("function-", "union", "tagged")):
            continue
        else:
            path.append(part)
    return tuple(path)


def unknown_key(key: str, allowed: Sequence[str]) -> str:
    """The problem of a key that is not one of `allowed`, with the closest spelling."""
    hint = did_you_mean(key, allowed, cutoff=0.5)  # 0.5: `Kz` is one letter from `Ks`
    return f"unknown key; {hint + ' ' if hint else ''}allowed here: {', '.join(allowed) or 'none'}"


# pydantic's wording of a problem, and panc's.
WORDING = (
    (re.compile(r"^Value error, "), ""),
    (re.compile(r"^Input should be a valid dictionary or instance of \w+"), "must be a mapping"),
    (re.compile(r"^Input should be "), "must be "),
    (
        re.compile(r"^String should match pattern '\^(.*)\$'"),
        r"use only letters, digits, _, . and - (the pattern \1)",
    ),
)


def in_panc_words(message: str) -> str:
    for pattern, words in WORDING:
        message = pattern.sub(words, message)
    return message


def describe(value: Any) -> str:
    text = json.dumps(value) if isinstance(value, (dict, list, str, bool)) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# Keys whose value takes one of several forms: the forms, told with any problem of the
# value (but an unknown key, which comes with its own spelling).
FORMS: dict[Path_, str] = {
    ("robot", "q0"): "write [x, y, theta] (absolute) or {relative: [dx, dy, dtheta]}",
    ("robot", "v0"): "write [v_l, omega_a] or reference",
    ("robot", "torque_limit"): "write [tau_1max, tau_2max] (N, N m), each above 0, or null "
    "for no limit",
    ("sensors", "noise", "velocity"): "write [sigma_v, sigma_omega] (m/s, rad/s), each 0 or above",
    ("sensors", "noise", "posture"): "write [sigma_x, sigma_y, sigma_theta] (m, m, rad), "
    "each 0 or above",
    ("sensors", "seed"): "write a whole number from 0 to 2^64 - 1",
}


def _form_of(path: Path_) -> str | None:
    """The forms of the value at `path` or at a key above it, if it has several."""
    return next(
        (FORMS[path[:end]] for end in range(len(path), 0, -1) if path[:end] in FORMS), None
    )


class Reporter:
    """Turns validation errors into lines naming file, line, column, key path and fix."""

    def __init__(self, source: str, positions: Positions) -> None:
        self.source = source
        self.positions = positions
        self.problems: list[str] = []

    def add(self, path: Path_, message: str) -> None:
        where = self.positions.where(self.source, path)
        self.problems.append(f"{where}: {_dotted(path)}: {message}")

    def pydantic(self, errors: list[Any], model: Any, data: Any, prefix: Path_ = ()) -> None:
        for item in errors:
            path = clean_loc(model, data, item["loc"])
            full = (*prefix, *path)
            kind = item["type"]
            kept = len(self.problems)
            if kind == "extra_forbidden":
                parent = path[:-1]
                allowed = _keys_of(_model_at(model, parent), get_at(data, parent))
                self.add(full, unknown_key(str(path[-1]), allowed))
            elif kind == "missing" and isinstance(path[-1], int):
                got = get_at(data, path[:-1])
                self.add(
                    full[:-1],
                    f"too few values: got {len(got)} ({describe(got)}), "
                    f"value {path[-1] + 1} is missing",
                )
            elif kind == "missing":
                self.add(full, "required key is missing; add it")
            elif kind == "literal_error":
                choices = re.findall(r"'([^']*)'", item["ctx"]["expected"])
                hint = did_you_mean(str(item["input"]), choices, cutoff=0.5)
                got = f"{in_panc_words(item['msg'])} (got {describe(item['input'])})"
                self.add(full, f"{got}; {hint}" if hint else got)
            elif kind == "union_tag_invalid":
                self.add(
                    (*full, "kind"),
                    f"unknown kind {describe(item['input'].get('kind'))}; "
                    "expected one of figure_eight, circle, line",
                )
            elif kind == "union_tag_not_found":
                self.add(full, "needs a `kind` (figure_eight, circle or line)")
            else:
                message = in_panc_words(item["msg"])
                got = item.get("input")
                got_text = "" if isinstance(got, dict) else f" (got {describe(got)})"
                self.add(full, f"{message}{got_text}")
            form = _form_of(path)
            if form and kind != "extra_forbidden":  # an unknown key has its fix already
                self.problems[kept:] = [f"{p}; {form}" for p in self.problems[kept:]]

    def raise_if_any(self) -> None:
        if self.problems:
            raise ConfigError(self.source, self.problems)


class Loader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml's parser when built
    """PyYAML's safe loader, reading `1e-3` as a number (YAML 1.2) rather than a string."""


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def parse_yaml(text: str, source: str) -> tuple[Any, Positions]:
    """Parse one YAML document, keeping where every key stands; refuse duplicate keys."""
    loader = Loader(text)
    try:
        node = loader.get_single_node()
        data = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"{source}:{mark.line + 1}:{mark.column + 1}" if mark else source
        problem = getattr(error, "problem", None) or str(error)
        raise ConfigError(
            source, [f"{where}: YAML syntax error: {problem}; check the indentation and quotes"]
        ) from None
    finally:
        loader.dispose()
    positions = Positions()
    try:
        if node is not None:
            positions.walk(node, ())
    except (_TooLarge, RecursionError) as error:
        where = (
            f"{source}:{error.args[0]}:{error.args[1]}" if isinstance(error, _TooLarge) else source
        )
        raise ConfigError(
            source,
            [
                f"{where}: the document expands to more than {MAX_VALUES:,} values or nests "
                "too deeply (through YAML aliases?); write the experiment out plainly"
            ],
        ) from None
    if positions.duplicates:
        reporter = Reporter(source, positions)
        for path, _ in positions.duplicates:
            reporter.add(path, "duplicate key; give each key once")
        reporter.raise_if_any()
    return data, positions
