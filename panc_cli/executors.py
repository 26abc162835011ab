"""Where a run's batches are simulated: here, on this process's threads, or on a Dask cluster.

The runner plans the batches, hands them to an executor with the function that simulates
one (`Simulate`: a batch of cases -> its results and what the results file keeps of each),
and writes each batch as the executor yields it. The executor only decides where that
function runs:

- `LocalExecutor`: in this process, one batch after another, each on `jobs` threads, with
  progress inside each batch.
- `DaskExecutor`: as Dask tasks, one batch a task, on the workers of a scheduler at an
  address, or of a `distributed.LocalCluster` it starts (one worker process per core).
  The client stays the one writer of the results file; the workers send back their
  batches' recorded signals, statuses and metrics.

This module imports neither the engine nor Dask at import time: `panc query` must not
load numba. Its errors that the command line catches (`ClusterRefused`, `WorkerError`)
are declared in panc_cli/errors.py.
"""

from __future__ import annotations

import ipaddress
import json
import logging
import pickle
import re
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from panc_cli import __version__, interrupts
from panc_cli.errors import ClusterRefused, WorkerError
from panc_cli.machine import available_cores
from panc_cli.vocabulary import plural

if TYPE_CHECKING:
    from rich.console import Console

    from panc_cli.config import Case
    from panc_cli.engine.simulate import CaseResult
    from panc_cli.record import CaseData

# A case's result, and what the results file keeps of it (runner.record).
Recorded = tuple["CaseResult", "CaseData"]
# Simulates one batch; the second argument, if not None, is called with (step, steps).
Simulate = Callable[[Sequence["Case"], Callable[[int, int], None] | None], list[Recorded]]
# Seconds to wait for a scheduler to answer, and for its first worker.
CONNECT_SECONDS = 3.0
WORKER_WAIT_SECONDS = 30.0
# Seconds between two looks at the Dask tasks, and so at the stop flag (interrupts.py).
POLL_SECONDS = 0.05
# The form of a scheduler's address that panc connects to, as the messages say it.
ADDRESS_FORM = "tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786"
ADDRESS = re.compile(r"tcp://(?P<host>\[[0-9A-Fa-f:.]+\]|[^:/\[\]]+):(?P<port>[0-9]{1,5})")
HOST_NAME = re.compile(
    r"[A-Za-z0-9_]([A-Za-z0-9_-]*[A-Za-z0-9_])?(\.[A-Za-z0-9_]([A-Za-z0-9_-]*[A-Za-z0-9_])?)*"
)
# Dask batches: at least this many per worker thread, so that a worker that finishes
# early finds work; at most this many cases each, so that the client writes while the
# workers simulate and has little left to write when they are done.
BATCHES_PER_THREAD, DASK_BATCH_CASES = 4, 50


class SchedulerLost(Exception):
    """The Dask scheduler went away during the run (exit 1): the run cannot finish there;
    the message names the scheduler."""


class Executor(Protocol):
    """Runs a run's batches; a context manager that releases what `start` took."""

    shows_steps: bool  # whether `report` is called inside a batch (local) or not (Dask)

    def start(self, console: Console) -> None:
        """Make ready to simulate (load the engine, reach the workers), before any file
        is written: a refusal here writes nothing."""

    def plan(self, cases: Sequence[Case], max_batch: int) -> list[list[Case]]:
        """The batches of `cases`, each of at most `max_batch` cases."""

    def completed(
        self,
        batches: Sequence[Sequence[Case]],
        simulate: Simulate,
        report: Callable[[int, int, int], None],
    ) -> Iterator[tuple[int, list[Recorded]]]:
        """(batch index, its records) of each batch as it finishes, in any order;
        `report(index, k, n)` on progress inside batch `index` where it can be seen."""

    def __enter__(self) -> Executor: ...

    def __exit__(self, *exc: object) -> None: ...


class LocalExecutor:
    """Batches one after another in this process, each on `jobs` threads (default: every
    core this process may use)."""

    shows_steps = True

    def __init__(self, jobs: int | None = None) -> None:
        self.jobs = jobs

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def start(self, console: Console) -> None:
        from panc_cli.engine.kernel import set_threads

        set_threads(available_cores() if self.jobs is None else self.jobs)
        prepare_engine(console)

    def plan(self, cases: Sequence[Case], max_batch: int) -> list[list[Case]]:
        from panc_cli.engine.simulate import plan_batches

        return plan_batches(cases, max_batch)

    def completed(
        self,
        batches: Sequence[Sequence[Case]],
        simulate: Simulate,
        report: Callable[[int, int, int], None],
    ) -> Iterator[tuple[int, list[Recorded]]]:
        for index, batch in enumerate(batches):
            interrupts.check()

            def progress(k: int, n: int, index: int = index) -> None:
                # Called between two kernel calls of the batch: a signal stops it here,
                # the batch's results dropped, the batches written before it kept.
                interrupts.check()
                report(index, k, n)

            yield index, simulate(batch, progress)


def prepare_engine(console: Console) -> None:
    """Load the compiled engine, or compile it on a machine's first run, and say so."""
    from panc_cli.engine.simulate import compile_engine

    with console.status("loading the engine (the first run on a machine compiles it)"):
        seconds = compile_engine()
    if seconds is not None:
        console.print(f"compiling the engine, once: {seconds:.1f} s")


class DaskExecutor:
    """Batches as Dask tasks on a cluster's workers, written by this client as they finish.

    scheduler: a scheduler's address (`tcp://host:8786`); scheduler_file: the JSON file a
    scheduler wrote (`dask scheduler --scheduler-file PATH`, dask-jobqueue); neither: a
    LocalCluster of `workers` processes (default: one per core) of one thread each.
    """

    shows_steps = False

    def __init__(
        self,
        scheduler: str | None = None,
        scheduler_file: Path | None = None,
        workers: int | None = None,
    ) -> None:
        if scheduler is not None and scheduler_file is not None:
            raise ClusterRefused("--scheduler and --scheduler-file: give one, not both")
        if workers is not None and (scheduler is not None or scheduler_file is not None):
            raise ClusterRefused(
                "--jobs sets the workers of a cluster on this machine; a scheduler's workers "
                "bring their own threads (dask worker --nthreads N): leave --jobs out"
            )
        if scheduler is not None:  # before anything else: a typo is refused at once
            scheduler_address(scheduler, f"--scheduler {scheduler!r}")
        self.scheduler = scheduler
        self.scheduler_file = scheduler_file
        self.workers = workers
        self.client: Any = None
        self.cluster: Any = None
        self.threads = 0
        self.futures: dict[Any, int] = {}
        self.console: Console | None = None
        self.where = ""  # the scheduler, as the messages name it
        self.lost = False  # whether the scheduler went away
        self.log_levels: dict[str, int] = {}  # of Dask's loggers, restored by close
        self.scratch: Path | None = None  # a LocalCluster's workers' folder, removed by close
        self.ready_in = 0.0  # s: from start() to workers ready, the engine loaded
        self.ready_at = 0.0  # time.monotonic() then

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        stopped = kind is not None
        if stopped and interrupts.received() > 1:  # a second signal while the run stopped
            self._leave()
            return
        if stopped and interrupts.received() and self.cluster is not None and self.console:
            self.console.print("stopping the Dask cluster on this machine (Ctrl-C again: at once)")
        if not stopped:
            self._say_if_it_did_not_pay()
        try:
            with interrupts.cuttable():  # "Ctrl-C again: at once"
                self.close()
        except KeyboardInterrupt:
            if not stopped:
                raise
            self._leave()

    def _say_if_it_did_not_pay(self) -> None:
        """Say once, on stderr, when a LocalCluster took longer to start (processes, the
        engine loaded on each) than its workers then ran the cases for: the rule by which
        a run this small is quicker in this process (--executor local), whose start is
        the engine's load alone. A scheduler's cluster was there before: nothing said."""
        if self.cluster is None or self.console is None or not self.ready_at:
            return
        ran = time.monotonic() - self.ready_at
        if self.ready_in > ran:
            self.console.print(
                f"note: starting the Dask cluster on this machine took {self.ready_in:.1f} s, "
                f"longer than the {ran:.1f} s it then ran the cases for; a run this small "
                "is quicker without it (--executor local)",
                markup=False,
            )

    def _leave(self) -> None:
        """Leave a stopped run's cluster without waiting, at exit too: a LocalCluster's
        processes end with this one, a scheduler forgets the tasks of a client gone."""
        if self.cluster is not None:
            self.cluster.shutdown_on_close = False

    def start(self, console: Console) -> None:
        try:
            import distributed
        except ImportError:
            raise ClusterRefused(
                "--executor dask needs Dask's distributed scheduler: pip install 'panc[dask]'"
            ) from None
        self.console = console
        self.log_levels = _quiet_dask()
        began = time.monotonic()
        where = self.where = self._connect(distributed, console)
        prepare, _ = worker_functions(__version__)
        with console.status(f"loading the engine on the workers of {where}"):
            loaded = self.client.run(prepare, on_error="return")
        # A worker without panc, or with another version, fails before anything is written.
        unfit = [
            str(answer)  # worker_functions' check: it names the worker
            if isinstance(answer, RuntimeError)
            else f"the Dask worker at {address} could not load the engine: {answer!r}"
            for address, answer in loaded.items()
            if isinstance(answer, Exception)
        ]
        if unfit:
            raise WorkerError("; ".join(unfit))
        self.ready_at = time.monotonic()
        self.ready_in = self.ready_at - began
        compiled = [seconds for seconds in loaded.values() if seconds is not None]
        if compiled:
            console.print(f"compiling the engine on the workers, once: {max(compiled):.1f} s")
        self.threads = sum(self.client.nthreads().values())
        console.print(
            f"Dask: {plural(len(loaded), 'worker')}, {plural(self.threads, 'thread')} at {where}",
            markup=False,
        )

    def _connect(self, distributed: Any, console: Console) -> str:
        """Reach the scheduler (or start a LocalCluster) and wait for a worker; where it is."""
        if self.scheduler is None and self.scheduler_file is None:
            starting = console.status("starting a Dask cluster on this machine")
            # The workers' scratch folder a private one, not Dask's default (a folder
            # `dask-scratch-space` left where it is configured or in the working folder).
            self.scratch = Path(tempfile.mkdtemp(prefix="panc-dask-"))
            with starting, _no_ctrl_c_in_children():
                self.cluster = distributed.LocalCluster(
                    local_directory=str(self.scratch),
                    n_workers=self.workers or available_cores(),
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    # No dashboard; the scheduler's HTTP server on loopback, on a free port.
                    scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                    # A worker's errors reach panc through its tasks; logged, they are
                    # noise (tracebacks of a heartbeat when a stopped run closes).
                    silence_logs=logging.CRITICAL,
                )
            self.client = distributed.Client(self.cluster)
            return f"a LocalCluster ({self.cluster.scheduler_address})"
        if self.scheduler_file is not None:
            address = _address_in(self.scheduler_file)
            scheduler_address(address, f"--scheduler-file {self.scheduler_file}: its address")
            where = f"{address} (from --scheduler-file {self.scheduler_file})"
        else:
            address = self.scheduler
            where = address
        try:
            with console.status(f"connecting to the Dask scheduler at {address}"):
                self.client = distributed.Client(
                    address, timeout=CONNECT_SECONDS, set_as_default=False
                )
        except (OSError, TimeoutError, ValueError) as error:
            raise ClusterRefused(
                f"no Dask scheduler answered at {where} within {CONNECT_SECONDS:g} s "
                f"({error}); start one (dask scheduler) or correct the address"
            ) from None
        try:
            with console.status(f"waiting for a Dask worker at {address}"):
                self.client.wait_for_workers(1, timeout=WORKER_WAIT_SECONDS)
        except TimeoutError:
            raise ClusterRefused(
                f"the Dask scheduler at {where} has no worker after "
                f"{WORKER_WAIT_SECONDS:g} s; start one with: dask worker {address}"
            ) from None
        return where

    def plan(self, cases: Sequence[Case], max_batch: int) -> list[list[Case]]:
        from panc_cli.engine.simulate import plan_batches

        share = len(cases) // (BATCHES_PER_THREAD * max(1, self.threads))
        return plan_batches(cases, max(1, min(max_batch, DASK_BATCH_CASES, share)))

    def completed(
        self,
        batches: Sequence[Sequence[Case]],
        simulate: Simulate,
        report: Callable[[int, int, int], None],
    ) -> Iterator[tuple[int, list[Recorded]]]:
        import distributed

        _, on_worker = worker_functions(__version__)
        # Pickled here, unpickled on the worker after its panc is checked: a scheduler or a
        # worker without panc cannot unpickle a Case.
        self.futures = {
            self.client.submit(on_worker, pickle.dumps((simulate, batch)), pure=False): index
            for index, batch in enumerate(batches)
        }
        finished = distributed.as_completed(list(self.futures), loop=self.client.loop)
        # Polled, not waited on: a signal's flag is read every POLL_SECONDS.
        while not finished.is_empty():
            interrupts.check()
            ready = finished.next_batch(block=False)
            if not ready:
                time.sleep(POLL_SECONDS)
            for future in ready:
                index = self.futures.pop(future)
                yield index, self._records(future, batches[index])

    def _records(self, future: Any, batch: Sequence[Case]) -> list[Recorded]:
        """The records of a finished task; SchedulerLost if the client lost the scheduler
        (Dask then cancels every task), WorkerError if the task failed."""
        from distributed.comm import CommClosedError

        try:
            return pickle.loads(future.result())
        except Exception as error:
            # A result is gathered through the scheduler: its connection closing then is a
            # CommClosedError, the other futures' the cancellation's reason.
            reason = getattr(error, "reason", None)
            if reason == "scheduler-connection-lost" or isinstance(error, CommClosedError):
                self.lost = True
                raise SchedulerLost(
                    f"the Dask scheduler at {self.where} was lost (its connection closed) "
                    "while the run waited for its batches"
                ) from None
            raise WorkerError(
                f"the batch of {plural(len(batch), 'case')} from {batch[0].case_id} "
                f"failed on the Dask cluster: {error}"
            ) from None

    def close(self) -> None:
        """Cancel the batches not yet done, leave the scheduler, stop a LocalCluster.
        A lost scheduler is not asked anything: the client only closes."""
        if self.client is not None:
            if self.lost:
                with suppress(TimeoutError):  # it tries to reach the scheduler again
                    self.client.close(timeout=CONNECT_SECONDS)
            else:
                if self.futures:
                    self.client.cancel(list(self.futures))
                self.client.close()
            self.futures = {}
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None
        if self.scratch is not None:
            shutil.rmtree(self.scratch, ignore_errors=True)
            self.scratch = None
        for name, level in self.log_levels.items():
            logging.getLogger(name).setLevel(level)
        self.log_levels = {}


def scheduler_address(address: str, given: str) -> None:
    """Refuse (ClusterRefused, naming `given`: the option, or the file it came from) an
    address that is not of ADDRESS_FORM: a host name, an IPv4 address or an [IPv6] one,
    and a port from 1 to 65535. Checked before connecting: Dask would take seconds to
    say less."""
    found = ADDRESS.fullmatch(address)
    if found is None or not 0 < int(found["port"]) < 2**16 or not _host(found["host"]):
        raise ClusterRefused(f"{given}: not a Dask scheduler address; give it as {ADDRESS_FORM}")


def _host(host: str) -> bool:
    """Whether `host` (of an address) is a host name, an IPv4 address or an [IPv6] one."""
    bracketed = host.startswith("[") and host.endswith("]")
    try:
        address = ipaddress.ip_address(host[1:-1] if bracketed else host)
    except ValueError:
        return not bracketed and HOST_NAME.fullmatch(host) is not None
    return bracketed == (address.version == 6)


def _address_in(scheduler_file: Path) -> str:
    """The scheduler address that a `dask scheduler --scheduler-file` wrote."""
    try:
        address = json.loads(Path(scheduler_file).read_text())["address"]
    except FileNotFoundError:
        raise ClusterRefused(
            f"--scheduler-file {scheduler_file}: no such file; start a scheduler with "
            f"dask scheduler --scheduler-file {scheduler_file}"
        ) from None
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ClusterRefused(
            f"--scheduler-file {scheduler_file}: not a Dask scheduler file ({error!r}); "
            "name the file that dask scheduler --scheduler-file wrote"
        ) from None
    if not isinstance(address, str):
        raise ClusterRefused(f"--scheduler-file {scheduler_file}: its address is not text")
    return address


def _quiet_dask() -> dict[str, int]:
    """Silence the loggers of Dask's distributed in this process; their levels before.

    Dask logs its failures with their tracebacks (a lost scheduler, each attempt to reach
    it again); panc says them once, in its words (SchedulerLost, WorkerError)."""
    names = ["distributed"]
    names += [
        name for name in logging.Logger.manager.loggerDict if name.startswith("distributed.")
    ]
    levels = {name: logging.getLogger(name).level for name in names}
    for name in names:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    return levels


@contextmanager
def _no_ctrl_c_in_children() -> Iterator[None]:
    """Start processes that ignore SIGINT: Ctrl-C in a terminal reaches the whole process
    group, and the LocalCluster's workers must be stopped by this client, not die mid-task.

    CPython installs its KeyboardInterrupt handler only where SIGINT is not ignored, and an
    ignored signal stays ignored in a spawned child.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def worker_functions(
    version: str,
) -> tuple[Callable[[Any], float | None], Callable[[bytes], bytes]]:
    """The two functions a Dask worker runs: `prepare(dask_worker)` (through `Client.run`)
    loads the engine (its compile seconds, or None), the task `simulate(payload)` runs a
    pickled `(Simulate, batch)` and returns its records, pickled.

    Both first check that the worker's panc is `version`, and raise a RuntimeError naming
    the worker and both versions if not. They are closures on purpose: cloudpickle sends
    them by value, so that a worker (or scheduler) without panc can run them and say so.
    """

    def check(address: str) -> None:
        import sys

        try:
            import panc_cli
        except ImportError:
            found = f"no panc (its Python, {sys.executable}, cannot import panc_cli)"
        else:
            if panc_cli.__version__ == version:
                return
            found = f"panc {panc_cli.__version__}"
        raise RuntimeError(
            f"the Dask worker at {address} has {found}, this client panc "
            f"{version}: install panc {version} on every worker"
        )

    def prepare(dask_worker: Any) -> float | None:
        check(dask_worker.address)
        from panc_cli.engine.simulate import compile_engine

        return compile_engine()

    def simulate(payload: bytes) -> bytes:
        import pickle

        from distributed import get_worker

        check(get_worker().address)

        from panc_cli.executors import simulate_here

        return pickle.dumps(simulate_here(*pickle.loads(payload)))

    return prepare, simulate


_ONE_AT_A_TIME = threading.Lock()


def simulate_here(simulate: Simulate, batch: Sequence[Case]) -> list[Recorded]:
    """A batch on this Dask worker, on one core: the worker's threads are its cores.

    numba's `workqueue` threading layer (the one left where neither OpenMP nor TBB is
    found) cannot run two kernels at once: there the batches of a worker take turns, each
    on all of its threads.
    """
    import numba
    from distributed import get_worker

    from panc_cli.engine.kernel import set_threads
    from panc_cli.engine.simulate import compile_engine

    compile_engine()  # the threading layer is known once a kernel has run
    if numba.threading_layer() != "workqueue":
        set_threads(1)  # per thread: the other Dask threads have their own
        return simulate(batch, None)
    with _ONE_AT_A_TIME:
        set_threads(get_worker().state.nthreads)
        return simulate(batch, None)
