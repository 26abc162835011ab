"""Numbers for people (docs/cli.md): one rule for the terminal tables and the report."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from panc_cli.api import open_store
from panc_cli.number import number

# What the rule may write: a fixed number, a mantissa and a short exponent, nan or inf.
SHOWN = re.compile(r"-?(\d+(\.\d+)?(e-?[1-9]\d*)?|inf)|nan")


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        (0.2249, "0.2249"),
        (0.36, "0.36"),
        (1.0, "1"),
        (2507.097, "2507"),
        (12345.6, "12350"),
        (99990.0, "99990"),
        (99999.7, "1e5"),  # rounds up out of the fixed range
        (1e5, "1e5"),
        (0.001, "0.001"),
        (0.00099996, "0.001"),  # rounds up into the fixed range
        (0.00099, "9.9e-4"),
        (-0.0004862, "-4.862e-4"),
        (5.129e-07, "5.129e-7"),
        (3.2e7, "3.2e7"),
        (0.0, "0"),
        (-0.0, "0"),
        (123456, "123456"),
        (np.int64(42), "42"),
        (np.float64(0.0001054), "1.054e-4"),
        (math.nan, "nan"),
        (math.inf, "inf"),
        (-math.inf, "-inf"),
    ],
)
def test_the_rule(value: float, shown: str) -> None:
    assert number(value) == shown


# Below 1e300: a value near the largest float may round up past it.
@given(st.floats(-1e300, 1e300, allow_nan=False).filter(lambda x: x != 0))
@example(10000.0)  # places held by zeros before the point (found by a run)
@example(12345.6)
def test_a_shown_number_reads_back_to_4_significant_digits(value: float) -> None:
    shown = number(value)
    assert SHOWN.fullmatch(shown), shown
    assert math.isclose(float(shown), value, rel_tol=5e-4), (value, shown)
    digits = shown.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
    # trailing zeros are dropped after a point, and only hold places before one (12340)
    assert len(digits.rstrip("0")) <= 4, shown
    fixed = 1e-3 <= abs(float(f"{value:.3e}")) < 1e5
    assert ("e" not in shown) == fixed, shown


def test_the_report_writes_each_metric_by_the_rule(
    short_run: Path, short_report: tuple[Path, Path]
) -> None:
    """Each number of a case's rows in the report's metrics tables is the rule's text of
    one of that case's metrics."""
    html = short_report[0].read_text()
    run = open_store(short_run.parent).run(str(short_run))
    for case in run.cases():
        rows = re.findall(rf'title="{case.id}">.*?</tr>', html)
        assert rows, case.id
        written = {number(v) for v in case.metrics.values()}
        for row in rows:
            shown = re.findall(r'<td class="n[^"]*">([^<]*)</td>', row)
            assert shown and set(shown) <= written, (case.id, set(shown) - written)
