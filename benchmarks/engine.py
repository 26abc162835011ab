"""Engine benchmark: the paper suite as users run it, the kernel by batch size and option.

Run from the repository root:  python benchmarks/engine.py [--steps N] [--quick] [--against DIR]

Whole-process rows run `python -m panc_cli run FILE` in a process of their own, with a
copy of the `panc_cli` package in a temporary directory: its numba cache starts empty, so
the first run compiles the kernel (the first run on a machine) and the next ones load it.
Their peak memory is that process's maximum resident set (os.wait4). Rows:

- the paper suite (experiments.yaml), first run with an empty cache, then warm;
- a file of 1000 disturbed-neural-tnc cases of T = 10 s, warm, with the share of its
  wall time spent writing the results file (inside the RunWriter methods that write,
  timed in the process by benchmarks/timed_run.py);
- in this process, `run_batch` on batches of 1 ... 10,000 copies of the costliest case
  (disturbed, KNC with its neural term, TNC), shortened to N steps, on every thread, and
  the batch of 1000 on one thread;
- the batch of 1000 on every thread under each option beyond the paper's ideal loop
  that this checkout's config accepts (an option it refuses is a row saying so):
  robot.torque_limit at a level the case reaches part of the time (the row gives the
  share of the recorded time at the limit), controllers.sample_time = 10 dt and = dt
  (which must cost what the default does), simulation.integrator = rk4, sensors.noise on
  the velocity and the posture (drawn at every step, the case staying finite); the default's
  batch taking turns with them, and each one's robot-steps/s as a ratio to the default's
  of those turns (a load that changes between rows would otherwise show as a cost);
- the scalar test oracle (tests/oracle.py) on one such case;
- `panc --version` and `panc --help`, whole process;
- with `--against DIR` (another checkout, e.g. a worktree of main), the two checkouts
  taking turns in processes of their own: each one's kernel on the costliest case alone,
  20,000 steps on one thread, and each one's paper suite warm; the ratios of this
  checkout to that one.

Each row but the first run is the best of 3 (of 2 for batches of 1000 and more); a warm
row's peak memory is the largest of its runs. --quick is a smoke run: N = 200, 50 steps
for the batch of 10,000, one run a row.

A robot's steps are its step indices 0 ... n (each evaluates every law), so a case of
n = round(T / dt) counts n + 1. Times on a shared machine drift from run to run (the load
average is printed at the start and the end): compare the ratios printed by one run, not
absolute times across runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from oracle import simulate_case  # noqa: E402

from panc_cli.config import Case, ConfigError, load_experiment, parse_experiment  # noqa: E402
from panc_cli.engine import kernel  # noqa: E402
from panc_cli.engine.simulate import compile_engine, run_batch, steps_of  # noqa: E402
from panc_cli.machine import available_cores  # noqa: E402
from panc_cli.metrics import time_at_limit  # noqa: E402

PAPER = ROOT / "experiments.yaml"
TIMED_RUN = ROOT / "benchmarks" / "timed_run.py"
COSTLIEST = "disturbed-neural-tnc"
BATCH_SIZES = (1, 12, 100, 1000, 10_000)
# The extra file of many cases: this many copies of COSTLIEST, of this duration, s
# (--quick: QUICK_MANY), recorded every MANY_RECORD_EVERY steps.
MANY_CASES, MANY_DURATION, QUICK_MANY, MANY_RECORD_EVERY = 1000, 10.0, (100, 1.0), 100
COMPILE_LINE = "compiling the engine, once:"
# The targets: the largest wall times, s, memory, MiB, and the smallest rate.
SUITE_WARM_S, FIRST_RUN_S, MANY_CASES_S, SUITE_PEAK_MIB = 2.0, 10.0, 6.0, 300.0
MANY_WRITING_SHARE = 0.20  # the file of many cases' share of wall time writing, at most
KERNEL_1000_RATE = 2.5e6
VERSION_S, HELP_S = 0.3, 0.5
# Against another checkout: this checkout's kernel rate at least, its suite's wall at most.
KERNEL_RATIO, SUITE_RATIO = 1.8, 0.6
# The option rows' batch size, and the torque limit (N, N m) of theirs: below the
# costliest case's peak torques, so that it saturates part of the time.
OPTION_BATCH, TORQUE_LIMIT = 1000, (60, 3)
# Sensor noise's deviations (m/s, rad/s; m, m, rad): drawn at every 1 ms step, a posture
# noise of 1 mm makes the costliest case diverge (docs/model.md), this one does not.
NOISE = {"velocity": [0.01, 0.02], "posture": [0.0002, 0.0002, 0.0005]}
# Steps of the kernel rows against another checkout (--quick: a tenth): long enough that
# packing the case is a small part of the time.
AGAINST_STEPS = 20_000

# The child of a kernel row against another checkout: the costliest case, shortened to
# STEPS steps, alone on one thread with the panc_cli of CHECKOUT; prints the best seconds.
KERNEL_CHILD = """
import sys, time
checkout, paper, steps, repeats = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
sys.path.insert(0, checkout)
from panc_cli.config import load_experiment
from panc_cli.engine import kernel
from panc_cli.engine.simulate import compile_engine, run_batch
case = next(c for c in load_experiment(paper).cases if c.case_id == sys.argv[5])
simulation = case.parameters.simulation
simulation = simulation.model_copy(update={"duration": steps * simulation.dt})
parameters = case.parameters.model_copy(update={"simulation": simulation})
case = case.model_copy(update={"parameters": parameters})
kernel.set_threads(1)
compile_engine()
times = []
for _ in range(repeats):
    started = time.perf_counter()
    run_batch([case])
    times.append(time.perf_counter() - started)
print(min(times))
"""


@dataclass
class Row:
    """One measurement: `robots` robots of `steps` steps each took `wall` s."""

    what: str
    wall: float
    steps: int
    robots: int
    peak_mib: float | None = None  # a whole process's maximum resident set
    note: str = ""  # printed after the figures

    @property
    def rate(self) -> float:
        """Each robot's steps a second."""
        return self.steps / self.wall

    @property
    def robot_rate(self) -> float:
        """Robot-steps a second, every robot together."""
        return self.steps * self.robots / self.wall


@dataclass
class Process:
    """What one run of a whole process took: wall s, peak memory MiB, its stderr, and for
    a timed `panc run` the seconds it spent writing its results file."""

    wall: float
    peak_mib: float
    stderr: str
    writing_s: float | None = None

    @property
    def writing_share(self) -> float:
        """The share of the wall time spent writing the results file."""
        assert self.writing_s is not None, "not a timed panc run"
        return self.writing_s / self.wall


@dataclass(frozen=True)
class Option:
    """An option beyond the paper's ideal loop: `label` in the table, `change` the
    `--set PATH=VALUE` that gives it over the paper file."""

    label: str
    change: str


def options(dt: float) -> tuple[Option, ...]:
    """The options measured beside the default, for a case of Euler step `dt`, s."""
    limit = ", ".join(str(tau_max) for tau_max in TORQUE_LIMIT)
    return (
        Option(f"torque_limit [{limit}]", f"robot.torque_limit=[{limit}]"),
        Option("sample_time 10 dt", f"controllers.sample_time={10 * dt!r}"),
        Option("sample_time dt", f"controllers.sample_time={dt!r}"),
        Option("integrator rk4", "simulation.integrator=rk4"),
        Option("sensors.noise", f"sensors.noise={json.dumps(NOISE)}"),
    )


def option_case(option: Option, steps: int) -> Case:
    """COSTLIEST of the paper file with `option.change` applied, cut to `steps` steps.

    Raises ConfigError if this checkout's config refuses the change.
    """
    cases = load_experiment(PAPER, sets=[option.change]).cases
    return shortened(next(c for c in cases if c.case_id == COSTLIEST), steps)


def limit_note(case: Case) -> str:
    """The share of the recorded time at the torque limit, per channel, of `case` run
    alone; "" for a case without a limit."""
    if case.parameters.robot.torque_limit is None:
        return ""
    signals = run_batch([case])[0].signals
    shares = time_at_limit(signals["tau"], signals["tau_applied"])
    return "at the limit " + " / ".join(f"{share:.0%}" for share in shares) + " of the time"


def kernel_what(label: str) -> str:
    """The table's name of a row of the batch of OPTION_BATCH under `label`."""
    return f"kernel, batch of {OPTION_BATCH:,}, {label}"


def option_turns(case: Case, repeats: int) -> tuple[Row, dict[Option, Row | str]]:
    """The batch of OPTION_BATCH copies of `case` (the default) and of it under each
    option, on every thread, taking turns `repeats` times so that a change of the
    machine's load falls on all of them alike; each one's best. Returns the default's row
    and each option's (its ratio to the default and its `limit_note`), or why this
    checkout's config refused the option."""
    steps = steps_of(case)
    changed: dict[Option, Case] = {}
    refusals: dict[Option, str] = {}
    for option in options(case.parameters.simulation.dt):
        try:
            changed[option] = option_case(option, steps)
        except ConfigError as refused:
            problem = refused.problems[0].removeprefix(f"--set {option.change}: ")
            refusals[option] = f"refused by this checkout's config: {problem}"
    batches = {None: copies(case, OPTION_BATCH)}
    batches.update({option: copies(c, OPTION_BATCH) for option, c in changed.items()})
    walls = dict.fromkeys(batches, math.inf)
    for _ in range(repeats):
        for option, batch in batches.items():
            walls[option] = min(walls[option], best_of(1, lambda b=batch: run_batch(b)))
    default = Row(kernel_what("default, in turns"), walls[None], case_steps(case), OPTION_BATCH)
    rows: dict[Option, Row | str] = dict(refusals)
    for option, one in changed.items():
        row = Row(kernel_what(option.label), walls[option], case_steps(one), OPTION_BATCH)
        ratio = f"{row.robot_rate / default.robot_rate:.2f} x the default"
        row.note = ", ".join(filter(None, (ratio, limit_note(one))))
        rows[option] = row
    order = options(case.parameters.simulation.dt)
    return default, {option: rows[option] for option in order}


def case_steps(case: Case) -> int:
    """A case's step indices 0 ... n, the kernel's unit of work."""
    return steps_of(case) + 1


def shortened(case: Case, steps: int) -> Case:
    """`case` cut to `steps` Euler steps (n = steps)."""
    simulation = case.parameters.simulation
    simulation = simulation.model_copy(update={"duration": steps * simulation.dt})
    parameters = case.parameters.model_copy(update={"simulation": simulation})
    return case.model_copy(update={"parameters": parameters})


def copies(case: Case, count: int) -> list[Case]:
    """`count` copies of `case`, each with a case_id of its own."""
    return [case.model_copy(update={"case_id": f"{case.case_id}-{i}"}) for i in range(count)]


def best_of(repeats: int, work: Callable[[], object]) -> float:
    """The shortest wall time of `repeats` calls of `work()`, s."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        work()
        times.append(time.perf_counter() - started)
    return min(times)


def run_process(command: Sequence[str], cwd: Path, env: dict[str, str]) -> Process:
    """Run `command` to its end; its wall time, its own peak memory and its stderr.

    Raises CalledProcessError, with its stderr, if it fails.
    """
    with tempfile.TemporaryFile("w+") as stderr:
        started = time.perf_counter()
        child = subprocess.Popen(
            command, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=stderr
        )
        _, status, usage = os.wait4(child.pid, 0)
        wall = time.perf_counter() - started
        child.returncode = os.waitstatus_to_exitcode(status)
        stderr.seek(0)
        text = stderr.read()
    if child.returncode:
        raise subprocess.CalledProcessError(child.returncode, command, stderr=text)
    return Process(wall, usage.ru_maxrss / 1024, text)  # ru_maxrss: KiB on Linux


def best_process(repeats: int, run: Callable[[], Process]) -> Process:
    """The run of the shortest wall time of `repeats` runs (its writing seconds), with the
    largest peak memory of them and the last one's stderr."""
    runs = [run() for _ in range(repeats)]
    best = min(runs, key=lambda r: r.wall)
    peak = max(r.peak_mib for r in runs)
    return Process(best.wall, peak, runs[-1].stderr, best.writing_s)


def cache_files(package: Path) -> int:
    """The numba cache index files (*.nbi) under `package`."""
    return len(list(package.rglob("*.nbi")))


def many_cases_text(count: int, duration: float) -> str:
    """The experiment file `mc<count>` of `count` disturbed-neural-tnc cases of `duration` s."""
    lines = [
        f"name: mc{count}",
        f"simulation: {{duration: {duration}, record_every: {MANY_RECORD_EVERY}}}",
        "cases:",
        *(f"  r{i:04d}: {{scenario: disturbed, knc: neural, torque: tnc}}" for i in range(count)),
    ]
    return "\n".join(lines) + "\n"


def print_row(row: Row) -> None:
    """One line of the table."""
    peak = "" if row.peak_mib is None else f"{row.peak_mib:.0f}"
    print(
        f"{row.what:<44}{row.wall:>9.3f}{row.rate:>12,.0f}{row.robot_rate:>16,.0f}{peak:>9}"
        f"{row.note and '  ' + row.note}",
        flush=True,
    )


def print_process(what: str, process: Process) -> None:
    """One line of the table for a whole process that steps no robot; no peak memory: a
    child this small reports its parent's at the fork."""
    print(f"{what:<44}{process.wall:>9.3f}", flush=True)


def judged(what: str, value: str, met: bool | None) -> None:
    """One target's line: what it asks, the value measured, met or not (None: not judged,
    the run measured something else)."""
    status = "not judged (--quick)" if met is None else "met" if met else "not met"
    print(f"  {what:<64}{value:>12}  {status}")


class Copy:
    """A copy of a checkout's `panc_cli` in a temporary directory, with an empty numba
    cache of its own (numba then caches next to the copy's source)."""

    def __init__(self, checkout: Path, tmp: Path) -> None:
        self.tmp = tmp
        self.package = tmp / "panc_cli"
        ignore = shutil.ignore_patterns("__pycache__")
        shutil.copytree(checkout / "panc_cli", self.package, ignore=ignore)
        self.env = {**os.environ, "PYTHONPATH": str(tmp)}
        self.env.pop("NUMBA_CACHE_DIR", None)

    def run(self, experiment: Path, timed: bool = False) -> Process:
        """`panc run EXPERIMENT` to a results folder of its own, removed after; `timed`:
        with the seconds spent writing the results file (benchmarks/timed_run.py)."""
        results = Path(tempfile.mkdtemp(prefix="results-", dir=self.tmp))
        writing = results / "writing.json"
        command = [sys.executable, "-m", "panc_cli", "run", str(experiment)]
        if timed:
            command = [sys.executable, "-P", str(TIMED_RUN), str(self.tmp), str(writing)]
            command.append(str(experiment))
        try:
            done = run_process([*command, "--results-dir", str(results)], self.tmp, self.env)
            if timed:
                done.writing_s = json.loads(writing.read_text())["writing_s"]
            return done
        finally:
            shutil.rmtree(results)


def whole_processes(
    repeats: int, many_name: str, many_text: str
) -> tuple[Process, Process, Process, int]:
    """`panc run` of the paper suite, first (empty numba cache) and warm (best of
    `repeats`), and of the file `many_name` of text `many_text`, warm; and the cache
    indexes the first run wrote."""
    with tempfile.TemporaryDirectory(prefix="panc-bench-") as name:
        copy = Copy(ROOT, Path(name))
        many = copy.tmp / many_name
        many.write_text(many_text)
        first = copy.run(PAPER)
        written = cache_files(copy.package)
        warm = best_process(repeats, lambda: copy.run(PAPER))
        mc = best_process(repeats, lambda: copy.run(many, timed=True))
    return first, warm, mc, written


def panc_process(checkout: Path, args: Sequence[str], repeats: int) -> Process:
    """`python -P -m panc_cli ARGS` with `checkout`'s panc_cli, best of `repeats`."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    command = [sys.executable, "-P", "-m", "panc_cli", *args]
    return best_process(repeats, lambda: run_process(command, checkout, env))


def kernel_seconds(checkout: Path, steps: int) -> float:
    """The wall time of `checkout`'s kernel on COSTLIEST of `steps` steps, one thread, in
    a process of its own (the best of 3 runs there)."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    arguments = [str(checkout), str(PAPER), str(steps), "3", COSTLIEST]
    done = subprocess.run(
        [sys.executable, "-P", "-c", KERNEL_CHILD, *arguments],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return float(done.stdout.split()[-1])


def against(
    other: Path, repeats: int, steps: int
) -> tuple[dict[Path, float], dict[Path, Process]]:
    """This checkout and `other` taking turns, `repeats` times: each one's best kernel
    time on COSTLIEST (`kernel_seconds`) and its paper suite warm (a copy's cache filled
    by a first run), best of the turns."""
    sides = (ROOT, other)
    seconds: dict[Path, float] = {}
    for _ in range(repeats):
        for side in sides:
            seconds[side] = min(seconds.get(side, math.inf), kernel_seconds(side, steps))
    warm: dict[Path, list[Process]] = {side: [] for side in sides}
    with tempfile.TemporaryDirectory(prefix="panc-bench-") as name:
        made = {side: Copy(side, Path(name) / str(i)) for i, side in enumerate(sides)}
        for copy in made.values():
            copy.run(PAPER)
        for _ in range(repeats):
            for side, copy in made.items():
                warm[side].append(copy.run(PAPER))
    best = {
        side: Process(min(r.wall for r in runs), max(r.peak_mib for r in runs), "")
        for side, runs in warm.items()
    }
    return seconds, best


def main() -> None:
    """Measure every row, print the table, the ratios and the targets."""
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="The option rows: the kernel's batch of 1000 under robot.torque_limit, "
        "controllers.sample_time (10 dt and dt), simulation.integrator=rk4 and "
        "sensors.noise, each where "
        "this checkout's config accepts it, with its ratio to the default's rate.",
    )
    parser.add_argument("--steps", type=int, default=None, help="steps a kernel run (2000)")
    parser.add_argument(
        "--quick", action="store_true", help="a smoke run: 200 steps, one repeat of each row"
    )
    parser.add_argument(
        "--against", type=Path, help="another checkout of panc to compare with (e.g. main)"
    )
    args = parser.parse_args()
    steps = args.steps or (200 if args.quick else 2000)
    repeats = 1 if args.quick else 3
    paper = load_experiment(PAPER).cases
    case = shortened(next(c for c in paper if c.case_id == COSTLIEST), steps)
    threads = kernel.set_threads(available_cores())
    compile_engine()  # loads this repository's cache (or fills it); not timed
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs "
        f"({threads} usable), Python {platform.python_version()}, NumPy {np.__version__}, "
        f"numba {numba.__version__} ({numba.threading_layer()} threading layer); "
        f"kernel rows: {case_steps(case)} steps of {COSTLIEST}{', quick' if args.quick else ''}"
    )
    print(f"load average (1 min) at the start: {os.getloadavg()[0]:.2f}")
    print(f"{'what':<44}{'wall s':>9}{'steps/s':>12}{'robot-steps/s':>16}{'peak MiB':>9}")

    many_count, many_duration = QUICK_MANY if args.quick else (MANY_CASES, MANY_DURATION)
    many_name, many_text = f"mc{many_count}.yaml", many_cases_text(many_count, many_duration)
    first, warm, mc, written = whole_processes(repeats, many_name, many_text)
    suite_steps = max(case_steps(c) for c in paper)  # every case of the suite is this long
    suite = f"panc run experiments.yaml ({len(paper)} cases)"
    print_row(Row(f"{suite}, first", first.wall, suite_steps, len(paper), first.peak_mib))
    compiled = [line.strip() for line in first.stderr.splitlines() if COMPILE_LINE in line]
    said = compiled[0] if compiled else "no compile line"
    print(f"  first run's stderr: {said}; {written} numba cache indexes written")
    print_row(Row(f"{suite}, warm", warm.wall, suite_steps, len(paper), warm.peak_mib))
    many = parse_experiment(many_text).cases
    what = f"panc run {many_name} ({many_count} cases of {many_duration:g} s)"
    writing = f"writing {mc.writing_share:.1%} of the wall time"
    print_row(Row(what, mc.wall, case_steps(many[0]), many_count, mc.peak_mib, writing))
    version = panc_process(ROOT, ["--version"], repeats)
    print_process("panc --version, whole process", version)
    help_ = panc_process(ROOT, ["--help"], repeats)
    print_process("panc --help, whole process", help_)
    ratios = None
    if args.against is not None:  # before the large batches: a child's peak memory
        other = args.against.resolve()  # counts its parent's at the fork
        against_steps = AGAINST_STEPS // 10 if args.quick else AGAINST_STEPS
        seconds, warms = against(other, repeats, against_steps)
        rows = {
            side: Row(f"kernel, costliest, 1 thread, {side.name}", wall, against_steps + 1, 1)
            for side, wall in seconds.items()
        }
        for side, process in warms.items():
            print_row(rows[side])
            what = f"paper suite warm, {side.name}"
            print_row(Row(what, process.wall, suite_steps, len(paper), process.peak_mib))
        ratios = (
            rows[ROOT].rate / rows[other].rate,
            warms[ROOT].wall / warms[other].wall,
        )

    kernel_rows = {}
    for size in BATCH_SIZES:
        sized = shortened(case, max(1, steps // 4)) if args.quick and size > 1000 else case
        batch = copies(sized, size)
        wall = best_of(repeats if size < 1000 else min(repeats, 2), lambda b=batch: run_batch(b))
        kernel_rows[size] = Row(
            f"kernel, batch of {size:,}, {threads} threads", wall, case_steps(sized), size
        )
        print_row(kernel_rows[size])
    batch = copies(case, 1000)
    kernel.set_threads(1)
    try:
        wall = best_of(min(repeats, 2), lambda: run_batch(batch))
    finally:
        kernel.set_threads(threads)
    one_thread = Row("kernel, batch of 1,000, 1 thread", wall, case_steps(case), 1000)
    print_row(one_thread)
    default, option_rows = option_turns(case, min(repeats, 2))
    print_row(default)
    for option, row in option_rows.items():
        if isinstance(row, Row):
            print_row(row)
        else:
            print(f"{kernel_what(option.label):<44}  not in this checkout's config", flush=True)
    wall = best_of(repeats, lambda: simulate_case(case))
    oracle = Row("scalar oracle, one case", wall, case_steps(case), 1)
    print_row(oracle)
    print("ratios:")
    print(f"  kernel batch of 1 / oracle, steps/s: {kernel_rows[1].rate / oracle.rate:.1f}x")
    oracle_suite = sum(case_steps(c) for c in paper) / oracle.robot_rate
    print(
        "  paper suite warm, whole process / the oracle running its cases one by one "
        f"(est. {oracle_suite:,.0f} s at the costliest case's rate): "
        f"{oracle_suite / warm.wall:,.0f}x"
    )
    thousand = kernel_rows[1000]
    print(
        f"  1000 robots, {threads} threads / 1 thread, robot-steps/s: "
        f"{thousand.robot_rate / one_thread.robot_rate:.2f}x"
    )
    print(
        f"options, robot-steps/s / the default's ({default.robot_rate:,.0f}, the batch of "
        f"{OPTION_BATCH:,} in turns with them):"
    )
    for option, row in option_rows.items():
        said = row
        if isinstance(row, Row):
            said = f"{row.robot_rate / default.robot_rate:.2f}x ({row.robot_rate:,.0f})"
        print(f"  --set {option.change:<34} {said}")
    print("targets:")
    judged(
        f"paper suite warm <= {SUITE_WARM_S} s", f"{warm.wall:.2f} s", warm.wall <= SUITE_WARM_S
    )
    judged(
        f"paper suite first run <= {FIRST_RUN_S} s",
        f"{first.wall:.2f} s",
        first.wall <= FIRST_RUN_S,
    )
    judged(
        f"1000 {COSTLIEST} in the kernel >= {KERNEL_1000_RATE / 1e6} M robot-steps/s",
        f"{thousand.robot_rate / 1e6:.2f} M/s",
        thousand.robot_rate >= KERNEL_1000_RATE,
    )
    judged(
        f"{MANY_CASES}-case file, whole process <= {MANY_CASES_S} s",
        f"{mc.wall:.2f} s",
        None if args.quick else mc.wall <= MANY_CASES_S,
    )
    judged(
        f"{MANY_CASES}-case file, writing <= {MANY_WRITING_SHARE:.0%} of the wall time",
        f"{mc.writing_share:.1%}",
        None if args.quick else mc.writing_share <= MANY_WRITING_SHARE,
    )
    judged(
        f"paper suite warm peak memory <= {SUITE_PEAK_MIB:.0f} MiB",
        f"{warm.peak_mib:.0f} MiB",
        warm.peak_mib <= SUITE_PEAK_MIB,
    )
    judged(f"panc --version <= {VERSION_S} s", f"{version.wall:.2f} s", version.wall <= VERSION_S)
    judged(f"panc --help <= {HELP_S} s", f"{help_.wall:.2f} s", help_.wall <= HELP_S)
    if ratios is not None:
        kernel_ratio, suite_ratio = ratios
        judged(
            f"{COSTLIEST}, kernel, 1 thread >= {KERNEL_RATIO} x {args.against}'s rate",
            f"{kernel_ratio:.2f} x",
            kernel_ratio >= KERNEL_RATIO,
        )
        judged(
            f"paper suite warm <= {SUITE_RATIO} of {args.against}'s wall time",
            f"{suite_ratio:.2f}",
            suite_ratio <= SUITE_RATIO,
        )
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
