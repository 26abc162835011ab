"""The torque laws, each declared once: every layer reads its facets from here.

A torque law (docs/model.md) turns the KNC's velocity command into the wheels' torques.
Its declaration says what the other layers need to know of it: the experiment file's
word, the report's label and colour, the paper's equations, whether it estimates the
inertia, the signals that only it records and the kernel's code for it. Its parameters
are the config model `controllers.<name>` (config/schema.py checks at import that one exists
per law) and its arithmetic is its branch of `engine/kernel.py` (which checks the codes).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

_EQUATION = re.compile(r"^(\(\d+\))?$")  # empty for a law the paper does not number
_COLOUR = re.compile(r"^#[0-9A-F]{6}$")
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class TorqueLaw:
    """One torque law. Every facet is required: a declaration that lacks one is refused.

    name: the word in experiment files, case ids and results files, `tnc`;
    label: the paper's name of the control, `Control 3`;
    colour: its lines' colour in every figure, `#RRGGBB` (the paper's are Okabe-Ito's,
    told apart with colour blindness);
    tau_equation, H_hat_equation: the paper's equations of its torque and of the inertia
    it uses, `(62)`, or '' for a law that is not the paper's;
    estimates_inertia: whether its H_hat is an estimate that learns, so that the report
    ranks how close it ends to the plant's H (a fixed model is not ranked);
    own_signals: the signals that only cases of this law record (panc_cli.signals);
    code: the kernel's option value that selects its branch (engine/kernel.py).
    """

    name: str
    label: str
    colour: str
    tau_equation: str
    H_hat_equation: str
    estimates_inertia: bool
    own_signals: tuple[str, ...]
    code: int

    def __post_init__(self) -> None:
        problems = [
            f"{facet} {value!r} is not {form}"
            for facet, value, form, pattern in (
                ("name", self.name, "a lower-case word", _NAME),
                ("colour", self.colour, "#RRGGBB", _COLOUR),
                ("tau_equation", self.tau_equation, "(n) or empty", _EQUATION),
                ("H_hat_equation", self.H_hat_equation, "(n) or empty", _EQUATION),
            )
            if not isinstance(value, str) or not pattern.match(value)
        ]
        if not isinstance(self.label, str) or not self.label:
            problems.append("label is empty")
        if not isinstance(self.estimates_inertia, bool):
            problems.append("estimates_inertia is not a bool")
        if not isinstance(self.own_signals, tuple):
            problems.append("own_signals is not a tuple of signal names")
        if not isinstance(self.code, int) or self.code < 0:
            problems.append(f"code {self.code!r} is not a non-negative int")
        if problems:
            raise ValueError(f"torque law {self.name!r}: {'; '.join(problems)}")

    @property
    def title(self) -> str:
        """`Control 3 (TNC)`: how the report names the control."""
        return f"{self.label} ({self.name.upper()})"


CTC = TorqueLaw(
    name="ctc",
    label="Control 1",
    colour="#0072B2",
    tau_equation="(85)",
    H_hat_equation="(85)",  # its fixed nominal model H_bar
    estimates_inertia=False,
    own_signals=(),
    code=0,
)
NNC = TorqueLaw(
    name="nnc",
    label="Control 2",
    colour="#D55E00",
    tau_equation="(88)",
    H_hat_equation="(89)",
    estimates_inertia=True,
    own_signals=(),
    code=1,
)
TNC = TorqueLaw(
    name="tnc",
    label="Control 3",
    colour="#009E73",
    tau_equation="(62)",
    H_hat_equation="(62)",
    estimates_inertia=True,
    own_signals=("s", "P_hat_s"),
    code=2,
)

# The paper's three, in its order: the default grid, the paper's case ids and its claims.
PAPER_LAWS: tuple[TorqueLaw, ...] = (CTC, NNC, TNC)
# Every declared law, the paper's first.
LAWS: tuple[TorqueLaw, ...] = PAPER_LAWS
LAW = {law.name: law for law in LAWS}
if len(LAW) != len(LAWS) or len({law.code for law in LAWS}) != len(LAWS):
    raise RuntimeError("every torque law needs its own name and its own kernel code")
