"""The HDF5 results files (docs/results.md): writing a run safely, and reading it back.

The store knows files, arrays and attributes, not what computed them: it imports
neither the engine nor the config. A run is written to `<run_id>.h5.partial` and renamed
to `<run_id>.h5` when it ends. Each case group is flushed as soon as it is written; its
`status` attribute is written last, so a group without one is unfinished.

Each change (a case, the study table, the closing status) is made under an exclusive
lock and ends with a flush; readers of a `.partial` hold a shared lock while they read,
so they only see the file as a flush left it. A failed write puts the file back as the
last flush left it (`_UndoFile`), and the run ends with a `WriteFault`.

    format.py   the file's names and errors; how files and attributes are opened and read
    layout.py   format 2's layout: the case table's columns, grids, chunks, text as bytes
    cases.py    a file's cases read back, from format 2's tables or format 1's groups
    locks.py    the writer's and the readers' locks
    runs.py     run ids, folders of runs, `latest`, RUN resolved, the resume command
    writer.py   RunWriter: a run's file written safely, datasets and attributes made low-level
    reader.py   ResultsFile: a results file read back
"""

from panc_cli.errors import ResultsError
from panc_cli.store.format import (
    COMPONENT_AXES,
    FORMAT_1,
    PARTIAL,
    SCHEMA,
    WriteFault,
    sha256_hex,
)
from panc_cli.store.reader import ResultsFile
from panc_cli.store.runs import (
    list_runs,
    make_folder,
    recorded_experiment_path,
    recorded_resume_command,
    reserve_run_id,
    resolve_run,
    resume_command,
    run_command,
    run_form,
    utc_now,
)
from panc_cli.store.writer import RunWriter

__all__ = [
    "COMPONENT_AXES",
    "FORMAT_1",
    "PARTIAL",
    "SCHEMA",
    "ResultsError",
    "ResultsFile",
    "RunWriter",
    "WriteFault",
    "list_runs",
    "make_folder",
    "recorded_experiment_path",
    "recorded_resume_command",
    "reserve_run_id",
    "resolve_run",
    "resume_command",
    "run_command",
    "run_form",
    "sha256_hex",
    "utc_now",
]
