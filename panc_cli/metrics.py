"""Numbers from recorded signals: the metrics of docs/results.md.

Means and RMS values are over the recorded samples (uniform in time but for the
last one); integrals use the trapezoidal rule on the recorded time axis.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from panc_cli.record import CaseData

TAIL_WINDOW = 25.0  # s, the default `tail` of docs/results.md and docs/claims.md
SETTLING_BAND = 0.02  # m, the position error band of settling_time_e_pos
# The metrics of the share of time at a torque limit, per channel (`time_at_limit`).
AT_LIMIT = ("time_at_limit_1", "time_at_limit_2")


def true_inertia(case: CaseData) -> tuple[float, float]:
    """(m, I), kg and kg m^2: the true H = diag(m, I) (82) of the case's robot."""
    robot = case.config["parameters"]["robot"]
    return float(robot["mass"]), float(robot["inertia"])


def torque_limit(case: CaseData) -> tuple[float, float] | None:
    """(tau_1,max, tau_2,max), N and N m, the case's `robot.torque_limit` (82)-(84); None
    for none (the paper's unlimited torque, and every case of a file from before it)."""
    limit = case.config["parameters"]["robot"].get("torque_limit")
    return None if limit is None else (float(limit[0]), float(limit[1]))


def e_pos(signals: Mapping[str, np.ndarray]) -> np.ndarray:
    """The position error ||(e_x, e_y)|| (N,), m."""
    e = signals["e"]
    return np.hypot(e[:, 0], e[:, 1])


def tail_mask(time: np.ndarray, window: float = TAIL_WINDOW) -> np.ndarray:
    """(N,) True for the samples of the last `window` seconds: every sample of a run
    shorter than the window (the `tail_duration` metric then says how long it was)."""
    return time >= time[-1] - window if len(time) else np.zeros(0, dtype=bool)


def tail_mean(x: np.ndarray, tail: np.ndarray) -> float:
    """The mean of `x` (N,) over the samples of `tail` (N,), a `tail_mask`; NaN for none."""
    return _mean(x[tail])


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    if len(t) < 2:
        return 0.0
    return float(np.sum((y[1:] + y[:-1]) * np.diff(t)) / 2)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x))) if len(x) else float("nan")


def _mean(x: np.ndarray) -> float:
    return float(np.mean(x)) if len(x) else float("nan")


def total_variation(time: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Each torque's total variation per second (the chattering index), (2,), N/s, N m/s.

    time: (N,) s; tau: (N, 2). NaN for a run of no duration.
    """
    duration = float(time[-1] - time[0])
    if duration <= 0:
        return np.full(tau.shape[1], np.nan)
    return np.sum(np.abs(np.diff(tau, axis=0)), axis=0) / duration


def time_at_limit(tau: np.ndarray, tau_applied: np.ndarray) -> np.ndarray:
    """Each channel's share of the recorded samples at which the plant received its torque
    limit instead of the command, |tau_applied| < |tau| (82)-(84), (2,), from 0 to 1.

    tau, tau_applied: (N, 2). 0 without a limit (tau_applied is tau, a NaN of a diverged
    case included), NaN for no sample.
    """
    if len(tau) == 0:
        return np.full(tau.shape[1], np.nan)
    return np.mean(np.abs(tau_applied) < np.abs(tau), axis=0)


def settling_time(time: np.ndarray, error: np.ndarray, band: float = SETTLING_BAND) -> float:
    """First time after which `error` stays at or below `band`; NaN if it never does."""
    outside = np.flatnonzero(error > band)
    if len(outside) == 0:
        return float(time[0]) if len(time) else float("nan")
    last = outside[-1]
    return float(time[last + 1]) if last + 1 < len(time) else float("nan")


def compute_metrics(
    time: np.ndarray, signals: Mapping[str, np.ndarray], tail_window: float = TAIL_WINDOW
) -> dict[str, float]:
    """Every metric of docs/results.md for one case, from its recorded signals.

    A diverged case's signals may hold huge values: its metrics are then inf, silently.
    """
    if len(time) == 0:
        return {}
    with np.errstate(over="ignore", invalid="ignore"):
        return _metrics(time, signals, tail_window)


def _metrics(
    time: np.ndarray, signals: Mapping[str, np.ndarray], tail_window: float
) -> dict[str, float]:
    pos = e_pos(signals)
    theta = signals["e"][:, 2]
    tail = tail_mask(time, tail_window)
    e_c, tau = signals["e_c"], signals["tau"]
    per_second = total_variation(time, tau)
    # A file written before the limit existed has no tau_applied: its plant received tau.
    at_limit = time_at_limit(tau, signals.get("tau_applied", tau))
    H_hat = signals["H_hat"][-1]
    return {
        "rms_e_pos": _rms(pos),
        "rms_e_pos_tail": _rms(pos[tail]),
        "max_e_pos": float(np.max(pos)),
        "final_e_pos": float(pos[-1]),
        "rms_e_theta": _rms(theta),
        "rms_e_theta_tail": _rms(theta[tail]),
        "iae_e_pos": _trapezoid(pos, time),
        "ise_e_pos": _trapezoid(pos * pos, time),
        "itae_e_pos": _trapezoid(time * pos, time),
        "mean_e_c_tail_1": tail_mean(e_c[:, 0], tail),
        "mean_e_c_tail_2": tail_mean(e_c[:, 1], tail),
        "max_abs_tau_1": float(np.max(np.abs(tau[:, 0]))),
        "max_abs_tau_2": float(np.max(np.abs(tau[:, 1]))),
        "effort": _trapezoid(np.sum(tau * tau, axis=1), time),
        "tv_tau_1": float(per_second[0]),
        "tv_tau_2": float(per_second[1]),
        AT_LIMIT[0]: float(at_limit[0]),
        AT_LIMIT[1]: float(at_limit[1]),
        "settling_time_e_pos": settling_time(time, pos),
        "H_hat_final_1": float(H_hat[0]),
        "H_hat_final_2": float(H_hat[1]),
        "tail_duration": float(time[-1] - time[tail][0]),
    }


@dataclass(frozen=True)
class Metric:
    """One metric of docs/results.md: its name, its unit (UDUNITS spelling) and what it
    is, in a few words (the long_name of an exported case's variable)."""

    name: str
    units: str
    long_name: str


# In the order compute_metrics returns them.
METRICS = (
    Metric("rms_e_pos", "m", "RMS of the position error"),
    Metric("rms_e_pos_tail", "m", "RMS of the position error over the tail"),
    Metric("max_e_pos", "m", "maximum of the position error"),
    Metric("final_e_pos", "m", "position error at the last sample"),
    Metric("rms_e_theta", "rad", "RMS of the heading error"),
    Metric("rms_e_theta_tail", "rad", "RMS of the heading error over the tail"),
    Metric("iae_e_pos", "m s", "integral of the position error"),
    Metric("ise_e_pos", "m^2 s", "integral of the squared position error"),
    Metric("itae_e_pos", "m s^2", "integral of time times the position error"),
    Metric("mean_e_c_tail_1", "m/s", "mean of e_c1 over the tail"),
    Metric("mean_e_c_tail_2", "rad/s", "mean of e_c2 over the tail"),
    Metric("max_abs_tau_1", "N", "maximum of abs(tau_1)"),
    Metric("max_abs_tau_2", "N m", "maximum of abs(tau_2)"),
    Metric("effort", "N^2 s", "control effort, integral of tau^T tau"),
    Metric("tv_tau_1", "N/s", "total variation of tau_1 per second (chattering index)"),
    Metric("tv_tau_2", "N m/s", "total variation of tau_2 per second (chattering index)"),
    Metric(AT_LIMIT[0], "1", "share of the samples with tau_1 at its torque limit"),
    Metric(AT_LIMIT[1], "1", "share of the samples with tau_2 at its torque limit"),
    Metric(
        "settling_time_e_pos",
        "s",
        f"time after which the position error stays within {SETTLING_BAND:g} m",
    ),
    Metric("H_hat_final_1", "kg", "H_hat 11 at the last sample"),
    Metric("H_hat_final_2", "kg m^2", "H_hat 22 at the last sample"),
    Metric("tail_duration", "s", "length of the tail the tail metrics used"),
)
METRIC_UNITS = {metric.name: metric.units for metric in METRICS}
METRIC_NAMES = tuple(METRIC_UNITS)
