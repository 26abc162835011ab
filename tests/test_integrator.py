"""`simulation.integrator: euler | rk4`: the plant's order under each, the option through a
real `panc run`, and the file's refusals.

The oracle's agreement with rk4 cases (one sampled and torque-limited) is in
tests/test_engine.py (the mixed batch).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import panc_here, run_refused, short_text
from test_engine import cases_of, paper_with

from panc_cli import Run
from panc_cli.engine.simulate import run_batch

DT = 1e-3  # s, the coarsest of the three steps
W = 100.0  # rad/s: d_v's frequency, fast enough for RK4's error to stand above rounding


def end_states(integrator: str, divisor: int) -> np.ndarray:
    """The plant's end state [x, y, theta, v_l, omega_a] (6, 5) of the six disturbed cases
    over 0.5 s at dt = DT / divisor, the controller every 10 ms, without friction."""
    data = paper_with(
        0.5,
        simulation={"dt": DT / divisor, "record_every": 500 * divisor, "integrator": integrator},
        grid={"scenario": ["disturbed"]},
        controllers={"sample_time": 0.01},
        disturbance={"f_s": [0.0, 0.0], "d_v": {"frequency": [W, W]}},
    )
    results = run_batch(cases_of(data))
    assert [r.status for r in results] == ["ok"] * 6
    return np.array([np.concatenate([r.signals["q"][-1], r.signals["v"][-1]]) for r in results])


@pytest.mark.parametrize(
    ("integrator", "order", "tolerance"), [("euler", 1, 0.1), ("rk4", 4, 0.5)]
)
def test_halving_dt_shrinks_the_plants_difference_by_2_to_the_order(
    integrator: str, order: int, tolerance: float
) -> None:
    """With the controller sampled at Ts = 10 ms in every run (so that it sees the plant at
    the same instants), no friction (its sign changes are not smooth) and d_v at 100 rad/s,
    the end states' differences d(dt) = |X(dt) - X(dt/2)| shrink by 2^p each halving, p the
    order: measured, 2.00 (1.996 ... 2.026) under euler and 16.00 (16.003 ... 16.004) under
    rk4 at dt = 1, 0.5, 0.25 ms. The tolerances (0.1 and 0.5) keep the neighbouring orders
    out (4 and 8, 32), and RK4 with d_v or its derivative read at the step's time, not the
    stage's, would be first order.
    """
    ends = {divisor: end_states(integrator, divisor) for divisor in (1, 2, 4)}
    first = np.abs(ends[1] - ends[2]).max(axis=1)
    second = np.abs(ends[2] - ends[4]).max(axis=1)
    ratios = first / second
    print(
        f"{integrator}: d(1 ms) = {first.max():.3e}, ratios {np.array2string(ratios, precision=4)}"
    )
    assert (second > 0).all()
    np.testing.assert_allclose(ratios, 2.0**order, rtol=0, atol=tolerance)


def test_rk4_through_the_command_moves_the_plant_only(tmp_path: Path) -> None:
    """`panc run --set simulation.integrator=rk4`: stored in each case's config; the paper's
    cases stay within 1e-3 of euler's over 1 s, and differ from them, while the first sample
    (before any plant step) is the same bit for bit."""
    (tmp_path / "e.yaml").write_text(short_text(1.0))
    paths = {}
    for integrator in ("euler", "rk4"):
        done = panc_here(
            "run",
            "e.yaml",
            "--set",
            f"simulation.integrator={integrator}",
            "--results-dir",
            integrator,
            cwd=tmp_path,
        )
        assert done.returncode == 0, done.stderr
        paths[integrator] = tmp_path / done.stdout.strip().splitlines()[-1]
    euler, rk4 = Run(paths["euler"]).cases(), Run(paths["rk4"]).cases()
    assert len(rk4) == 12
    for one, other in zip(rk4, euler, strict=True):
        assert one.config["parameters"]["simulation"]["integrator"] == "rk4"
        q, q_euler = one.signal("q").values, other.signal("q").values
        assert q[0].tobytes() == q_euler[0].tobytes(), one.id
        assert (q[1:] != q_euler[1:]).any(), one.id
        np.testing.assert_allclose(q, q_euler, rtol=0, atol=1e-3, err_msg=one.id)


BAD = {
    "a capital": ("Euler", "must be 'euler' or 'rk4' (got \"Euler\"); did you mean \"euler\"?"),
    "another method": ("rk45", "must be 'euler' or 'rk4' (got \"rk45\")"),
    "a number": ("4", "must be 'euler' or 'rk4' (got 4)"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_a_bad_integrator_is_refused_with_where_and_a_fix_and_nothing_is_written(
    name: str, tmp_path: Path
) -> None:
    """In the file: refused with the file, line and key path and the values allowed, exit
    2, no results file; given by --set, the --set is named instead of a line."""
    value, words = BAD[name]
    lines = short_text(1.0).splitlines()
    line = next(i for i, text in enumerate(lines) if text.startswith("  integrator:")) + 1
    lines[line - 1] = f"  integrator: {value}"
    (tmp_path / "e.yaml").write_text("\n".join(lines) + "\n")
    done = run_refused(tmp_path)
    where = f"e.yaml:{line}:3: simulation.integrator: {words}"
    assert where in done.stderr and "Traceback" not in done.stderr, done.stderr
    (tmp_path / "e.yaml").write_text(short_text(1.0))
    setting = f"simulation.integrator={value}"
    done = run_refused(tmp_path, "--set", setting, results="r")
    assert f"--set {setting}: simulation.integrator: {words}" in done.stderr, done.stderr
