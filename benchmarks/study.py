"""Benchmark of studies: `panc run` of examples/robustness.yaml (the paper's twelve cases,
T = 40 pi s) over a number of worlds, each as a whole process of its own.

    python benchmarks/study.py                    # 25 and 100 worlds
    python benchmarks/study.py --samples 10,200   # other sizes
    python benchmarks/study.py --duration 10      # shorter runs

For each size: the wall time of the process, the robot-steps a second, its peak memory
(the largest resident set, from the operating system), and the share of the wall time
spent writing the results file (case groups and the study table). Peak memory bounded by
the batch shows as the same peak for every size. Measured on a shared machine, the sizes
are run in turn and the figures are best read against each other.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "examples" / "robustness.yaml"

# The child: `panc run` with the results file's writers timed; the seconds spent in them
# go to the file that PANC_BENCH_OUT names.
CHILD = """
import json, os, sys, time
from panc_cli import store
from panc_cli.cli import main
spent = [0.0]
def timed(write):
    def call(*args, **kwargs):
        start = time.perf_counter()
        try:
            return write(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - start
    return call
store.RunWriter.write_case = timed(store.RunWriter.write_case)
store.RunWriter.write_table = timed(store.RunWriter.write_table)
sys.argv = ["panc", "run", *sys.argv[2:]]
try:
    main()
finally:
    with open(os.environ["PANC_BENCH_OUT"], "w") as f:
        json.dump({"writing_s": spent[0]}, f)
"""


def run_study(samples: int, duration: float | None, folder: Path) -> dict[str, float]:
    """One whole `panc run` of the study with `samples` worlds: its figures."""
    out = folder / f"writing-{samples}.json"
    sets = ["--set", f"study.samples={samples}"]
    if duration is not None:
        sets += ["--set", f"simulation.duration={duration}"]
    command = [sys.executable, "-c", CHILD, "-", str(STUDY), *sets]
    command += ["--results-dir", str(folder / f"results-{samples}")]
    start = time.perf_counter()
    process = subprocess.Popen(
        command,
        env={**os.environ, "PANC_BENCH_OUT": str(out)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    if status != 0:
        raise SystemExit(f"panc run of {samples} worlds failed (status {status})")
    steps = 12 * samples * round((duration or 40 * 3.141592653589793) / 0.001)
    writing = json.loads(out.read_text())["writing_s"]
    (results,) = (folder / f"results-{samples}").glob("*.h5")
    return {
        "worlds": samples,
        "wall_s": wall,
        "robot_steps_per_s": steps / wall,
        "peak_MiB": usage.ru_maxrss / 1024,
        "writing_share": writing / wall,
        "file_GB": results.stat().st_size / 1e9,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", default="25,100", help="worlds of each run, e.g. 25,100")
    parser.add_argument("--duration", type=float, default=None, help="T, s (default 40 pi)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as temporary:
        folder = Path(temporary)
        print("| worlds | wall, s | robot-steps/s | peak memory, MiB | writing | file, GB |")
        print("| --- | --- | --- | --- | --- | --- |")
        for samples in (int(n) for n in args.samples.split(",")):
            got = run_study(samples, args.duration, folder)
            print(
                f"| 12 x {got['worlds']} | {got['wall_s']:.1f} | "
                f"{got['robot_steps_per_s']:,.0f} | {got['peak_MiB']:.0f} | "
                f"{got['writing_share']:.1%} | {got['file_GB']:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
