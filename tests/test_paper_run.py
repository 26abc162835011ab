"""The full-length paper suite (experiments.yaml, T = 40 pi s) against docs/claims.md."""

from __future__ import annotations

from pathlib import Path

import pytest

from panc_cli.claims import NOT_REPRODUCED, REPRODUCED, ClaimResult, evaluate_claims
from panc_cli.store import ResultsFile

ASSERTED = ("P1", "P2", "P3", "P4", "P5", "P6", "P7", "P8")
REPORTED = ("R1", "R2", "R3", "R4", "R5")
# What the full-length run gives R1-R5 (docs/claims.md: "On the paper's experiment R1-R4
# are not reproduced and R5 is"), and which of each claim's checks hold, in its order:
# a change of model or defaults that flips one must be seen, not pass unnoticed.
REPORTED_OUTCOMES = {
    "R1": (NOT_REPRODUCED, [False, False]),
    "R2": (NOT_REPRODUCED, [False, True, False, True]),
    "R3": (NOT_REPRODUCED, [True, False]),
    "R4": (NOT_REPRODUCED, [False, True]),
    "R5": (REPRODUCED, [True, True]),
}


def show(claim: ClaimResult) -> str:
    lines = [f"{claim.id} ({claim.kind}): {claim.outcome}"]
    lines += [
        f"    {check.what}: {check.measured:.4g} {check.op} {check.threshold:g}"
        f" {'holds' if check.holds else 'fails'}"
        for check in claim.checks
    ]
    return "\n".join(lines)


@pytest.mark.slow
def test_paper_claims(paper_run: Path) -> None:
    """P1-P8 hold on the full-length run; R1-R5 come out as pinned, and are printed with
    their numbers."""
    with ResultsFile(paper_run) as run:
        assert run.attrs["status"] == "complete"
        ids = run.case_ids()
        cases = {case_id: run.case_data(case_id) for case_id in ids}
        tails = {case_id: run.metrics(case_id)["rms_e_pos_tail"] for case_id in ids}
    assert len(cases) == 12
    assert {c.status for c in cases.values()} == {"ok"}
    for case in cases.values():
        # T = 40 pi s at dt = 1 ms: 125664 steps, every 10th recorded, and the last.
        assert case.attrs["steps_completed"] == 125664 and len(case.time) == 12568
    claims = {claim.id: claim for claim in evaluate_claims(cases)}
    assert set(claims) == set(ASSERTED) | set(REPORTED)
    # a run of the paper's length whose tails start after e_pos settled: no context
    assert {claim.context for claim in claims.values()} == {""}
    print()
    for case_id, value in tails.items():
        H_hat = cases[case_id].signals["H_hat"][-1]
        print(
            f"{case_id}: rms_e_pos_tail {value:.3e} m, final H_hat {H_hat[0]:.4g}, {H_hat[1]:.4g}"
        )
    for claim_id in (*ASSERTED, *REPORTED):
        print(show(claims[claim_id]))
    for claim_id in ASSERTED:
        assert claims[claim_id].kind == "asserted"
        assert claims[claim_id].outcome == REPRODUCED, show(claims[claim_id])
    for claim_id in REPORTED:
        assert claims[claim_id].kind == "reported"
        outcome, holds = REPORTED_OUTCOMES[claim_id]
        assert claims[claim_id].outcome == outcome, show(claims[claim_id])
        assert [check.holds for check in claims[claim_id].checks] == holds, show(claims[claim_id])
