"""The claims over a study's worlds: each claim in each world, and k / N per sweep point."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from panc_cli.claims.evaluation import evaluate
from panc_cli.claims.outcome import NOT_APPLICABLE, REPRODUCED, Check, ClaimResult
from panc_cli.claims.quantities import ClaimCase

# z of a two-sided 95 % interval: the 0.975 quantile of the standard normal.
Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a proportion: k successes of n trials, at
    the level that `z` gives (95 % by default); (NaN, NaN) for n = 0.

    (k + z²/2) / (n + z²) ± z / (n + z²) · √(k (n − k) / n + z²/4)
    """
    if n == 0:
        return math.nan, math.nan
    centre = (k + z * z / 2) / (n + z * z)
    half = z / (n + z * z) * math.sqrt(k * (n - k) / n + z * z / 4)
    # The bounds are exactly 0 for k = 0 and 1 for k = n, where rounding would miss them.
    low = 0.0 if k == 0 else centre - half
    high = 1.0 if k == n else centre + half
    return low, high


@dataclass(frozen=True)
class World:
    """One world of a study (docs/studies.md) and its cases as the claims read them, by
    the experiment's case ids (`disturbed-neural-tnc`)."""

    id: str  # p0.s017
    point: int
    sample: int
    cases: dict[str, ClaimCase]


@dataclass(frozen=True)
class WorldClaim:
    """One claim in one world: a row of the long table world × claim."""

    world: str
    point: int
    sample: int
    result: ClaimResult


def evaluate_worlds(worlds: Sequence[World]) -> list[WorldClaim]:
    """Every claim in every world, world by world in the order given."""
    return [
        WorldClaim(world.id, world.point, world.sample, result)
        for world in worlds
        for result in evaluate(world.cases)
    ]


@dataclass(frozen=True)
class ClaimSummary:
    """One claim over the worlds of one sweep point.

    reproduced of worlds: k / N over the worlds where the claim could be evaluated;
    not_applicable: the worlds where it could not (a case missing or not `ok`), not in N;
    low, high: the 95 % Wilson score interval of k / N (NaN when N = 0); worst_world and
    worst_check: the evaluated world whose claim has the least margin (the least
    `Check.margin` of its checks: closest to failing, or failing by most), the first such
    world on a tie, and that check; note: why it was not applicable (the first such
    world's reason) and the worst world's note, if any.
    """

    point: int
    id: str
    kind: str
    reproduced: int
    worlds: int
    not_applicable: int
    low: float
    high: float
    worst_world: str | None
    worst_check: Check | None
    note: str
    context: str = ""  # in how many evaluated worlds the claim has a context, the first's

    @property
    def share(self) -> float:
        """k / N; NaN when no world could be evaluated."""
        return self.reproduced / self.worlds if self.worlds else math.nan


def summarize(claims: Sequence[WorldClaim]) -> list[ClaimSummary]:
    """Per sweep point (in order of first appearance) and claim (in the order of
    docs/claims.md): how many worlds reproduce it, with its Wilson interval and its
    worst world (`ClaimSummary`)."""
    groups: dict[tuple[int, str], list[WorldClaim]] = {}
    for item in claims:
        groups.setdefault((item.point, item.result.id), []).append(item)
    out = []
    for (point, claim_id), items in groups.items():
        evaluated = [item for item in items if item.result.outcome != NOT_APPLICABLE]
        skipped = [item for item in items if item.result.outcome == NOT_APPLICABLE]
        k = sum(item.result.outcome == REPRODUCED for item in evaluated)
        worst = min(evaluated, key=_claim_margin, default=None)
        notes = []
        if skipped:
            first = skipped[0]
            notes.append(
                f"not applicable in {len(skipped)} of {len(items)} worlds, first "
                f"{first.world}: {first.result.note}"
            )
        if worst is not None and worst.result.note:
            notes.append(f"{worst.world}: {worst.result.note}")
        read_with = [item for item in evaluated if item.result.context]
        said = (
            f"in {len(read_with)} of {len(evaluated)} worlds, first {read_with[0].world}: "
            f"{read_with[0].result.context}"
            if read_with
            else ""
        )
        out.append(
            ClaimSummary(
                point,
                claim_id,
                items[0].result.kind,
                k,
                len(evaluated),
                len(skipped),
                *wilson_interval(k, len(evaluated)),
                worst.world if worst else None,
                worst.result.worst_check() if worst else None,
                "; ".join(notes),
                said,
            )
        )
    return out


def _claim_margin(item: WorldClaim) -> float:
    check = item.result.worst_check()
    return check.margin if check is not None else math.inf
