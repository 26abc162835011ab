"""What the claims read of a case: its claim quantities, its non-default options, its kind.

The checks read a case through its claim quantities (`claim_quantities`): a few named
scalars, tail means and final values, computed by one function from the case's signals
and read from its metrics (`FROM_METRICS`).
A study's runner computes them while every signal is still there and keeps them in the
case group and in the `/study` table, so that the claims of thousands of worlds read the
table only.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from panc_cli.keypaths import flat
from panc_cli.metrics import compute_metrics, e_pos, settling_time, tail_mask, tail_mean
from panc_cli.record import CaseData

# The claim quantities: name -> (unit, the signal it is computed from, or None for a
# parameter of the case). Tail means are over the claims' 25 s tail (docs/claims.md).
QUANTITIES: dict[str, tuple[str, str | None]] = {
    "mean_e_pos": ("m", "e"),
    "mean_abs_e_theta": ("rad", "e"),
    "mean_e_c_1": ("m/s", "e_c"),
    "mean_e_c_2": ("rad/s", "e_c"),
    "mean_abs_sigma_1": ("m", "sigma"),
    "mean_abs_sigma_2": ("m", "sigma"),
    "mean_P_hat_v_1": ("m/s", "P_hat_v"),
    "mean_P_hat_v_2": ("rad/s", "P_hat_v"),
    "mean_P_hat_s_1": ("N", "P_hat_s"),
    "mean_P_hat_s_2": ("N m", "P_hat_s"),
    "final_H_hat_1": ("kg", "H_hat"),
    "final_H_hat_2": ("kg m^2", "H_hat"),
    "tv_tau_1": ("N/s", "tau"),
    "tv_tau_2": ("N m/s", "tau"),
    "mass": ("kg", None),
    "inertia": ("kg m^2", None),
    "f_s_1": ("N", None),
    "f_s_2": ("N m", None),
}
# The case-group attributes of a study's case that keep its quantities (a JSON object)
# and its non-default options (a JSON list), computed when it was recorded.
QUANTITIES_ATTRIBUTE = "claim_quantities"
OPTIONS_ATTRIBUTE = "claim_options"


# The claim quantities that are metrics (docs/results.md) of the whole run: claim
# quantity -> metric. The claims' tail means are over their own 25 s tail, which the
# metrics' `tail_window` may not be, so they are computed here by the metrics' formula.
FROM_METRICS = {
    "final_H_hat_1": "H_hat_final_1",
    "final_H_hat_2": "H_hat_final_2",
    "tv_tau_1": "tv_tau_1",
    "tv_tau_2": "tv_tau_2",
}


def claim_quantities(
    time: np.ndarray,
    signals: Mapping[str, np.ndarray],
    parameters: Mapping[str, Any],
    metrics: Mapping[str, float],
) -> dict[str, float]:
    """Every claim quantity of one case (`QUANTITIES`, in that order) that its signals and
    metrics allow: those of a signal it lacks are left out; all but the parameters' for a
    case with no recorded sample.

    time: (N,) s; signals[name]: (N, components); parameters: the resolved case's
    `parameters` (JSON dict); metrics: its metrics (`compute_metrics`), read for
    `FROM_METRICS`. A diverged case's quantities may be inf or NaN, silently.
    """
    robot, f_s = parameters["robot"], parameters["disturbance"]["f_s"]
    out: dict[str, float] = {}
    if len(time):
        tail = tail_mask(time)
        with np.errstate(over="ignore", invalid="ignore"):
            if "e" in signals:
                out["mean_e_pos"] = tail_mean(e_pos(signals), tail)
                out["mean_abs_e_theta"] = tail_mean(np.abs(signals["e"][:, 2]), tail)
            for name, key, absolute in (
                ("e_c", "mean_e_c", False),
                ("sigma", "mean_abs_sigma", True),
                ("P_hat_v", "mean_P_hat_v", False),
                ("P_hat_s", "mean_P_hat_s", False),
            ):
                if name in signals:
                    for k in (0, 1):
                        column = signals[name][:, k]
                        out[f"{key}_{k + 1}"] = tail_mean(
                            np.abs(column) if absolute else column, tail
                        )
        out.update({q: metrics[m] for q, m in FROM_METRICS.items() if m in metrics})
    out.update(mass=float(robot["mass"]), inertia=float(robot["inertia"]))
    out.update(f_s_1=float(f_s[0]), f_s_2=float(f_s[1]))
    return {name: out[name] for name in QUANTITIES if name in out}


# The readings of docs/model.md (options, and values the paper does not give) whose
# non-default value changes what a claim measures; their defaults are the schema's.
OPTION_PATHS = (
    "disturbance.sensors_see_disturbance",
    "controllers.knc.on_singular",
    "controllers.knc.law",
    "controllers.knc.network.layout",
    "controllers.tnc.inertia_network.layout",
    "controllers.tnc.robust_network.layout",
    "simulation.integrator",
    "trajectory.kind",
    "trajectory.theta_r",
    "robot.v0",
    "controllers.nnc.H_hat0",
    "controllers.tnc.H_hat0",
)


@functools.cache
def option_defaults() -> dict[str, Any]:
    """The default of each of OPTION_PATHS, read from the schema (`config.Parameters`)."""
    # Imported here: opening results (`import panc_cli`) does not load the schema.
    from panc_cli.config import Parameters

    defaults = flat(Parameters().model_dump(mode="json"))
    return {path: defaults[path] for path in OPTION_PATHS}


def claim_options(parameters: Mapping[str, Any]) -> list[str]:
    """The options of OPTION_PATHS that the case's parameters (JSON) set otherwise than
    the schema's default, as `path = value`."""
    own = flat(parameters)
    return [
        f"{path} = {own[path]}"
        for path, default in option_defaults().items()
        if own.get(path, default) != default
    ]


@dataclass(frozen=True)
class ClaimCase:
    """What the claims read of one case: its kind and status, its claim quantities and
    its non-default options (`claim_options`); unrecorded: the quantities its results
    file has no place for (a study table written before they were added), which the
    claims read as absent."""

    status: str
    scenario: str | None
    knc_neural: bool | None
    torque: str | None
    quantities: Mapping[str, float]
    options: tuple[str, ...] = ()
    unrecorded: frozenset[str] = frozenset()
    t_end: float = math.nan  # s, the last recorded time
    settled: float = math.nan  # s, settling_time_e_pos: e_pos within 0.02 m from then on


def claim_case(case: CaseData) -> ClaimCase:
    """A recorded case as the claims read it: the quantities and options its group keeps
    (a study's case, computed from every signal when it was recorded), or else computed
    now from the signals it has; a quantity added after its group was written is
    computed now too, if its signals allow."""
    c = case.config
    parameters = c.get("parameters", {})
    metrics = case.metrics or compute_metrics(case.time, case.signals)
    quantities = claim_quantities(case.time, case.signals, parameters, metrics)
    if QUANTITIES_ATTRIBUTE in case.attrs:
        quantities.update(json.loads(case.attrs[QUANTITIES_ATTRIBUTE]))
        options = json.loads(case.attrs.get(OPTIONS_ATTRIBUTE, "[]"))
    else:
        options = claim_options(parameters)
    t_end = float(case.time[-1]) if len(case.time) else math.nan
    settled = settling_time(case.time, e_pos(case.signals)) if "e" in case.signals else math.nan
    return ClaimCase(
        case.status,
        c.get("scenario"),
        c.get("knc_neural"),
        c.get("torque"),
        quantities,
        tuple(options),
        t_end=t_end,
        settled=settled,
    )
