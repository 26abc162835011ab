"""Benchmark of studies: this checkout against another, on the targets of
results format 2.

    python benchmarks/study.py --against ../main               # W = 1000
    python benchmarks/study.py --against ../main --worlds 20   # a quick look
    python benchmarks/study.py --against ../main --part b --duration 20

Each checkout runs with its own interpreter (CHECKOUT/.venv/bin/python if it
has one, else this one), its panc_cli first on sys.path, in processes of its
own, the two taking turns; each with a numba cache of its own, filled by a
short run first (not timed).

a. `panc run examples/robustness.yaml --only 'disturbed-neural-tnc.*'`: W
   worlds of the costliest case (disturbed, KNC neural, TNC), T = 10 s, the
   example's `store`. The whole process's wall time, and this checkout's over
   the other's; the share of it spent writing (inside the RunWriter methods
   that write: `write_batch` and `write_table` in format 2, `write_case` and
   `write_table` in format 1); peak memory (largest resident set, os.wait4).
b. `panc run examples/robustness.yaml`: the paper's twelve cases in W worlds,
   T = --duration (default 10 s; the example's is 40 pi s). Each results
   file's size; the run's peak memory, wall time and writing share; then, on
   each file, with the checkout that wrote it, the best of 3 processes each:
   opening the run (`panc_cli.open_store(DIR).run(PATH)`, timed in the process
   once panc_cli.api is imported), `panc query metrics RUN --format csv` (the
   whole process) and, if the checkout has it, `run.study_signal("e")` of
   every world (timed in the process, xarray imported first).

Each part prints a markdown table, the issue's target beside each figure,
judged for this checkout; the load average is printed at the start and the
end. Times on a shared machine drift: read the ratios of one run, not
absolute times across runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from engine import run_process  # benchmarks/engine.py, beside this script

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "examples" / "robustness.yaml"
TIMED_RUN = ROOT / "benchmarks" / "timed_run.py"
COSTLIEST = "disturbed-neural-tnc"
COSTLIEST_DURATION = 10.0  # s, part a's T
REPEATS = 3  # processes of each reading figure; its best is kept
MIB = 1 << 20
# The targets: part a's writing share at most and wall time over the other's at most;
# part b's file size over the other's at most, opening, query and study_signal seconds
# at most, peak memory at most.
WRITING_SHARE, WALL_RATIO = 0.10, 0.55
FILE_RATIO, OPEN_S, QUERY_S, STUDY_SIGNAL_S, PEAK_MIB = 1.0, 0.5, 1.5, 2.0, 1024.0

# A reading process: open the run in DIR at PATH with CHECKOUT's panc_cli, then read
# signal e of every world if this panc_cli can; print the seconds of each as JSON.
READ_CHILD = """
import json, sys, time
checkout, results_dir, path = sys.argv[1:4]
sys.path.insert(0, checkout)
import panc_cli, panc_cli.api
started = time.perf_counter()
run = panc_cli.open_store(results_dir).run(path)
got = {"open_s": time.perf_counter() - started}
if hasattr(run, "study_signal"):
    import xarray
    started = time.perf_counter()
    e = run.study_signal("e")
    got.update(study_signal_s=time.perf_counter() - started, shape=list(e.shape))
print(json.dumps(got))
"""


@dataclass
class Checkout:
    """A checkout of panc run by its own interpreter, with its own numba cache."""

    root: Path
    name: str
    cache: Path

    @property
    def python(self) -> str:
        venv = self.root / ".venv" / "bin" / "python"
        return str(venv) if venv.exists() else sys.executable

    @property
    def env(self) -> dict[str, str]:
        return {**os.environ, "PYTHONPATH": str(self.root), "NUMBA_CACHE_DIR": str(self.cache)}

    def commit(self) -> str:
        done = subprocess.run(
            ["git", "-C", str(self.root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
        )
        return done.stdout.strip() or "not a git checkout"


@dataclass
class Run:
    """One whole `panc run`: wall s, peak memory MiB, seconds writing, its results file."""

    wall: float
    peak_mib: float
    writing: float
    path: Path


def panc_run(checkout: Checkout, folder: Path, arguments: Sequence[str]) -> Run:
    """`panc run STUDY ARGUMENTS` by `checkout` into a new folder under `folder`, its
    writers timed (benchmarks/timed_run.py)."""
    results = Path(tempfile.mkdtemp(prefix=f"{checkout.name}-", dir=folder))
    out = results / "writing.json"
    command = [checkout.python, "-P", str(TIMED_RUN), str(checkout.root), str(out), str(STUDY)]
    done = run_process([*command, *arguments, "--results-dir", str(results)], ROOT, checkout.env)
    wall, peak = done.wall, done.peak_mib
    (path,) = results.glob("*.h5")
    return Run(wall, peak, json.loads(out.read_text())["writing_s"], path)


def study_sets(worlds: int, duration: float) -> list[str]:
    return ["--set", f"study.samples={worlds}", "--set", f"simulation.duration={duration}"]


def read_figures(checkout: Checkout, path: Path) -> dict[str, float]:
    """One reading process (READ_CHILD) and one `panc query metrics` of `path`."""
    command = [checkout.python, "-P", "-c", READ_CHILD, str(checkout.root), str(path.parent)]
    done = subprocess.run(
        [*command, str(path)], cwd=ROOT, env=checkout.env, capture_output=True, text=True
    )
    if done.returncode:
        raise SystemExit(f"reading {path} failed:\n{done.stderr}")
    got = json.loads(done.stdout.strip().splitlines()[-1])
    query = [checkout.python, "-P", "-m", "panc_cli", "query", "metrics", str(path)]
    got["query_s"] = run_process([*query, "--format", "csv"], ROOT, checkout.env).wall
    return got


def judged(met: bool) -> str:
    return "met" if met else "**not met**"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> None:
    print("| " + " | ".join(header) + " |")
    print("|" + " --- |" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print(flush=True)


def part_a(sides: Sequence[Checkout], worlds: int, folder: Path) -> None:
    """The costliest case in `worlds` worlds of T = 10 s, each checkout in turn."""
    arguments = ["--only", f"{COSTLIEST}.*", *study_sets(worlds, COSTLIEST_DURATION)]
    runs = [panc_run(side, folder, arguments) for side in sides]
    ours, theirs = runs
    ratio = ours.wall / theirs.wall
    share = [run.writing / run.wall for run in runs]
    print(
        f"## a. {worlds} worlds of {COSTLIEST}, T = {COSTLIEST_DURATION:g} s, "
        f"the example's store ({worlds} cases)\n"
    )
    table(
        ("figure", *(side.name for side in sides), "ratio", "target"),
        [
            (
                "whole process, s",
                *(f"{run.wall:.1f}" for run in runs),
                f"{ratio:.2f}",
                f"ratio <= {WALL_RATIO}: {judged(ratio <= WALL_RATIO)}",
            ),
            (
                "writing, share of the wall time",
                *(f"{s:.1%} ({run.writing:.1f} s)" for s, run in zip(share, runs)),
                "",
                f"<= {WRITING_SHARE:.0%}: {judged(share[0] <= WRITING_SHARE)}",
            ),
            (
                "peak memory, MiB",
                *(f"{run.peak_mib:.0f}" for run in runs),
                f"{ours.peak_mib / theirs.peak_mib:.2f}",
                "",
            ),
        ],
    )
    for run in runs:
        run.path.unlink()


def part_b(sides: Sequence[Checkout], worlds: int, duration: float, folder: Path) -> None:
    """The twelve cases in `worlds` worlds of T = `duration`: sizes, memory, reading."""
    runs = [panc_run(side, folder, study_sets(worlds, duration)) for side in sides]
    reads: list[list[dict[str, float]]] = [[], []]
    for _ in range(REPEATS):
        for i, side in enumerate(sides):
            reads[i].append(read_figures(side, runs[i].path))
    best = [
        {key: min(got[key] for got in side) for key in side[0] if key != "shape"} for side in reads
    ]
    ours, theirs = runs
    size = [run.path.stat().st_size for run in runs]
    shape = reads[0][0].get("shape")
    print(
        f"## b. 12 x {worlds} worlds ({12 * worlds:,} cases) of {STUDY.name}, "
        f"T = {duration:g} s (the example's: 40 pi s), the example's store\n"
    )
    at = "" if math.isclose(duration, 40 * math.pi) else f" (at T = {duration:g} s)"

    def figure(key: str, target: float, what: str) -> tuple[str, ...]:
        values = [side.get(key) for side in best]
        shown = [f"{v:.2f}" if v is not None else "n/a" for v in values]
        ratio = f"{values[0] / values[1]:.2f}" if None not in values else ""
        met = values[0] is not None and values[0] <= target
        return (what, *shown, ratio, f"<= {target} s: {judged(met)}")

    table(
        ("figure", *(side.name for side in sides), "ratio", "target"),
        [
            (
                "results file, MB",
                *(f"{s / 1e6:,.1f}" for s in size),
                f"{size[0] / size[1]:.2f}",
                f"ratio <= {FILE_RATIO:g}{at}: {judged(size[0] <= size[1] * FILE_RATIO)}",
            ),
            (
                "peak memory of `panc run`, MiB",
                *(f"{run.peak_mib:.0f}" for run in runs),
                f"{ours.peak_mib / theirs.peak_mib:.2f}",
                f"<= {PEAK_MIB:.0f} MiB{at}: {judged(ours.peak_mib <= PEAK_MIB)}",
            ),
            (
                "`panc run`, whole process, s",
                *(f"{run.wall:.1f}" for run in runs),
                f"{ours.wall / theirs.wall:.2f}",
                "",
            ),
            (
                "writing, share of `panc run`'s wall time",
                *(f"{run.writing / run.wall:.1%}" for run in runs),
                "",
                "",
            ),
            figure("open_s", OPEN_S, "opening the run, in process, s"),
            figure("query_s", QUERY_S, "`panc query metrics --format csv`, whole process, s"),
            figure("study_signal_s", STUDY_SIGNAL_S, '`run.study_signal("e")`, in process, s'),
        ],
    )
    if shape is not None:
        print(f"study_signal('e') of {sides[0].name}: shape {tuple(shape)}\n")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="At W = 1000, part a takes about a minute a checkout, part b several.",
    )
    parser.add_argument(
        "--against", type=Path, required=True, metavar="DIR", help="the other checkout of panc"
    )
    parser.add_argument(
        "--worlds", type=int, default=1000, metavar="W", help="worlds of each study (1000)"
    )
    parser.add_argument(
        "--duration", type=float, default=10.0, metavar="T", help="part b's T, s (10)"
    )
    parser.add_argument(
        "--part",
        choices=("a", "b"),
        action="append",
        help="run this part only (repeatable; default: both)",
    )
    args = parser.parse_args()
    parts = args.part or ["a", "b"]
    with tempfile.TemporaryDirectory(prefix="panc-bench-") as temporary:
        folder = Path(temporary)
        roots = (ROOT, args.against.resolve())
        sides = [
            Checkout(root, f"{root.name} (this)" if i == 0 else root.name, folder / f"numba-{i}")
            for i, root in enumerate(roots)
        ]
        for side in sides:
            print(f"{side.name}: {side.root} at {side.commit()}, {side.python}")
        print(f"load average (1 min) at the start: {os.getloadavg()[0]:.2f}\n", flush=True)
        for side in sides:  # fill each checkout's numba cache
            panc_run(side, folder, ["--only", f"{COSTLIEST}.*", *study_sets(1, 0.01)])
        if "a" in parts:
            part_a(sides, args.worlds, folder)
        if "b" in parts:
            part_b(sides, args.worlds, args.duration, folder)
    print(f"load average (1 min) at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
