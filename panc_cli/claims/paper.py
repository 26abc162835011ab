"""The paper's claims P1-P8 and R1-R5 (docs/claims.md): the cases each needs, its checks."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from panc_cli.claims.outcome import Check
from panc_cli.claims.quantities import ClaimCase
from panc_cli.vocabulary import KNC_VARIANTS, PAPER_TORQUES, paper_id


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
