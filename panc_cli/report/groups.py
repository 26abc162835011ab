"""The report's groups of cases: the paper's four (scenario x KNC), or a case of its own.

Cases are grouped as the paper groups them (nominal | disturbed x KNC plain | neural)
and Controls 1-3 are overlaid in each group's figures; a case outside the paper's grid
is a group of its own.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

from panc_cli.laws import LAW
from panc_cli.record import CaseData
from panc_cli.status import Status
from panc_cli.vocabulary import TORQUES, is_paper_case, knc_variant

SECTION = {"nominal": "4.1", "disturbed": "4.2"}
_NOT_IN_ID = re.compile(r"[^A-Za-z0-9_.-]")


class GroupKey(NamedTuple):
    """One of the paper's four groups of cases."""

    scenario: str  # 'nominal' or 'disturbed'
    neural: bool  # whether KNC has its neural term


GROUP_ORDER = (
    GroupKey("nominal", False),
    GroupKey("nominal", True),
    GroupKey("disturbed", False),
    GroupKey("disturbed", True),
)


@dataclass(frozen=True)
class Group:
    """Cases drawn together: one of the paper's four groups, or one case of its own.

    key: that of a paper group, None for a case outside the grid.
    cases: in the order CTC, NNC, TNC.
    """

    id: str
    title: str
    key: GroupKey | None
    cases: tuple[CaseData, ...]

    def section(self) -> str:
        """The paper's section of this group, '' outside the paper's grid."""
        if self.key is None:
            return ""
        if self.key.scenario == "disturbed" and self.key.neural:
            return "4.3"
        return SECTION[self.key.scenario]


def safe_id(text: str) -> str:
    """`text` with every character but letters, digits, `_`, `.` and `-` written `_`: a
    name from a results file made fit for an HTML id, a link, an SVG reference, a file."""
    return _NOT_IN_ID.sub("_", text)


def _by_torque(cases: Sequence[CaseData]) -> tuple[CaseData, ...]:
    """The cases in the order of TORQUES: CTC, NNC, TNC."""
    return tuple(sorted(cases, key=lambda c: TORQUES.index(c.attrs["torque"])))


def _paper_group(key: GroupKey, cases: Sequence[CaseData]) -> Group:
    """The group of the paper's cases of `key`, id `<scenario>-<plain|neural>`."""
    term = "with" if key.neural else "without"
    title = f"{key.scenario.capitalize()}, KNC {term} the neural term"
    return Group(f"{key.scenario}-{knc_variant(key.neural)}", title, key, _by_torque(cases))


def group_cases(cases: Sequence[CaseData]) -> list[Group]:
    """The paper's groups in the paper's order, then each other case on its own.

    A case with no recorded sample (failed before its first step) has nothing to draw:
    it is in no group, only in the list of cases that did not end ok.
    """
    grid: dict[GroupKey, list[CaseData]] = {}
    own = []
    for case in cases:
        if len(case.time) == 0:
            continue
        a = case.attrs
        key = GroupKey(a["scenario"], bool(a["knc_neural"]))
        if is_paper_case(case.case_id, key.scenario, key.neural, a["torque"]):
            grid.setdefault(key, []).append(case)
        else:
            own.append(case)
    groups = [_paper_group(key, grid[key]) for key in GROUP_ORDER if key in grid]
    taken = {g.id for g in groups}
    for case in own:
        group_id = safe_id(case.case_id)
        while group_id in taken:
            group_id += "-case"
        taken.add(group_id)
        groups.append(Group(group_id, f"{case.case_id}: {case.attrs['label']}", None, (case,)))
    return groups


def control_name(case: CaseData) -> str:
    """'Control 1 (CTC)', with the status when the case did not end ok."""
    name = LAW[case.attrs["torque"]].title
    return name if case.status == Status.OK else f"{name}, {case.status}"
