"""The paper's claims made measurable (docs/claims.md), evaluated on recorded cases.

Each claim is a list of checks; a check compares one measured number with a threshold.
A claim is reproduced when every check holds, not applicable when a case it needs is
missing or did not end `ok`.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from panc_cli.metrics import CaseData, e_pos, tail_mask, total_variation, true_inertia
from panc_cli.signals import BY_NAME
from panc_cli.vocabulary import KNC_VARIANTS, TORQUES, is_paper_case, paper_id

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
        return not np.isnan(self.measured) and _OPS[self.op](self.measured, self.threshold)


@dataclass
class ClaimResult:
    id: str
    paper: str
    test: str
    kind: str  # asserted | reported
    outcome: str
    checks: list[Check] = field(default_factory=list)
    note: str = ""


@dataclass(frozen=True)
class _Claim:
    id: str
    paper: str
    test: str
    kind: str
    needs: tuple[str, ...]
    evaluate: Callable[[Mapping[str, CaseData]], list[Check]]


def _ratio(a: float, b: float) -> float:
    """a / b, with a / 0 = inf (or NaN for 0 / 0), so that a check can say so."""
    if b == 0:
        return float("nan") if a == 0 else float("inf")
    return a / b


def _tail(case: CaseData, name: str) -> np.ndarray:
    return case.signals[name][tail_mask(case.time)]


def _mean_e_pos(case: CaseData) -> float:
    return float(np.mean(e_pos(case.signals)[tail_mask(case.time)]))


def _mean(case: CaseData, name: str, k: int) -> float:
    return float(np.mean(_tail(case, name)[:, k]))


def _mean_abs(case: CaseData, name: str, k: int) -> float:
    return float(np.mean(np.abs(_tail(case, name)[:, k])))


def _f_s(case: CaseData) -> tuple[float, float]:
    return tuple(case.config["parameters"]["disturbance"]["f_s"])  # type: ignore[return-value]


def _total_variation(case: CaseData) -> float:
    """tv_tau_1 + tv_tau_2: the torques' total variation per second."""
    return float(np.sum(total_variation(case.time, case.signals["tau"])))


def _inertia_error(case: CaseData, k: int) -> float:
    """|H_hat_kk(final) - H_kk| / H_kk, with H = diag(m, I) of the case's robot."""
    true = true_inertia(case)[k]
    return abs(float(case.signals["H_hat"][-1, k]) - true) / true


NOMINAL = tuple(paper_id("nominal", neural, t) for neural in (False, True) for t in TORQUES)


def _p1(c: Mapping[str, CaseData]) -> list[Check]:
    checks = []
    for i in NOMINAL:
        checks.append(Check(f"mean e_pos of C({i}), m", _mean_e_pos(c[i]), "<=", 0.005))
        checks.append(Check(f"mean |e_theta| of C({i}), rad", _mean_abs(c[i], "e", 2), "<=", 0.01))
    return checks


def _p2(c: Mapping[str, CaseData]) -> list[Check]:
    checks = []
    for t in ("ctc", "nnc", "tnc"):
        i = f"nominal-neural-{t}"
        for k in (0, 1):
            value = abs(_mean(c[i], "P_hat_v", k))
            checks.append(Check(f"|mean P_hat_v{k + 1}| of C({i})", value, "<=", 0.01))
    for i in ("nominal-plain-tnc", "nominal-neural-tnc"):
        for k in (0, 1):
            value = abs(_mean(c[i], "P_hat_s", k))
            checks.append(Check(f"|mean P_hat_s{k + 1}| of C({i})", value, "<=", 0.05))
    return checks


def _p3(c: Mapping[str, CaseData]) -> list[Check]:
    i = "disturbed-plain-ctc"
    case = c[i]
    sigma1, sigma2 = _mean_abs(case, "sigma", 0), _mean_abs(case, "sigma", 1)
    return [
        Check(f"mean e_pos of C({i}), m", _mean_e_pos(case), ">=", 0.05),
        Check(f"|mean e_c2| of C({i}), rad/s", abs(_mean(case, "e_c", 1)), ">=", 0.1),
        Check(f"|mean e_c1| of C({i}), m/s", abs(_mean(case, "e_c", 0)), "<=", 0.05),
        Check(
            f"mean |sigma2| / mean |sigma1| of C({i})",
            _ratio(sigma2, sigma1),
            ">=",
            10.0,
        ),
    ]


def _p4(c: Mapping[str, CaseData]) -> list[Check]:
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


def _p5(c: Mapping[str, CaseData]) -> list[Check]:
    ratio = _ratio(_mean_e_pos(c["disturbed-neural-ctc"]), _mean_e_pos(c["disturbed-plain-ctc"]))
    return [
        Check(
            "mean e_pos of C(disturbed-neural-ctc) / that of C(disturbed-plain-ctc)",
            ratio,
            "<=",
            0.1,
        )
    ]


def _p6(c: Mapping[str, CaseData]) -> list[Check]:
    return [
        Check(
            f"mean e_pos of C(disturbed-neural-{t}), m",
            _mean_e_pos(c[f"disturbed-neural-{t}"]),
            "<=",
            0.005,
        )
        for t in ("ctc", "nnc", "tnc")
    ]


def _p7(c: Mapping[str, CaseData]) -> list[Check]:
    case = c["disturbed-neural-ctc"]
    e_c2 = _mean(case, "e_c", 1)
    residual = abs(_mean(case, "P_hat_v", 1) + e_c2)
    return [
        Check(
            "|mean P_hat_v2 + mean e_c2| / |mean e_c2| of C(disturbed-neural-ctc)",
            _ratio(residual, abs(e_c2)),
            "<=",
            0.05,
        )
    ]


def _p8(c: Mapping[str, CaseData]) -> list[Check]:
    checks = []
    for i in ("disturbed-plain-tnc", "disturbed-neural-tnc"):
        f_s = _f_s(c[i])
        for k in (0, 1):
            value = _ratio(abs(abs(_mean(c[i], "P_hat_s", k)) - f_s[k]), f_s[k])
            checks.append(
                Check(
                    f"||mean P_hat_s{k + 1}| - f_s{k + 1}| / f_s{k + 1} of C({i})",
                    value,
                    "<=",
                    0.2,
                )
            )
    return checks


def _r1(c: Mapping[str, CaseData]) -> list[Check]:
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


def _r2(c: Mapping[str, CaseData]) -> list[Check]:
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


def _r3(c: Mapping[str, CaseData]) -> list[Check]:
    i = "disturbed-plain-nnc"
    return [
        Check(f"relative error of final H_hat11 of C({i})", _inertia_error(c[i], 0), ">", 0.25),
        Check(f"relative error of final H_hat22 of C({i})", _inertia_error(c[i], 1), "<=", 0.25),
    ]


def _r4(c: Mapping[str, CaseData]) -> list[Check]:
    i = "disturbed-plain-tnc"
    return [
        Check(f"relative error of final H_hat11 of C({i})", _inertia_error(c[i], 0), "<=", 0.25),
        Check(f"relative error of final H_hat22 of C({i})", _inertia_error(c[i], 1), ">", 0.25),
    ]


def _r5(c: Mapping[str, CaseData]) -> list[Check]:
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
           "C(nominal-plain-nnc): final H_hat11 and H_hat22 within 10 % of 22.9644 and 0.4732",
           "reported", ("nominal-plain-nnc",), _r1),
    _Claim("R2", "4.1, Figs. 10, 12: TNC estimates stay close to the true inertia",
           "C(nominal-{plain,neural}-tnc): final H_hat within 10 %",
           "reported", ("nominal-plain-tnc", "nominal-neural-tnc"), _r2),
    _Claim("R3", "4.2, Fig. 26: under disturbance NNC's H_hat11 drifts away, H_hat22 approaches",
           "C(disturbed-plain-nnc): H_hat11 off by > 25 %, H_hat22 within 25 %",
           "reported", ("disturbed-plain-nnc",), _r3),
    _Claim("R4", "4.2, Fig. 27: under disturbance TNC's H_hat11 approaches, H_hat22 drifts away",
           "C(disturbed-plain-tnc): H_hat11 within 25 %, H_hat22 off by > 25 %",
           "reported", ("disturbed-plain-tnc",), _r4),
    _Claim("R5", "4.2, Fig. 15: Control 2 chatters more than Controls 1 and 3",
           "over the whole run, tv_tau_1 + tv_tau_2 of C(disturbed-plain-nnc) exceeds that of "
           "C(disturbed-plain-ctc) and of C(disturbed-plain-tnc)",
           "reported", ("disturbed-plain-ctc", "disturbed-plain-nnc", "disturbed-plain-tnc"),
           _r5),
)  # fmt: skip

# Options of docs/model.md whose non-default value changes what a claim measures.
DEFAULT_OPTIONS = {
    ("disturbance", "sensors_see_disturbance"): True,
    ("controllers", "knc", "on_singular"): "stop",
    ("controllers", "knc", "network", "layout"): "diagonal",
    ("controllers", "tnc", "inertia_network", "layout"): "diagonal",
    ("controllers", "tnc", "robust_network", "layout"): "diagonal",
    ("simulation", "integrator"): "euler",
    ("trajectory", "kind"): "figure_eight",
}


def _unfit(case_id: str, case: CaseData | None) -> str | None:
    """Why C(case_id) cannot serve a claim, or None: missing, not ok, or another kind of
    case under a paper id (a custom case may take any free id)."""
    if case is None:
        return "missing"
    if case.status != "ok":
        return case.status
    c = case.config
    if not is_paper_case(case_id, c.get("scenario"), c.get("knc_neural"), c.get("torque")):
        return "not the paper's case of that name"
    return None


def _non_default_options(cases: list[CaseData]) -> list[str]:
    found = []
    for path, default in DEFAULT_OPTIONS.items():
        for case in cases:
            value = case.config.get("parameters", {})
            for part in path:
                value = value.get(part, default) if isinstance(value, dict) else default
            if value != default:
                found.append(f"{'.'.join(path)} = {value} in C({case.case_id})")
    return found


def evaluate_claims(cases: Mapping[str, CaseData]) -> list[ClaimResult]:
    """Every claim of docs/claims.md on these cases (keyed by case id)."""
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
            except KeyError as absent:  # a study keeps the signals of its `store` only
                if absent.args[0] not in BY_NAME:
                    raise
                result.note = f"needs the signal {absent.args[0]}, which the run did not keep"
                results.append(result)
                continue
            ok = all(check.holds for check in result.checks)
            result.outcome = REPRODUCED if ok else NOT_REPRODUCED
            options = _non_default_options([cases[i] for i in claim.needs])
            if options:
                result.note = "run with non-default options: " + "; ".join(options)
        results.append(result)
    return results
