"""Key paths of a case's parameters: a nested JSON value as {`robot.mass`: value}.

One flattener for every reader: `panc validate --changes` and the report's changes from
the paper, `panc query diff`, the claims' options, and the study table's columns.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

# Keys whose value takes one of several forms (a list, or `{relative: [...]}`): compared
# whole, not key by key.
WHOLE_VALUES = ("robot.q0",)


def flat(value: Any, prefix: str = "", components: bool = False) -> dict[str, Any]:
    """A nested mapping (a model's JSON dump) as {dotted key path: leaf value}.

    By default lists, and the keys of WHOLE_VALUES, stay leaves: values as they are
    compared. With `components`, every leaf is a scalar, as a table's column needs: a
    list gives one a component (`robot.q0[2]`), a mapping one a key
    (`robot.q0.relative[0]`), WHOLE_VALUES included.
    """
    if isinstance(value, Mapping) and (components or prefix not in WHOLE_VALUES):
        out: dict[str, Any] = {}
        for key, item in value.items():
            out.update(flat(item, f"{prefix}.{key}" if prefix else str(key), components))
        return out
    if isinstance(value, list) and components:
        out = {}
        for index, item in enumerate(value):
            out.update(flat(item, f"{prefix}[{index}]", components))
        return out
    return {prefix: value}
