"""`robot.torque_limit`: the plant receives tau clipped to [-tau_max, tau_max] (82)-(84),
recorded as `tau_applied`, through real `panc run`s of the paper's cases over 1 s; the
share of samples at the limit; the torque figure's limits; the file's refusals.

The oracle's agreement with a saturated case is in tests/test_engine.py (the mixed batch).
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import panc_here, run_refused, short_text

from panc_cli import Run
from panc_cli.engine.kernel import applied_torque
from panc_cli.metrics import AT_LIMIT, time_at_limit
from panc_cli.report.figures import plan_figures
from panc_cli.report.spec import Dash, Kind
from panc_cli.report.tables import load_report, metric_tables

LIMIT = (60.0, 0.3)  # N, N m: below every paper case's first peak (85 N, 0.39 N m and up)
LIMIT_SET = f"robot.torque_limit=[{LIMIT[0]}, {LIMIT[1]}]"


def test_the_clip_by_hand() -> None:
    """kernel.applied_torque, the law (82)-(84) reads tau through: within the limit tau,
    beyond it the limit of tau's sign; an infinite limit (none) gives tau, NaN too."""
    assert [applied_torque(tau, 3.0) for tau in (2.5, 3.0, 7.0, -3.0, -7.0, -0.0)] == [
        2.5,
        3.0,
        3.0,
        -3.0,
        -3.0,
        -0.0,
    ]
    assert applied_torque(-1e300, math.inf) == -1e300
    assert math.isnan(applied_torque(math.nan, 3.0))
    assert math.isnan(applied_torque(math.nan, math.inf))


def test_the_time_at_the_limit_by_hand() -> None:
    """A sample counts when the plant received less than the command: never without a
    limit, not even at a diverged case's NaN or infinite last torque."""
    tau = np.array([[1.0, -4.0], [3.0, 0.5], [np.nan, np.inf]])
    assert list(time_at_limit(tau, tau)) == [0.0, 0.0]
    applied = np.array([[1.0, -2.0], [2.0, 0.5], [np.nan, 2.0]])
    np.testing.assert_array_equal(time_at_limit(tau, applied), [1 / 3, 2 / 3])
    assert np.isnan(time_at_limit(np.zeros((0, 2)), np.zeros((0, 2)))).all()


def run(folder: Path, *args: str) -> Path:
    """`panc run e.yaml ARGS` in `folder` (the paper's cases over 1 s) into its results/;
    the results file written."""
    (folder / "e.yaml").write_text(short_text(1.0))
    done = panc_here("run", "e.yaml", *args, "--results-dir", "results", cwd=folder)
    assert done.returncode == 0, done.stderr
    return folder / done.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def limited(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run(tmp_path_factory.mktemp("limited"), "--set", LIMIT_SET)


@pytest.fixture(scope="module")
def unlimited(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run(tmp_path_factory.mktemp("unlimited"))


def test_the_stored_applied_torque_reaches_the_limit_and_never_passes_it(limited: Path) -> None:
    """Every case: |tau_applied| <= tau_max at every sample, = tau_max at some on each
    channel (the start's peak), and tau_applied is tau wherever tau is within the limit,
    else the limit of tau's sign; tau itself, the command, goes beyond it."""
    tau_max = np.array(LIMIT)
    cases = Run(limited).cases()
    assert len(cases) == 12
    for case in cases:
        assert case.config["parameters"]["robot"]["torque_limit"] == list(LIMIT)
        tau, applied = case.signal("tau").values, case.signal("tau_applied").values
        assert (np.abs(applied) <= tau_max).all(), case.id
        assert (np.abs(applied) == tau_max).any(axis=0).all(), case.id
        assert (np.abs(tau) > tau_max).any(axis=0).all(), case.id
        np.testing.assert_array_equal(applied, np.clip(tau, -tau_max, tau_max), err_msg=case.id)
        assert case.signal("tau_applied").units == ["N", "N m"]


def test_the_time_at_the_limit_is_the_share_of_samples_held_at_it(
    limited: Path, unlimited: Path
) -> None:
    """time_at_limit_k: the share of recorded samples with tau_applied,k != tau_k, between 0
    and 1 (unit "1"); 0 on both channels of every case without a limit."""
    seen: set[float] = set()
    for case in Run(limited).cases():
        held = case.signal("tau_applied").values != case.signal("tau").values
        shares = [case.metrics[name] for name in AT_LIMIT]
        np.testing.assert_array_equal(shares, held.mean(axis=0))
        assert all(0 < share <= 1 for share in shares), (case.id, shares)
        seen.update(shares)
    assert min(seen) < 0.5 and max(seen) == 1.0  # disturbed TNC is at the limit throughout
    for case in Run(unlimited).cases():
        assert [case.metrics[name] for name in AT_LIMIT] == [0.0, 0.0], case.id
        tau, applied = case.signal("tau").values, case.signal("tau_applied").values
        assert applied.tobytes() == tau.tobytes(), case.id


def test_the_torque_figure_draws_the_limits_dashed_only_where_set(
    limited: Path, unlimited: Path
) -> None:
    """Each panel of a torque figure (both channels, whole and zoomed) has +-tau_k,max as
    dashed horizontal lines, named once in the legend, and its caption says so; without a
    limit the figure has no horizontal line and its caption no word of one."""
    for path, lines in ((limited, True), (unlimited, False)):
        torques = [f for f in plan_figures(load_report(path).groups).figures if "torques" in f.id]
        assert len(torques) == 4  # a group each: nominal or disturbed x KNC plain or neural
        for planned in torques:
            assert ("torque limits" in planned.caption) is lines, planned.caption
            panels = planned.spec().panels
            assert len(panels) == 4
            for k, panel in enumerate(panels):
                drawn = [s for s in panel.series if s.kind == Kind.HLINE]
                if not lines:
                    assert drawn == []
                    continue
                assert sorted(float(s.y) for s in drawn) == [-LIMIT[k % 2], LIMIT[k % 2]]
                assert all(s.dash == Dash.DASHED for s in drawn)
                assert [s.label.text for s in drawn if s.label] == ["torque limit"]


def test_the_report_tables_the_time_at_the_limit_only_with_a_limit(
    limited: Path, unlimited: Path
) -> None:
    def columns(path: Path) -> set[str]:
        return {name for table in metric_tables(load_report(path)) for name in table.columns}

    assert set(AT_LIMIT) <= columns(limited)
    assert not set(AT_LIMIT) & columns(unlimited)


def test_a_file_without_the_new_metrics_and_signal_still_reads(
    unlimited: Path, tmp_path: Path
) -> None:
    """A file written before the limit existed has neither tau_applied nor the time at a
    limit (crafted here from a run, with h5py): its metrics read without them, and its
    report tables none."""
    old = tmp_path / "results" / unlimited.name
    old.parent.mkdir()
    shutil.copy(unlimited, old)
    with h5py.File(old, "r+") as file:
        table = file["cases"]
        for name in AT_LIMIT:
            del table[name]
        table.attrs["columns"] = json.dumps(
            [c for c in json.loads(table.attrs["columns"]) if c not in AT_LIMIT]
        )
        table.attrs["metrics"] = json.dumps(
            [c for c in json.loads(table.attrs["metrics"]) if c not in AT_LIMIT]
        )
        for grid in file["grids"].values():
            del grid["tau_applied"]
    done = panc_here("query", "metrics", str(old), "-m", "*")
    assert done.returncode == 0, done.stderr
    assert "rms_e_pos" in done.stdout and "time_at_limit" not in done.stdout
    (case, *_) = Run(old).cases()
    assert "tau_applied" not in case.signal_names() and not set(AT_LIMIT) & set(case.metrics)
    assert not set(AT_LIMIT) & {n for t in metric_tables(load_report(old)) for n in t.columns}


BAD = {
    "negative": ("[60.0, -0.3]", "robot.torque_limit.1: must be greater than 0 (got -0.3)"),
    "zero": ("[0, 0.3]", "robot.torque_limit.0: must be greater than 0 (got 0)"),
    "one value": ("[60.0]", "robot.torque_limit: too few values: got 1 ([60.0])"),
    "three values": ("[60.0, 0.3, 2.0]", "robot.torque_limit: "),
    "a number": ("60.0", "robot.torque_limit: must be a valid tuple (got 60.0)"),
    "a word": ("[60.0, big]", 'robot.torque_limit.1: must be a valid number (got "big")'),
    "infinite": ("[.inf, 0.3]", "robot.torque_limit.0: must be a finite number (got inf)"),
}
FIX = "write [tau_1max, tau_2max] (N, N m), each above 0, or null for no limit"


@pytest.mark.parametrize("name", sorted(BAD))
def test_a_bad_limit_is_refused_with_where_and_a_fix_and_nothing_is_written(
    name: str, tmp_path: Path
) -> None:
    """In the file: refused with the file, line and key path and the fix, exit 2, no
    results file; given by --set, the --set is named instead of a line."""
    value, words = BAD[name]
    lines = short_text(1.0).splitlines()
    line = next(i for i, text in enumerate(lines) if text.startswith("  v0: ")) + 2
    lines.insert(line - 1, f"  torque_limit: {value}")  # after robot.v0
    text = "\n".join(lines) + "\n"
    (tmp_path / "e.yaml").write_text(text)
    done = run_refused(tmp_path)
    assert f"e.yaml:{line}:" in done.stderr and words in done.stderr, done.stderr
    assert FIX in done.stderr and "Traceback" not in done.stderr
    (tmp_path / "e.yaml").write_text(short_text(1.0))
    done = run_refused(tmp_path, "--set", f"robot.torque_limit={value}", results="r")
    assert f"--set robot.torque_limit={value}: {words}" in done.stderr, done.stderr


def test_null_is_no_limit(unlimited: Path, tmp_path: Path) -> None:
    """`torque_limit: null` is the default: the same signals, bit for bit."""
    written = run(tmp_path, "--set", "robot.torque_limit=null")
    for case, default in zip(Run(written).cases(), Run(unlimited).cases(), strict=True):
        assert case.config["parameters"]["robot"]["torque_limit"] is None
        for name in default.signal_names():
            assert case.signal(name).values.tobytes() == default.signal(name).values.tobytes()
