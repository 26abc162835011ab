"""Numbers as text for people: the one rule of the terminal tables and the report.

The rule (docs/cli.md, "Numbers for people"): four significant digits, trailing
zeros dropped; fixed notation from 0.001 up to 1e5 (0.005, -0.06388, 2507, 12350),
scientific outside with the shortest exponent (2.604e-4, -1.062e-5, 3.2e7); integers
whole; no thousands separators, so that a shown number reads back as one; `nan`, `inf`
and `-inf` as csv writes them. csv and json carry every digit instead.
"""

from __future__ import annotations

import math
import numbers

SIGNIFICANT = 4  # digits shown
FIXED_POWERS = range(-3, 5)  # powers of ten, after rounding, shown without an exponent


def number(value: float) -> str:
    """`value` (a float or an integer, numpy's included) as text by the rule above."""
    if isinstance(value, numbers.Integral):
        return str(value)
    value = float(value)
    if not math.isfinite(value):
        return repr(value)
    if value == 0:
        return "0"
    mantissa, exponent = f"{value:.{SIGNIFICANT - 1}e}".split("e")
    power = int(exponent)  # of the rounded value: 99999.7 has power 5
    if power not in FIXED_POWERS:
        return f"{mantissa.rstrip('0').rstrip('.')}e{power}"
    fixed = f"{float(mantissa) * 10.0**power:.{max(0, SIGNIFICANT - 1 - power)}f}"
    return fixed.rstrip("0").rstrip(".") if "." in fixed else fixed
