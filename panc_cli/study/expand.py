"""A study's worlds: every case of the experiment file run at every sweep point x sample.

Each world's case is the file's case with the point's swept values and the world's draws
written in at their key paths, validated as the file is; a refused value is reported at
the `study` key that gave it (docs/studies.md).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

from pydantic import ValidationError

from panc_cli.config.positions import (
    Reporter,
    clean_loc,
    describe,
    in_panc_words,
    unknown_key,
)
from panc_cli.config.schema import (
    MAX_CASES,
    PARAMETER_SECTIONS,
    Case,
    ExperimentFile,
    Parameters,
    merge,
)
from panc_cli.strict import Strict_
from panc_cli.study.draws import SEED_PATH, point_indices, world_draws, world_seed
from panc_cli.study.spec import STUDY_STORE, Study
from panc_cli.study.world import world_case_id, world_id
from panc_cli.vocabulary import plural


class World(Strict_):
    """Where a case of a study runs: its sweep point and sample, and their values."""

    case: str  # the id of the file's case that this one runs in the world
    point: int  # the sweep point, 0 ... points - 1 (first swept path slowest)
    sample: int  # 0 ... samples - 1
    index: int  # the world, point * samples + sample
    values: dict[str, Any]  # key path -> its swept or drawn value, sweep first
    store: tuple[str, ...]  # the signals the results keep


class WorldCase(Case):
    """A case of a study: the file's case `world.case` with the world's values."""

    world: World


def check_size(study: Study, cases: int, reporter: Reporter) -> None:
    """Refuse a study of more than MAX_CASES runs, counted before any is made."""
    runs = study.points * study.samples * cases
    if runs > MAX_CASES:
        reporter.add(
            ("study",),
            f"{plural(study.points, 'sweep point')} x {plural(study.samples, 'sample')} x "
            f"{plural(cases, 'case')} is {runs:,} runs, more than panc's limit of "
            f"{MAX_CASES:,}; take fewer samples, sweep values or cases",
        )
        reporter.raise_if_any()


SEED_REFUSED = (
    "a study draws each world's noise seed from study.seed; set study.seed instead of this"
)


def check_seeds(top: ExperimentFile, reporter: Reporter) -> None:
    """Refuse a noise seed given to a study's cases: written in a shared section, an
    override or an extra case, or swept or drawn. Each world's is drawn (`world_seed`)."""
    if top.study is None:
        return
    seed = SEED_PATH.split(".")
    places = [((), top.sensors)]
    places += [(("overrides", name), own.get("sensors")) for name, own in top.overrides.items()]
    places += [(("cases", name), extra.sensors) for name, extra in top.cases.items()]
    for where, sensors in places:
        if isinstance(sensors, dict) and seed[1] in sensors:
            reporter.add((*where, *seed), SEED_REFUSED)
    given = [("sweep", key, values) for key, values in top.study.sweep.items()]
    given += [("vary", key, draw.choice or []) for key, draw in top.study.vary.items()]
    for section, key, values in given:
        whole = key == seed[0] and any(isinstance(v, dict) and seed[1] in v for v in values)
        if key == SEED_PATH or whole:
            reporter.add(("study", section, key), SEED_REFUSED)


def sweep_points(study: Study) -> list[dict[str, Any]]:
    """The full factorial of the sweep, first path slowest: key path -> value per point."""
    paths = list(study.sweep)
    return [dict(zip(paths, values)) for values in itertools.product(*study.sweep.values())]


def _at(dump: dict[str, Any], parts: Sequence[str]) -> Any:
    """The value at a key path of a case's parameters (KeyError if there is none)."""
    value: Any = dump
    for part in parts:
        if not isinstance(value, dict):
            raise KeyError(part)
        value = value[part]
    return value


def _with(dump: dict[str, Any], parts: Sequence[str], value: Any) -> dict[str, Any]:
    """A copy of `dump` with `value` at the key path (only the mappings on the path are
    copied; the rest is shared, and never changed). A mapping is merged over the mapping
    there, as the file's sections are (`merge`)."""
    out = dict(dump)
    if len(parts) > 1:
        out[parts[0]] = _with(dump[parts[0]], parts[1:], value)
    elif isinstance(value, dict) and isinstance(dump[parts[0]], dict):
        out[parts[0]] = merge(dump[parts[0]], value)
    else:
        out[parts[0]] = value
    return out


def _study_paths(study: Study, cases: Sequence[Case], reporter: Reporter) -> dict[str, Any]:
    """Check every swept and drawn key path against every case; the size each draw
    takes (None: a scalar; n: a list of n). Problems are reported, not raised."""
    given = [("sweep", path) for path in study.sweep] + [("vary", path) for path in study.vary]
    dumps = [(case.case_id, case.parameters.model_dump(mode="json")) for case in cases]
    sizes: dict[str, Any] = {}
    for section, path in given:
        where = ("study", section, path)
        parts = path.split(".")
        problem = _missing_path(parts, dumps)
        if problem:
            reporter.add(where, problem)
            continue
        clash = next(
            (
                (other_section, other)
                for other_section, other in given
                if (other_section, other) != (section, path)
                and (f"{other}.".startswith(f"{path}.") or f"{path}.".startswith(f"{other}."))
            ),
            None,
        )
        if clash:
            reporter.add(
                where,
                f"overlaps study.{clash[0]} {clash[1]}: sweep or draw each parameter once",
            )
        if section == "vary":
            draw = study.vary[path]
            shapes = {_shape(_at(dump, parts)) for _, dump in dumps}
            if draw.numeric and shapes & {"other"}:
                reporter.add(
                    where,
                    "is not a number or a list of numbers; draw its values with `choice: [...]`",
                )
            elif draw.numeric and len(shapes) > 1:
                reporter.add(where, "has other shapes in other cases; draw it with `choice`")
            elif draw.numeric:
                (shape,) = shapes
                size = draw.size()
                if size is not None and size != shape:
                    want = "one number" if shape is None else f"one or {shape} numbers"
                    reporter.add(
                        where, f"the distribution gives {size} values; the parameter takes {want}"
                    )
                sizes[path] = shape
    return sizes


def _shape(value: Any) -> Any:
    """None for a number, n for a list of n numbers, "other" for anything else."""
    number = (int, float)
    if isinstance(value, number) and not isinstance(value, bool):
        return None
    if isinstance(value, list) and all(
        isinstance(v, number) and not isinstance(v, bool) for v in value
    ):
        return len(value)
    return "other"


def _missing_path(parts: Sequence[str], dumps: Sequence[tuple[str, dict[str, Any]]]) -> str:
    """Why a key path names no parameter of some case, or "" when it names one in each."""
    if parts[0] not in PARAMETER_SECTIONS:
        return f"not a parameter: {unknown_key(parts[0], PARAMETER_SECTIONS)}"
    for case_id, dump in dumps:
        here: Any = dump
        for depth, part in enumerate(parts):
            above = ".".join(parts[:depth]) or "(top level)"
            if not isinstance(here, dict):
                return f"{above} is a value in case {case_id}, with no key {part}"
            if part not in here:
                return f"no parameter {part} under {above} in case {case_id}: " + unknown_key(
                    part, list(here)
                )
            here = here[part]
    return ""


# At most this many refused worlds are named for one drawn parameter.
MAX_REFUSED_WORLDS = 3


def study_cases(
    study: Study, points: list[dict[str, Any]], cases: Sequence[Case], reporter: Reporter
) -> list[Case]:
    """Every case in every world: for each point and sample, each case with the point's
    swept values and the world's draws, validated like the file. Refused values are
    reported at the study key that gave them."""
    sizes = _study_paths(study, cases, reporter)
    reporter.raise_if_any()
    split = {path: path.split(".") for path in [*study.sweep, *study.vary]}
    store = tuple(study.store if study.store is not None else STUDY_STORE)
    refused: dict[str, list[str]] = {}
    out: list[Case] = []
    for point, swept in enumerate(points):
        indices = point_indices(study, point)
        # Cases whose parameters are equal (the paper's twelve are) are validated once.
        distinct: list[tuple[dict[str, Any], list[Case]]] = []
        for case in cases:
            dump = case.parameters.model_dump(mode="json")
            for path, value in swept.items():
                dump = _with(dump, split[path], value)
            same = next((group for known, group in distinct if known == dump), None)
            if same is not None:
                same.append(case)
            elif _refused(dump, swept, {}, split, refused, f"point {point}") is not None:
                distinct.append((dump, [case]))
        for sample in range(study.samples):
            drawn = world_draws(study, indices, sample, sizes)
            seed = world_seed(study.seed, indices, sample)
            world = world_id(point, sample, study.points, study.samples)
            for dump, group in distinct:
                for path, value in drawn.items():
                    dump = _with(dump, split[path], value)
                parameters = _refused(dump, {}, drawn, split, refused, f"world {world}")
                if parameters is None:
                    continue
                if parameters.sensors.noisy:  # one seed for the world's cases: their noise
                    sensors = parameters.sensors.model_copy(update={"seed": seed})
                    parameters = parameters.model_copy(update={"sensors": sensors})
                for case in group:  # every part was validated: constructed as they are
                    here = World.model_construct(
                        case=case.case_id,
                        point=point,
                        sample=sample,
                        index=point * study.samples + sample,
                        values={**swept, **drawn},
                        store=store,
                    )
                    out.append(
                        WorldCase.model_construct(
                            case_id=world_case_id(case.case_id, world),
                            scenario=case.scenario,
                            knc_neural=case.knc_neural,
                            torque=case.torque,
                            label=case.label,
                            parameters=parameters,
                            world=here,
                        )
                    )
    for key, problems in refused.items():
        section = "sweep" if key in study.sweep else "vary"
        more = len(problems) - MAX_REFUSED_WORLDS
        tail = [f"and in {plural(more, 'more world')}"] if more > 0 else []
        fix = (
            "give values the parameter takes"
            if section == "sweep"
            else "bound the draw (uniform, or normal with truncated: [low, high])"
        )
        head = "; ".join(problems[:MAX_REFUSED_WORLDS] + tail)
        reporter.add(("study", section, key) if key else ("study",), f"{head}; {fix}")
    reporter.raise_if_any()
    return out


def _refused(
    dump: dict[str, Any],
    swept: dict[str, Any],
    drawn: dict[str, Any],
    split: dict[str, list[str]],
    refused: dict[str, list[str]],
    where: str,
) -> Parameters | None:
    """`dump` validated, or None with each problem noted in `refused` under the study key
    path that gave the value (the first one, for a problem of a whole section)."""
    try:
        return Parameters.model_validate(dump)
    except ValidationError as error:
        given = {**swept, **drawn}
        for item in error.errors():
            loc = [str(part) for part in clean_loc(Parameters, dump, item["loc"])]
            key = next(
                (path for path in given if loc[: len(split[path])] == split[path][: len(loc)]),
                "",
            )
            value = describe(given[key]) if key else ""
            message = in_panc_words(item["msg"])
            problem = f"{where} gives {key} = {value}: {message}" if key else f"{where}: {message}"
            if problem not in refused.setdefault(key, []):
                refused[key].append(problem)
        return None
