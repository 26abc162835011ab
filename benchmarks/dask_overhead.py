"""Dask executor overhead: a many-case run on a 2-worker LocalCluster against the local executor.

Run from the repository root:  python benchmarks/dask_overhead.py [--worlds N] [--duration T]
[--repeats R]

The file stands in for a study of the twelve paper cases in N worlds (default 100, so
1200 cases): each world is the twelve cases with its own start, the paper's offset from
the reference turned by 0.001 rad a world, T s long (default 40, a third of the paper's
40 pi), recorded every 100 steps. Each executor runs it as users run it, `python -m panc_cli
run FILE` in a process of its own (engine cache warm, from a first untimed run), taken in
turn R times (default 2):

- `--executor local` (the default): batches one after another on every core;
- `--executor dask --jobs 2`: a LocalCluster of two worker processes of one thread each,
  started and stopped by the run, its time included.

Printed: each run's wall time, s, the medians and their ratio dask / local. The machine
is shared: compare the ratio of one run of this script, not absolute times across runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GRID = [
    (scenario, knc, torque)
    for scenario in ("nominal", "disturbed")
    for knc in ("plain", "neural")
    for torque in ("ctc", "nnc", "tnc")
]
PAPER_START = (0.2, -0.3, 0.5836)  # the paper's start, relative to the reference at t = 0
EXECUTORS = {"local": [], "dask": ["--executor", "dask", "--jobs", "2"]}


def study_text(worlds: int, duration: float) -> str:
    """An experiment file of the twelve cases in `worlds` worlds, as extra cases."""
    lines = [
        "name: overhead",
        f"simulation: {{duration: {duration}, record_every: 100}}",
        "grid: {scenario: [nominal], knc: [plain], torque: [ctc]}",
        "cases:",
    ]
    dx, dy, dtheta = PAPER_START
    for world in range(worlds):
        start = f"{{relative: [{dx}, {dy}, {dtheta + 0.001 * world:.4f}]}}"
        for scenario, knc, torque in GRID:
            lines.append(
                f"  {scenario}-{knc}-{torque}-w{world:03d}: {{scenario: {scenario}, "
                f"knc: {knc}, torque: {torque}, robot: {{q0: {start}}}}}"
            )
    return "\n".join(lines) + "\n"


def timed_run(experiments: Path, results_dir: Path, options: list[str]) -> float:
    """The wall time, s, of one `panc run` process of `experiments`."""
    command = [sys.executable, "-m", "panc_cli", "run", str(experiments), *options]
    started = time.perf_counter()
    subprocess.run(
        [*command, "--results-dir", str(results_dir)],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=ROOT,
    )
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=100)
    parser.add_argument("--duration", type=float, default=40.0)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    cases = 12 * args.worlds + 1
    print(f"{cases} cases of T = {args.duration:g} s; load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as folder:
        experiments = Path(folder) / "overhead.yaml"
        experiments.write_text(study_text(args.worlds, args.duration))
        warm = Path(folder) / "warm.yaml"
        warm.write_text(study_text(1, 0.01))
        timed_run(warm, Path(folder) / "warm", [])  # the engine's cache, before timing
        times: dict[str, list[float]] = {name: [] for name in EXECUTORS}
        for repeat in range(args.repeats):
            for name, options in EXECUTORS.items():
                wall = timed_run(experiments, Path(folder) / f"{name}-{repeat}", options)
                times[name].append(wall)
                print(f"{name:>5}, run {repeat + 1}: {wall:.2f} s", flush=True)
    local, dask = (statistics.median(times[name]) for name in EXECUTORS)
    print(f"median local {local:.2f} s, dask {dask:.2f} s: dask / local = {dask / local:.3f}")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
