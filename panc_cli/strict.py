"""The strict models: the pydantic base and value types of every experiment-file section.

Read by the experiment file's schema (panc_cli.config) and a study's (panc_cli.study),
which the file's top level holds: here, beside both, so neither imports the other's
package to declare its models.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, Strict

Real = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Positive = Annotated[float, Strict(), Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Strict(), Field(ge=0, allow_inf_nan=False)]
PositivePair = tuple[Positive, Positive]
RealPair = tuple[Real, Real]
NonNegativePair = tuple[NonNegative, NonNegative]
RealTriple = tuple[Real, Real, Real]
Count = Annotated[int, Strict(), Field(ge=1)]


class Strict_(BaseModel):
    """Base of every model: unknown keys refused, values frozen once validated."""

    model_config = ConfigDict(extra="forbid", frozen=True)
