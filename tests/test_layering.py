"""Which parts a command loads: reading results compiles nothing, running plots nothing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import PAPER

# Runs `panc ARGS` in a fresh interpreter, then prints the top-level modules it imported.
PROBE = """
import sys
from panc_cli.cli import main
sys.argv = ["panc", *sys.argv[1:]]
try:
    main()
except SystemExit:
    pass
print("MODULES", " ".join(sorted({name.split(".")[0] for name in sys.modules})))
print("ENGINE", any(name.startswith("panc_cli.engine") for name in sys.modules))
"""


def loaded(*args: str) -> tuple[set[str], bool]:
    """The top-level modules `panc ARGS` imports, and whether it imports panc's engine."""
    done = subprocess.run(
        [sys.executable, "-c", PROBE, *args], capture_output=True, text=True, check=True
    )
    lines = dict(line.split(" ", 1) for line in done.stdout.splitlines() if " " in line)
    return set(lines["MODULES"].split()), lines["ENGINE"] == "True"


def test_importing_panc_loads_neither_the_engine_nor_numba() -> None:
    probe = "import sys, panc_cli; print(sorted(m for m in sys.modules if 'numba' in m or "
    probe += "m.startswith(('panc_cli.engine', 'panc_cli.config'))))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_queries_load_neither_the_engine_nor_numba(paper_run: Path) -> None:
    for args in (
        ("query", "runs", "--results-dir", str(paper_run.parent)),
        ("query", "metrics", str(paper_run), "--format", "csv"),
        ("claims", str(paper_run), "--format", "json"),
    ):
        modules, engine = loaded(*args)
        assert "numba" not in modules and not engine, args


def test_a_run_loads_no_plotting_or_dataframe_library(tmp_path: Path) -> None:
    short = tmp_path / "short.yaml"
    short.write_text(PAPER.read_text().replace("duration: 125.66370614359172", "duration: 0.01"))
    modules, engine = loaded("run", str(short), "--results-dir", str(tmp_path))
    assert engine and "numba" in modules
    assert not modules & {"matplotlib", "pandas", "xarray"}


def test_a_plot_loads_neither_the_engine_nor_numba(paper_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "e_c.png"
    args = ("plot", str(paper_run), "--case", "disturbed-neural-tnc", "--signal", "e_c")
    modules, engine = loaded(*args, "--out", str(out))
    assert out.exists()
    assert "numba" not in modules and not engine


# A run, then numba compiling np.dot and np.correlate in the same process.
LINEAR_ALGEBRA_AFTER_A_RUN = """
import sys
import numba
import numpy as np
from panc_cli.cli import main
sys.argv = ["panc", *sys.argv[1:]]
try:
    main()
except SystemExit:
    pass
print("AFTER_RUN", "scipy.linalg" in sys.modules)
dot = numba.njit(lambda a, b: np.dot(a, b))
correlate = numba.njit(lambda a, b: np.correlate(a, b))
a, b = np.arange(3.0), np.array([2.0, -1.0])
print("DOT", dot(a, a), np.dot(a, a))
print("CORRELATE", correlate(a, b).tolist(), np.correlate(a, b).tolist())
"""


def test_a_run_loads_no_linear_algebra_and_numba_still_has_it(tmp_path: Path) -> None:
    """numba's array functions load without SciPy's BLAS (panc_cli.engine.loading): a run
    imports no scipy.linalg, and numba code compiled after it still has np.dot (SciPy
    imported then) and np.correlate (numba's own loop), each equal to NumPy's."""
    short = tmp_path / "short.yaml"
    short.write_text(PAPER.read_text().replace("duration: 125.66370614359172", "duration: 0.01"))
    args = ("run", str(short), "--results-dir", str(tmp_path))
    done = subprocess.run(
        [sys.executable, "-c", LINEAR_ALGEBRA_AFTER_A_RUN, *args], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    lines = dict(line.split(" ", 1) for line in done.stdout.splitlines() if " " in line)
    assert lines["AFTER_RUN"] == "False"
    assert lines["DOT"] == "5.0 5.0"
    assert lines["CORRELATE"] == "[-1.0, 0.0] [-1.0, 0.0]"
