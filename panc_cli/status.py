"""How a case ended: one enumeration of the statuses, each with its message form.

The members are strings equal to the words the results file stores and the CLI prints
(docs/results.md, case statuses), so `Status.OK == "ok"` and a stored word reads back
as `Status(word)`. The kernel's integer codes map to them in `engine/simulate.py`.
"""

from __future__ import annotations

from enum import Enum
from typing import Any


class Status(str, Enum):
    """A case's status; `message(**details)` words why it did not end ok ('' if it did)."""

    form: str

    def __new__(cls, word: str, form: str) -> Status:
        member = str.__new__(cls, word)
        member._value_ = word
        member.form = form
        return member

    OK = "ok", ""
    DIVERGED = "diverged", "diverged at t = {t:.3f} s: {cause}"
    SINGULAR = (
        "singular",
        "B0sigma singular at t = {t:.3f} s: k2 x~ + k3 = {D:.3g}{before}; "
        "set controllers.knc.on_singular: floor to go on",
    )
    FAILED = "failed", "the batch of {cases} cases failed: {error}"

    def __str__(self) -> str:
        return self.value

    def message(self, **details: Any) -> str:
        """The message of a case that ended so: the form filled with `details`."""
        return self.form.format(**details)


class RunStatus(str, Enum):
    """A run's status, its results file's root `status` (docs/results.md, run statuses)."""

    RUNNING = "running"  # writing, or killed while it wrote
    COMPLETE = "complete"  # every case written; the file is `.h5`
    INCOMPLETE = "incomplete"  # interrupted and closed; it stays `.partial`

    def __str__(self) -> str:
        return self.value
