"""The claims evaluated on one set of cases: each claim's outcome, note and context."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from panc_cli.claims.outcome import NOT_APPLICABLE, NOT_REPRODUCED, REPRODUCED, ClaimResult
from panc_cli.claims.paper import CLAIMS
from panc_cli.claims.quantities import OPTION_PATHS, QUANTITIES, ClaimCase, claim_case
from panc_cli.claims.reading import context
from panc_cli.record import CaseData
from panc_cli.status import Status
from panc_cli.vocabulary import is_paper_case


def _unfit(case_id: str, case: ClaimCase | None) -> str | None:
    """Why C(case_id) cannot serve a claim, or None: missing, not ok, or another kind of
    case under a paper id (a custom case may take any free id)."""
    if case is None:
        return "missing"
    if case.status != Status.OK:
        return case.status
    if not is_paper_case(case_id, case.scenario, case.knc_neural, case.torque):
        return "not the paper's case of that name"
    return None


def _absent_note(quantity: str, cases: Sequence[ClaimCase]) -> str:
    """Why a claim quantity that a claim needs is absent from one of its `cases`: the
    results file has no place for it (written before it was added), or a study did not
    keep its signal (a study keeps the signals of its `store` only)."""
    if any(quantity in case.unrecorded for case in cases):
        return (
            f"needs the claim quantity {quantity}, which the results file does not have "
            "(an older panc wrote it)"
        )
    signal = QUANTITIES.get(quantity, ("", None))[1]
    if signal is None:  # a parameter is always there: a missing one is panc's fault
        raise KeyError(quantity)
    return f"needs the signal {signal}, which the run did not keep"


def evaluate(cases: Mapping[str, ClaimCase]) -> list[ClaimResult]:
    """Every claim of docs/claims.md on these cases (keyed by the experiment's case id)."""
    results = []
    for claim in CLAIMS:
        unfit = {i: _unfit(i, cases.get(i)) for i in claim.needs}
        missing = {i: why for i, why in unfit.items() if why is not None}
        result = ClaimResult(claim.id, claim.paper, claim.test, claim.kind, NOT_APPLICABLE)
        if missing:
            result.note = "needs " + ", ".join(f"C({i}) ({why})" for i, why in missing.items())
        else:
            try:
                result.checks = claim.evaluate(cases)
            except KeyError as absent:
                result.note = _absent_note(absent.args[0], [cases[i] for i in claim.needs])
                results.append(result)
                continue
            ok = all(check.holds for check in result.checks)
            result.outcome = REPRODUCED if ok else NOT_REPRODUCED
            result.context = context(claim.needs, cases, claim.tail)
            options = [
                f"{option} in C({i})"
                for path in OPTION_PATHS
                for i in claim.needs
                for option in cases[i].options
                if option.startswith(f"{path} = ")
            ]
            if options:
                result.note = "run with non-default options: " + "; ".join(options)
        results.append(result)
    return results


def evaluate_claims(cases: Mapping[str, CaseData]) -> list[ClaimResult]:
    """Every claim of docs/claims.md on these recorded cases (keyed by case id)."""
    return evaluate({case_id: claim_case(case) for case_id, case in cases.items()})
