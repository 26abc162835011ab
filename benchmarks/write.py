"""Benchmark of writing results files: the paper run's cases written by this checkout's
RunWriter and by another checkout's, in one run.

    python benchmarks/write.py --against ../main              # runs the paper suite first
    python benchmarks/write.py --against ../main --results results/<paper run>.h5

Each checkout writes, in a process of its own, the same records (read from a paper run)
into a new results file: its twelve cases (`paper`), and 240 short cases made of their
first 1000 rows (`many`, as a study writes them). Each row is the best of 5, the
checkouts taking turns; the ratio is this checkout's time over the other's. Times on a
shared machine drift: read the ratios of one run, not absolute times across runs.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
REPEATS = 5
PANC_RUN = (sys.executable, "-m", "panc_cli", "run")

# The child: write the records of RESULTS with the panc_cli of CHECKOUT; print seconds.
CHILD = """
import dataclasses, json, sys, tempfile, time
from pathlib import Path
checkout, results, shape = sys.argv[1:4]
sys.path.insert(0, checkout)
from panc_cli import store

with store.ResultsFile(results) as run:
    attrs = run.attrs
    records = [(run.case_data(case_id), run.metrics(case_id)) for case_id in run.case_ids()]
if shape == "many":
    short = []
    for copy in range(20):
        for data, metrics in records:
            case_id = f"{data.case_id}.s{copy:03d}"
            signals = {name: values[:1000] for name, values in data.signals.items()}
            short.append((dataclasses.replace(
                data, case_id=case_id, time=data.time[:1000], signals=signals,
                attrs={**data.attrs, "case_id": case_id}), metrics))
    records = short

class Source:
    name = "bench"
    source = "experiments.yaml"
    text = attrs["experiment_yaml"]
    resolved_json = "{}"
    compression = attrs.get("compression", "none")
    sets = ()
    def sha256(self):
        return attrs["experiment_sha256"]

with tempfile.TemporaryDirectory() as folder:
    start = time.perf_counter()
    writer = store.RunWriter.create(Path(folder), Source(), store.utc_now())
    for data, metrics in records:
        writer.write_case(data, metrics)
    writer.close("complete")
    print(json.dumps(time.perf_counter() - start))
"""


def timed(checkout: Path, results: Path, shape: str) -> float:
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(checkout), str(results), shape],
        capture_output=True,
        text=True,
        check=True,
    )
    return float(json.loads(done.stdout.strip().splitlines()[-1]))


def paper_run(folder: Path) -> Path:
    """The paper suite run by this checkout into `folder`."""
    subprocess.run(
        [*PANC_RUN, str(ROOT / "experiments.yaml"), "--results-dir", str(folder)],
        cwd=ROOT,
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    (path,) = folder.glob("*.h5")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--against", type=Path, required=True, help="the other checkout")
    parser.add_argument("--results", type=Path, help="a paper run (default: run one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as temporary:
        results = args.results or paper_run(Path(temporary))
        print(f"records of {results.name}; this checkout against {args.against}")
        print("| write | this, s | other, s | ratio |")
        print("| --- | --- | --- | --- |")
        for shape in ("paper", "many"):
            ours, theirs = [], []
            for _ in range(REPEATS):
                ours.append(timed(ROOT, results, shape))
                theirs.append(timed(args.against.resolve(), results, shape))
            print(
                f"| {shape} | {min(ours):.3f} | {min(theirs):.3f} | "
                f"{min(ours) / min(theirs):.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
