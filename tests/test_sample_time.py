"""`controllers.sample_time`: the controller runs at t = j Ts and holds its values, the
torque among them, between samples, while the plant advances every dt; through real
`panc run`s of the paper's cases over 1 s, and the file's refusals.

The oracle's agreement with sampled cases (one torque-limited) is in tests/test_engine.py
(the mixed batch).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import assert_chunks_make_one_run, panc_here, run_refused, short_text

from panc_cli import Run
from panc_cli.config import parse_experiment
from panc_cli.signals import SIGNALS

TS, DT = 0.01, 0.001  # s: the controller every 10th step
M = 10
# What the controller computes at a sample, held until the next; and the plant's own.
HELD = ("q_r", "e", "z_tilde", "sigma", "sigma_star", "v_c", "e_c", "tau", "tau_applied")
PLANT = ("q", "v")
SIGNAL_NAMES = {signal.name for signal in SIGNALS}


def run(folder: Path, *args: str) -> Path:
    """`panc run e.yaml ARGS` in `folder` (the paper's cases over 1 s, every step
    recorded) into its results/; the results file written."""
    folder.mkdir(exist_ok=True)
    (folder / "e.yaml").write_text(
        short_text(1.0).replace("record_every: 10 ", "record_every: 1 ")
    )
    done = panc_here("run", "e.yaml", *args, "--results-dir", "results", cwd=folder)
    assert done.returncode == 0, done.stderr
    return folder / done.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def sampled(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run(tmp_path_factory.mktemp("sampled"), "--set", f"controllers.sample_time={TS}")


def test_tau_is_held_between_samples_and_the_plant_moves_every_step(sampled: Path) -> None:
    """Every case, every step recorded: tau, tau_applied and the controller's other values
    change only at the steps k = 10 j (t = j Ts), and do change at most of them; the
    posture and velocity change within each 10 ms."""
    cases = Run(sampled).cases()
    assert len(cases) == 12
    for case in cases:
        assert case.config["parameters"]["controllers"]["sample_time"] == TS
        time = case.signal("tau").time
        np.testing.assert_allclose(time, np.arange(1001) * DT, rtol=0, atol=1e-12)
        sample = np.arange(1, 1001) % M == 0  # row k + 1 starts a sample
        for name in HELD:
            values = case.signal(name).values
            changed = (np.diff(values, axis=0) != 0).any(axis=1)
            assert not changed[~sample].any(), (case.id, name)
            if name in ("tau", "tau_applied", "e_c", "v_c"):
                assert changed[sample].mean() > 0.9, (case.id, name)
        for name in PLANT:
            moved = (np.diff(case.signal(name).values, axis=0) != 0).any(axis=1)
            assert moved[~sample].mean() > 0.9, (case.id, name)


def test_the_backward_differences_are_over_ts(sampled: Path) -> None:
    """sigma_dot at a sample is (sigma - sigma of the sample before) / Ts, to the bit of
    the kernel's own division; zero at t = 0."""
    for case in Run(sampled).cases():
        for name in ("sigma", "sigma_star"):
            values = case.signal(name).values[::M]
            rate = case.signal(f"{name}_dot").values[::M]
            np.testing.assert_array_equal(rate[0], [0.0, 0.0])
            np.testing.assert_array_equal(rate[1:], (values[1:] - values[:-1]) / (M * DT))


def test_ts_equal_to_dt_is_the_default_bit_for_bit(tmp_path: Path) -> None:
    """sample_time: 0.001 (= dt) runs the controller at every step: every stored signal
    of every case (each grid's datasets, docs/results.md) is the default's, byte for
    byte."""
    default = run(tmp_path / "default")
    every = run(tmp_path / "every", "--set", f"controllers.sample_time={DT}")
    with h5py.File(default, "r") as one, h5py.File(every, "r") as other:
        assert list(one["grids"]) == list(other["grids"])
        compared = 0
        for grid in one["grids"]:
            a, b = one["grids"][grid], other["grids"][grid]
            assert sorted(a) == sorted(b)
            for name in a:
                assert a[name][()].tobytes() == b[name][()].tobytes(), (grid, name)
                compared += name in SIGNAL_NAMES
        assert compared == 19 + 19 + 21  # a grid a torque law; TNC adds s and P_hat_s


def test_a_sampled_run_in_many_chunks_is_the_run_of_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """Chunks of a few steps start between samples (Ts = 7 dt): the held values are in the
    robot's state, so the run is that of one chunk, bit for bit."""
    text = (
        "name: chunks\nsimulation: {duration: 0.3, record_every: 1}\n"
        "controllers: {sample_time: 0.007}\n"
        "grid: {scenario: [disturbed], knc: [neural], torque: [ctc, nnc, tnc]}\n"
    )
    cases = parse_experiment(text, "chunks.yaml").cases
    assert_chunks_make_one_run(cases, monkeypatch, every=7)


BAD = {
    "not a multiple": (
        "0.0025",
        "controllers.sample_time: 0.0025 s is not a multiple of simulation.dt = 0.001 s; "
        "use 0.002 or 0.003",
    ),
    "shorter than dt": (
        "0.0005",
        "controllers.sample_time: 0.0005 s is shorter than simulation.dt = 0.001 s; "
        "use 0.001 (every step) or a multiple of it",
    ),
    "longer than the run": (
        "2.0",
        "controllers.sample_time: 2 s is longer than simulation.duration = 1 s; "
        "make it at most the duration",
    ),
    "zero": ("0", "controllers.sample_time: must be greater than 0 (got 0)"),
    "negative": ("-0.01", "controllers.sample_time: must be greater than 0 (got -0.01)"),
    "a word": ("fast", 'controllers.sample_time: must be a valid number (got "fast")'),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_a_bad_sample_time_is_refused_with_where_and_a_fix_and_nothing_is_written(
    name: str, tmp_path: Path
) -> None:
    """In the file: refused with the file, line and key path and the fix, exit 2, no
    results file; given by --set, the --set is named instead of a line."""
    value, words = BAD[name]
    lines = short_text(1.0).splitlines()
    line = lines.index("controllers:") + 2
    lines.insert(line - 1, f"  sample_time: {value}")
    (tmp_path / "e.yaml").write_text("\n".join(lines) + "\n")
    done = run_refused(tmp_path)
    assert f"e.yaml:{line}:" in done.stderr and words in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    (tmp_path / "e.yaml").write_text(short_text(1.0))
    setting = f"controllers.sample_time={value}"
    done = run_refused(tmp_path, "--set", setting, results="r")
    assert f"--set {setting}: {words}" in done.stderr, done.stderr
