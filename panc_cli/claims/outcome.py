"""A claim's outcome: its checks (`measured op threshold`) and whether they hold."""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from dataclasses import dataclass, field

REPRODUCED = "reproduced"
NOT_REPRODUCED = "not reproduced"
NOT_APPLICABLE = "not applicable"

_OPS: dict[str, Callable[[float, float], bool]] = {
    "<=": operator.le,
    ">=": operator.ge,
    "<": operator.lt,
    ">": operator.gt,
}


@dataclass(frozen=True)
class Check:
    """`measured op threshold`, e.g. mean e_pos of C(x) <= 0.005."""

    what: str
    measured: float
    op: str
    threshold: float

    @property
    def holds(self) -> bool:
        return not math.isnan(self.measured) and _OPS[self.op](self.measured, self.threshold)

    @property
    def margin(self) -> float:
        """How far `measured` is on the holding side of the threshold, in units of the
        threshold (every threshold of docs/claims.md is positive): `(threshold −
        measured) / threshold` for `<=` and `<`, `(measured − threshold) / threshold` for
        `>=` and `>`; −inf when `measured` is NaN. A check that fails has a margin ≤ 0."""
        if math.isnan(self.measured):
            return -math.inf
        below = self.op in ("<=", "<")
        gap = self.threshold - self.measured if below else self.measured - self.threshold
        return gap / abs(self.threshold)


@dataclass
class ClaimResult:
    id: str
    paper: str
    test: str
    kind: str  # asserted | reported
    outcome: str
    checks: list[Check] = field(default_factory=list)
    note: str = ""
    context: str = ""  # why the outcome may not mean what the paper's run would (`context`)

    def worst_check(self) -> Check | None:
        """The check of least margin (`Check.margin`): the one closest to failing, or
        failing by most; the first of them on a tie; None without checks."""
        return min(self.checks, key=lambda check: check.margin, default=None)
