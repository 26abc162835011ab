"""The paper's claims made measurable (docs/claims.md), evaluated on recorded cases.

Each claim is a list of checks; a check compares one measured number with a threshold.
A claim is reproduced when every check holds, not applicable when a case it needs is
missing or did not end `ok`.

`outcome` holds a check and a claim's outcome, `quantities` what the claims read of a
case, `paper` the claims themselves, `reading` the context an outcome is read with,
`evaluation` the claims on one set of cases and `worlds` over a study's worlds
(`evaluate_worlds`, `summarize`); what other modules use is imported from here.
"""

from panc_cli.claims.evaluation import evaluate, evaluate_claims
from panc_cli.claims.outcome import (
    NOT_APPLICABLE,
    NOT_REPRODUCED,
    REPRODUCED,
    Check,
    ClaimResult,
)
from panc_cli.claims.paper import CLAIMS, NOMINAL
from panc_cli.claims.quantities import (
    FROM_METRICS,
    OPTION_PATHS,
    OPTIONS_ATTRIBUTE,
    QUANTITIES,
    QUANTITIES_ATTRIBUTE,
    ClaimCase,
    claim_case,
    claim_options,
    claim_quantities,
    option_defaults,
)
from panc_cli.claims.reading import PAPER_T, SHORT_BY, context
from panc_cli.claims.worlds import (
    Z95,
    ClaimSummary,
    World,
    WorldClaim,
    evaluate_worlds,
    summarize,
    wilson_interval,
)

__all__ = [
    "CLAIMS",
    "FROM_METRICS",
    "NOMINAL",
    "NOT_APPLICABLE",
    "NOT_REPRODUCED",
    "OPTIONS_ATTRIBUTE",
    "OPTION_PATHS",
    "PAPER_T",
    "QUANTITIES",
    "QUANTITIES_ATTRIBUTE",
    "REPRODUCED",
    "SHORT_BY",
    "Z95",
    "Check",
    "ClaimCase",
    "ClaimResult",
    "ClaimSummary",
    "World",
    "WorldClaim",
    "claim_case",
    "claim_options",
    "claim_quantities",
    "context",
    "evaluate",
    "evaluate_claims",
    "evaluate_worlds",
    "option_defaults",
    "summarize",
    "wilson_interval",
]
