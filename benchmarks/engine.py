"""Engine benchmark: steps per second by batch size, the paper suite, the scalar oracle.

Run from the repository root:  python benchmarks/engine.py [--steps N] [--skip-suite]

Every batch is made of copies of the costliest case (disturbed, KNC with its neural
term, TNC), shortened to N steps. The paper suite is timed as a whole process
(`python -m panc_cli run experiments.yaml` into a temporary directory), with its peak
memory. The scalar oracle is the tests' per-case loop (tests/oracle.py). Times on a
shared machine drift: compare the ratios printed by one run, not absolute times.
"""

from __future__ import annotations

import argparse
import platform
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from oracle import simulate_case  # noqa: E402

from panc_cli.config import Case, load_experiment  # noqa: E402
from panc_cli.engine.parallel import Workers, available_cores, spread  # noqa: E402
from panc_cli.engine.simulate import run_batch, steps_of  # noqa: E402

COSTLIEST = "disturbed-neural-tnc"


def shortened(case: Case, steps: int, index: int) -> Case:
    """A copy of `case` with its own id, running `steps` Euler steps."""
    simulation = case.parameters.simulation
    simulation = simulation.model_copy(update={"duration": steps * simulation.dt})
    parameters = case.parameters.model_copy(update={"simulation": simulation})
    return case.model_copy(update={"case_id": f"{case.case_id}-{index}", "parameters": parameters})


def best_of(repeats: int, work: Callable[[], object]) -> float:
    """The shortest wall time of `repeats` calls of `work()`, s."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        work()
        times.append(time.perf_counter() - started)
    return min(times)


def row(what: str, wall: float, steps: float, robot_steps: float) -> None:
    print(f"{what:<32}{wall:>10.3f}{steps:>12,.0f}{robot_steps:>16,.0f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="Euler steps per batch run")
    parser.add_argument("--skip-suite", action="store_true", help="do not time the paper suite")
    args = parser.parse_args()
    cases = {c.case_id: c for c in load_experiment(ROOT / "experiments.yaml").cases}
    case = cases[COSTLIEST]
    if not args.skip_suite:  # first, so that the peak memory is the suite's alone
        suite_steps = sum(steps_of(c) for c in cases.values())
        with tempfile.TemporaryDirectory() as results:
            command = [sys.executable, "-m", "panc_cli", "run", str(ROOT / "experiments.yaml")]
            started = time.perf_counter()
            subprocess.run(
                [*command, "--results-dir", results], check=True, capture_output=True, cwd=ROOT
            )
            suite_wall = time.perf_counter() - started
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(f"machine: {platform.processor() or platform.machine()}, {platform.python_version()}, "
          f"numpy {np.__version__}; {args.steps} steps of {COSTLIEST} per batch")  # fmt: skip
    print(f"{'what':<32}{'wall s':>10}{'steps/s':>12}{'robot-steps/s':>16}")
    engine_one = 0.0
    for size in (1, 12, 100, 1000):
        batch = [shortened(case, args.steps, i) for i in range(size)]
        wall = best_of(3 if size < 1000 else 2, lambda batch=batch: run_batch(batch))
        rate = args.steps / wall
        engine_one = engine_one or rate
        row(f"engine, batch of {size}", wall, rate, rate * size)
    cores = available_cores()
    batch = [shortened(case, args.steps, i) for i in range(1000)]
    parts = spread([batch], cores)
    with Workers(cores) as workers:
        wall = best_of(2, lambda: list(workers.run(parts)))
    rate = args.steps / wall
    row(f"engine, 1000 on {cores} processes", wall, rate, rate * 1000)
    single = shortened(case, args.steps, 0)
    wall = best_of(3, lambda: simulate_case(single))
    oracle = args.steps / wall
    row("scalar oracle, one case", wall, oracle, oracle)
    print(f"engine (batch of 1) / oracle, steps per second: {engine_one / oracle:.2f}")
    if not args.skip_suite:
        print(f"paper suite ({len(cases)} cases, {suite_steps:,} robot-steps), whole process: "
              f"{suite_wall:.2f} s wall, {suite_steps / suite_wall:,.0f} robot-steps/s, "
              f"peak memory {peak:.0f} MiB")  # fmt: skip
        print(f"paper suite / the oracle running its cases one by one (estimated): "
              f"{suite_steps / oracle / suite_wall:.1f}x faster")  # fmt: skip


if __name__ == "__main__":
    main()
