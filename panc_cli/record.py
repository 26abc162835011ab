"""The record of one case as the results file keeps it, which every reader reads."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class CaseData:
    """One case's record, as the results file keeps it and metrics, claims and the report
    read it: its attributes (docs/results.md), status and recorded signals.

    time: (N,) s; signals[name]: (N, components); config: the resolved case (JSON dict);
    metrics: its metrics as the results file keeps them (docs/results.md), {} for a record
    made in memory, whose readers compute them from its signals.
    The engine's `CaseResult` is a case as simulated (with the config object it ran); the
    runner turns it into this record.
    """

    case_id: str
    status: str
    time: np.ndarray
    signals: Mapping[str, np.ndarray]
    config: dict[str, Any] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)
    metrics: Mapping[str, float] = field(default_factory=dict)
