"""`sensors.noise` and `sensors.seed`: the controller measures v_m + n_v and q + n_q, the
noise drawn at each control sample by Philox4x64-10 and held until the next; `v` records
the measured velocity, `q` the true posture, `q_measured` the measured one.

The generator's words against NumPy's Philox, its normals' moments over 10^6 draws, the
noise in stored signals of real `panc run`s, its reproduction (chunked, resumed, in a
study's worlds) and the file's refusals. The oracle's agreement with noisy cases, and a
robot alone against a batch of 1000 on 1 and 2 threads, are in tests/test_engine.py.
"""

from __future__ import annotations

import math
import shutil
import signal
from pathlib import Path

import h5py
import numpy as np
import pytest
from conftest import assert_chunks_make_one_run, panc_here, run_refused, short_text
from rich.console import Console

from panc_cli import Run, interrupts, runner
from panc_cli.config import parse_experiment
from panc_cli.engine import kernel
from panc_cli.engine.simulate import run_batch
from panc_cli.runner import RunInterrupted, run_experiment

WORD = 2**64
DT, TS, M = 0.001, 0.01, 10  # s, s, Ts / dt: the controller every 10th step
VELOCITY, POSTURE = (0.01, 0.02), (0.0005, 0.0005, 0.001)  # m/s, rad/s; m, m, rad
NOISE = f"sensors.noise={{velocity: {list(VELOCITY)}, posture: {list(POSTURE)}}}"
TOLERANCE = 5  # standard errors: a true mean or deviation lies farther 1 time in 1.7 million


def numpy_words(key: tuple[int, int], counter: tuple[int, int, int, int]) -> list[int]:
    """The Philox4x64-10 block of `counter` under `key` from NumPy's bit generator, which
    adds one to its 256-bit counter before each block: it starts from the one before."""
    before = (sum(word << (64 * i) for i, word in enumerate(counter)) - 1) % 2**256
    generator = np.random.Philox(
        key=np.array(key, dtype=np.uint64),
        counter=np.array([(before >> (64 * i)) % WORD for i in range(4)], dtype=np.uint64),
    )
    return [int(word) for word in generator.random_raw(4)]


def kernel_words(key: tuple[int, int], counter: tuple[int, int, int, int]) -> list[int]:
    words = kernel.philox(*(np.uint64(w) for w in counter), *(np.uint64(k) for k in key))
    return [int(word) for word in words]


def test_the_kernels_philox_is_numpys() -> None:
    """kernel.philox gives NumPy's words for the extremes of key and counter (0, 2^64 - 1),
    counters whose start NumPy reaches through a carry or borrow across words, and 300
    random keys and counters; a word in uint64, never a float."""
    top = WORD - 1
    extremes = [(0, 0), (top, 0), (0, top), (top, top), (2**63, 1)]
    counters = [(0, 0, 0, 0), (top, top, top, top), (0, 1, 0, 0), (0, 0, 0, 1), (top, 0, 0, 0)]
    cases = [(key, counter) for key in extremes for counter in counters]
    rng = np.random.default_rng(27)
    for _ in range(300):
        key = tuple(int(w) for w in rng.integers(WORD, size=2, dtype=np.uint64))
        counter = tuple(int(w) for w in rng.integers(WORD, size=4, dtype=np.uint64))
        cases.append((key, counter))
    for key, counter in cases:
        assert kernel_words(key, counter) == numpy_words(key, counter), (key, counter)
    high, low = kernel.mulhilo(np.uint64(top), np.uint64(top))  # (2^64 - 1)^2
    assert (int(high), int(low)) == divmod(top * top, WORD)


def test_a_uniform_is_strictly_inside_0_1() -> None:
    """The extreme words give 2^-54 and 1 - 2^-54: a logarithm of each is finite."""
    assert kernel.uniform(np.uint64(0)) == 2.0**-54
    assert kernel.uniform(np.uint64(WORD - 1)) == 1 - 2.0**-54
    z = kernel.box_muller(2.0**-54, 0.25)
    assert z[0] == pytest.approx(0.0, abs=1e-15) and z[1] == pytest.approx(
        math.sqrt(108 * math.log(2))
    )


def test_the_noise_has_its_deviations_over_a_million_draws() -> None:
    """2 x 10^5 control samples, 5 channels: 10^6 normals. Each channel's mean is within
    TOLERANCE standard errors (std / sqrt(N)) of 0 and its standard deviation within
    TOLERANCE of its own (std / sqrt(2 N)); channels and successive samples are
    uncorrelated to TOLERANCE / sqrt(N). Measured: every statistic within 1.50 errors."""
    std = np.array([0.5, 1.0, 2.0, 3.0, 4.0])
    N = 200_000
    n = np.array([kernel.sensor_noise(np.uint64(2**63 + 5), j, std) for j in range(N)])
    worst = 0.0
    for c in range(5):
        errors = (
            n[:, c].mean() / (std[c] / math.sqrt(N)),
            (n[:, c].std() - std[c]) / (std[c] / math.sqrt(2 * N)),
        )
        worst = max(worst, *map(abs, errors))
        lag = np.corrcoef(n[1:, c], n[:-1, c])[0, 1] * math.sqrt(N)
        worst = max(worst, abs(lag))
    correlations = np.corrcoef(n.T)[np.triu_indices(5, 1)] * math.sqrt(N)
    worst = max(worst, *np.abs(correlations))
    print(f"worst of the noise's statistics: {worst:.2f} standard errors")
    assert worst < TOLERANCE


def run(folder: Path, duration: float, *args: str) -> Path:
    """`panc run e.yaml ARGS` in `folder` (the paper's cases over `duration` s, every step
    recorded) into its results/; the results file written."""
    folder.mkdir(exist_ok=True)
    text = short_text(duration).replace("record_every: 10 ", "record_every: 1 ")
    (folder / "e.yaml").write_text(text)
    done = panc_here("run", "e.yaml", *args, "--results-dir", "results", cwd=folder)
    assert done.returncode == 0, done.stderr
    return folder / done.stdout.strip().splitlines()[-1]


@pytest.fixture(scope="module")
def noisy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The paper's cases over 3 s with noise, the controller every 10 ms."""
    folder = tmp_path_factory.mktemp("noisy")
    return run(folder, 3.0, "--set", NOISE, "--set", f"controllers.sample_time={TS}")


def true_velocity(q: np.ndarray, dt: float) -> np.ndarray:
    """[v_l, omega_a] (N - 1, 2) of the Euler steps of a posture recorded at every step,
    q_(k+1) = q_k + dt [u cos theta, u sin theta, omega] (1): the velocity the sensors see
    without noise (the nominal scenario's v, the disturbed one's v + d_v)."""
    dq = np.diff(q, axis=0) / dt
    theta = q[:-1, 2]
    return np.column_stack([dq[:, 0] * np.cos(theta) + dq[:, 1] * np.sin(theta), dq[:, 2]])


def test_the_stored_noise_is_held_between_samples_with_its_deviations(noisy: Path) -> None:
    """In each of the twelve cases (whose sensors see the velocity u that moves the robot):
    q_measured - q and v minus the true velocity (from q's own Euler steps) change only
    at the samples k = 10 j, to rounding, and over the run's 300 samples have the
    deviations given: mean within TOLERANCE standard errors of 0, the standard deviation
    within TOLERANCE of its own."""
    checked = 0
    for case in Run(noisy).cases():
        sensors = case.config["parameters"]["sensors"]
        assert sensors == {
            "noise": {"velocity": list(VELOCITY), "posture": list(POSTURE)},
            "seed": 0,
        }
        q = case.signal("q").values
        n_q = case.signal("q_measured").values - q
        n_v = case.signal("v").values[:-1] - true_velocity(q, DT)
        for n, std in ((n_q, POSTURE), (n_v, VELOCITY)):
            n = n[: len(n_v)]
            within = np.arange(1, len(n)) % M != 0  # row k + 1 is in row k's period
            np.testing.assert_allclose(n[1:][within], n[:-1][within], rtol=0, atol=1e-9)
            samples = n[::M]
            N = len(samples)
            assert N == 300
            np.testing.assert_array_less(
                np.abs(samples.mean(axis=0)), TOLERANCE * np.array(std) / math.sqrt(N)
            )
            np.testing.assert_array_less(
                np.abs(samples.std(axis=0) - std), TOLERANCE * np.array(std) / math.sqrt(2 * N)
            )
        checked += 1
    assert checked == 12


def test_no_noise_is_the_default_bit_for_bit() -> None:
    """Deviations of zero, any seed: the paper's cases over 0.3 s are the default's, every
    signal byte for byte, and q_measured is q's bytes (a copy, -0.0 kept)."""
    text = short_text(0.3)
    default = run_batch(parse_experiment(text, "e.yaml").cases)
    zero = "sensors.noise={velocity: [0, 0], posture: [0.0, 0, 0]}"
    quiet = run_batch(parse_experiment(text, "e.yaml", sets=[zero, "sensors.seed=99"]).cases)
    for one, other in zip(default, quiet, strict=True):
        assert not other.case.parameters.sensors.noisy
        for name, values in one.signals.items():
            assert values.tobytes() == other.signals[name].tobytes(), name
        assert one.signals["q_measured"].tobytes() == one.signals["q"].tobytes()


def noisy_text(duration: float, seed: int, sample_time: float = DT) -> str:
    return (
        f"name: noisy\nsimulation: {{duration: {duration}, record_every: 1}}\n"
        f"sensors: {{noise: {{velocity: [0.01, 0.02], posture: [0.0002, 0.0002, 0.0005]}}, "
        f"seed: {seed}}}\ncontrollers: {{sample_time: {sample_time}}}\n"
        "grid: {scenario: [disturbed], knc: [neural], torque: [ctc, nnc, tnc]}\n"
    )


def test_a_noisy_run_in_many_chunks_is_the_run_of_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """Chunks of a few steps start between samples (Ts = 7 dt): the held noise is in the
    robot's state, so the run is that of one chunk, bit for bit."""
    cases = parse_experiment(noisy_text(0.3, 2**64 - 1, 0.007), "chunks.yaml").cases
    assert_chunks_make_one_run(cases, monkeypatch, every=7)


def test_two_seeds_give_different_noise() -> None:
    """Seeds 1 and 2: the noise differs at every sample and on every channel."""
    one, two = (
        run_batch(parse_experiment(noisy_text(0.2, seed), "e.yaml").cases[:1])[0]
        for seed in (1, 2)
    )
    noise = [r.signals["q_measured"] - r.signals["q"] for r in (one, two)]
    assert (noise[0] != noise[1]).all()
    assert (one.signals["e_c"][1:] != two.signals["e_c"][1:]).all()


def test_a_resumed_run_has_the_noise_of_an_uninterrupted_one(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """A run stopped after its first batch (one case a batch), then resumed: every case's
    signals are those of a run that was never stopped, bit for bit."""
    experiment = parse_experiment(noisy_text(0.2, 12345), "e.yaml")
    quiet = Console(stderr=True, quiet=True)
    whole = run_experiment(experiment, experiment.cases, tmp_path / "whole", console=quiet).path
    monkeypatch.setattr(runner, "MAX_BATCH", 1)
    written: list[int] = []
    write_batch, real_check = runner.RunWriter.write_batch, interrupts.check

    def counted(self: runner.RunWriter, records: list) -> None:
        write_batch(self, records)
        written.append(len(records))

    def stop_after_the_first_batch() -> None:
        if written:
            raise interrupts.Interrupted(signal.SIGINT)
        real_check()

    monkeypatch.setattr(runner.RunWriter, "write_batch", counted)
    monkeypatch.setattr(interrupts, "check", stop_after_the_first_batch)
    with pytest.raises(RunInterrupted) as stopped:
        run_experiment(experiment, experiment.cases, tmp_path / "resumed", console=quiet)
    partial = stopped.value.path
    assert len(Run(partial).cases()) == 1
    monkeypatch.setattr(interrupts, "check", real_check)
    resumed = run_experiment(
        experiment, experiment.cases, tmp_path / "resumed", resume=str(partial), console=quiet
    ).path
    for one, other in zip(Run(whole).cases(), Run(resumed).cases(), strict=True):
        assert one.id == other.id and one.attrs["status"] == "ok"
        for name in one.signal_names():
            assert one.signal(name).values.tobytes() == other.signal(name).values.tobytes()


STUDY = """name: worlds
simulation: {{duration: 0.2, record_every: 5}}
sensors: {{noise: {{velocity: [0.01, 0.02], posture: [0.001, 0.001, 0.002]}}}}
grid: {{scenario: [nominal], knc: [plain], torque: [ctc, tnc]}}
overrides:
  nominal-plain-tnc: {{sensors: {{noise: {{velocity: [0, 0], posture: [0, 0, 0]}}}}}}
study: {{samples: {samples}, seed: 2027, store: [q, q_measured, v]}}
"""


def study_run(folder: Path, samples: int) -> Run:
    folder.mkdir()
    (folder / "e.yaml").write_text(STUDY.format(samples=samples))
    done = panc_here("run", "e.yaml", "--results-dir", "results", cwd=folder)
    assert done.returncode == 0, done.stderr
    return Run(folder / done.stdout.strip().splitlines()[-1])


def test_each_world_has_its_seed_and_more_worlds_keep_the_first(tmp_path: Path) -> None:
    """A study's noisy case takes its world's seed, drawn from study.seed (the world's
    noise differs from the others'); a noise-free case keeps seed 0; with 3 samples
    instead of 2, the first two worlds' stored q_measured are the same bits."""
    two, three = study_run(tmp_path / "two", 2), study_run(tmp_path / "three", 3)
    seeds = {}
    for case in three.cases():
        seed = case.config["parameters"]["sensors"]["seed"]
        if case.id.startswith("nominal-plain-tnc"):
            assert seed == 0
            assert case.signal("q_measured").values.tobytes() == case.signal("q").values.tobytes()
        else:
            seeds[case.id] = seed
    assert len(set(seeds.values())) == 3 and all(0 < s < WORD for s in seeds.values())
    noise = [
        three.case(i).signal("q_measured").values - three.case(i).signal("q").values for i in seeds
    ]
    assert (noise[0] != noise[1]).all() and (noise[1] != noise[2]).all()
    for case in two.cases():
        again = three.case(case.id)
        assert again.config["parameters"]["sensors"] == case.config["parameters"]["sensors"]
        for name in ("q_measured", "v"):
            assert case.signal(name).values.tobytes() == again.signal(name).values.tobytes()


def test_a_files_cases_without_q_measured_still_read(noisy: Path, tmp_path: Path) -> None:
    """A file written before q_measured existed (crafted here from a run, with h5py):
    its cases read without it, and panc query and export show the others."""
    old = tmp_path / "results" / noisy.name
    old.parent.mkdir()
    shutil.copy(noisy, old)
    with h5py.File(old, "r+") as file:
        for grid in file["grids"].values():
            del grid["q_measured"]
    case = Run(old).cases()[0]
    assert "q_measured" not in case.signal_names() and "q" in case.signal_names()
    done = panc_here("query", "metrics", str(old), "-m", "rms_e_pos")
    assert done.returncode == 0, done.stderr
    out = tmp_path / "case.csv"
    done = panc_here("export", str(old), "--case", case.id, "--out", str(out))
    assert done.returncode == 0, done.stderr
    header = out.read_text().splitlines()[0]
    assert "q_x_m" in header and "q_measured" not in header


BAD = {
    "negative": (
        "{velocity: [0.01, -0.02]}",
        "sensors.noise.velocity.1: must be greater than or equal to 0 (got -0.02)",
    ),
    "NaN": (
        "{posture: [0.01, .nan, 0.0]}",
        "sensors.noise.posture.1: must be a finite number (got nan)",
    ),
    "infinite": (
        "{velocity: [.inf, 0.0]}",
        "sensors.noise.velocity.0: must be a finite number (got inf)",
    ),
    "too short": (
        "{posture: [0.01, 0.01]}",
        "sensors.noise.posture: too few values: got 2 ([0.01, 0.01]), value 3 is missing",
    ),
    "too long": ("{velocity: [0.01, 0.01, 0.01]}", "sensors.noise.velocity: "),
}
FIXES = {
    "velocity": "write [sigma_v, sigma_omega] (m/s, rad/s), each 0 or above",
    "posture": "write [sigma_x, sigma_y, sigma_theta] (m, m, rad), each 0 or above",
}


def file_with(line: str) -> tuple[str, int]:
    """The 1 s paper file with a `sensors:` section of `line` after the robot's; the text
    and that line's number."""
    lines = short_text(1.0).splitlines()
    at = next(i for i, text in enumerate(lines) if text.startswith("disturbance:"))
    lines[at:at] = ["sensors:", f"  {line}"]
    return "\n".join(lines) + "\n", at + 2


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_noise_is_refused_with_where_and_a_fix_and_nothing_is_written(
    name: str, tmp_path: Path
) -> None:
    """In the file: refused with the file, line, key path and fix, exit 2, no results
    file; given by --set, the --set is named instead of a line."""
    value, words = BAD[name]
    text, line = file_with(f"noise: {value}")
    (tmp_path / "e.yaml").write_text(text)
    done = run_refused(tmp_path)
    fix = FIXES["velocity" if "velocity" in value else "posture"]
    assert f"e.yaml:{line}:" in done.stderr and words in done.stderr, done.stderr
    assert fix in done.stderr and "Traceback" not in done.stderr
    (tmp_path / "e.yaml").write_text(short_text(1.0))
    done = run_refused(tmp_path, "--set", f"sensors.noise={value}", results="r")
    assert f"--set sensors.noise={value}: {words}" in done.stderr, done.stderr


@pytest.mark.parametrize(
    ("value", "words"),
    [
        (str(WORD), f"must be less than {WORD} (got {WORD})"),
        ("-1", "must be greater than or equal to 0 (got -1)"),
        ("1.5", "must be a valid integer (got 1.5)"),
    ],
)
def test_a_bad_seed_is_refused(value: str, words: str, tmp_path: Path) -> None:
    """A seed outside 0 ... 2^64 - 1, or not whole: refused at its line, with the fix."""
    text, line = file_with(f"seed: {value}")
    (tmp_path / "e.yaml").write_text(text)
    done = run_refused(tmp_path)
    assert f"e.yaml:{line}:3: sensors.seed: {words}" in done.stderr, done.stderr
    assert "write a whole number from 0 to 2^64 - 1" in done.stderr


SEED_REFUSED = "a study draws each world's noise seed from study.seed; set study.seed instead"


@pytest.mark.parametrize("where", ["file", "--set", "override", "sweep", "vary"])
def test_a_seed_given_to_a_studys_cases_is_refused(where: str, tmp_path: Path) -> None:
    """Written, set, overridden, swept or drawn: a study's seed is each world's, from
    study.seed; refused at that key, exit 2, nothing written."""
    text = STUDY.format(samples=2)
    options: tuple[str, ...] = ()
    key = "sensors.seed"
    if where == "file":
        text = text.replace(
            "posture: [0.001, 0.001, 0.002]}}", "posture: [0.001, 0.001, 0.002]}, seed: 3}"
        )
    elif where == "--set":
        options = ("--set", "sensors.seed=3")
    elif where == "override":
        text = text.replace("{sensors: {noise:", "{sensors: {seed: 3, noise:")
        key = "overrides.nominal-plain-tnc.sensors.seed"
    else:
        given = "[1, 2]" if where == "sweep" else "{choice: [1, 2]}"
        text = text.replace("study: {", f"study: {{{where}: {{sensors.seed: {given}}}, ")
        key = f'study.{where}."sensors.seed"'
    (tmp_path / "e.yaml").write_text(text)
    done = run_refused(tmp_path, *options)
    assert f"{key}: {SEED_REFUSED}" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
