"""The claims as panc_cli.claims tests them equal the table of docs/claims.md, parsed.

Every claim's checks, in order, against the table's clauses: the case each check is
about, its operator and its threshold. Changing a threshold (P3's 0.05 to 0.5, say) in
the code or in the docs alone fails here.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from test_claims import paper_cases

from panc_cli.claims import CLAIMS, evaluate_claims

DOCS = Path(__file__).resolve().parent.parent / "docs" / "claims.md"
OPERATORS = {"≤": "<=", "≥": ">=", "<": "<", ">": ">"}
CHECK = re.compile(r"(≤|≥|<|>)\s*(-?[0-9.]+(?:e-?[0-9]+)?)")


def table() -> dict[str, tuple[str, list[tuple[str, str, float]]]]:
    """id -> (kind, [(case id, operator, threshold), ...]) from docs/claims.md, each
    clause's checks expanded case by case in the order the table writes them."""
    rows = {}
    for line in DOCS.read_text().splitlines():
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if len(cells) != 4 or not re.fullmatch(r"[PR]\d", cells[0]):
            continue
        claim, _, test, kind = cells
        expanded = []
        for clause in test.split("; "):
            cases_text, checks_text = clause.split(": ", 1)
            cases = re.findall(r"C\(([a-z-]+)\)", cases_text)
            checks = [
                (OPERATORS[op], float(threshold))
                for check in checks_text.split(", ")
                for op, threshold in CHECK.findall(check)[-1:]
            ]
            expanded += [(case, op, threshold) for case in cases for op, threshold in checks]
        rows[claim] = (kind, expanded)
    return rows


def test_the_docs_table_lists_every_claim_once() -> None:
    assert list(table()) == [claim.id for claim in CLAIMS]


@pytest.mark.parametrize("claim", [claim.id for claim in CLAIMS])
def test_each_claim_tests_what_the_docs_say(claim: str) -> None:
    kind, expected = table()[claim]
    (result,) = [r for r in evaluate_claims(paper_cases(1.0)) if r.id == claim]
    assert result.kind == kind
    found = [
        (re.search(r"C\(([a-z-]+)\)", check.what).group(1), check.op, check.threshold)
        for check in result.checks
    ]
    assert found == expected
