"""A Dask cluster of real processes on loopback for the executor tests.

`dask scheduler` and `dask worker` processes on 127.0.0.1 at a free port, started and
stopped by the test, every wait bounded. A worker may start with a few lines of Python
first (`prelude`), e.g. to hide panc from it or to give it another version.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import distributed

DASK = str(Path(sys.executable).parent / "dask")
# Seconds to wait for the scheduler or a worker to come up, and for a process to end;
# and how long `close` lets processes end on SIGTERM before it kills them (no test is
# about how a worker shuts down, and one busy in a task can take many seconds).
START_SECONDS, STOP_SECONDS, TERM_SECONDS = 60.0, 20.0, 2.0
# `dask worker ARGS` after `prelude`, in a worker process of its own (no nanny).
WORKER_WITH_PRELUDE = "{prelude}\nfrom distributed.cli.dask_worker import main\nmain()\n"
WITHOUT_PANC = "import sys\nsys.modules['panc_cli'] = None  # import panc_cli fails"
OTHER_VERSION = "import panc_cli\npanc_cli.__version__ = '0.0.1'"


def free_port() -> int:
    """A TCP port of 127.0.0.1 that nothing listens on (as far as can be known)."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Cluster:
    """A scheduler at `address` (on `port`, default a free one) and the workers
    `add_worker` starts; `client` watches them."""

    def __init__(self, folder: Path, port: int | None = None) -> None:
        self.folder = folder
        self.port = free_port() if port is None else port
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.processes: list[subprocess.Popen[bytes]] = []
        self.scheduler = self._start(
            [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(self.port),
             "--no-dashboard"],
            "scheduler",
        )  # fmt: skip
        try:
            self.client = distributed.Client(self.address, timeout=START_SECONDS)
        except BaseException:
            self.scheduler.kill()
            raise

    def _start(self, command: list[str], name: str) -> subprocess.Popen[bytes]:
        log = open(self.folder / f"{name}.log", "wb")  # noqa: SIM115 - closed with the process
        process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)
        log.close()
        self.processes.append(process)
        return process

    def add_worker(self, prelude: str = "", nanny: bool = False) -> subprocess.Popen[bytes]:
        """Start a worker of one thread and wait until the scheduler has it; with `nanny`
        (not with a `prelude`), a nanny process that starts it again if it dies."""
        count = len(self.client.nthreads())
        arguments = [self.address, "--nthreads", "1", "--no-dashboard"]
        if prelude:
            code = WORKER_WITH_PRELUDE.format(prelude=prelude)
            command = [sys.executable, "-c", code, *arguments, "--no-nanny"]
        else:
            command = [DASK, "worker", *arguments, "--nanny" if nanny else "--no-nanny"]
        process = self._start(command, f"worker-{len(self.processes)}")
        self.client.wait_for_workers(count + 1, timeout=START_SECONDS)
        return process

    def worker_pids(self) -> dict[str, int]:
        """Each worker's address and the id of the process that computes its tasks."""
        return self.client.run(os.getpid)

    def lose_scheduler(self) -> None:
        """SIGKILL the scheduler (this client leaves it first, so as not to wait for it)."""
        self.client.close()
        self.scheduler.kill()
        self.scheduler.wait(timeout=STOP_SECONDS)

    def close(self) -> None:
        """Stop every process, the workers first; SIGKILL what does not end in time."""
        self.client.close()
        for process in reversed(self.processes):
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + TERM_SECONDS
        for process in self.processes:
            try:
                process.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(timeout=STOP_SECONDS)

    def __enter__(self) -> Cluster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
