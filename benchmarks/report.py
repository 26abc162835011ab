"""Report benchmark: `panc report` and `panc plot` on a results file, as users run them.

Run from the repository root:  python benchmarks/report.py [RUN] [--against DIR] [--runs N]

Each timing is a whole process, `python -m panc_cli report RUN --out TMP` (the page
alone, both files, the PDF alone) or `plot`, from start to exit. RUN is resolved as the
command line resolves it (default `latest` of `results/`). With `--against DIR`, a
checkout of panc to compare (e.g. one made with `git worktree add DIR main`), its
`panc_cli` is timed too, first on PYTHONPATH, the two taken in turn N times each; the
ratio printed is of their medians, and of each pair.
The machine's speed drifts (the load average is printed at the start and the end):
compare the ratios of one run, not absolute times across runs.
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
# `panc report` rows, each timed beside the checkout of --against: (label, arguments)
REPORTS = (
    ("report, html", ["--format", "html"]),
    ("report, html and pdf", []),
    ("report, pdf", ["--format", "pdf"]),
)
# `panc plot` rows: (label, arguments after RUN)
PLOTS = (
    ("plot, one case", ["--case", "disturbed-neural-tnc", "--signal", "e_c"]),
    ("plot, three cases overlaid", ["--case", "disturbed-neural-*", "--signal", "tau"]),
    ("plot, svg", ["--case", "disturbed-neural-tnc", "--signal", "e_c", "--format-svg"]),
)


def timed(checkout: Path, args: list[str]) -> float:
    """Wall seconds of `python -m panc_cli ARGS` with `checkout`'s panc_cli first.

    `-P`: the working directory, this checkout, must not come before PYTHONPATH.
    """
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-P", "-m", "panc_cli", *args],
        cwd=ROOT,
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    return time.perf_counter() - start


def _folder(side: str) -> str:
    """A folder name for the reports of one side (`this checkout` or a path)."""
    return "".join(c if c.isalnum() else "_" for c in side)


def plot_args(run: str, rest: list[str], out: Path) -> list[str]:
    """`plot RUN ... --out OUT/plot.png`, or `.svg` for the row that says so."""
    suffix = ".svg" if "--format-svg" in rest else ".png"
    file = str(out / f"plot{suffix}")
    return ["plot", run, *[a for a in rest if a != "--format-svg"], "--out", file]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", nargs="?", default="latest", help="the run (default latest)")
    parser.add_argument("--against", type=Path, help="a checkout of panc to compare with")
    parser.add_argument("--runs", type=int, default=5, help="timings of each (default 5)")
    options = parser.parse_args()
    sides = {"this checkout": ROOT}
    if options.against is not None:
        sides[f"{options.against}"] = options.against.resolve()
    print(f"load average at the start: {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        for label, extra in REPORTS:
            times: dict[str, list[float]] = {name: [] for name in sides}
            for _ in range(options.runs):
                for name, checkout in sides.items():
                    args = ["report", options.run, "--out", str(out / _folder(name)), *extra]
                    times[name].append(timed(checkout, args))
            for name, values in times.items():
                shown = ", ".join(f"{v:.2f}" for v in values)
                print(f"{label}, {name}: median {statistics.median(values):.2f} s ({shown})")
            if options.against is not None:
                new, old = times.values()
                pairs = ", ".join(f"{a / b:.2f}" for a, b in zip(new, old))
                ratio = statistics.median(new) / statistics.median(old)
                print(f"  {label}: {ratio:.2f} of {options.against}'s time (pairs: {pairs})")
        for name in sides:
            sizes = ", ".join(
                f"{p.name} {p.stat().st_size / 1e6:.1f} MB" for p in (out / name).iterdir()
            )
            print(f"files, {name}: {sizes}")
        for label, rest in PLOTS:
            values = [timed(ROOT, plot_args(options.run, rest, out)) for _ in range(3)]
            shown = ", ".join(f"{v:.2f}" for v in values)
            print(f"{label}: median {statistics.median(values):.2f} s ({shown})")
    print(f"load average at the end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
