"""Benchmark of writing results files: the paper run's cases written by this checkout's
RunWriter and by another checkout's, in one run.

    python benchmarks/write.py --against ../main              # runs the paper suite first
    python benchmarks/write.py --against ../main --results results/<paper run>.h5

Each checkout writes, in a process of its own, the same records (read from a paper run
of either results format by this checkout) into a new results file: its twelve cases
(`paper`), and 240 short cases made of their first 1000 rows (`many`, as a study writes
them). A RunWriter of format 2 writes them in batches (`write_batch`: the twelve in one,
the 240 in one), one of format 1 a case at a time (`write_case`). Each row is the best
of 5, the checkouts taking turns; the ratio is this checkout's time over the other's. Times on a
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
# Format 2's batches, cases: all the paper run's in one, 240 (every short case) for `many`.
BATCHES = {"paper": 0, "many": 240}
PANC_RUN = (sys.executable, "-m", "panc_cli", "run")

# The records of RESULTS, read with this checkout's panc_cli (which reads results files
# of either format), pickled as plain fields to RECORDS for the writing children; each
# record's `steps`, the planned steps n of its time grid (format 2), set: round(T / dt)
# for `paper`, and n of its first 1000 rows for `many`.
RECORDS_CHILD = """
import pickle, sys
checkout, results, records = sys.argv[1:4]
sys.path.insert(0, checkout)
from panc_cli import store

def fields(data, case_id=None, rows=None):
    time = data.time[:rows]
    simulation = data.config["parameters"]["simulation"]
    steps = round((time[-1] if rows else simulation["duration"]) / simulation["dt"])
    case_id = case_id or data.case_id
    return dict(
        case_id=case_id, status=data.status, time=time,
        signals={name: values[:rows] for name, values in data.signals.items()},
        config=data.config, metrics=dict(data.metrics),
        attrs={**data.attrs, "case_id": case_id, "steps": steps,
               "steps_completed": min(steps, data.attrs["steps_completed"])})

with store.ResultsFile(results) as run:
    attrs = {key: run.attrs[key] for key in ("experiment_yaml", "experiment_sha256")}
    attrs["compression"] = run.attrs.get("compression", "none")
    records = [run.case_data(case_id) for case_id in run.case_ids()]
shapes = {
    "paper": [fields(data) for data in records],
    "many": [
        fields(data, f"{data.case_id}.s{copy:03d}", 1000)
        for copy in range(20) for data in records
    ],
}
with open(sys.argv[3], "wb") as f:
    pickle.dump((attrs, shapes), f)
"""

# The child: write the records of shape SHAPE in RECORDS with the panc_cli of CHECKOUT;
# print seconds. Format 2's RunWriter writes batches (`write_batch`, of BATCH cases at
# most, 0: all in one), as the runner does; format 1's writes a case at a time
# (`write_case`) and keeps no `steps`.
CHILD = """
import pickle, sys, tempfile, time
from pathlib import Path
checkout, records, shape, batch = *sys.argv[1:4], int(sys.argv[4])
sys.path.insert(0, checkout)
from panc_cli import store
from panc_cli.record import CaseData

with open(records, "rb") as f:
    attrs, shapes = pickle.load(f)
batches = hasattr(store.RunWriter, "write_batch")
if not batches:
    for fields in shapes[shape]:
        del fields["attrs"]["steps"]
cases = [CaseData(**fields) for fields in shapes[shape]]
batch = batch or len(cases)

class Source:
    name = "bench"
    source = "experiments.yaml"
    text = attrs["experiment_yaml"]
    resolved_json = "{}"
    compression = attrs["compression"]
    sets = ()
    def sha256(self):
        return attrs["experiment_sha256"]

with tempfile.TemporaryDirectory() as folder:
    start = time.perf_counter()
    writer = store.RunWriter.create(Path(folder), Source(), store.utc_now())
    if batches:
        writer.expect([case.case_id for case in cases])
        for at in range(0, len(cases), batch):
            writer.write_batch(cases[at : at + batch])
    else:
        for case in cases:
            writer.write_case(case, case.metrics)
    writer.close("complete")
    print(time.perf_counter() - start)
"""


def records(results: Path, folder: Path) -> Path:
    """The records of `results` for the writing children (RECORDS_CHILD), in `folder`."""
    path = folder / "records.pickle"
    subprocess.run(
        [sys.executable, "-c", RECORDS_CHILD, str(ROOT), str(results), str(path)], check=True
    )
    return path


def timed(checkout: Path, records: Path, shape: str) -> float:
    """Seconds `checkout`'s RunWriter takes to write the records of `shape`."""
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(checkout), str(records), shape, str(BATCHES[shape])],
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
        kept = records(results, Path(temporary))
        print(f"records of {results.name}; this checkout against {args.against}")
        print("| write | this, s | other, s | ratio |")
        print("| --- | --- | --- | --- |")
        for shape in ("paper", "many"):
            ours, theirs = [], []
            for _ in range(REPEATS):
                ours.append(timed(ROOT, kept, shape))
                theirs.append(timed(args.against.resolve(), kept, shape))
            print(
                f"| {shape} | {min(ours):.3f} | {min(theirs):.3f} | "
                f"{min(ours) / min(theirs):.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
