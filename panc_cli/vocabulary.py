"""The words every layer shares: the paper's case kinds, their ids and labels.

A case is a scenario x a KNC variant x a torque law (docs/results.md; the laws are
declared in panc_cli.laws). The experiment file and case ids say `plain` or `neural`;
the results file stores the bool `knc_neural`.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Sequence
from typing import Literal, get_args

from panc_cli.laws import LAWS, PAPER_LAWS

Scenario = Literal["nominal", "disturbed"]
KncVariant = Literal["plain", "neural"]
SCENARIOS: tuple[str, ...] = get_args(Scenario)
KNC_VARIANTS: tuple[str, ...] = get_args(KncVariant)
TORQUES: tuple[str, ...] = tuple(law.name for law in LAWS)
PAPER_TORQUES: tuple[str, ...] = tuple(law.name for law in PAPER_LAWS)
Torque = Literal[TORQUES]  # type: ignore[valid-type]  # the declared laws' names
PAPER_ID = re.compile(
    rf"^({'|'.join(SCENARIOS)})-({'|'.join(KNC_VARIANTS)})-({'|'.join(TORQUES)})$"
)


def knc_variant(knc_neural: bool) -> str:
    """`neural` or `plain`: the experiment file's word for a KNC with or without its term."""
    return "neural" if knc_neural else "plain"


def paper_id(scenario: str, knc_neural: bool, torque: str) -> str:
    """The id the paper's grid gives a case of this kind, e.g. `disturbed-neural-tnc`."""
    return f"{scenario}-{knc_variant(knc_neural)}-{torque}"


def is_paper_case(case_id: str, scenario: str, knc_neural: bool, torque: str) -> bool:
    """Whether `case_id` is the paper's id of a case of this kind (a custom case may take
    any other id)."""
    return case_id == paper_id(scenario, knc_neural, torque)


def closest_first(name: str, names: Iterable[str]) -> list[str]:
    """`names` ordered by similarity to `name` (difflib's ratio), the closest first."""
    return sorted(names, key=lambda n: -difflib.SequenceMatcher(None, name, n).ratio())


def closest(word: str, choices: Sequence[str], cutoff: float = 0.6) -> str | None:
    """The valid spelling nearest to `word`, ignoring case (`KP` -> `Kp`), or None."""
    lowered = [c.lower() for c in choices]
    found = difflib.get_close_matches(word.lower(), lowered, n=1, cutoff=cutoff)
    return choices[lowered.index(found[0])] if found else None


def did_you_mean(word: str, choices: Sequence[str], cutoff: float = 0.6) -> str:
    """`did you mean "x"?` for the closest valid spelling of `word`, or '' if none is close."""
    guess = closest(word, choices, cutoff)
    return f'did you mean "{guess}"?' if guess else ""


def plural(count: int, noun: str) -> str:
    """`1 case`, `12 cases`."""
    return f"{count:,} {noun}{'' if count == 1 else 's'}"
