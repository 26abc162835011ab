"""Run ids and folders of runs: reserving an id, listing, `latest`, RUN resolved, resuming."""

from __future__ import annotations

import datetime as dt
import json
import os
import re
import shlex
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from panc_cli.errors import ResultsError
from panc_cli.store.format import (
    PARTIAL,
    RUN_ID,
    RUN_ID_LENGTH,
    WriteFault,
    _current,
    _open_for_reading,
    _text,
)
from panc_cli.vocabulary import closest, closest_first


def run_command(
    experiment: str, selection: Sequence[str], sets: Sequence[str], options: Sequence[str] = ()
) -> str:
    """`panc run EXPERIMENT --only GLOB ... --set PATH=VALUE ... OPTIONS`, each word quoted
    for a POSIX shell; `options` are given quoted already."""
    words = ["panc run", shlex.quote(experiment)]
    words += [f"--only {shlex.quote(glob)}" for glob in selection]
    words += [f"--set {shlex.quote(given)}" for given in sets]
    return " ".join([*words, *options])


def resume_command(
    experiment: str,
    selection: Sequence[str],
    sets: Sequence[str],
    path: Path | str,
    options: Sequence[str] = (),
) -> str:
    """The `panc run ... --resume PATH` that finishes a run of `experiment` (a path) with
    these `--only` globs and `--set` changes; `options` (where it runs: `--jobs 2`, ...)
    come before `--resume`."""
    return run_command(experiment, selection, sets, [*options, "--resume", shlex.quote(str(path))])


def recorded_experiment_path(attrs: Mapping[str, Any]) -> str:
    """The experiment file's path as `panc run` was given it, from a run's root attribute
    `experiment_path`; `EXPERIMENTS.yaml` for a file that does not record it (an older
    panc wrote it) or records something that is not text."""
    experiment = attrs.get("experiment_path")
    return experiment if isinstance(experiment, str) and experiment else "EXPERIMENTS.yaml"


def recorded_resume_command(attrs: Mapping[str, Any], path: Path) -> str:
    """The resume command of a run as its file's root attributes record it (the file is
    not trusted: what is not text is left out)."""
    selection = attrs.get("selection")
    try:
        sets = json.loads(attrs.get("set", "[]"))
    except (TypeError, ValueError):
        sets = []
    return resume_command(
        recorded_experiment_path(attrs),
        selection.split() if isinstance(selection, str) else [],
        [given for given in sets if isinstance(given, str)] if isinstance(sets, list) else [],
        path,
    )


def utc_now() -> dt.datetime:
    return dt.datetime.now(dt.timezone.utc).replace(microsecond=0)


def make_folder(folder: Path) -> None:
    """Create `folder` (and its parents); a path that cannot be one is the user's to fix."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ResultsError(
            f"{folder}: cannot be used as a folder ({error.strerror or error}); "
            "give a directory path"
        ) from None


def reserve_run_id(
    results_dir: Path,
    name: str,
    now: dt.datetime,
    content: Callable[[str], bytes] = lambda run_id: b"",
) -> tuple[str, Path]:
    """Create the `.partial` file of a new run atomically; returns its id and path.

    `O_EXCL` makes two runs started at once in one directory take different ids.
    `content(run_id)` is written at once, so a kill leaves the file empty or whole.
    """
    base = f"{now.strftime('%Y%m%dT%H%M%SZ')}-{name}"
    if not RUN_ID.fullmatch(f"{base}-9999"):  # the id with the longest suffix it may take
        raise ResultsError(
            f"run name {name[:60]}...: too long for a run id ({RUN_ID_LENGTH} characters at "
            "most, its start time and a `-N` suffix included); give a shorter --name"
        )
    make_folder(results_dir)
    for n in range(1, 10_000):
        run_id = base if n == 1 else f"{base}-{n}"
        final = results_dir / f"{run_id}.h5"
        partial = results_dir / f"{run_id}.h5{PARTIAL}"
        if final.exists():
            continue
        data = content(run_id)
        try:
            fd = os.open(partial, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            continue
        except OSError as error:
            raise ResultsError(f"{partial}: cannot create the results file ({error})") from None
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view) :]
        except OSError as error:
            partial.unlink()
            raise WriteFault(partial, error, kept=False) from None
        finally:
            os.close(fd)
        if final.exists():  # a run of this id was renamed between our check and our create
            partial.unlink()
            continue
        return run_id, partial
    raise ResultsError(f"{results_dir}: no free run id for {base}")


def selection_suffix(globs: Sequence[str]) -> str:
    """`-only-disturbed-neural-tnc`: what a run id says of the `--only` globs of its run."""
    parts = [re.sub(r"[^A-Za-z0-9_.-]+", "", glob).strip("-_.") or "x" for glob in globs]
    return "-only-" + "_".join(parts)[:60]


def _latest(folder: Path, name: str | None) -> Path:
    """The newest complete run of `folder`: named `name`, or else the newest of every case
    of its experiment (then the newest of any)."""
    runs = [path for path in list_runs(folder) if RUN_ID.fullmatch(run_id_of(path))]
    if not runs:
        raise ResultsError(f"{folder}: no runs yet; {_first_run(folder)}")
    described = []
    for path in reversed(runs):
        try:
            with _open_for_reading(path) as file:
                attrs = {k: _text(file.attrs.get(k, "")) for k in ("run_name", "selection")}
                experiment = _text(file.attrs.get("experiment_name", ""))
        except OSError:
            continue
        run_name = attrs["run_name"] or experiment
        if name is None and not attrs["selection"]:
            return path
        if name is not None and run_name == name:
            return path
        described.append(run_name)
    if name is None:
        return runs[-1]
    names = ", ".join(closest_first(name, dict.fromkeys(described)))
    raise ResultsError(f"latest:{name}: no complete run of that name in {folder}; names: {names}")


def _first_run(folder: Path) -> str:
    """The advice for a folder with no run: the command that writes one there."""
    command = f"panc run experiments.yaml --results-dir {shlex.quote(str(folder))}"
    return f"write one there with `{command}`"


def results_folder(results_dir: str | Path) -> Path:
    """`results_dir` as a folder to read runs from; `ResultsError` if it is none, naming
    the existing folder beside it whose name is closest, if one is close (a misspelling
    must not read as an empty store)."""
    folder = Path(results_dir)
    if folder.is_dir():
        return folder
    if folder.exists():
        raise ResultsError(f"{folder}: not a folder; give the folder of the results files")
    try:
        beside = [path.name for path in folder.parent.iterdir() if path.is_dir()]
    except OSError:  # the parent is missing too, or unreadable
        beside = []
    guess = closest(folder.name, beside)
    advice = _first_run(folder)
    if guess:
        advice = f"did you mean {folder.parent / guess}? Or {advice}"
    raise ResultsError(f"{folder}: no such folder, so no runs yet; {advice}")


def run_id_of(path: Path) -> str:
    """The run id a results file's name carries (its name less `.h5` or `.h5.partial`)."""
    name = path.name
    return name.removesuffix(PARTIAL).removesuffix(".h5")


def list_runs(results_dir: str | Path, partial: bool = False) -> list[Path]:
    """The results files of a directory, oldest first; with `partial`, unfinished ones too;
    `ResultsError` for a directory that does not exist (`results_folder`).

    Ordered by the UTC time their run id starts with, then by modification time (runs
    started in the same second); files whose name is not a run id come first.
    """
    folder = results_folder(results_dir)
    patterns = ("*.h5", f"*.h5{PARTIAL}") if partial else ("*.h5",)
    files = [path for pattern in patterns for path in folder.glob(pattern)]

    def order(path: Path) -> tuple[bool, str, float]:
        match = RUN_ID.fullmatch(run_id_of(path))
        return (match is not None, match.group(1) if match else "", path.stat().st_mtime)

    return sorted(files, key=order)


def run_form(run: str | None) -> str:
    """Which form of RUN `run` is: `latest` (None too), `latest:NAME`, `path` (it ends in
    `.h5` or `.partial`, or names a file) or `id` (`resolve_run`)."""
    if run is None or run == "latest":
        return "latest"
    if run.startswith("latest:"):
        return "latest:NAME"
    candidate = _current(Path(run))
    return "path" if candidate.suffix in (".h5", PARTIAL) or candidate.exists() else "id"


def resolve_run(run: str | None, results_dir: str | Path) -> Path:
    """RUN of the command line (`run_form`): a path (of a `.partial` renamed since: its
    `.h5`), a run id, `latest` (the default) or `latest:NAME`.

    `latest` is the newest complete run of every case of its experiment (not one made with
    `--only`), or if there is none the newest complete run; `latest:NAME` the newest
    complete run named NAME (`panc run --name`, by default the experiment's name).
    """
    folder = Path(results_dir)
    if run == "latest:":
        raise ResultsError("latest:: give a run name after the colon, e.g. latest:paper")
    run, form = run or "latest", run_form(run)
    if form == "latest":
        return _latest(folder, None)
    if form == "latest:NAME":
        return _latest(folder, run.split(":", 1)[1])
    if form == "path":
        candidate = _current(Path(run))
        if not candidate.exists():
            raise ResultsError(f"{candidate}: no such results file")
        return candidate
    for path in (folder / f"{run}.h5", folder / f"{run}.h5{PARTIAL}"):
        if path.exists():
            return path
    ids = [run_id_of(path) for path in list_runs(folder, partial=True)]
    if not ids:
        raise ResultsError(f"{run}: no such run; {folder} has no runs yet; {_first_run(folder)}")
    ids = closest_first(run, ids)
    shown = ", ".join(ids[:20]) + (f", ... ({len(ids)} in all)" if len(ids) > 20 else "")
    raise ResultsError(f"{run}: no such run in {folder}; the runs, closest first: {shown}")
