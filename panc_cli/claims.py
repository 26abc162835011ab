"""The paper's claims made measurable (docs/claims.md), evaluated on recorded cases.

Each claim is a list of checks; a check compares one measured number with a threshold.
A claim is reproduced when every check holds, not applicable when a case it needs is
missing or did not end `ok`.

The checks read a case through its claim quantities (`claim_quantities`): a few named
scalars, tail means and final values, computed by one function from the case's signals
and read from its metrics (`FROM_METRICS`).
A study's runner computes them while every signal is still there and keeps them in the
case group and in the `/study` table, so that the claims of thousands of worlds read the
table only (`evaluate_worlds`, `summarize`).
"""

from __future__ import annotations

import functools
import json
import math
import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from panc_cli.keypaths import flat
from panc_cli.metrics import (
    SETTLING_BAND,
    TAIL_WINDOW,
    compute_metrics,
    e_pos,
    settling_time,
    tail_mean,
)
from panc_cli.number import number
from panc_cli.record import CaseData
from panc_cli.status import Status
from panc_cli.vocabulary import KNC_VARIANTS, PAPER_TORQUES, is_paper_case, paper_id

REPRODUCED = "reproduced"
NOT_REPRODUCED = "not reproduced"
NOT_APPLICABLE = "not applicable"

_OPS: dict[str, Callable[[float, float], bool]] = {
    "<=": operator.le,
    ">=": operator.ge,
    "<": operator.lt,
    ">": operator.gt,
}


@dataclass(frozen=True)
class Check:
    """`measured op threshold`, e.g. mean e_pos of C(x) <= 0.005."""

    what: str
    measured: float
    op: str
    threshold: float

    @property
    def holds(self) -> bool:
        return not math.isnan(self.measured) and _OPS[self.op](self.measured, self.threshold)

    @property
    def margin(self) -> float:
        """How far `measured` is on the holding side of the threshold, in units of the
        threshold (every threshold of docs/claims.md is positive): `(threshold −
        measured) / threshold` for `<=` and `<`, `(measured − threshold) / threshold` for
        `>=` and `>`; −inf when `measured` is NaN. A check that fails has a margin ≤ 0."""
        if math.isnan(self.measured):
            return -math.inf
        below = self.op in ("<=", "<")
        gap = self.threshold - self.measured if below else self.measured - self.threshold
        return gap / abs(self.threshold)


@dataclass
class ClaimResult:
    id: str
    paper: str
    test: str
    kind: str  # asserted | reported
    outcome: str
    checks: list[Check] = field(default_factory=list)
    note: str = ""
    context: str = ""  # why the outcome may not mean what the paper's run would (`context`)

    def worst_check(self) -> Check | None:
        """The check of least margin (`Check.margin`): the one closest to failing, or
        failing by most; the first of them on a tie; None without checks."""
        return min(self.checks, key=lambda check: check.margin, default=None)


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
        with np.errstate(over="ignore", invalid="ignore"):
            if "e" in signals:
                out["mean_e_pos"] = tail_mean(time, e_pos(signals))
                out["mean_abs_e_theta"] = tail_mean(time, np.abs(signals["e"][:, 2]))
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
                            time, np.abs(column) if absolute else column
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


@dataclass(frozen=True)
class _Claim:
    id: str
    paper: str
    test: str
    kind: str
    needs: tuple[str, ...]
    evaluate: Callable[[Mapping[str, ClaimCase]], list[Check]]
    tail: bool = True  # whether its checks read the 25 s tail (R1-R5 read final values or
    # the whole run)


def _ratio(a: float, b: float) -> float:
    """a / b, with a / 0 = inf (or NaN for 0 / 0), so that a check can say so."""
    if b == 0:
        return float("nan") if a == 0 else float("inf")
    return a / b


def _q(case: ClaimCase, name: str) -> float:
    """A claim quantity; KeyError(name) when the case lacks it (a signal not kept)."""
    return float(case.quantities[name])


def _mean_e_pos(case: ClaimCase) -> float:
    return _q(case, "mean_e_pos")


def _total_variation(case: ClaimCase) -> float:
    """tv_tau_1 + tv_tau_2: the torques' total variation per second."""
    return _q(case, "tv_tau_1") + _q(case, "tv_tau_2")


def _inertia_error(case: ClaimCase, k: int) -> float:
    """|H_hat_kk(final) - H_kk| / H_kk, with H = diag(m, I) of the case's robot."""
    true = _q(case, ("mass", "inertia")[k])
    return abs(_q(case, f"final_H_hat_{k + 1}") - true) / true


NOMINAL = tuple(paper_id("nominal", neural, t) for neural in (False, True) for t in PAPER_TORQUES)


def _p1(c: Mapping[str, ClaimCase]) -> list[Check]:
    checks = []
    for i in NOMINAL:
        checks.append(Check(f"mean e_pos of C({i}), m", _mean_e_pos(c[i]), "<=", 0.005))
        checks.append(
            Check(f"mean |e_theta| of C({i}), rad", _q(c[i], "mean_abs_e_theta"), "<=", 0.01)
        )
    return checks


def _p2(c: Mapping[str, ClaimCase]) -> list[Check]:
    checks = []
    for t in PAPER_TORQUES:
        i = f"nominal-neural-{t}"
        for k in (0, 1):
            value = abs(_q(c[i], f"mean_P_hat_v_{k + 1}"))
            checks.append(Check(f"|mean P_hat_v{k + 1}| of C({i})", value, "<=", 0.01))
    for i in ("nominal-plain-tnc", "nominal-neural-tnc"):
        for k in (0, 1):
            value = abs(_q(c[i], f"mean_P_hat_s_{k + 1}"))
            checks.append(Check(f"|mean P_hat_s{k + 1}| of C({i})", value, "<=", 0.05))
    return checks


def _p3(c: Mapping[str, ClaimCase]) -> list[Check]:
    i = "disturbed-plain-ctc"
    case = c[i]
    sigma1, sigma2 = _q(case, "mean_abs_sigma_1"), _q(case, "mean_abs_sigma_2")
    return [
        Check(f"mean e_pos of C({i}), m", _mean_e_pos(case), ">=", 0.05),
        Check(f"|mean e_c2| of C({i}), rad/s", abs(_q(case, "mean_e_c_2")), ">=", 0.1),
        Check(f"|mean e_c1| of C({i}), m/s", abs(_q(case, "mean_e_c_1")), "<=", 0.05),
        Check(
            f"mean |sigma2| / mean |sigma1| of C({i})",
            _ratio(sigma2, sigma1),
            ">=",
            10.0,
        ),
    ]


def _p4(c: Mapping[str, ClaimCase]) -> list[Check]:
    ctc = _mean_e_pos(c["disturbed-plain-ctc"])
    return [
        Check(
            f"mean e_pos of C(disturbed-plain-{t}) / that of C(disturbed-plain-ctc)",
            _ratio(_mean_e_pos(c[f"disturbed-plain-{t}"]), ctc),
            "<=",
            0.2,
        )
        for t in ("nnc", "tnc")
    ]


def _p5(c: Mapping[str, ClaimCase]) -> list[Check]:
    ratio = _ratio(_mean_e_pos(c["disturbed-neural-ctc"]), _mean_e_pos(c["disturbed-plain-ctc"]))
    return [
        Check(
            "mean e_pos of C(disturbed-neural-ctc) / that of C(disturbed-plain-ctc)",
            ratio,
            "<=",
            0.1,
        )
    ]


def _p6(c: Mapping[str, ClaimCase]) -> list[Check]:
    return [
        Check(
            f"mean e_pos of C(disturbed-neural-{t}), m",
            _mean_e_pos(c[f"disturbed-neural-{t}"]),
            "<=",
            0.005,
        )
        for t in PAPER_TORQUES
    ]


def _p7(c: Mapping[str, ClaimCase]) -> list[Check]:
    case = c["disturbed-neural-ctc"]
    e_c2 = _q(case, "mean_e_c_2")
    residual = abs(_q(case, "mean_P_hat_v_2") + e_c2)
    return [
        Check(
            "|mean P_hat_v2 + mean e_c2| / |mean e_c2| of C(disturbed-neural-ctc)",
            _ratio(residual, abs(e_c2)),
            "<=",
            0.05,
        )
    ]


def _p8(c: Mapping[str, ClaimCase]) -> list[Check]:
    checks = []
    for i in ("disturbed-plain-tnc", "disturbed-neural-tnc"):
        f_s = (_q(c[i], "f_s_1"), _q(c[i], "f_s_2"))
        for k in (0, 1):
            value = _ratio(abs(abs(_q(c[i], f"mean_P_hat_s_{k + 1}")) - f_s[k]), f_s[k])
            checks.append(
                Check(
                    f"||mean P_hat_s{k + 1}| - f_s{k + 1}| / f_s{k + 1} of C({i})",
                    value,
                    "<=",
                    0.2,
                )
            )
    return checks


def _r1(c: Mapping[str, ClaimCase]) -> list[Check]:
    i = "nominal-plain-nnc"
    return [
        Check(
            f"relative error of final H_hat{k}{k} of C({i})",
            _inertia_error(c[i], k - 1),
            "<=",
            0.1,
        )
        for k in (1, 2)
    ]


def _r2(c: Mapping[str, ClaimCase]) -> list[Check]:
    return [
        Check(
            f"relative error of final H_hat{k}{k} of C(nominal-{v}-tnc)",
            _inertia_error(c[f"nominal-{v}-tnc"], k - 1),
            "<=",
            0.1,
        )
        for v in KNC_VARIANTS
        for k in (1, 2)
    ]


def _r3(c: Mapping[str, ClaimCase]) -> list[Check]:
    i = "disturbed-plain-nnc"
    return [
        Check(f"relative error of final H_hat11 of C({i})", _inertia_error(c[i], 0), ">", 0.25),
        Check(f"relative error of final H_hat22 of C({i})", _inertia_error(c[i], 1), "<=", 0.25),
    ]


def _r4(c: Mapping[str, ClaimCase]) -> list[Check]:
    i = "disturbed-plain-tnc"
    return [
        Check(f"relative error of final H_hat11 of C({i})", _inertia_error(c[i], 0), "<=", 0.25),
        Check(f"relative error of final H_hat22 of C({i})", _inertia_error(c[i], 1), ">", 0.25),
    ]


def _r5(c: Mapping[str, ClaimCase]) -> list[Check]:
    nnc = _total_variation(c["disturbed-plain-nnc"])
    return [
        Check(
            f"tv_tau_1 + tv_tau_2 of C(disturbed-plain-nnc) / that of C(disturbed-plain-{t})",
            _ratio(nnc, _total_variation(c[f"disturbed-plain-{t}"])),
            ">",
            1.0,
        )
        for t in ("ctc", "tnc")
    ]


CLAIMS: tuple[_Claim, ...] = (
    _Claim("P1", "4.1: in the nominal case all controls track",
           "every nominal case: mean e_pos <= 0.005 m and mean |e_theta| <= 0.01 rad",
           "asserted", NOMINAL, _p1),
    _Claim("P2", "4.1: without disturbances the neural outputs go to zero",
           "nominal neural cases: |mean P_hat_v,k| <= 0.01; nominal TNC cases: "
           "|mean P_hat_s,k| <= 0.05",
           "asserted",
           ("nominal-neural-ctc", "nominal-neural-nnc", "nominal-neural-tnc",
            "nominal-plain-tnc"), _p2),
    _Claim("P3", "4.2, Figs. 14, 16, 20: Control 1 fails under disturbance; e_c1 and sigma1 "
           "settle, e_c2 and sigma2 do not",
           "C(disturbed-plain-ctc): mean e_pos >= 0.05 m, |mean e_c2| >= 0.1, "
           "|mean e_c1| <= 0.05, mean |sigma2| >= 10 mean |sigma1|",
           "asserted", ("disturbed-plain-ctc",), _p3),
    _Claim("P4", "4.2, Fig. 14: Controls 2 and 3 converge under disturbance without the "
           "neural term",
           "mean e_pos of C(disturbed-plain-nnc) and of C(disturbed-plain-tnc) <= 0.2 x that "
           "of C(disturbed-plain-ctc)",
           "asserted", ("disturbed-plain-ctc", "disturbed-plain-nnc", "disturbed-plain-tnc"),
           _p4),
    _Claim("P5", "4.3, Fig. 29: the KNC neural term rescues Control 1",
           "mean e_pos of C(disturbed-neural-ctc) <= 0.1 x that of C(disturbed-plain-ctc)",
           "asserted", ("disturbed-neural-ctc", "disturbed-plain-ctc"), _p5),
    _Claim("P6", "4.3: with the neural term all controls converge under disturbance",
           "C(disturbed-neural-{ctc,nnc,tnc}): mean e_pos <= 0.005 m",
           "asserted", ("disturbed-neural-ctc", "disturbed-neural-nnc", "disturbed-neural-tnc"),
           _p6),
    _Claim("P7", "4.3, Fig. 31: the KNC neural output compensates the velocity tracking error",
           "C(disturbed-neural-ctc): |mean P_hat_v2 + mean e_c2| <= 0.05 |mean e_c2|",
           "asserted", ("disturbed-neural-ctc",), _p7),
    _Claim("P8", "4.2, Fig. 24: the TNC robust term takes the size of the disturbance",
           "C(disturbed-{plain,neural}-tnc), k = 1, 2: ||mean P_hat_s,k| - f_s,k| <= 0.2 f_s,k",
           "asserted", ("disturbed-plain-tnc", "disturbed-neural-tnc"), _p8),
    _Claim("R1", "4.1, Fig. 9: NNC estimates reach the true inertia",
           "C(nominal-plain-nnc): final H_hat11 and H_hat22 within 10 % of the plant's m and I",
           "reported", ("nominal-plain-nnc",), _r1, tail=False),
    _Claim("R2", "4.1, Figs. 10, 12: TNC estimates stay close to the true inertia",
           "C(nominal-{plain,neural}-tnc): final H_hat within 10 %",
           "reported", ("nominal-plain-tnc", "nominal-neural-tnc"), _r2, tail=False),
    _Claim("R3", "4.2, Fig. 26: under disturbance NNC's H_hat11 drifts away, H_hat22 approaches",
           "C(disturbed-plain-nnc): H_hat11 off by > 25 %, H_hat22 within 25 %",
           "reported", ("disturbed-plain-nnc",), _r3, tail=False),
    _Claim("R4", "4.2, Fig. 27: under disturbance TNC's H_hat11 approaches, H_hat22 drifts away",
           "C(disturbed-plain-tnc): H_hat11 within 25 %, H_hat22 off by > 25 %",
           "reported", ("disturbed-plain-tnc",), _r4, tail=False),
    _Claim("R5", "4.2, Fig. 15: Control 2 chatters more than Controls 1 and 3",
           "over the whole run, tv_tau_1 + tv_tau_2 of C(disturbed-plain-nnc) exceeds that of "
           "C(disturbed-plain-ctc) and of C(disturbed-plain-tnc)",
           "reported", ("disturbed-plain-ctc", "disturbed-plain-nnc", "disturbed-plain-tnc"),
           _r5, tail=False),
)  # fmt: skip


def _unfit(case_id: str, case: ClaimCase | None) -> str | None:
    """Why C(case_id) cannot serve a claim, or None: missing, not ok, or another kind of
    case under a paper id (a custom case may take any free id)."""
    if case is None:
        return "missing"
    if case.status != Status.OK:
        return case.status
    if not is_paper_case(case_id, case.scenario, case.knc_neural, case.torque):
        return "not the paper's case of that name"
    return None


def _absent_note(quantity: str, cases: Sequence[ClaimCase]) -> str:
    """Why a claim quantity that a claim needs is absent from one of its `cases`: the
    results file has no place for it (written before it was added), or a study did not
    keep its signal (a study keeps the signals of its `store` only)."""
    if any(quantity in case.unrecorded for case in cases):
        return (
            f"needs the claim quantity {quantity}, which the results file does not have "
            "(an older panc wrote it)"
        )
    signal = QUANTITIES.get(quantity, ("", None))[1]
    if signal is None:  # a parameter is always there: a missing one is panc's fault
        raise KeyError(quantity)
    return f"needs the signal {signal}, which the run did not keep"


PAPER_T = 40 * math.pi  # s, the length of the paper's runs (section 4)
SHORT_BY = 0.1  # s: a run whose t_end is further below PAPER_T is shorter than the paper's


def context(needs: Sequence[str], cases: Mapping[str, ClaimCase], tail: bool = True) -> str:
    """What the outcome of a claim on `needs` must be read with (docs/claims.md, "Read
    with its context"), "" if nothing: that the run is shorter than the paper's T = 40π
    s, and, for a claim that reads the tail (`tail`), that its 25 s tail starts before
    e_pos has settled (`settling_time_e_pos`, within 0.02 m from then on) in some of the
    cases it reads; a case that never settles is not in a transient, and says nothing
    here."""
    read = [(i, cases[i]) for i in needs]
    said = []
    t_end = max(case.t_end for _, case in read)
    if t_end < PAPER_T - SHORT_BY:
        said.append(f"a run of {number(t_end)} s, shorter than the paper's T = 40π s")
    late = [(case.settled, i) for i, case in read if case.settled > case.t_end - TAIL_WINDOW]
    late = late if tail else []
    if late:
        settled, last = max(late)
        start = min(cases[i].t_end for _, i in late) - TAIL_WINDOW
        n = len(read)
        count = f"all {n} of its cases" if len(late) == n else f"{len(late)} of its {n} cases"
        where = (
            f"C({last}), at {number(settled)} s"
            if n == 1
            else f"{count}, the last C({last}) at {number(settled)} s"
        )
        said.append(
            f"the {TAIL_WINDOW:g} s tail starts at t = {number(max(start, 0.0))} s, before "
            f"e_pos settles (within {SETTLING_BAND:g} m) in {where}"
        )
    return "; ".join(said)


def evaluate(cases: Mapping[str, ClaimCase]) -> list[ClaimResult]:
    """Every claim of docs/claims.md on these cases (keyed by the experiment's case id)."""
    results = []
    for claim in CLAIMS:
        unfit = {i: _unfit(i, cases.get(i)) for i in claim.needs}
        missing = {i: why for i, why in unfit.items() if why is not None}
        result = ClaimResult(claim.id, claim.paper, claim.test, claim.kind, NOT_APPLICABLE)
        if missing:
            result.note = "needs " + ", ".join(f"C({i}) ({why})" for i, why in missing.items())
        else:
            try:
                result.checks = claim.evaluate(cases)
            except KeyError as absent:
                result.note = _absent_note(absent.args[0], [cases[i] for i in claim.needs])
                results.append(result)
                continue
            ok = all(check.holds for check in result.checks)
            result.outcome = REPRODUCED if ok else NOT_REPRODUCED
            result.context = context(claim.needs, cases, claim.tail)
            options = [
                f"{option} in C({i})"
                for path in OPTION_PATHS
                for i in claim.needs
                for option in cases[i].options
                if option.startswith(f"{path} = ")
            ]
            if options:
                result.note = "run with non-default options: " + "; ".join(options)
        results.append(result)
    return results


def evaluate_claims(cases: Mapping[str, CaseData]) -> list[ClaimResult]:
    """Every claim of docs/claims.md on these recorded cases (keyed by case id)."""
    return evaluate({case_id: claim_case(case) for case_id, case in cases.items()})


# z of a two-sided 95 % interval: the 0.975 quantile of the standard normal.
Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval (low, high) of a proportion: k successes of n trials, at
    the level that `z` gives (95 % by default); (NaN, NaN) for n = 0.

    (k + z²/2) / (n + z²) ± z / (n + z²) · √(k (n − k) / n + z²/4)
    """
    if n == 0:
        return math.nan, math.nan
    centre = (k + z * z / 2) / (n + z * z)
    half = z / (n + z * z) * math.sqrt(k * (n - k) / n + z * z / 4)
    # The bounds are exactly 0 for k = 0 and 1 for k = n, where rounding would miss them.
    low = 0.0 if k == 0 else centre - half
    high = 1.0 if k == n else centre + half
    return low, high


@dataclass(frozen=True)
class World:
    """One world of a study (docs/studies.md) and its cases as the claims read them, by
    the experiment's case ids (`disturbed-neural-tnc`)."""

    id: str  # p0.s017
    point: int
    sample: int
    cases: dict[str, ClaimCase]


@dataclass(frozen=True)
class WorldClaim:
    """One claim in one world: a row of the long table world × claim."""

    world: str
    point: int
    sample: int
    result: ClaimResult


def evaluate_worlds(worlds: Sequence[World]) -> list[WorldClaim]:
    """Every claim in every world, world by world in the order given."""
    return [
        WorldClaim(world.id, world.point, world.sample, result)
        for world in worlds
        for result in evaluate(world.cases)
    ]


@dataclass(frozen=True)
class ClaimSummary:
    """One claim over the worlds of one sweep point.

    reproduced of worlds: k / N over the worlds where the claim could be evaluated;
    not_applicable: the worlds where it could not (a case missing or not `ok`), not in N;
    low, high: the 95 % Wilson score interval of k / N (NaN when N = 0); worst_world and
    worst_check: the evaluated world whose claim has the least margin (the least
    `Check.margin` of its checks: closest to failing, or failing by most), the first such
    world on a tie, and that check; note: why it was not applicable (the first such
    world's reason) and the worst world's note, if any.
    """

    point: int
    id: str
    kind: str
    reproduced: int
    worlds: int
    not_applicable: int
    low: float
    high: float
    worst_world: str | None
    worst_check: Check | None
    note: str
    context: str = ""  # in how many evaluated worlds the claim has a context, the first's

    @property
    def share(self) -> float:
        """k / N; NaN when no world could be evaluated."""
        return self.reproduced / self.worlds if self.worlds else math.nan


def summarize(claims: Sequence[WorldClaim]) -> list[ClaimSummary]:
    """Per sweep point (in order of first appearance) and claim (in the order of
    docs/claims.md): how many worlds reproduce it, with its Wilson interval and its
    worst world (`ClaimSummary`)."""
    groups: dict[tuple[int, str], list[WorldClaim]] = {}
    for item in claims:
        groups.setdefault((item.point, item.result.id), []).append(item)
    out = []
    for (point, claim_id), items in groups.items():
        evaluated = [item for item in items if item.result.outcome != NOT_APPLICABLE]
        skipped = [item for item in items if item.result.outcome == NOT_APPLICABLE]
        k = sum(item.result.outcome == REPRODUCED for item in evaluated)
        worst = min(evaluated, key=_claim_margin, default=None)
        notes = []
        if skipped:
            first = skipped[0]
            notes.append(
                f"not applicable in {len(skipped)} of {len(items)} worlds, first "
                f"{first.world}: {first.result.note}"
            )
        if worst is not None and worst.result.note:
            notes.append(f"{worst.world}: {worst.result.note}")
        read_with = [item for item in evaluated if item.result.context]
        said = (
            f"in {len(read_with)} of {len(evaluated)} worlds, first {read_with[0].world}: "
            f"{read_with[0].result.context}"
            if read_with
            else ""
        )
        out.append(
            ClaimSummary(
                point,
                claim_id,
                items[0].result.kind,
                k,
                len(evaluated),
                len(skipped),
                *wilson_interval(k, len(evaluated)),
                worst.world if worst else None,
                worst.result.worst_check() if worst else None,
                "; ".join(notes),
                said,
            )
        )
    return out


def _claim_margin(item: WorldClaim) -> float:
    check = item.result.worst_check()
    return check.margin if check is not None else math.inf
